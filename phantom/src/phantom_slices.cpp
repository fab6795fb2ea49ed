#include "phantom_slices.hpp"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <string>

#include "unfurl/core/error.hpp"

namespace unfurl::phantom::detail {
namespace {

constexpr double kMaxColumns = double(1 << 25);
constexpr double kMaxSlices = 65536.0;

std::uint64_t mix(std::uint64_t z) {  // splitmix64's finalizer: a well-spread 64-bit hash
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
  return z ^ (z >> 31);
}

std::uint64_t hash3(std::uint64_t key, std::int64_t a, std::int64_t b, std::int64_t c) {
  std::uint64_t h = mix(key + 0x9e3779b97f4a7c15ULL);
  h = mix(h ^ (std::uint64_t(a) * 0xd6e8feb86659fd93ULL));
  h = mix(h ^ (std::uint64_t(b) * 0xa0761d6478bd642fULL));
  return mix(h ^ (std::uint64_t(c) * 0xe7037ed1a0b428dbULL));
}

double unit(std::uint64_t h) { return double(h >> 11) * (1.0 / 9007199254740992.0); }  // [0, 1)

// Value noise in [−1, 1]: uniform lattice values, quintic interpolation (C² and bounded).
double valueNoise(std::uint64_t key, double x, double y) {
  const double fx = std::floor(x), fy = std::floor(y);
  const std::int64_t ix = std::int64_t(fx), iy = std::int64_t(fy);
  const double tx = x - fx, ty = y - fy;
  const auto fade = [](double t) { return t * t * t * (t * (t * 6.0 - 15.0) + 10.0); };
  const double u = fade(tx), v = fade(ty);
  const auto at = [&](std::int64_t dx, std::int64_t dy) { return 2.0 * unit(hash3(key, ix + dx, iy + dy, 0)) - 1.0; };
  const double bottom = at(0, 0) + u * (at(1, 0) - at(0, 0));
  const double top = at(0, 1) + u * (at(1, 1) - at(0, 1));
  return bottom + v * (top - bottom);
}

// Fibres along `along`: long correlation along it, short across; two octaves across (fine fibres
// on coarser bundles), weights summing to 1 so the result stays in [−1, 1].
double fibres(std::uint64_t key, double along, double across, double length, double width) {
  return 0.65 * valueNoise(key, along / length, across / width) +
         0.35 * valueNoise(key ^ 0x5bd1e995ULL, along / (0.5 * length), across / (0.5 * width));
}

double ramp(double x) { return std::clamp(x + 0.5, 0.0, 1.0); }

void require(bool ok, const std::string& what) {
  if (!ok) throw InvalidInputError("phantom volume: " + what);
}

const PhantomVolumeParams& validated(const PhantomVolumeParams& p) {
  const auto finiteNonNegative = [](double v) { return std::isfinite(v) && v >= 0.0; };
  require(std::isfinite(p.thickness) && p.thickness > 0, "thickness must be positive");
  require(finiteNonNegative(p.inkThickness), "ink thickness must be ≥ 0");
  require(finiteNonNegative(p.margin), "margin must be ≥ 0");
  require(finiteNonNegative(p.papyrusLevel) && p.papyrusLevel <= 65535, "papyrus level must be in [0, 65535]");
  require(finiteNonNegative(p.inkContrast) && p.inkContrast <= 65535, "ink contrast must be in [0, 65535]");
  require(finiteNonNegative(p.fibreContrast) && p.fibreContrast < 1, "fibre contrast must be in [0, 1)");
  require(std::isfinite(p.fibreLength) && p.fibreLength > 0 && std::isfinite(p.fibreWidth) && p.fibreWidth > 0,
          "fibre length and width must be positive");
  require(finiteNonNegative(p.noiseSigma) && p.noiseSigma <= 65535, "noise sigma must be in [0, 65535]");
  require(std::isfinite(p.voxelSizeUm) && p.voxelSizeUm > 0, "voxel size must be positive");
  return p;
}

}  // namespace

PhantomSlices::PhantomSlices(const PhantomVolumeParams& params)
    : m_params(validated(params)),
      m_sheet(params.sheet),
      m_text(params.text, m_sheet.length(), params.sheet.height, params.seed) {
  const auto& p = m_params;
  const double bumps = p.sheet.bumpAmplitude;
  // Neighbouring wraps' material (the sheet, its ramps and the ink on the recto) must not meet,
  // so that every material voxel's nearest wrap is its own.
  const double gap = m_sheet.wrapSpacing() - 2.0 * (p.sheet.waviness + bumps);
  require(p.thickness + 2.0 * p.inkThickness + 1.0 < gap,
          "thickness + 2 · ink thickness + 1 must stay below the smallest gap between wraps (" + std::to_string(gap) +
              " voxels: wrap spacing − 2 · (waviness + bump amplitude))");

  // Bounding box of the material: the mid-curve offset by the reach on both sides, sampled every
  // half voxel (the curve bulges between samples by far less than the added half voxel).
  const double reachIn = 0.5 * p.thickness + 0.5 + bumps;
  const double reachOut = 0.5 * p.thickness + p.inkThickness + 0.5 + bumps;
  Box3d box;
  const double length = m_sheet.length();
  const int samples = int(std::ceil(length / 0.5));
  for (int i = 0; i <= samples; ++i) {
    const double s = std::min(length, i * 0.5);
    const Vec3d c = m_sheet.point(s, 0.0), n = m_sheet.normal(s);
    const Vec3d t{-n.y, n.x, 0.0};
    for (const Vec3d& q : {c + n * reachOut, c - n * reachIn}) {
      box.add(q);
      if (i == 0) box.add(q - t * 0.5);
      if (i == samples) box.add(q + t * 0.5);
    }
  }
  const double z0 = p.sheet.center.z;
  box.add({box.min.x, box.min.y, z0 - 0.5});
  box.add({box.max.x, box.max.y, z0 + p.sheet.height + 0.5});
  // Voxels whose centre lies outside (lo, hi) hold no material (half a voxel more across the
  // sheet for the sampling). Voxel −1 is air if lo ≥ −1.
  const Vec3d lo = box.min - Vec3d{0.5, 0.5, 0.0}, hi = box.max + Vec3d{0.5, 0.5, 0.0};
  require(lo.x >= -1.0 && lo.y >= -1.0 && lo.z >= -1.0,
          "the sheet reaches below index 0 (box min " + std::to_string(lo.x) + ", " + std::to_string(lo.y) + ", " +
              std::to_string(lo.z) + "): move the sheet's center so it lies in non-negative index space");
  std::array<double, 3> first{}, last{};
  for (int a = 0; a < 3; ++a) {
    first[a] = std::max(0.0, std::floor(lo[a] - p.margin));
    last[a] = std::ceil(hi[a] + p.margin);
  }
  const double w = last[0] - first[0] + 1, h = last[1] - first[1] + 1, d = last[2] - first[2] + 1;
  if (!(w * h <= kMaxColumns && d <= kMaxSlices && last[0] < 2e9 && last[1] < 2e9 && last[2] < 2e9)) {
    throw OutOfMemoryError("phantom volume: the extent " + std::to_string(w) + " × " + std::to_string(h) + " × " +
                           std::to_string(d) + " voxels exceeds the generator's limits (2^25 voxels per slice, " +
                           "65536 slices)");
  }
  m_indexMin = {int(first[0]), int(first[1]), int(first[2])};
  m_info.width = int(w);
  m_info.height = int(h);
  m_info.depth = int(d);

  m_inkImage = m_text.renderInkImage();
  m_anyInk = std::any_of(m_inkImage.data(), m_inkImage.data() + m_inkImage.size(), [](auto v) { return v != 0; });

  m_columns.resize(std::size_t(m_info.width) * std::size_t(m_info.height));
  tbb::parallel_for(tbb::blocked_range<int>(0, m_info.height), [&](const tbb::blocked_range<int>& rows) {
    for (int j = rows.begin(); j != rows.end(); ++j) {
      for (int i = 0; i < m_info.width; ++i) {
        const Vec3d q{double(m_indexMin[0] + i), double(m_indexMin[1] + j), z0};
        const SheetLocation at = m_sheet.locate(q);
        Column& c = m_columns[std::size_t(j) * std::size_t(m_info.width) + std::size_t(i)];
        c.s = at.s;
        c.offset = at.offset;  // h = 0: no bump
        c.beyond = at.beyond;
        c.material = at.beyond < 0.5 && at.offset > -reachIn && at.offset < reachOut;
      }
    }
  });
}

double PhantomSlices::inkCoverage(double s, double h) const noexcept {
  if (!m_anyInk) return 0.0;
  // Pixel (x, y) is centred at (x + ½, y + ½) (inkSheetPoint: row 0 at the lowest slices).
  const double u = s - 0.5, v = h - 0.5;
  if (!(u > -1.0 && v > -1.0 && u < m_inkImage.width() && v < m_inkImage.height())) return 0.0;
  const int x0 = int(std::floor(u)), y0 = int(std::floor(v));
  const double fx = u - x0, fy = v - y0;
  const auto at = [&](int x, int y) {
    if (x < 0 || y < 0 || x >= m_inkImage.width() || y >= m_inkImage.height()) return 0.0;
    return m_inkImage.at(x, y) * (1.0 / 255.0);
  };
  const double top = at(x0, y0) + fx * (at(x0 + 1, y0) - at(x0, y0));
  const double bottom = at(x0, y0 + 1) + fx * (at(x0 + 1, y0 + 1) - at(x0, y0 + 1));
  return top + fy * (bottom - top);
}

double PhantomSlices::value(const SheetLocation& at, int i, int j, int k, bool noisy) const {
  const auto& p = m_params;
  const double length = m_sheet.length(), height = p.sheet.height;
  const double edges = ramp(std::min(at.s, length - at.s) - at.beyond) * ramp(std::min(at.h, height - at.h));
  if (edges <= 0.0) return 0.0;
  const double d = at.offset, half = 0.5 * p.thickness;
  const double sheet = ramp(half - std::abs(d)) * edges;
  double ink = 0.0;
  if (p.inkThickness > 0.0 && d > half - 0.5 && d < half + p.inkThickness + 0.5) {
    const double across = ramp(std::min(d - half, half + p.inkThickness - d));
    if (across > 0.0) ink = across * inkCoverage(at.s, at.h) * edges;
  }
  if (sheet <= 0.0 && ink <= 0.0) return 0.0;

  double v = 0.0;
  if (sheet > 0.0) {
    const double recto = ramp(d);  // 1 on the recto half, 0 on the verso half
    double fibre = 0.0;
    if (recto > 0.0) fibre += recto * fibres(p.seed * 4 + 1, at.s, at.h, p.fibreLength, p.fibreWidth);
    if (recto < 1.0) fibre += (1.0 - recto) * fibres(p.seed * 4 + 2, at.h, at.s, p.fibreLength, p.fibreWidth);
    v += p.papyrusLevel * (1.0 + p.fibreContrast * fibre) * sheet;
  }
  v += (p.papyrusLevel + p.inkContrast) * ink;
  if (noisy && p.noiseSigma > 0.0) {
    const std::uint64_t hsh = hash3(p.seed * 4 + 3, i, j, k);
    const double u1 = 1.0 - unit(hsh), u2 = unit(mix(hsh ^ 0x632be59bd9b4e019ULL));  // u1 ∈ (0, 1]
    const double gauss = std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * kPi * u2);
    v += p.noiseSigma * gauss * std::min(1.0, sheet + ink);
  }
  return v;
}

