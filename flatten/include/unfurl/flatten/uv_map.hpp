#pragma once
// A flattened segment: one 2D point per mesh vertex, in physical units (1 unit = 1 voxel), and the
// normalizations every flattener's output goes through.

#include <filesystem>
#include <string>
#include <vector>

#include "unfurl/core/math.hpp"
#include "unfurl/segment/mesh.hpp"

namespace unfurl::flatten {

struct UvMap {
  std::vector<Vec2d> uv;  ///< per vertex of the mesh it was computed for
  /// Uniform factor that was applied so the 2D area equals the 3D area (Sander's normalization).
  double scale = 1.0;
  /// Rotation (radians, counter-clockwise) applied to put the sheet's main axis horizontal.
  double rotation = 0.0;
  Vec2d min, max;  ///< bounding box of uv after normalization (min is (0, 0) after placement)
};

/// Signed 2D area of face f under uv (positive = counter-clockwise = same orientation as 3D).
double signedUvArea(const segment::Mesh& mesh, const std::vector<Vec2d>& uv, std::size_t f);

struct NormalizeOptions {
  bool scaleToArea = true;          ///< uniform scale so Σ|A2| = Σ A3
  bool preserveOrientation = true;  ///< mirror (u → −u) if most area is clockwise
  bool alignMainAxis = true;        ///< rotate the principal axis of the UV area to horizontal
  /// When non-zero (and alignMainAxis): rotate instead so that the direction in which up·p grows
  /// over the surface points along +v — text upright in an image whose top row is the largest v,
  /// for a scroll scanned standing with up = (0, 0, 1). Falls back to the principal axis when
  /// up·p hardly varies over the surface.
  Vec3d up{0.0, 0.0, 0.0};
  bool moveToOrigin = true;  ///< translate so the bounding box starts at (0, 0)
};

/// Applies the normalizations in the order of the fields and fills UvMap's bookkeeping.
/// \throw InvalidInputError if uv.size() != vertex count or the uv area is zero/non-finite.
UvMap normalizeUvMap(const segment::Mesh& mesh, std::vector<Vec2d> uv, const NormalizeOptions& options = {});

struct UvObjOptions {
  std::string textureFile;                  ///< written into an MTL beside the OBJ when set
  std::vector<std::string> headerComments;  ///< extra "# ..." lines
};

/// Writes the mesh with `vt` = uv normalized to [0, 1] (aspect kept: both divided by the larger
/// extent), the physical width and height in the header comments, and a JSON sidecar
/// "<path>.json" with width, height, scale, rotation and `extraJson` (a JSON object's text,
/// merged in) — e.g. the flattening result.
void writeUvObj(const std::filesystem::path& path, const segment::Mesh& mesh, const UvMap& map,
                const UvObjOptions& options = {}, const std::string& extraJson = "{}");

/// Reads the physical UVs back from an OBJ written by writeUvObj (vt × the extent in the header).
/// An OBJ without that header whose vt all lie in [0, 1] (normalized texture coordinates, as Volume
/// Cartographer and most tools write them) carries no size: its uvs are scaled uniformly so the
/// 2D area equals the 3D area (1 uv unit = 1 voxel), with a warning saying so, never taken as a
/// 1 × 1 voxel map. Other OBJs' vt and other sources (a tifxyz folder's grid uvs, a PLY's): the
/// uvs as they are. Warnings go to `warnings` when given.
/// \throw InvalidInputError if the mesh has no per-vertex UVs, or [0, 1] uvs of zero area.
std::vector<Vec2d> physicalUvs(const std::filesystem::path& objPath, const segment::Mesh& meshWithUvs,
                               std::vector<std::string>* warnings = nullptr);

}  // namespace unfurl::flatten
