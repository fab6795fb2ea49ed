// Samplers over a const grid: nearest, trilinear, Catmull-Rom tricubic, with a per-thread cache of
// dense bricks. One interpolation kernel reads either a brick (strides B, B²) or a small gathered
// neighbourhood (strides n, n²) with the same arithmetic, so cached and uncached samples agree
// bit for bit.

#include <algorithm>
#include <climits>
#include <cmath>
#include <vector>

#include "unfurl/core/error.hpp"
#include "volume_impl.hpp"

namespace unfurl::volume {
namespace {

constexpr int kLeafLog2 = 3;
constexpr int kLeafDim = 1 << kLeafLog2;  // 8: OpenVDB's leaf edge
// Coordinates beyond this (voxels) are treated as out of bounds: keeps int arithmetic safe.
constexpr double kMaxCoordinate = double(1 << 29);

// Voxels an interpolation needs below and above floor(p) (nearest: the rounded voxel itself).
struct Footprint {
  int lo, hi;
};
Footprint footprintOf(Interpolation interpolation) {
  switch (interpolation) {
    case Interpolation::Nearest: return {0, 0};
    case Interpolation::Trilinear: return {0, 1};
    case Interpolation::Tricubic: return {1, 2};
  }
  return {0, 1};
}

inline float lerp(float a, float b, float t) { return a + t * (b - a); }

// v points at voxel (x0, y0, z0) of a block with strides (1, sy, sz).
inline float trilinearKernel(const float* v, int sy, int sz, float tx, float ty, float tz) {
  const float c00 = lerp(v[0], v[1], tx);
  const float c10 = lerp(v[sy], v[sy + 1], tx);
  const float c01 = lerp(v[sz], v[sz + 1], tx);
  const float c11 = lerp(v[sz + sy], v[sz + sy + 1], tx);
  return lerp(lerp(c00, c10, ty), lerp(c01, c11, ty), tz);
}

// Catmull-Rom weights for t ∈ [0, 1) over samples at −1, 0, 1, 2. They sum to 1 and reproduce
// quadratics.
inline void catmullRomWeights(float t, float w[4]) {
  const float t2 = t * t, t3 = t2 * t;
  w[0] = 0.5f * (-t3 + 2.0f * t2 - t);
  w[1] = 0.5f * (3.0f * t3 - 5.0f * t2 + 2.0f);
  w[2] = 0.5f * (-3.0f * t3 + 4.0f * t2 + t);
  w[3] = 0.5f * (t3 - t2);
}

// v points at voxel (x0 − 1, y0 − 1, z0 − 1).
inline float tricubicKernel(const float* v, int sy, int sz, float tx, float ty, float tz) {
  float wx[4], wy[4], wz[4];
  catmullRomWeights(tx, wx);
  catmullRomWeights(ty, wy);
  catmullRomWeights(tz, wz);
  float result = 0.0f;
  for (int k = 0; k < 4; ++k) {
    float plane = 0.0f;
    for (int j = 0; j < 4; ++j) {
      const float* r = v + k * sz + j * sy;
      plane += wy[j] * (wx[0] * r[0] + wx[1] * r[1] + wx[2] * r[2] + wx[3] * r[3]);
    }
    result += wz[k] * plane;
  }
  return result;
}

inline bool sameKey(const std::array<int, 3>& a, int x, int y, int z) { return a[0] == x && a[1] == y && a[2] == z; }

inline unsigned brickHash(int x, int y, int z) {
  return unsigned(x) * 73856093u ^ unsigned(y) * 19349663u ^ unsigned(z) * 83492791u;
}

}  // namespace

const char* interpolationName(Interpolation interpolation) noexcept {
  switch (interpolation) {
    case Interpolation::Nearest: return "nearest";
    case Interpolation::Trilinear: return "trilinear";
    case Interpolation::Tricubic: return "tricubic";
  }
  return "unknown";
}

Interpolation parseInterpolation(std::string_view name) {
  if (name == "nearest") return Interpolation::Nearest;
  if (name == "trilinear" || name == "linear") return Interpolation::Trilinear;
  if (name == "tricubic" || name == "cubic") return Interpolation::Tricubic;
  throw InvalidInputError("unknown interpolation '" + std::string(name) + "' (use nearest, trilinear or tricubic)");
}

// The grid-independent part of a sampler: the brick cache and the kernels. gather() is the only
// access to the grid.
struct Sampler::Impl {
  Impl(Interpolation interp, int cacheBricks, float backgroundValue, const std::array<double, 12>& w2i)
      : interpolation(interp), background(backgroundValue), worldToIndex(w2i) {
    const Footprint f = footprintOf(interp);
    lo = f.lo;
    hi = f.hi;
    n = lo + hi + 1;
    brickEdge = kLeafDim + lo + hi;
    brickVoxels = brickEdge * brickEdge * brickEdge;
    if (cacheBricks > 0) {
      slots = 1;
      while (slots < cacheBricks) slots <<= 1;
      keys.assign(std::size_t(slots), {INT_MIN, INT_MIN, INT_MIN});
      candidates = keys;
    }
  }
  virtual ~Impl() = default;

