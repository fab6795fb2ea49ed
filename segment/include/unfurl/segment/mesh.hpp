#pragma once
// The triangle mesh of a surface segment, struct-of-arrays: one array per attribute.

#include <array>
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "unfurl/core/math.hpp"

namespace unfurl::segment {

using Face = std::array<std::uint32_t, 3>;

/// Positions are in volume index space (voxels) unless the source file says otherwise.
/// Invariant (checked by validate()): normals and uvs are empty or have one entry per vertex;
/// every face index is < positions.size().
struct Mesh {
  std::vector<Vec3d> positions;
  std::vector<Vec3d> normals;  ///< per vertex, unit length, or empty
  std::vector<Vec2d> uvs;      ///< per vertex texture/sheet coordinates, or empty
  std::vector<Face> faces;     ///< counter-clockwise seen from the front side

  std::size_t vertexCount() const noexcept { return positions.size(); }
  std::size_t faceCount() const noexcept { return faces.size(); }
  bool hasNormals() const noexcept { return !normals.empty(); }
  bool hasUvs() const noexcept { return !uvs.empty(); }

  /// \throw InvalidInputError naming `what` (e.g. the file) and the first bad element.
  void validate(const std::string& what = "mesh") const;
};

/// Area of face f in 3D.
double faceArea(const Mesh& mesh, std::size_t f);
/// Unnormalized face normal (cross product of two edges, |n| = 2 × area).
Vec3d faceNormalVector(const Mesh& mesh, std::size_t f);
/// Sum of face areas.
double totalArea(const Mesh& mesh);

}  // namespace unfurl::segment
