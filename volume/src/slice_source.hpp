#pragma once
// Internal: scanner data as a sequence of z-slices converted to float. The readers (TIFF stacks,
// NRRD, MetaImage, the procedural phantom) implement SliceSource; ingest pulls slices from one and
// feeds a VolumeBuilder, so memory stays at one slice plus the growing grid. No OpenVDB here.

#include <array>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <vector>

namespace unfurl::volume::detail {

struct SliceSourceInfo {
  std::filesystem::path path;  ///< what was opened (folder or file)
  std::string format;          ///< "tiff-stack", "tiff-multipage", "nrrd", "metaimage", "vdb", "zarr", "phantom"
  std::string dtype;           ///< "uint8", "int8", "uint16", "int16", "uint32", "int32", "float32", "float64"
  int width = 0, height = 0, depth = 0;
  std::optional<double> voxelSizeUm;  ///< from the header / meta.json when it says
  /// The index (x, y, z) of slice 0's first voxel in the source's own index space: 0 for scanner
  /// data; a volume whose extent starts below 0 starts there. Outputs keep it (.vdb index,
  /// zarr level-0 translation), so segments of the source render from them unchanged.
  std::array<int, 3> indexOrigin{0, 0, 0};
  std::vector<std::string> warnings;  ///< non-fatal findings (e.g. 32-bit integers stored as float)
};

class SliceSource {
public:
  virtual ~SliceSource() = default;
  const SliceSourceInfo& info() const noexcept { return m_info; }
  /// Writes slice z (0 ≤ z < depth) as width × height floats, row-major (x fastest), converting
  /// integer samples exactly. z must increase from call to call (gaps allowed: streams skip).
  /// \throw IoError / InvalidInputError naming the file and the problem (truncated data, a slice
  /// whose size or type differs from the first...).
  virtual void readSlice(int z, float* out) = 0;
  /// Only [x0, x1) × [y0, y1) of each slice will be used (an ingest's crop): a source that can read
  /// part of a slice (a volume, a remote store) may leave the rest of `out` 0. Default: read all.
  virtual void restrictTo(int x0, int y0, int x1, int y1) { (void)x0, (void)y0, (void)x1, (void)y1; }

protected:
  SliceSourceInfo m_info;
};

/// A folder of single-page TIFF slices (sorted by the number in their names; a gap in the numbering
/// is an error), a Volume Cartographer volume folder (TIFFs + meta.json), or one multi-page TIFF.
std::unique_ptr<SliceSource> openTiffSource(const std::filesystem::path& path);
/// .nrrd (attached data) or .nhdr (detached data file); raw or gzip encoding; little/big endian.
std::unique_ptr<SliceSource> openNrrdSource(const std::filesystem::path& path);
/// .mhd + data file (or ElementDataFile = LOCAL), optionally zlib-compressed (CompressedData).
std::unique_ptr<SliceSource> openMetaImageSource(const std::filesystem::path& path);
/// A volume unfurl reads (a .vdb, a zarr folder or an http(s)/s3 URL of one) as slices in its own
/// index space from 0: slice z, row y, column x are its voxel (x, y, z) sampled at the voxel (its
/// stored value), 0 before its extent; an extent below 0 starts there, with a warning.
std::unique_ptr<SliceSource> openVolumeSlices(const std::string& pathOrUrl);
/// Dispatches on the path: an http(s):// or s3:// URL, a zarr folder or a .vdb → openVolumeSlices;
/// another directory or .tif/.tiff → TIFF; .nrrd/.nhdr → NRRD; .mhd/.mha → MetaImage.
/// \throw InvalidInputError for anything else (naming the accepted kinds).
std::unique_ptr<SliceSource> openSliceSource(const std::filesystem::path& path);

}  // namespace unfurl::volume::detail