  /// Values of voxels [x0, x0+nx) × [y0, y0+ny) × [z0, z0+nz), x fastest, into out: background
  /// for inactive or non-finite voxels.
  virtual void gather(int x0, int y0, int z0, int nx, int ny, int nz, float* out) = 0;

  float kernel(const float* v, int sy, int sz, float tx, float ty, float tz) const {
    switch (interpolation) {
      case Interpolation::Nearest: return v[0];
      case Interpolation::Trilinear: return trilinearKernel(v, sy, sz, tx, ty, tz);
      case Interpolation::Tricubic: return tricubicKernel(v, sy, sz, tx, ty, tz);
    }
    return background;
  }

  float sample(const Vec3d& p) {
    ++stats.samples;
    if (!(std::fabs(p.x) < kMaxCoordinate && std::fabs(p.y) < kMaxCoordinate && std::fabs(p.z) < kMaxCoordinate)) {
      return background;  // also NaN
    }
    const bool nearest = interpolation == Interpolation::Nearest;
    const double fx = std::floor(nearest ? p.x + 0.5 : p.x);
    const double fy = std::floor(nearest ? p.y + 0.5 : p.y);
    const double fz = std::floor(nearest ? p.z + 0.5 : p.z);
    const float tx = float(p.x - fx), ty = float(p.y - fy), tz = float(p.z - fz);
    const int ix = int(fx), iy = int(fy), iz = int(fz);
    if (slots > 0) {
      const int bx = ix >> kLeafLog2, by = iy >> kLeafLog2, bz = iz >> kLeafLog2;
      const float* brick = findBrick(bx, by, bz);
      if (brick != nullptr) {
        // The brick starts at voxel b·8 − lo; the footprint at ix − lo: local index = ix & 7.
        const int lx = ix & (kLeafDim - 1), ly = iy & (kLeafDim - 1), lz = iz & (kLeafDim - 1);
        const float* v = brick + (std::ptrdiff_t(lz) * brickEdge + ly) * brickEdge + lx;
        return kernel(v, brickEdge, brickEdge * brickEdge, tx, ty, tz);
      }
    }
    float local[64];
    gather(ix - lo, iy - lo, iz - lo, n, n, n, local);
    return kernel(local, n, n * n, tx, ty, tz);
  }

  // The cached brick (bx, by, bz), built on its second request; nullptr on a first request.
  const float* findBrick(int bx, int by, int bz) {
    if (lastBrick != nullptr && sameKey(lastKey, bx, by, bz)) {
      ++stats.brickHits;
      return lastBrick;
    }
    const std::size_t slot = brickHash(bx, by, bz) & unsigned(slots - 1);
    float* data = nullptr;
    if (sameKey(keys[slot], bx, by, bz)) {
      ++stats.brickHits;
      data = bricks.data() + slot * std::size_t(brickVoxels);
    } else if (sameKey(candidates[slot], bx, by, bz)) {
      if (bricks.empty()) bricks.resize(std::size_t(slots) * std::size_t(brickVoxels));
      data = bricks.data() + slot * std::size_t(brickVoxels);
      gather(bx * kLeafDim - lo, by * kLeafDim - lo, bz * kLeafDim - lo, brickEdge, brickEdge, brickEdge, data);
      keys[slot] = {bx, by, bz};
      ++stats.brickBuilds;
    } else {
      candidates[slot] = {bx, by, bz};
      return nullptr;
    }
    lastKey = {bx, by, bz};
    lastBrick = data;
    return data;
  }

  Vec3d toIndex(const Vec3d& w) const {
    const auto& m = worldToIndex;
    return {m[0] * w.x + m[1] * w.y + m[2] * w.z + m[3], m[4] * w.x + m[5] * w.y + m[6] * w.z + m[7],
            m[8] * w.x + m[9] * w.y + m[10] * w.z + m[11]};
  }

  Interpolation interpolation;
  float background;
  std::array<double, 12> worldToIndex;
  int lo = 0, hi = 1, n = 2, brickEdge = 9, brickVoxels = 729;
  int slots = 0;  // 0: no cache
  std::vector<std::array<int, 3>> keys, candidates;
  std::vector<float> bricks;
  std::array<int, 3> lastKey{INT_MIN, INT_MIN, INT_MIN};
  const float* lastBrick = nullptr;
  Sampler::Stats stats;
};

namespace {

template <typename GridT>
struct GridSampler final : Sampler::Impl {
  GridSampler(const GridT& grid, Interpolation interp, int cacheBricks, float bg, const std::array<double, 12>& w2i)
      : Sampler::Impl(interp, cacheBricks, bg, w2i), accessor(grid.getConstUnsafeAccessor()) {}

