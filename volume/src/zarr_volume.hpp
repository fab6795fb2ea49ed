#pragma once
// Internal: what a zarr-backed Volume holds (Volume::Impl::zarr), without OpenVDB.

#include <array>
#include <memory>

#include "unfurl/volume/volume.hpp"
#include "zarr_array.hpp"

namespace unfurl::volume::zarr {

struct ZarrVolumeData {
  std::shared_ptr<const ZarrArray> array;
  /// Level-0 index p → this level's array index q = p · levelScale + levelOffset (per x, y, z).
  std::array<double, 3> levelScale{1, 1, 1}, levelOffset{0, 0, 0};
  bool identity = true;  ///< levelScale 1 and levelOffset 0: p is used as is (bit-identical)
};

}  // namespace unfurl::volume::zarr

namespace unfurl::volume::detail {
/// Wraps zarr data in a Volume (volume_file.cpp, where Volume::Impl is complete).
Volume makeZarrVolume(std::shared_ptr<const zarr::ZarrVolumeData> data, VolumeInfo info,
                      const std::array<double, 12>& worldToIndex, const std::array<double, 12>& indexToWorld);
/// The zarr back-end of a volume, or nullptr for a .vdb / empty volume.
const zarr::ZarrVolumeData* zarrData(const Volume& volume);
}  // namespace unfurl::volume::detail
