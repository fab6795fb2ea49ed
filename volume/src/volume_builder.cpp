// VolumeBuilder: grows a FloatGrid slice by slice and gathers intensity statistics on the way.
// The only file that edits grids (each such translation unit instantiates the whole tree).

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstring>
#include <limits>
#include <vector>

#include "unfurl/core/error.hpp"
#include "unfurl/core/version.hpp"
#include "volume_impl.hpp"

namespace unfurl::volume {
namespace {

// A key for every float that orders like the float: sign, exponent and the top 7 mantissa bits.
inline std::uint32_t orderedKey(float v) {
  const std::uint32_t bits = std::bit_cast<std::uint32_t>(v);
  const std::uint32_t ordered = (bits & 0x80000000u) ? ~bits : (bits | 0x80000000u);
  return ordered >> 16;
}

// The smallest float with a given key (the inverse of orderedKey on the bin's low end).
inline float keyLowValue(std::uint32_t key) {
  const std::uint32_t ordered = key << 16;
  const std::uint32_t bits = (ordered & 0x80000000u) ? (ordered & 0x7fffffffu) : ~ordered;
  return std::bit_cast<float>(bits);
}

// Streaming statistics: exact histogram while every value is an integer in [0, 65535], a float-key
// histogram always.
struct StatsAccumulator {
  std::uint64_t count = 0;
  double sum = 0.0;
  float min = std::numeric_limits<float>::infinity(), max = -std::numeric_limits<float>::infinity();
  bool integral = true;
  std::vector<std::uint64_t> exact = std::vector<std::uint64_t>(65536, 0);
  std::vector<std::uint64_t> keyed = std::vector<std::uint64_t>(65536, 0);

  void add(float v) {
    ++count;
    sum += v;
    min = std::min(min, v);
    max = std::max(max, v);
    ++keyed[orderedKey(v)];
    if (integral) {
      if (v >= 0.0f && v <= 65535.0f && v == std::nearbyint(v)) {
        ++exact[std::size_t(v)];
      } else {
        integral = false;
      }
    }
  }

  IntensityStats result() const {
    IntensityStats s;
    s.count = count;
    if (count == 0) return s;
    s.min = min;
    s.max = max;
    s.mean = sum / double(count);
    const auto& hist = integral ? exact : keyed;
    for (std::size_t i = 0; i < s.percentiles.size(); ++i) {
      // Nearest rank: the smallest value with at least ceil(p·N) values at or below it.
      const double level = IntensityStats::kPercentileLevels[i] / 100.0;
      const std::uint64_t rank = std::max<std::uint64_t>(1, std::uint64_t(std::ceil(level * double(count))));
      std::uint64_t seen = 0;
      std::size_t bin = 0;
      while (bin < hist.size() && (seen += hist[bin]) < rank) ++bin;
      bin = std::min(bin, hist.size() - 1);
      double value = integral ? double(bin) : double(keyLowValue(std::uint32_t(bin)));
      s.percentiles[i] = std::clamp(value, double(min), double(max));
    }
    return s;
  }
};

}  // namespace

struct VolumeBuilder::Impl {
  int width = 0, height = 0;
  BuildOptions options;
  openvdb::FloatGrid::Ptr grid;
  openvdb::FloatGrid::UnsafeAccessor accessor;  // unregistered: the grid outlives the builder
  StatsAccumulator stats;
  int lastZ = std::numeric_limits<int>::min();
  int slices = 0;