  void gather(int x0, int y0, int z0, int nx, int ny, int nz, float* out) override {
    using LeafT = typename GridT::TreeType::LeafNodeType;
    using ValueT = typename GridT::ValueType;
    for (int z = z0; z < z0 + nz; ++z) {
      for (int y = y0; y < y0 + ny; ++y) {
        int x = x0;
        while (x < x0 + nx) {
          // The run of this row inside one leaf-sized cell.
          const int cellEnd = ((x >> kLeafLog2) + 1) << kLeafLog2;
          const int end = std::min(cellEnd, x0 + nx);
          const openvdb::Coord ijk(x, y, z);
          if (const LeafT* leaf = accessor.probeConstLeaf(ijk)) {
            const ValueT* data = leaf->buffer().data();
            const auto& mask = leaf->getValueMask();
            openvdb::Index offset = LeafT::coordToOffset(ijk);
            for (; x < end; ++x, offset += LeafT::DIM * LeafT::DIM) {
              const float v = float(data[offset]);
              *out++ = mask.isOn(offset) && std::isfinite(v) ? v : background;
            }
          } else {
            // No leaf: a tile (active with its value, or inactive) or nothing (background).
            ValueT value{};
            const bool active = accessor.probeValue(ijk, value);
            const float v = active && std::isfinite(float(value)) ? float(value) : background;
            for (; x < end; ++x) *out++ = v;
          }
        }
      }
    }
  }

  typename GridT::ConstUnsafeAccessor accessor;
};

// OpenVDB's leaf offset is x·64 + y·8 + z: x is the slowest axis. The run above walks x, hence
// the stride of DIM² per step.
static_assert(openvdb::FloatGrid::TreeType::LeafNodeType::DIM == kLeafDim);

std::unique_ptr<Sampler::Impl> makeSamplerImpl(const Volume::Impl* impl, Interpolation interpolation, int cacheBricks) {
  static const openvdb::FloatGrid emptyGrid(0.0f);
  const auto& w2i = impl ? impl->worldToIndex : std::array<double, 12>{1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0};
  if (impl && impl->doubleGrid) {
    return std::make_unique<GridSampler<openvdb::DoubleGrid>>(*impl->doubleGrid, interpolation, cacheBricks,
                                                              impl->info.background, w2i);
  }
  const openvdb::FloatGrid& grid = impl && impl->floatGrid ? *impl->floatGrid : emptyGrid;
  return std::make_unique<GridSampler<openvdb::FloatGrid>>(grid, interpolation, cacheBricks,
                                                           impl ? impl->info.background : 0.0f, w2i);
}

}  // namespace

Sampler::Sampler(std::unique_ptr<Impl> impl) : m_impl(std::move(impl)) {}
Sampler::~Sampler() = default;
Sampler::Sampler(Sampler&&) noexcept = default;
Sampler& Sampler::operator=(Sampler&&) noexcept = default;

Interpolation Sampler::interpolation() const noexcept { return m_impl->interpolation; }
float Sampler::sampleIndex(const Vec3d& p) { return m_impl->sample(p); }
float Sampler::sampleWorld(const Vec3d& p) { return m_impl->sample(m_impl->toIndex(p)); }
void Sampler::sampleLine(const Vec3d& start, const Vec3d& step, int count, float* out) {
  Impl& impl = *m_impl;
  for (int i = 0; i < count; ++i) out[i] = impl.sample(start + step * double(i));
}
Sampler::Stats Sampler::stats() const noexcept { return m_impl->stats; }

Sampler Volume::sampler(Interpolation interpolation, const SamplerOptions& options) const {
  if (options.cacheBricks < 0 || options.cacheBricks > (1 << 20)) {
    throw InvalidInputError("SamplerOptions::cacheBricks must be in [0, 2^20], got " +
                            std::to_string(options.cacheBricks));
  }
  return Sampler(makeSamplerImpl(m_impl.get(), interpolation, options.cacheBricks));
}

float Volume::voxel(int i, int j, int k) const {
  auto impl = makeSamplerImpl(m_impl.get(), Interpolation::Nearest, 0);
  float v = 0.0f;
  impl->gather(i, j, k, 1, 1, 1, &v);
  return v;
}

float Volume::sampleIndex(const Vec3d& p, Interpolation interpolation) const {
  return makeSamplerImpl(m_impl.get(), interpolation, 0)->sample(p);
}

float Volume::sampleWorld(const Vec3d& p, Interpolation interpolation) const {
  auto impl = makeSamplerImpl(m_impl.get(), interpolation, 0);
  return impl->sample(impl->toIndex(p));
}

}  // namespace unfurl::volume
