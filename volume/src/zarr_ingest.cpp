// ingest SRC -o OUT.zarr: slices from a SliceSource (TIFF, NRRD, MetaImage) or from a .vdb
// (through a nearest sampler at voxel centres: exact stored values) → crop → ZarrVolumeWriter.

#include <algorithm>
#include <chrono>

#include "slice_source.hpp"
#include "unfurl/core/error.hpp"
#include "unfurl/volume/zarr_write.hpp"

namespace unfurl::volume {

namespace {

bool isVdb(const std::filesystem::path& p) {
  std::string ext = p.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return char(std::tolower(c)); });
  return ext == ".vdb";
}

// A .vdb as slices (x fastest) in its own index space: slice z, row y, column x are its voxel
// (x, y, z), from index 0 to the end of its extent (air before the extent is stored as 0), so the
// store's array indices are the coordinates its segments use. An extent that starts below 0 starts
// the store there instead, with a warning (a zarr array has no negative indices).
class VdbSlices final : public detail::SliceSource {
public:
  explicit VdbSlices(const std::filesystem::path& path) : m_volume(openVolume(path)) {
    const VolumeInfo& v = m_volume.info();
    m_info.path = path;
    m_info.format = "vdb";
    m_info.dtype = v.sourceDtype.empty() ? "float32" : v.sourceDtype;
    for (int a = 0; a < 3; ++a) m_min[std::size_t(a)] = std::min(0, v.indexMin[std::size_t(a)]);
    m_info.width = v.indexMin[0] + v.dims[0] - m_min[0];
    m_info.height = v.indexMin[1] + v.dims[1] - m_min[1];
    m_info.depth = v.indexMin[2] + v.dims[2] - m_min[2];
    m_info.voxelSizeUm = v.voxelSizeUm;
    if (m_min != std::array<int, 3>{0, 0, 0}) {
      m_info.warnings.push_back("the volume's extent starts at index (" + std::to_string(v.indexMin[0]) + ", " +
                                std::to_string(v.indexMin[1]) + ", " + std::to_string(v.indexMin[2]) +
                                "), below 0: the store's voxel (0, 0, 0) is its voxel (" + std::to_string(m_min[0]) +
                                ", " + std::to_string(m_min[1]) + ", " + std::to_string(m_min[2]) +
                                "); shift segments by the opposite to render them from it");
    }
  }
  void readSlice(int z, float* out) override {
    Sampler s = m_volume.sampler(Interpolation::Nearest);
    for (int y = 0; y < m_info.height; ++y)
      s.sampleLine(Vec3d{double(m_min[0]), double(m_min[1] + y), double(m_min[2] + z)}, Vec3d{1, 0, 0}, m_info.width,
                   out + std::size_t(y) * m_info.width);
  }

private:
  Volume m_volume;
  std::array<int, 3> m_min{};
};

}  // namespace

ZarrIngestResult ingestToZarr(const std::filesystem::path& sourcePath, const std::filesystem::path& output,
                              const IngestOptions& ingest, const ZarrVolumeOptions& options, const Progress& progress) {
  const auto t0 = std::chrono::steady_clock::now();
  if (ingest.threshold)
    throw InvalidInputError("a zarr output stores every voxel: --threshold applies to .vdb outputs only");
  if (ingest.downsample != 1)
    throw InvalidInputError("a zarr output has its own pyramid: use levels (--levels) instead of --downsample");
  std::unique_ptr<detail::SliceSource> source =
      isVdb(sourcePath) ? std::make_unique<VdbSlices>(sourcePath) : detail::openSliceSource(sourcePath);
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
