// A volume unfurl reads (a .vdb, a zarr folder or URL) as a SliceSource, so ingest can crop,
// downsample or convert it like scanner data: its index space from 0 (or from below, where its
// extent starts there: SliceSourceInfo::indexOrigin), sampled at the voxels.

#include <algorithm>

#include "slice_source.hpp"
#include "unfurl/volume/volume.hpp"

namespace unfurl::volume::detail {

namespace {

class VolumeSlices final : public SliceSource {
public:
  explicit VolumeSlices(const std::string& pathOrUrl) : m_volume(openAnyVolume(pathOrUrl)) {
    const VolumeInfo& v = m_volume.info();
    const bool vdb = !isZarrFolder(pathOrUrl) && pathOrUrl.find("://") == std::string::npos;
    m_info.path = pathOrUrl;
    m_info.format = vdb ? "vdb" : "zarr";
    m_info.dtype = v.sourceDtype.empty() ? "float32" : v.sourceDtype;
    // Slice z, row y, column x are voxel (x, y, z) + indexOrigin of the volume's index space: the
    // store or grid an ingest writes keeps the coordinates the volume's segments use (air between
    // 0 and the extent, so tools that ignore a zarr's translation see the same indices).
    for (int a = 0; a < 3; ++a) m_min[std::size_t(a)] = std::min(0, v.indexMin[std::size_t(a)]);
    m_info.width = v.indexMin[0] + v.dims[0] - m_min[0];
    m_info.height = v.indexMin[1] + v.dims[1] - m_min[1];
    m_info.depth = v.indexMin[2] + v.dims[2] - m_min[2];
    m_info.voxelSizeUm = v.voxelSizeUm;
    m_info.indexOrigin = m_min;
    // The volume's warnings, named by it (a zarr store by its name without a URL's credentials).
    for (const std::string& w : v.warnings) m_info.warnings.push_back((vdb ? pathOrUrl : v.source) + ": " + w);
    m_x1 = m_info.width, m_y1 = m_info.height;
  }

  void restrictTo(int x0, int y0, int x1, int y1) override {
    m_x0 = std::clamp(x0, 0, m_info.width), m_x1 = std::clamp(x1, m_x0, m_info.width);
    m_y0 = std::clamp(y0, 0, m_info.height), m_y1 = std::clamp(y1, m_y0, m_info.height);
  }

  // Nearest sampling at voxel centres: the stored values, fetched (for a zarr) only for the rows
  // and columns asked for, the next slice's chunks prefetched in one batch.
  void readSlice(int z, float* out) override {
    std::fill(out, out + std::size_t(m_info.width) * std::size_t(m_info.height), 0.0f);
    if (m_x1 <= m_x0 || m_y1 <= m_y0) return;
    const Vec3d lo{double(m_min[0] + m_x0), double(m_min[1] + m_y0), double(m_min[2] + z)};
    prefetch(m_volume, Box3d{lo, Vec3d{double(m_min[0] + m_x1 - 1), double(m_min[1] + m_y1 - 1), lo.z}});
    for (int y = m_y0; y < m_y1; ++y) {
      m_sampler.sampleLine(Vec3d{lo.x, double(m_min[1] + y), lo.z}, Vec3d{1, 0, 0}, m_x1 - m_x0,
                           out + std::size_t(y) * std::size_t(m_info.width) + std::size_t(m_x0));
    }
  }

private:
  Volume m_volume;
  Sampler m_sampler = m_volume.sampler(Interpolation::Nearest);
  std::array<int, 3> m_min{};
  int m_x0 = 0, m_y0 = 0, m_x1 = 0, m_y1 = 0;
};

}  // namespace

std::unique_ptr<SliceSource> openVolumeSlices(const std::string& pathOrUrl) {
  return std::make_unique<VolumeSlices>(pathOrUrl);
}

}  // namespace unfurl::volume::detail
