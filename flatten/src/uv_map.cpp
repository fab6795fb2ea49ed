// UV map normalizations (area scale, orientation, main axis, placement) and the UV OBJ output with
// its physical size in the header and a JSON sidecar.

#include "unfurl/flatten/uv_map.hpp"

#include <algorithm>
#include <cctype>
#include <charconv>
#include <cmath>
#include <nlohmann/json.hpp>
#include <string>
#include <string_view>
#include <system_error>

#include "unfurl/core/atomic_file.hpp"
#include "unfurl/core/error.hpp"
#include "unfurl/core/stream_reader.hpp"
#include "unfurl/segment/io.hpp"
#include "unfurl/segment/normals.hpp"

namespace unfurl::flatten {
namespace {

using segment::Mesh;

/// The header line physicalUvs() reads back: "uv normalization: origin X Y extent E".
constexpr std::string_view kNormalizationKey = "uv normalization:";

/// Shortest round-trip text of a double.
std::string formatNumber(double value) {
  char buffer[32];
  const auto [end, ec] = std::to_chars(buffer, buffer + sizeof(buffer), value);
  return ec == std::errc() ? std::string(buffer, end) : std::string("nan");
}

void requireUvCount(const Mesh& mesh, const std::vector<Vec2d>& uv, std::string_view what) {
  if (uv.size() != mesh.vertexCount()) {
    throw InvalidInputError(std::string(what) + ": " + std::to_string(uv.size()) + " uvs for a mesh with " +
                            std::to_string(mesh.vertexCount()) + " vertices");
  }
}

struct Bounds {
  Vec2d min{INFINITY, INFINITY}, max{-INFINITY, -INFINITY};
};

Bounds boundsOf(const std::vector<Vec2d>& uv) {
  Bounds b;
  for (const Vec2d& p : uv) {
    b.min = {std::min(b.min.x, p.x), std::min(b.min.y, p.y)};
    b.max = {std::max(b.max.x, p.x), std::max(b.max.y, p.y)};
  }
  return b;
}

}  // namespace

double signedUvArea(const Mesh& mesh, const std::vector<Vec2d>& uv, std::size_t f) {
  if (f >= mesh.faceCount()) {
    throw InvalidInputError("signedUvArea: face " + std::to_string(f) + " out of range (the mesh has " +
                            std::to_string(mesh.faceCount()) + " faces)");
  }
  const segment::Face& face = mesh.faces[f];
  if (face[0] >= uv.size() || face[1] >= uv.size() || face[2] >= uv.size()) {
    throw InvalidInputError("signedUvArea: face " + std::to_string(f) + " references a vertex without a uv");
  }
  return 0.5 * cross(uv[face[1]] - uv[face[0]], uv[face[2]] - uv[face[0]]);
}

UvMap normalizeUvMap(const Mesh& mesh, std::vector<Vec2d> uv, const NormalizeOptions& options) {
  requireUvCount(mesh, uv, "normalizeUvMap");
  for (std::size_t v = 0; v < uv.size(); ++v) {
    if (!isFinite(uv[v]))
      throw InvalidInputError("normalizeUvMap: uv of vertex " + std::to_string(v) + " is not finite");
  }
  double signedTotal = 0.0, absoluteTotal = 0.0;
  for (std::size_t f = 0; f < mesh.faceCount(); ++f) {
    const double a = signedUvArea(mesh, uv, f);
    signedTotal += a;
    absoluteTotal += std::abs(a);
  }
  if (!(absoluteTotal > 0.0) || !std::isfinite(absoluteTotal)) {
    throw InvalidInputError("normalizeUvMap: the uv map has zero area");
  }

  UvMap map;
  if (options.scaleToArea) {
    const double area3 = segment::totalArea(mesh);
    if (!(area3 > 0.0) || !std::isfinite(area3)) throw InvalidInputError("normalizeUvMap: the mesh has zero area");
    map.scale = std::sqrt(area3 / absoluteTotal);
    for (Vec2d& p : uv) p = p * map.scale;
  }
  if (options.preserveOrientation && signedTotal < 0.0) {
    for (Vec2d& p : uv) p.x = -p.x;  // most area is clockwise: mirror it back
  }
  if (options.alignMainAxis) {
    // Covariance of the area-weighted UV point distribution: the centroids weighted by area plus
    // each triangle's own spread, (A/12) Σ_i (v_i − c)(v_i − c)ᵀ, so that it is the exact second
    // moment of the UV area and does not depend on how the area is triangulated (with centroids
    // alone, a rectangle split along parallel diagonals would come out a few mrad off its sides).
    // Its principal axis at angle θ is turned to the u axis by a rotation of −θ about the mean.
    double weight = 0.0;
    Vec2d mean{};
    std::vector<Vec2d> centroids(mesh.faceCount());
    std::vector<double> weights(mesh.faceCount());
    for (std::size_t f = 0; f < mesh.faceCount(); ++f) {
      const segment::Face& face = mesh.faces[f];
      centroids[f] = (uv[face[0]] + uv[face[1]] + uv[face[2]]) / 3.0;
      weights[f] = std::abs(signedUvArea(mesh, uv, f));
      weight += weights[f];
      mean += centroids[f] * weights[f];
    }
    mean = mean / weight;
    double cxx = 0.0, cxy = 0.0, cyy = 0.0;
    for (std::size_t f = 0; f < mesh.faceCount(); ++f) {
      const segment::Face& face = mesh.faces[f];
      const Vec2d d = centroids[f] - mean;
      double sxx = 0.0, sxy = 0.0, syy = 0.0;
      for (const std::uint32_t v : face) {
        const Vec2d e = uv[v] - centroids[f];
        sxx += e.x * e.x;
        sxy += e.x * e.y;
        syy += e.y * e.y;
      }
      cxx += weights[f] * (d.x * d.x + sxx / 12.0);
      cxy += weights[f] * (d.x * d.y + sxy / 12.0);
      cyy += weights[f] * (d.y * d.y + syy / 12.0);
    }
    const double theta = 0.5 * std::atan2(2.0 * cxy, cxx - cyy);  // in [−π/2, π/2]
    map.rotation = -theta;
    if (options.up != Vec3d{}) {
      // Least-squares gradient g of w = up·p over the uv points: g = C_uu⁻¹ C_uw (area-weighted
      // like the covariance above, per face centroid).
      double wMean = 0.0;
      std::vector<double> w(mesh.faceCount());
      for (std::size_t f = 0; f < mesh.faceCount(); ++f) {
        const segment::Face& face = mesh.faces[f];
        w[f] = dot(mesh.positions[face[0]] + mesh.positions[face[1]] + mesh.positions[face[2]], options.up) / 3.0;
        wMean += weights[f] * w[f];
      }
      wMean /= weight;
      // Exact second moments of the linear w over each uv triangle: centroid term + own spread.
      double cxw = 0.0, cyw = 0.0, ww = 0.0;
      for (std::size_t f = 0; f < mesh.faceCount(); ++f) {
        const segment::Face& face = mesh.faces[f];
        const Vec2d d = centroids[f] - mean;
        double sxw = 0.0, syw = 0.0, sww = 0.0;
        for (const std::uint32_t v : face) {
          const Vec2d e = uv[v] - centroids[f];
          const double dw = dot(mesh.positions[v], options.up) - w[f];
          sxw += e.x * dw;
          syw += e.y * dw;
          sww += dw * dw;
        }
        cxw += weights[f] * (d.x * (w[f] - wMean) + sxw / 12.0);
        cyw += weights[f] * (d.y * (w[f] - wMean) + syw / 12.0);
        ww += weights[f] * ((w[f] - wMean) * (w[f] - wMean) + sww / 12.0);
      }
      const double det = cxx * cyy - cxy * cxy;
      const Vec2d g{(cyy * cxw - cxy * cyw) / det, (cxx * cyw - cxy * cxw) / det};
      // Significant when up·p varies by more than a small fraction of the surface's extent.
      if (det > 0.0 && ww > 1e-6 * (cxx + cyy)) {
        map.rotation = kPi / 2.0 - std::atan2(g.y, g.x);  // turns g onto +v
      }
    }
    const double c = std::cos(map.rotation), s = std::sin(map.rotation);
    for (Vec2d& p : uv) {
      const Vec2d d = p - mean;
      p = mean + Vec2d{c * d.x - s * d.y, s * d.x + c * d.y};
    }
  }
  Bounds b = boundsOf(uv);
  if (options.moveToOrigin) {
    const Vec2d shift = b.min;
    for (Vec2d& p : uv) p -= shift;
    b = boundsOf(uv);
  }
  map.min = b.min;
  map.max = b.max;
  map.uv = std::move(uv);
  return map;
}

UpAxis parseUpAxis(std::string_view name) {
  static constexpr std::pair<std::string_view, UpAxis> kNames[] = {
      {"none", UpAxis::None}, {"+x", UpAxis::PosX}, {"-x", UpAxis::NegX}, {"+y", UpAxis::PosY},
      {"-y", UpAxis::NegY},   {"+z", UpAxis::PosZ}, {"-z", UpAxis::NegZ}};
  for (const auto& [n, a] : kNames) {
    if (name == n) return a;
  }
  throw InvalidInputError("up axis wants +x, -x, +y, -y, +z, -z or none, got '" + std::string(name) + "'");
}

const char* upAxisName(UpAxis axis) {
  switch (axis) {
    case UpAxis::PosX: return "+x";
    case UpAxis::NegX: return "-x";
    case UpAxis::PosY: return "+y";
    case UpAxis::NegY: return "-y";
    case UpAxis::PosZ: return "+z";
    case UpAxis::NegZ: return "-z";
    case UpAxis::None: break;
  }
  return "none";
}

Vec3d upVector(UpAxis axis) {
  switch (axis) {
    case UpAxis::PosX: return {1.0, 0.0, 0.0};
    case UpAxis::NegX: return {-1.0, 0.0, 0.0};
    case UpAxis::PosY: return {0.0, 1.0, 0.0};
    case UpAxis::NegY: return {0.0, -1.0, 0.0};
    case UpAxis::PosZ: return {0.0, 0.0, 1.0};
    case UpAxis::NegZ: return {0.0, 0.0, -1.0};
    case UpAxis::None: break;
  }
  return {};
}

ImageFlip parseImageFlip(std::string_view name) {
  if (name == "none") return ImageFlip::None;
  if (name == "h") return ImageFlip::Horizontal;
  if (name == "v") return ImageFlip::Vertical;
  throw InvalidInputError("flip wants none, h or v, got '" + std::string(name) + "'");
}

const char* imageFlipName(ImageFlip flip) {
  return flip == ImageFlip::Horizontal ? "h" : flip == ImageFlip::Vertical ? "v" : "none";
}

OrientResult orientUvMap(Mesh& mesh, UvMap& map, const OrientOptions& options) {
  requireUvCount(mesh, map.uv, "orientUvMap");
  OrientResult result;
  const bool viewMirror = options.lookAlongNormal != options.flipNormals;  // each is one mirror
  const bool odd = viewMirror != (options.flip != ImageFlip::None);
  if ((odd || options.flipNormals) && !mesh.hasNormals()) segment::computeVertexNormals(mesh);
  if (options.flipNormals) {
    for (Vec3d& n : mesh.normals) n = -n;
  }
  std::vector<Vec2d>& uv = map.uv;
  if (viewMirror) {
    for (Vec2d& p : uv) p.x = -p.x;
  }
  const Vec3d up = upVector(options.up);
  if (up != Vec3d{}) {
    // Area-weighted mean of the per-face gradients of w = up·p over the uv plane.
    Vec2d g{};
    double weight = 0.0;
    for (const segment::Face& f : mesh.faces) {
      const Vec2d e1 = uv[f[1]] - uv[f[0]], e2 = uv[f[2]] - uv[f[0]];
      const double det = cross(e1, e2);
      if (!(std::abs(det) > 0.0)) continue;
      const double w1 = dot(mesh.positions[f[1]] - mesh.positions[f[0]], up);
      const double w2 = dot(mesh.positions[f[2]] - mesh.positions[f[0]], up);
      // Solve [e1; e2] g_f = [w1; w2].
      const Vec2d gf{(w1 * e2.y - w2 * e1.y) / det, (e1.x * w2 - e2.x * w1) / det};
      const double a = 0.5 * std::abs(det);
      g += gf * a;
      weight += a;
    }
    if (weight > 0.0) g = g / weight;
    result.upGradient = std::sqrt(dot(g, g));
    if (std::isfinite(result.upGradient) && result.upGradient >= options.minUpGradient) {
      result.rotation = kPi / 2.0 - std::atan2(g.y, g.x);  // turns g onto +v (the top of the image)
      result.upApplied = true;
      const double c = std::cos(result.rotation), s = std::sin(result.rotation);
      for (Vec2d& p : uv) p = Vec2d{c * p.x - s * p.y, s * p.x + c * p.y};
    }
  }
  if (options.flip == ImageFlip::Horizontal) {
    for (Vec2d& p : uv) p.x = -p.x;
  } else if (options.flip == ImageFlip::Vertical) {
    for (Vec2d& p : uv) p.y = -p.y;
  }
  if (odd) {
    for (segment::Face& f : mesh.faces) std::swap(f[1], f[2]);  // counter-clockwise again
  }
  result.mirrored = odd;
  const Bounds b = boundsOf(uv);
  for (Vec2d& p : uv) p -= b.min;
  map.min = {0.0, 0.0};
  map.max = b.max - b.min;
  map.rotation += result.rotation;
  return result;
}

void writeUvObj(const std::filesystem::path& path, const Mesh& mesh, const UvMap& map, const UvObjOptions& options,
                const std::string& extraJson) {
  requireUvCount(mesh, map.uv, "writeUvObj");
  nlohmann::json sidecar;
  try {
    sidecar = nlohmann::json::parse(extraJson.empty() ? std::string("{}") : extraJson);
  } catch (const nlohmann::json::exception& e) {  // parse errors, and number overflow (out_of_range 406)
    throw InvalidInputError(fileMessage(path, std::string("extra JSON for the sidecar is malformed: ") + e.what()));
  }
  if (!sidecar.is_object()) throw InvalidInputError(fileMessage(path, "extra JSON for the sidecar is not an object"));

  const Bounds b = boundsOf(map.uv);
  const double width = b.max.x - b.min.x, height = b.max.y - b.min.y;
  const double extent = std::max(width, height);
  if (!(extent > 0.0) || !std::isfinite(extent)) {
    throw InvalidInputError(fileMessage(path, "the uv map has no extent (empty, a point, or not finite)"));
  }

  Mesh out = mesh;
  out.uvs.resize(map.uv.size());
  for (std::size_t v = 0; v < map.uv.size(); ++v) out.uvs[v] = (map.uv[v] - b.min) / extent;

  segment::ObjWriteOptions objOptions;
  objOptions.textureFile = options.textureFile;
  objOptions.headerComments = {
      "unfurl uv map (1 uv unit = 1 voxel): vt = (uv - origin) / extent",
      "physical size: width " + formatNumber(width) + " height " + formatNumber(height) + " voxels",
      std::string(kNormalizationKey) + " origin " + formatNumber(b.min.x) + " " + formatNumber(b.min.y) + " extent " +
          formatNumber(extent),
  };
  objOptions.headerComments.insert(objOptions.headerComments.end(), options.headerComments.begin(),
                                   options.headerComments.end());
  segment::writeObj(path, out, objOptions);

  // The sidecar: the caller's keys, then ours (which describe this file and take precedence).
  sidecar["obj"] = path.filename().string();
  sidecar["units"] = "voxels";
  sidecar["width"] = width;
  sidecar["height"] = height;
  sidecar["scale"] = map.scale;
  sidecar["rotation"] = map.rotation;
  sidecar["uv_origin"] = {b.min.x, b.min.y};
  sidecar["uv_extent"] = extent;
  if (!options.textureFile.empty()) sidecar["texture"] = options.textureFile;
  writeTextFile(std::filesystem::path(path.string() + ".json"), sidecar.dump(2) + "\n");
}

std::vector<Vec2d> physicalUvs(const std::filesystem::path& objPath, const Mesh& meshWithUvs,
                               std::vector<std::string>* warnings) {
  if (!meshWithUvs.hasUvs()) {
    throw InvalidInputError(fileMessage(objPath, "the mesh has no per-vertex texture coordinates (vt)"));
  }
  // Only writeUvObj's OBJs hold a normalization header; a tifxyz folder's uvs are its grid in voxels.
  std::string ext = objPath.extension().string();
  for (char& c : ext) c = char(std::tolower(static_cast<unsigned char>(c)));
  if (ext != ".obj" || std::filesystem::is_directory(objPath)) return meshWithUvs.uvs;
  StreamReader reader(objPath);
  std::string_view line;
  while (reader.nextLine(line)) {
    const std::size_t first = line.find_first_not_of(" \t\r");
    if (first == std::string_view::npos) continue;  // blank line
    if (line[first] != '#') break;                  // the header ends at the first statement
    std::string_view text = line.substr(first + 1);
    const std::size_t start = text.find_first_not_of(" \t");
    if (start == std::string_view::npos) continue;
    text = text.substr(start);
    if (text.substr(0, kNormalizationKey.size()) != kNormalizationKey) continue;
    text.remove_prefix(kNormalizationKey.size());
    double ox = 0.0, oy = 0.0, extent = 0.0;
    const bool ok = nextToken(text) == "origin" && parseNumber(nextToken(text), ox) &&
                    parseNumber(nextToken(text), oy) && nextToken(text) == "extent" &&
                    parseNumber(nextToken(text), extent) && nextToken(text).empty();
    if (!ok || !std::isfinite(ox) || !std::isfinite(oy) || !std::isfinite(extent) || !(extent > 0.0)) {
      reader.failAtLine(
          "malformed uv normalization comment (expected \"uv normalization: origin X Y extent E\", "
          "E > 0)");
    }
    std::vector<Vec2d> uv(meshWithUvs.uvs.size());
    for (std::size_t v = 0; v < uv.size(); ++v) uv[v] = meshWithUvs.uvs[v] * extent + Vec2d{ox, oy};
    return uv;
  }
  // No size header. Normalized texture coordinates ([0, 1]) say nothing about the physical size:
  // take it from the surface (2D area = 3D area), as unfurl's own flattenings are normalized.
  const Bounds b = boundsOf(meshWithUvs.uvs);
  if (!(b.min.x >= 0.0 && b.min.y >= 0.0 && b.max.x <= 1.0 && b.max.y <= 1.0)) return meshWithUvs.uvs;
  double uvArea = 0.0;
  for (std::size_t f = 0; f < meshWithUvs.faceCount(); ++f)
    uvArea += std::abs(signedUvArea(meshWithUvs, meshWithUvs.uvs, f));
  const double area = segment::totalArea(meshWithUvs);
  if (!(uvArea > 0.0) || !(area > 0.0) || !std::isfinite(area)) {
    throw InvalidInputError(fileMessage(objPath,
                                        "its texture coordinates lie in [0, 1] without a size header, and "
                                        "their area (" +
                                            formatNumber(uvArea) + ") or the surface's (" + formatNumber(area) +
                                            " voxels²) is zero: no physical size"));
  }
  const double factor = std::sqrt(area / uvArea);
  if (warnings) {
    warnings->push_back(
        fileMessage(objPath, "texture coordinates lie in [0, 1] and carry no unfurl size header: scaled by " +
                                 formatNumber(factor) + " so the uv area equals the surface area (" +
                                 formatNumber(area) + " voxels²)"));
  }
  std::vector<Vec2d> uv(meshWithUvs.uvs.size());
  for (std::size_t v = 0; v < uv.size(); ++v) uv[v] = meshWithUvs.uvs[v] * factor;
  return uv;
}

}  // namespace unfurl::flatten
