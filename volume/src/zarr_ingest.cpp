// ingest SRC -o OUT.zarr: slices from a SliceSource (TIFF, NRRD, MetaImage, or a volume: a .vdb
// or another zarr store, local or remote) → crop → ZarrVolumeWriter.

#include <algorithm>
#include <chrono>

#include "slice_source.hpp"
#include "unfurl/core/error.hpp"
#include "unfurl/volume/zarr_write.hpp"

namespace unfurl::volume {

ZarrIngestResult ingestToZarr(const std::filesystem::path& sourcePath, const std::filesystem::path& output,
                              const IngestOptions& ingest, const ZarrVolumeOptions& options, const Progress& progress) {
  const auto t0 = std::chrono::steady_clock::now();
  if (ingest.threshold)
    throw InvalidInputError("a zarr output stores every voxel: --threshold applies to .vdb outputs only");
  if (ingest.downsample != 1)
    throw InvalidInputError("a zarr output has its own pyramid: use levels (--levels) instead of --downsample");
  std::unique_ptr<detail::SliceSource> source = detail::openSliceSource(sourcePath);
  const detail::SliceSourceInfo& s = source->info();
  ZarrIngestResult result;
  result.source = {s.path, s.format, s.dtype, {s.width, s.height, s.depth}, s.voxelSizeUm, s.warnings};
  result.warnings = s.warnings;

  std::array<int, 3> lo{0, 0, 0}, hi{s.width, s.height, s.depth};
  if (ingest.crop) {
    const auto& c = *ingest.crop;
    for (int a = 0; a < 3; ++a) {
      lo[a] = std::clamp(c[std::size_t(a)], 0, hi[a]);
      hi[a] = std::clamp(c[std::size_t(a) + 3], 0, hi[a]);
    }
    if (hi[0] <= lo[0] || hi[1] <= lo[1] || hi[2] <= lo[2])
      throw InvalidInputError(fileMessage(s.path, "the crop box misses the volume (" + std::to_string(s.width) + " x " +
                                                      std::to_string(s.height) + " x " + std::to_string(s.depth) +
                                                      " voxels)"));
  }
  ZarrVolumeOptions o = options;
  if (s.dtype == "uint8") {
    o.dtype = ZarrDtype::UInt8;
  } else if (s.dtype == "uint16") {
    o.dtype = ZarrDtype::UInt16;
  } else {
    o.dtype = ZarrDtype::Float32;
    if (s.dtype == "uint32" || s.dtype == "int32" || s.dtype == "float64")
      result.warnings.push_back(s.path.string() + ": " + s.dtype +
                                " samples are stored as float32 (integers above 2^24 and doubles are rounded)");
  }
  if (ingest.voxelSizeUm) {
    o.voxelSizeUm = *ingest.voxelSizeUm;
  } else if (s.voxelSizeUm) {
    o.voxelSizeUm = *s.voxelSizeUm;
  } else {
    o.voxelSizeUm = 1.0;
    result.warnings.push_back(s.path.string() +
                              ": the source gives no voxel size; 1 µm assumed (set it with --voxel-size)");
  }
  // The store's first voxel keeps its index (the level-0 translation), so a crop's voxels stay
  // where the source's segments expect them (openZarrVolume places the array there).
  for (int a = 0; a < 3; ++a) o.indexOrigin[std::size_t(a)] = s.indexOrigin[std::size_t(a)] + lo[a];
  source->restrictTo(lo[0], lo[1], hi[0], hi[1]);
  const std::array<int, 3> dims{hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]};
  ZarrVolumeWriter writer(output, dims, o);
  std::vector<float> slice(std::size_t(s.width) * s.height), cropped(std::size_t(dims[0]) * dims[1]);
  for (int z = lo[2]; z < hi[2]; ++z) {
    progress.report(double(z - lo[2]) / double(dims[2]), "read");
    source->readSlice(z, slice.data());
    for (int y = 0; y < dims[1]; ++y)
      std::copy_n(&slice[std::size_t(y + lo[1]) * s.width + lo[0]], dims[0], &cropped[std::size_t(y) * dims[0]]);
    writer.addSlice(cropped.data());
    ++result.slicesRead;
  }
  progress.check();
  result.zarr = writer.finish();
  progress.report(1.0, "read");
  result.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return result;
}

}  // namespace unfurl::volume
