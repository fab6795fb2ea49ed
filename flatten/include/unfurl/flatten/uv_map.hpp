#pragma once
// A flattened segment: one 2D point per mesh vertex, in physical units (1 unit = 1 voxel), and the
// normalizations every flattener's output goes through.

#include <filesystem>
#include <string>
#include <string_view>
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

/// The volume axis the top of the image points to (`--up`).
enum class UpAxis { None, PosX, NegX, PosY, NegY, PosZ, NegZ };
/// A mirror of the image (`--flip`): Horizontal turns left and right, Vertical top and bottom.
enum class ImageFlip { None, Horizontal, Vertical };

/// How a flattened segment is turned into an image: which side of the sheet it shows, which way is
/// up, and an optional mirror. Applied by orientUvMap() after normalizeUvMap(). The defaults are
/// unfurl's documented convention (README, "Orientation"): the sheet seen looking along its normals
/// (as Volume Cartographer shows a segment: its v runs down the image), −z (slice 0) at the top.
struct OrientOptions {
  /// None: keep the flattening's own frame (main axis horizontal). Otherwise rotate so that the
  /// direction in which this axis grows over the surface points to the top of the image. Default
  /// NegZ: the lowest slice index at the top, as one pages through a TIFF stack.
  UpAxis up = UpAxis::NegZ;
  /// true: the image shows the sheet as seen by a viewer looking along the normals (the normals
  /// point into the page). false: seen from the side the normals point to (unfurl < 0.16).
  bool lookAlongNormal = true;
  /// Turn the normals over first: sample and view from the other side of the sheet (the image is
  /// mirrored, as a real view from the other side would be).
  bool flipNormals = false;
  ImageFlip flip = ImageFlip::None;  ///< mirror applied last, in the image's frame
  /// The up axis is used only when it changes by at least this much per voxel along the surface
  /// (a sheet perpendicular to it keeps its frame, and OrientResult says so).
  double minUpGradient = 1e-3;
};

struct OrientResult {
  double rotation = 0.0;    ///< radians, counter-clockwise, applied for `up`
  bool upApplied = false;   ///< false for UpAxis::None or a sheet perpendicular to the axis
  double upGradient = 0.0;  ///< |∇(up·p)| over the uv map, per voxel
  bool mirrored = false;    ///< the uv map was mirrored an odd number of times (faces reversed)
};

UpAxis parseUpAxis(std::string_view name);  ///< "+x" … "-z", "none"; \throw InvalidInputError
const char* upAxisName(UpAxis axis);
Vec3d upVector(UpAxis axis);                      ///< unit vector, zero for None
ImageFlip parseImageFlip(std::string_view name);  ///< "none", "h", "v"; \throw InvalidInputError
const char* imageFlipName(ImageFlip flip);

/// Orients the image of a flattened segment: flips the normals if asked, mirrors the uv map for
/// the viewing side, rotates it for `up`, applies `flip`, and moves it back to the origin. Every
/// mirror keeps the uv map counter-clockwise by reversing the faces of `mesh` (so metrics, merging
/// and the solvers see no flipped faces) while the per-vertex normals used for sampling stay where
/// they were (they are computed first when the mesh has none): the image changes, the sampling
/// direction changes only with flipNormals.
/// \throw InvalidInputError if the uv count differs from the vertex count.
OrientResult orientUvMap(segment::Mesh& mesh, UvMap& map, const OrientOptions& options = {});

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