  Impl(int w, int h, const BuildOptions& o)
      : width(w),
        height(h),
        options(o),
        grid(openvdb::FloatGrid::create(o.background)),
        accessor(grid->getUnsafeAccessor()) {}
};

VolumeBuilder::VolumeBuilder(int width, int height, const BuildOptions& options) {
  if (width <= 0 || height <= 0) {
    throw InvalidInputError("VolumeBuilder: slice size " + std::to_string(width) + " x " + std::to_string(height) +
                            " must be positive");
  }
  if (!(options.voxelSizeUm > 0.0) || !std::isfinite(options.voxelSizeUm)) {
    throw InvalidInputError("VolumeBuilder: voxel size must be positive, got " + std::to_string(options.voxelSizeUm));
  }
  openvdb::initialize();
  m_impl = std::make_unique<Impl>(width, height, options);
  m_impl->grid->setName(options.gridName.empty() ? "intensity" : options.gridName);
  m_impl->grid->setTransform(openvdb::math::Transform::createLinearTransform(options.voxelSizeUm));
  m_impl->grid->setGridClass(openvdb::GRID_FOG_VOLUME);
}

VolumeBuilder::~VolumeBuilder() = default;

void VolumeBuilder::addSlice(int z, const float* values) {
  Impl& b = *m_impl;
  if (!b.grid) throw InternalError("VolumeBuilder::addSlice after finish()");
  if (z <= b.lastZ) {
    throw InternalError("VolumeBuilder::addSlice: slice " + std::to_string(z) + " after slice " +
                        std::to_string(b.lastZ) + " (z must increase)");
  }
  b.lastZ = z;
  ++b.slices;
  const auto& o = b.options;
  const int gz = o.indexMin[2] + z;
  using LeafT = openvdb::FloatTree::LeafNodeType;
  for (int y = 0; y < b.height; ++y) {
    const float* row = values + std::size_t(y) * std::size_t(b.width);
    const int gy = o.indexMin[1] + y;
    LeafT* leaf = nullptr;
    int leafCell = std::numeric_limits<int>::min();
    for (int x = 0; x < b.width; ++x) {
      const float v = row[x];
      if (!std::isfinite(v) || (o.threshold && v < *o.threshold)) continue;
      const int gx = o.indexMin[0] + x;
      const openvdb::Coord ijk(gx, gy, gz);
      if ((gx >> 3) != leafCell) {
        leaf = b.accessor.touchLeaf(ijk);
        leafCell = gx >> 3;
      }
      leaf->setValueOn(LeafT::coordToOffset(ijk), v);
      b.stats.add(v);
    }
  }
}

Volume VolumeBuilder::finish() {
  Impl& b = *m_impl;
  if (!b.grid) throw InternalError("VolumeBuilder::finish called twice");
  const auto& o = b.options;
  openvdb::FloatGrid::Ptr grid = std::move(b.grid);
  b.grid.reset();
  grid->insertMeta(detail::kMetaVoxelSize, openvdb::DoubleMetadata(o.voxelSizeUm));
  grid->insertMeta(detail::kMetaSource, openvdb::StringMetadata(o.source));
  grid->insertMeta(detail::kMetaSourceDtype, openvdb::StringMetadata(o.sourceDtype));
  grid->insertMeta(detail::kMetaVersion, openvdb::StringMetadata(versionString()));
  grid->insertMeta(detail::kMetaIndexMin,
                   openvdb::Vec3IMetadata(openvdb::Vec3i(o.indexMin[0], o.indexMin[1], o.indexMin[2])));
  grid->insertMeta(detail::kMetaDims,
                   openvdb::Vec3IMetadata(openvdb::Vec3i(b.width, b.height, b.slices ? b.lastZ + 1 : 0)));
  const IntensityStats s = b.stats.result();
  grid->insertMeta(detail::kMetaCount, openvdb::DoubleMetadata(double(s.count)));
  grid->insertMeta(detail::kMetaMin, openvdb::DoubleMetadata(s.min));
  grid->insertMeta(detail::kMetaMax, openvdb::DoubleMetadata(s.max));
  grid->insertMeta(detail::kMetaMean, openvdb::DoubleMetadata(s.mean));
  for (std::size_t i = 0; i < s.percentiles.size(); ++i) {
    grid->insertMeta(detail::percentileKey(IntensityStats::kPercentileLevels[i]),
                     openvdb::DoubleMetadata(s.percentiles[i]));
  }
  return detail::makeVolume(grid, {});
}

}  // namespace unfurl::volume
