// Samplers over a const grid: nearest, trilinear, Catmull-Rom tricubic, with a per-thread cache of
// dense bricks. One interpolation kernel reads either a brick (strides B, B²) or a small gathered
// neighbourhood (strides n, n²) with the same arithmetic, so cached and uncached samples agree
// bit for bit.

#include <algorithm>
#include <climits>
#include <cmath>
#include <cstdlib>
#include <type_traits>
#include <vector>

#include "unfurl/core/error.hpp"
#include "volume_impl.hpp"
#include "zarr_volume.hpp"

// The per-sample path must inline completely (GCC otherwise keeps the kernels out of line).
#define UNFURL_HOT inline __attribute__((always_inline))

namespace unfurl::volume {
namespace {

constexpr int kLeafLog2 = 3;
constexpr int kLeafDim = 1 << kLeafLog2;  // 8: OpenVDB's leaf edge
// Cached bricks cover 2^kBrickLog2 voxels per axis (plus the interpolation's apron): larger than
// a leaf so the apron costs less memory and lines change bricks less often.
constexpr int kBrickLog2 = 4;
constexpr int kBrickDim = 1 << kBrickLog2;
// Coordinates beyond this (voxels) are treated as out of bounds: keeps int arithmetic safe and
// brick coordinates within 21 bits (a packed 64-bit key). 2²³ voxels is far beyond any scan.
constexpr double kMaxCoordinate = double(1 << 23);
constexpr std::uint64_t kNoKey = ~std::uint64_t(0);

// Voxels an interpolation needs below and above floor(p) (nearest: the rounded voxel itself).
struct Footprint {
  int lo, hi;
};
constexpr Footprint footprintOf(Interpolation interpolation) {
  switch (interpolation) {
    case Interpolation::Nearest: return {0, 0};
    case Interpolation::Trilinear: return {0, 1};
    case Interpolation::Tricubic: return {1, 2};
  }
  return {0, 1};
}

// floor() without a libm call (the x86-64 baseline has no roundsd); |x| < 2^29 here.
UNFURL_HOT int floorToInt(double x) {
  const int i = int(x);
  return i - (x < double(i));
}

UNFURL_HOT float lerp(float a, float b, float t) { return a + t * (b - a); }

// Blocks are stored like OpenVDB leaves: z fastest, then y, then x (strides 1, sy, sx).
// v points at voxel (x0, y0, z0).
UNFURL_HOT float trilinearKernel(const float* v, int sy, int sx, float tx, float ty, float tz) {
  const float c00 = lerp(v[0], v[1], tz);
  const float c10 = lerp(v[sy], v[sy + 1], tz);
  const float c01 = lerp(v[sx], v[sx + 1], tz);
  const float c11 = lerp(v[sx + sy], v[sx + sy + 1], tz);
  return lerp(lerp(c00, c10, ty), lerp(c01, c11, ty), tx);
}

// Catmull-Rom weights for t ∈ [0, 1) over samples at −1, 0, 1, 2. They sum to 1 and reproduce
// quadratics.
UNFURL_HOT void catmullRomWeights(float t, float w[4]) {
  const float t2 = t * t, t3 = t2 * t;
  w[0] = 0.5f * (-t3 + 2.0f * t2 - t);
  w[1] = 0.5f * (3.0f * t3 - 5.0f * t2 + 2.0f);
  w[2] = 0.5f * (-3.0f * t3 + 4.0f * t2 + t);
  w[3] = 0.5f * (t3 - t2);
}

// v points at voxel (x0 − 1, y0 − 1, z0 − 1).
UNFURL_HOT float tricubicKernel(const float* v, int sy, int sx, float tx, float ty, float tz) {
  float wx[4], wy[4], wz[4];
  catmullRomWeights(tx, wx);
  catmullRomWeights(ty, wy);
  catmullRomWeights(tz, wz);
  float result = 0.0f;
  for (int i = 0; i < 4; ++i) {
    float plane = 0.0f;
    for (int j = 0; j < 4; ++j) {
      const float* r = v + i * sx + j * sy;
      plane += wy[j] * (wz[0] * r[0] + wz[1] * r[1] + wz[2] * r[2] + wz[3] * r[3]);
    }
    result += wx[i] * plane;
  }
  return result;
}

// Brick coordinates (|b| < 2²⁰) packed into one key.
UNFURL_HOT std::uint64_t brickKey(int bx, int by, int bz) {
  constexpr std::uint64_t mask = (std::uint64_t(1) << 21) - 1;
  return (std::uint64_t(bx) & mask) | (std::uint64_t(by) & mask) << 21 | (std::uint64_t(bz) & mask) << 42;
}

inline std::size_t brickHash(std::uint64_t key) {
  key ^= key >> 29;
  key *= 0xbf58476d1ce4e5b9ull;
  return std::size_t(key ^ (key >> 32));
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
  Impl(Interpolation interp, const SamplerOptions& options, float backgroundValue, const std::array<double, 12>& w2i)
      : interpolation(interp),
        background(backgroundValue),
        worldToIndex(w2i),
        buildAfterVisits(std::max(1, options.buildAfterVisits)),
        visitWindow(std::uint32_t(std::max(1, options.visitWindow))) {
    const int cacheBricks = options.cacheBricks;
    const Footprint f = footprintOf(interp);
    lo = f.lo;
    hi = f.hi;
    n = lo + hi + 1;
    brickEdge = kBrickDim + lo + hi;
    brickVoxels = brickEdge * brickEdge * brickEdge;
    if (cacheBricks > 0) {
      slots = 1;
      while (slots < cacheBricks) slots <<= 1;
      table.assign(std::size_t(slots), {kNoKey, kNoKey, 0, 0});
    }
  }
  virtual ~Impl() = default;

  /// Values of voxels [x0, x0+nx) × [y0, y0+ny) × [z0, z0+nz), z fastest, into out: background
  /// for inactive or non-finite voxels.
  virtual void gather(int x0, int y0, int z0, int nx, int ny, int nz, float* out) = 0;
  /// The values of the float leaf holding voxel (x, y, z) when the n³ footprint starting there
  /// (inside the leaf) is all active, else nullptr.
  virtual const float* activeFootprint(int x, int y, int z, int n) = 0;

  template <Interpolation I>
  UNFURL_HOT static float kernel(const float* v, int sy, int sx, float tx, float ty, float tz) {
    if constexpr (I == Interpolation::Nearest) {
      return v[0];
    } else if constexpr (I == Interpolation::Trilinear) {
      return trilinearKernel(v, sy, sx, tx, ty, tz);
    } else {
      return tricubicKernel(v, sy, sx, tx, ty, tz);
    }
  }

  // A zarr level N ≠ 0: level-0 index coordinates → this level's array index (zarr_volume.hpp).
  Vec3d mapLevel(const Vec3d& p) const {
    return {p.x * mapScale[0] + mapOffset[0], p.y * mapScale[1] + mapOffset[1], p.z * mapScale[2] + mapOffset[2]};
  }

  float sample(const Vec3d& point) {
    const Vec3d p = levelMap ? mapLevel(point) : point;
    switch (interpolation) {
      case Interpolation::Nearest: return sampleWith<Interpolation::Nearest>(p);
      case Interpolation::Trilinear: return sampleWith<Interpolation::Trilinear>(p);
      case Interpolation::Tricubic: return sampleWith<Interpolation::Tricubic>(p);
    }
    return background;
  }

  template <Interpolation I>
  void sampleLineWith(const Vec3d& start, const Vec3d& step, int count, float* out) {
    if (count <= 0) return;
    if (count == 1) {  // an isolated point: coherent (or not) with the previous sample
      out[0] = sampleWith<I>(start);
      return;
    }
    // A line's first sample is coherent with the previous line's first sample (neighbouring
    // pixels), the others with the sample before them.
    previousBrick = lineStartBrick;
    out[0] = sampleWith<I>(start);
    lineStartBrick = brickOf<I>(start);
    for (int i = 1; i < count; ++i) out[i] = sampleWith<I>(start + step * double(i));
  }

  template <Interpolation I>
  static std::array<int, 3> brickOf(const Vec3d& p) {
    const double shift = I == Interpolation::Nearest ? 0.5 : 0.0;
    if (!(std::fabs(p.x) < kMaxCoordinate && std::fabs(p.y) < kMaxCoordinate && std::fabs(p.z) < kMaxCoordinate)) {
      return {INT_MIN / 2, INT_MIN / 2, INT_MIN / 2};
    }
    return {floorToInt(p.x + shift) >> kBrickLog2, floorToInt(p.y + shift) >> kBrickLog2,
            floorToInt(p.z + shift) >> kBrickLog2};
  }

  // The hot path counts nothing: stats.samples is added per call, the rare paths count themselves.
  template <Interpolation I>
  UNFURL_HOT float sampleWith(const Vec3d& p) {
    if (!(std::fabs(p.x) < kMaxCoordinate && std::fabs(p.y) < kMaxCoordinate && std::fabs(p.z) < kMaxCoordinate)) {
      return background;  // also NaN
    }
    constexpr bool nearest = I == Interpolation::Nearest;
    const int ix = floorToInt(nearest ? p.x + 0.5 : p.x);
    const int iy = floorToInt(nearest ? p.y + 0.5 : p.y);
    const int iz = floorToInt(nearest ? p.z + 0.5 : p.z);
    const float tx = float(p.x - ix), ty = float(p.y - iy), tz = float(p.z - iz);
    if (slots > 0) {
      const int bx = ix >> kBrickLog2, by = iy >> kBrickLog2, bz = iz >> kBrickLog2;
      const std::uint64_t key = brickKey(bx, by, bz);
      const float* brick = lastBrick;
      if (key != lastKey) {
        // Incoherent access (a jump to a brick not next to the previous lookup's: scattered
        // points) bypasses the cache: looking it up would only evict the grid's own data.
        const std::array<int, 3> prev = previousBrick;
        previousBrick = {bx, by, bz};
        const bool coherent = std::abs(bx - prev[0]) <= 1 && std::abs(by - prev[1]) <= 1 && std::abs(bz - prev[2]) <= 1;
        brick = coherent ? findBrick(key, bx, by, bz) : nullptr;
      }
      if (brick != nullptr) {
        // The brick starts at voxel b·16 − lo; the footprint at ix − lo: local index = ix & 15.
        const int lx = ix & (kBrickDim - 1), ly = iy & (kBrickDim - 1), lz = iz & (kBrickDim - 1);
        // The brick edge is a constant per interpolation: strides become immediate offsets.
        constexpr Footprint f = footprintOf(I);
        constexpr int edge = kBrickDim + f.lo + f.hi;
        const float* v = brick + (lx * edge + ly) * edge + lz;
        return kernel<I>(v, edge, edge * edge, tx, ty, tz);
      }
    }
    return sampleUncached<I>(ix, iy, iz, tx, ty, tz);
  }

  // Samples that no cached brick serves: kept out of line so the hot path stays small.
  template <Interpolation I>
  __attribute__((noinline)) float sampleUncached(int ix, int iy, int iz, float tx, float ty, float tz) {
    ++stats.uncachedSamples;
    // A footprint inside one fully active float leaf is read in place (leaves are stored like
    // bricks: z fastest), unless a value is non-finite.
    const int lx = ix & (kLeafDim - 1), ly = iy & (kLeafDim - 1), lz = iz & (kLeafDim - 1);
    if (lx >= lo && ly >= lo && lz >= lo && lx + hi < kLeafDim && ly + hi < kLeafDim && lz + hi < kLeafDim) {
      if (const float* leaf = activeFootprint(ix - lo, iy - lo, iz - lo, n)) {
        const float* v = leaf + ((lx - lo) * kLeafDim + (ly - lo)) * kLeafDim + (lz - lo);
        bool finite = true;
        for (int i = 0; i < n; ++i) {
          for (int j = 0; j < n; ++j) {
            for (int k = 0; k < n; ++k) finite &= std::isfinite(v[(i * kLeafDim + j) * kLeafDim + k]);
          }
        }
        if (finite) return kernel<I>(v, kLeafDim, kLeafDim * kLeafDim, tx, ty, tz);
      }
    }
    float local[64];
    gather(ix - lo, iy - lo, iz - lo, n, n, n, local);
    return kernel<I>(local, n, n * n, tx, ty, tz);
  }

  // The cached brick (bx, by, bz), or nullptr while it has been visited fewer than
  // `buildAfterVisits` times (a visit = a run of consecutive samples in the brick). A line
  // crossing a brick once never pays for building it; neighbouring pixels' lines do.
  __attribute__((noinline)) const float* findBrick(std::uint64_t key, int bx, int by, int bz) {
    const bool newVisit = key != previousKey;
    previousKey = key;
    ++clock;
    const std::size_t slot = brickHash(key) & std::size_t(slots - 1);
    float* data = bricks ? bricks.get() + slot * std::size_t(brickVoxels) : nullptr;
    Slot& entry = table[slot];
    if (entry.key != key) {
      // Visits count only while they come close together (neighbouring pixels' lines), not when
      // unrelated lines happen to cross the same brick now and then.
      if (entry.candidate != key || clock - entry.stamp > visitWindow) {
        entry.candidate = key;
        entry.visits = 1;
        entry.stamp = clock;
        return nullptr;
      }
      if (newVisit) ++entry.visits;
      entry.stamp = clock;
      if (entry.visits < std::uint32_t(buildAfterVisits)) return nullptr;
      // Not zero-filled: pages are touched (and count in RSS) only as bricks are built.
      if (!bricks) bricks.reset(new float[std::size_t(slots) * std::size_t(brickVoxels)]);
      data = bricks.get() + slot * std::size_t(brickVoxels);
      gather(bx * kBrickDim - lo, by * kBrickDim - lo, bz * kBrickDim - lo, brickEdge, brickEdge, brickEdge, data);
      entry.key = key;
      entry.visits = 0;
      ++stats.brickBuilds;
    }
    lastKey = key;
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
  bool levelMap = false;  // see mapLevel
  std::array<double, 3> mapScale{1, 1, 1}, mapOffset{0, 0, 0};
  int lo = 0, hi = 1, n = 2, brickEdge = 9, brickVoxels = 729;
  int slots = 0;  // 0: no cache
  int buildAfterVisits = 3;
  std::uint32_t visitWindow = 256;
  // One cache line holds several slots: the brick held and the candidate being counted.
  struct Slot {
    std::uint64_t key;        // brick held in this slot's storage
    std::uint64_t candidate;  // brick whose visits are being counted
    std::uint32_t visits;
    std::uint32_t stamp;  // lookup clock at the candidate's last visit
  };
  std::vector<Slot> table;
  std::uint32_t clock = 0;             // counts cache lookups
  std::uint64_t previousKey = kNoKey;  // brick of the previous cache lookup
  // Brick coordinates of the previous sample and of the previous line's first sample (far away
  // initially: the first access is incoherent).
  std::array<int, 3> previousBrick{INT_MIN / 2, INT_MIN / 2, INT_MIN / 2};
  std::array<int, 3> lineStartBrick{INT_MIN / 2, INT_MIN / 2, INT_MIN / 2};
  std::unique_ptr<float[]> bricks;
  std::uint64_t lastKey = kNoKey;  // the brick lastBrick holds
  const float* lastBrick = nullptr;
  struct {
    std::uint64_t samples = 0, uncachedSamples = 0, brickBuilds = 0;
  } stats;
};

namespace {

template <typename GridT>
struct GridSampler final : Sampler::Impl {
  GridSampler(const GridT& grid, Interpolation interp, const SamplerOptions& options, float bg,
              const std::array<double, 12>& w2i)
      : Sampler::Impl(interp, options, bg, w2i), accessor(grid.getConstUnsafeAccessor()) {}

  void gather(int x0, int y0, int z0, int nx, int ny, int nz, float* out) override {
    using LeafT = typename GridT::TreeType::LeafNodeType;
    using ValueT = typename GridT::ValueType;
    if (nx * ny * nz <= 8) {
      // A trilinear footprint across leaves: voxel by voxel (the accessor caches the leaves).
      for (int x = x0; x < x0 + nx; ++x) {
        for (int y = y0; y < y0 + ny; ++y) {
          for (int z = z0; z < z0 + nz; ++z) {
            ValueT value{};
            const bool active = accessor.probeValue(openvdb::Coord(x, y, z), value);
            *out++ = active && std::isfinite(float(value)) ? float(value) : background;
          }
        }
      }
      return;
    }
    // Visit the leaf-sized cells the box touches; copy each one's part in runs along z.
    for (int cx = x0 >> kLeafLog2; cx <= (x0 + nx - 1) >> kLeafLog2; ++cx) {
      const int xa = std::max(x0, cx << kLeafLog2), xb = std::min(x0 + nx, (cx + 1) << kLeafLog2);
      for (int cy = y0 >> kLeafLog2; cy <= (y0 + ny - 1) >> kLeafLog2; ++cy) {
        const int ya = std::max(y0, cy << kLeafLog2), yb = std::min(y0 + ny, (cy + 1) << kLeafLog2);
        for (int cz = z0 >> kLeafLog2; cz <= (z0 + nz - 1) >> kLeafLog2; ++cz) {
          const int za = std::max(z0, cz << kLeafLog2), zb = std::min(z0 + nz, (cz + 1) << kLeafLog2);
          const int run = zb - za;
          const openvdb::Coord origin(cx << kLeafLog2, cy << kLeafLog2, cz << kLeafLog2);
          if (const LeafT* leaf = accessor.probeConstLeaf(origin)) {
            const ValueT* data = leaf->buffer().data();
            const auto& mask = leaf->getValueMask();
            const bool dense = mask.isOn();
            for (int x = xa; x < xb; ++x) {
              for (int y = ya; y < yb; ++y) {
                const openvdb::Index offset = LeafT::coordToOffset(openvdb::Coord(x, y, za));
                float* dst = out + (std::ptrdiff_t(x - x0) * ny + (y - y0)) * nz + (za - z0);
                if (dense) {
                  for (int k = 0; k < run; ++k) {
                    const float v = float(data[offset + k]);
                    dst[k] = std::isfinite(v) ? v : background;
                  }
                } else {
                  for (int k = 0; k < run; ++k) {
                    const float v = float(data[offset + k]);
                    dst[k] = mask.isOn(offset + k) && std::isfinite(v) ? v : background;
                  }
                }
              }
            }
          } else {
            // No leaf: a tile (active with its value, or inactive) or nothing (background).
            ValueT value{};
            const bool active = accessor.probeValue(origin, value);
            const float v = active && std::isfinite(float(value)) ? float(value) : background;
            for (int x = xa; x < xb; ++x) {
              for (int y = ya; y < yb; ++y) {
                float* dst = out + (std::ptrdiff_t(x - x0) * ny + (y - y0)) * nz + (za - z0);
                std::fill(dst, dst + run, v);
              }
            }
          }
        }
      }
    }
  }

  const float* activeFootprint(int x, int y, int z, int n) override {
    if constexpr (std::is_same_v<typename GridT::ValueType, float>) {
      using LeafT = typename GridT::TreeType::LeafNodeType;
      const openvdb::Coord ijk(x, y, z);
      const LeafT* leaf = accessor.probeConstLeaf(ijk);
      if (leaf == nullptr) return nullptr;
      const auto& mask = leaf->getValueMask();
      if (n > 2) return mask.isOn() ? leaf->buffer().data() : nullptr;
      // Only the footprint's bits: fewer mask words touched than checking the whole leaf.
      const openvdb::Index o = LeafT::coordToOffset(ijk);
      constexpr openvdb::Index s1 = 1, sy = LeafT::DIM, sx = LeafT::DIM * LeafT::DIM;
      for (openvdb::Index d : {openvdb::Index(0), s1, sy, sy + s1, sx, sx + s1, sx + sy, sx + sy + s1}) {
        if (n == 1 && d > 0) break;
        if (!mask.isOn(o + d)) return nullptr;
      }
      return leaf->buffer().data();
    }
    return nullptr;
  }

  typename GridT::ConstUnsafeAccessor accessor;
};

// A zarr array: voxels come from the shared decoded-chunk cache (zarr_array.hpp) through the
// same gather interface, so the kernels and the brick cache above are shared with the grids.
struct ZarrSampler final : Sampler::Impl {
  ZarrSampler(std::shared_ptr<const zarr::ZarrVolumeData> d, Interpolation interp, const SamplerOptions& options,
              float bg, const std::array<double, 12>& w2i)
      : Sampler::Impl(interp, options, bg, w2i), data(std::move(d)) {
    if (!data->identity) {
      levelMap = true;
      mapScale = data->levelScale;
      mapOffset = data->levelOffset;
    }
  }
  void gather(int x0, int y0, int z0, int nx, int ny, int nz, float* out) override {
    data->array->gather(x0, y0, z0, nx, ny, nz, out, background, refs);
  }
  const float* activeFootprint(int, int, int, int) override { return nullptr; }

  std::shared_ptr<const zarr::ZarrVolumeData> data;
  zarr::ChunkRefs refs;
};

// OpenVDB's leaf offset is x·64 + y·8 + z (z fastest): the runs above are contiguous.
static_assert(openvdb::FloatGrid::TreeType::LeafNodeType::DIM == kLeafDim);

std::unique_ptr<Sampler::Impl> makeSamplerImpl(const Volume::Impl* impl, Interpolation interpolation,
                                               const SamplerOptions& options) {
  static const openvdb::FloatGrid emptyGrid(0.0f);
  const auto& w2i = impl ? impl->worldToIndex : std::array<double, 12>{1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0};
  if (impl && impl->zarr) {
    return std::make_unique<ZarrSampler>(impl->zarr, interpolation, options, impl->info.background, w2i);
  }
  if (impl && impl->doubleGrid) {
    return std::make_unique<GridSampler<openvdb::DoubleGrid>>(*impl->doubleGrid, interpolation, options,
                                                              impl->info.background, w2i);
  }
  const openvdb::FloatGrid& grid = impl && impl->floatGrid ? *impl->floatGrid : emptyGrid;
  return std::make_unique<GridSampler<openvdb::FloatGrid>>(grid, interpolation, options,
                                                           impl ? impl->info.background : 0.0f, w2i);
}

}  // namespace

Sampler::Sampler(std::unique_ptr<Impl> impl) : m_impl(std::move(impl)) {}
Sampler::~Sampler() = default;
Sampler::Sampler(Sampler&&) noexcept = default;
Sampler& Sampler::operator=(Sampler&&) noexcept = default;

Interpolation Sampler::interpolation() const noexcept { return m_impl->interpolation; }
float Sampler::sampleIndex(const Vec3d& p) {
  ++m_impl->stats.samples;
  return m_impl->sample(p);
}
float Sampler::sampleWorld(const Vec3d& p) {
  ++m_impl->stats.samples;
  return m_impl->sample(m_impl->toIndex(p));
}
void Sampler::sampleLine(const Vec3d& lineStart, const Vec3d& lineStep, int count, float* out) {
  m_impl->stats.samples += std::uint64_t(std::max(0, count));
  Vec3d start = lineStart, step = lineStep;
  if (m_impl->levelMap) {
    start = m_impl->mapLevel(lineStart);
    const auto& a = m_impl->mapScale;
    step = {lineStep.x * a[0], lineStep.y * a[1], lineStep.z * a[2]};
  }
  switch (m_impl->interpolation) {
    case Interpolation::Nearest: return m_impl->sampleLineWith<Interpolation::Nearest>(start, step, count, out);
    case Interpolation::Trilinear: return m_impl->sampleLineWith<Interpolation::Trilinear>(start, step, count, out);
    case Interpolation::Tricubic: return m_impl->sampleLineWith<Interpolation::Tricubic>(start, step, count, out);
  }
}
Sampler::Stats Sampler::stats() const noexcept {
  return {m_impl->stats.samples, m_impl->stats.uncachedSamples, m_impl->stats.brickBuilds};
}

Sampler Volume::sampler(Interpolation interpolation, const SamplerOptions& options) const {
  if (options.cacheBricks < 0 || options.cacheBricks > (1 << 20)) {
    throw InvalidInputError("SamplerOptions::cacheBricks must be in [0, 2^20], got " +
                            std::to_string(options.cacheBricks));
  }
  return Sampler(makeSamplerImpl(m_impl.get(), interpolation, options));
}

float Volume::voxel(int i, int j, int k) const {
  auto impl = makeSamplerImpl(m_impl.get(), Interpolation::Nearest, {0});
  if (impl->levelMap) return impl->sample({double(i), double(j), double(k)});  // level-0 index space
  float v = 0.0f;
  impl->gather(i, j, k, 1, 1, 1, &v);
  return v;
}

float Volume::sampleIndex(const Vec3d& p, Interpolation interpolation) const {
  return makeSamplerImpl(m_impl.get(), interpolation, {0})->sample(p);
}

float Volume::sampleWorld(const Vec3d& p, Interpolation interpolation) const {
  auto impl = makeSamplerImpl(m_impl.get(), interpolation, {0});
  return impl->sample(impl->toIndex(p));
}

}  // namespace unfurl::volume
