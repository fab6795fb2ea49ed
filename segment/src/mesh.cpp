#include "unfurl/segment/mesh.hpp"

#include <string>

#include "unfurl/core/error.hpp"

namespace unfurl::segment {

void Mesh::validate(const std::string& what) const {
  const std::size_t n = positions.size();
  if (!normals.empty() && normals.size() != n) {
    throw InvalidInputError(what + ": " + std::to_string(normals.size()) + " normals for " + std::to_string(n) +
                            " vertices");
  }
  if (!uvs.empty() && uvs.size() != n) {
    throw InvalidInputError(what + ": " + std::to_string(uvs.size()) + " uvs for " + std::to_string(n) + " vertices");
  }
  for (std::size_t f = 0; f < faces.size(); ++f) {
    for (int c = 0; c < 3; ++c) {
      if (faces[f][c] >= n) {
        throw InvalidInputError(what + ": face " + std::to_string(f) + " references vertex " +
                                std::to_string(faces[f][c]) + ", but there are " + std::to_string(n) + " vertices");
      }
    }
  }
}

Vec3d faceNormalVector(const Mesh& mesh, std::size_t f) {
  const Face& t = mesh.faces[f];
  const Vec3d a = mesh.positions[t[0]];
  return cross(mesh.positions[t[1]] - a, mesh.positions[t[2]] - a);
}

double faceArea(const Mesh& mesh, std::size_t f) { return 0.5 * norm(faceNormalVector(mesh, f)); }

double totalArea(const Mesh& mesh) {
  double sum = 0.0;
  for (std::size_t f = 0; f < mesh.faces.size(); ++f) sum += faceArea(mesh, f);
  return sum;
}

}  // namespace unfurl::segment