float PhantomSlices::quantize(double v) { return float(std::clamp(std::round(v), 0.0, 65535.0)); }

void PhantomSlices::readSlice(int z, float* out) {
  if (z < 0 || z >= m_info.depth) {
    throw InvalidInputError("phantom volume: slice " + std::to_string(z) + " out of range [0, " +
                            std::to_string(m_info.depth) + ")");
  }
  const int width = m_info.width, height = m_info.height;
  const int k = m_indexMin[2] + z;
  const double h = double(k) - m_params.sheet.center.z;
  const bool bumpy = m_params.sheet.bumpAmplitude > 0.0;
  tbb::parallel_for(tbb::blocked_range<int>(0, height), [&](const tbb::blocked_range<int>& rows) {
    for (int j = rows.begin(); j != rows.end(); ++j) {
      float* row = out + std::size_t(j) * std::size_t(width);
      const Column* columns = m_columns.data() + std::size_t(j) * std::size_t(width);
      for (int i = 0; i < width; ++i) {
        const Column& c = columns[i];
        if (!c.material) {
          row[i] = 0.0f;
          continue;
        }
        // The same numbers SpiralSheet::locate gives at the voxel centre (see voxelValue).
        SheetLocation at;
        at.s = c.s;
        at.h = h;
        at.offset = bumpy ? c.offset - m_sheet.bump(c.s, h) : c.offset;
        at.beyond = c.beyond;
        row[i] = quantize(value(at, m_indexMin[0] + i, m_indexMin[1] + j, k, true));
      }
    }
  });
}

float PhantomSlices::voxelValue(int i, int j, int k) const {
  const auto& m = m_indexMin;
  if (i < m[0] || j < m[1] || k < m[2] || i - m[0] >= m_info.width || j - m[1] >= m_info.height ||
      k - m[2] >= m_info.depth) {
    return 0.0f;
  }
  return quantize(value(m_sheet.locate({double(i), double(j), double(k)}), i, j, k, true));
}

double PhantomSlices::meanValue(const Vec3d& p) const { return value(m_sheet.locate(p), 0, 0, 0, false); }

}  // namespace unfurl::phantom::detail
