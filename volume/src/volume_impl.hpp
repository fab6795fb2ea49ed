#pragma once
// Internal: what a Volume holds. Includes OpenVDB: only for the module's grid-facing .cpp files.

#include <openvdb/openvdb.h>

#include <array>

#include "unfurl/volume/volume.hpp"

namespace unfurl::volume {
namespace zarr {
struct ZarrVolumeData;  // zarr_volume.hpp (no OpenVDB there)
}

struct Volume::Impl {
  openvdb::FloatGrid::ConstPtr floatGrid;    // exactly one of the two is set (or neither: empty)
  openvdb::DoubleGrid::ConstPtr doubleGrid;  //

  std::shared_ptr<const zarr::ZarrVolumeData> zarr;  // set: a zarr back-end (no grid)
  VolumeInfo info;
  // index = worldToIndex · (world, 1), world = indexToWorld · (index, 1): affine 3×4, row-major.
  std::array<double, 12> worldToIndex{1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0};
  std::array<double, 12> indexToWorld{1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0};
};

namespace detail {

/// Wraps a grid read from a file or built in memory: fills the info from the grid's metadata
/// (unfurl's keys when present, the tree otherwise) and the affine transform.
/// \throw InvalidInputError if the transform is not affine.
Volume makeVolume(openvdb::GridBase::ConstPtr grid, const std::filesystem::path& path);

/// Metadata keys unfurl writes.
inline constexpr const char* kMetaVoxelSize = "unfurl:voxel_size_um";
inline constexpr const char* kMetaSource = "unfurl:source";
inline constexpr const char* kMetaSourceDtype = "unfurl:source_dtype";
inline constexpr const char* kMetaIndexMin = "unfurl:index_min";
inline constexpr const char* kMetaDims = "unfurl:dims";
inline constexpr const char* kMetaVersion = "unfurl:version";
inline constexpr const char* kMetaCount = "unfurl:count";
inline constexpr const char* kMetaMin = "unfurl:min";
inline constexpr const char* kMetaMax = "unfurl:max";
inline constexpr const char* kMetaMean = "unfurl:mean";
/// "unfurl:percentile_0.1", "unfurl:percentile_1", ...
std::string percentileKey(double level);

}  // namespace detail
}  // namespace unfurl::volume
