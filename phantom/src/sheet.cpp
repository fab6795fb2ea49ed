#include "unfurl/phantom/sheet.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>

#include "unfurl/core/error.hpp"

namespace unfurl::phantom {
namespace {

// splitmix64: a portable, fully specified generator (std distributions are not).
struct SplitMix64 {
  std::uint64_t state;
  std::uint64_t next() {
    std::uint64_t z = (state += 0x9e3779b97f4a7c15ULL);
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
    return z ^ (z >> 31);
  }
  double uniform() { return double(next() >> 11) * (1.0 / 9007199254740992.0); }  // [0, 1)
};

// 5-point Gauss-Legendre nodes and weights on [-1, 1].
constexpr double kGaussNodes[5] = {0.0, -0.5384693101056831, 0.5384693101056831, -0.9061798459386640,
                                   0.9061798459386640};
constexpr double kGaussWeights[5] = {0.5688888888888889, 0.4786286704993665, 0.4786286704993665, 0.2369268850561891,
                                     0.2369268850561891};
constexpr int kTableStepsPerTurn = 720;

void require(bool ok, const std::string& what) {
  if (!ok) throw InvalidInputError("phantom: " + what);
}

}  // namespace

SpiralSheet::SpiralSheet(const SpiralSheetParams& params) : m_params(params) {
  const auto& p = params;
  require(std::isfinite(p.turns) && p.turns > 0, "turns must be positive");
  require(std::isfinite(p.innerRadius) && p.innerRadius > 0, "inner radius must be positive");
  require(std::isfinite(p.outerRadius) && p.outerRadius > p.innerRadius, "outer radius must exceed the inner radius");
  require(std::isfinite(p.height) && p.height > 0, "height must be positive");
  require(isFinite(p.center), "center must be finite");
  require(p.wavinessHarmonics >= 0 && p.wavinessHarmonics <= 64, "waviness harmonics must be in [0, 64]");
  m_thetaMax = 2.0 * kPi * p.turns;
  m_pitch = (p.outerRadius - p.innerRadius) / m_thetaMax;
  require(std::isfinite(p.waviness) && p.waviness >= 0 && p.waviness < 0.25 * wrapSpacing(),
          "waviness must be in [0, wrap spacing / 4) = [0, " + std::to_string(0.25 * wrapSpacing()) + ")");
  require(p.waviness < 0.5 * p.innerRadius, "waviness must be below half the inner radius");
  require(std::isfinite(p.bumpAmplitude) && p.bumpAmplitude >= 0 && p.waviness + p.bumpAmplitude < 0.25 * wrapSpacing(),
          "bump amplitude must be ≥ 0 and waviness + bumps below a quarter of the wrap spacing");
  require(std::isfinite(p.bumpWavelength) && p.bumpWavelength > 0, "bump wavelength must be positive");

  if (p.waviness > 0 && p.wavinessHarmonics > 0) {
    SplitMix64 rng{p.seed};
    double sum = 0.0;
    for (int k = 0; k < p.wavinessHarmonics; ++k) {
      m_frequencies.push_back(3.0 + std::floor(6.0 * rng.uniform()));  // 3..8 cycles per turn
      m_phases.push_back(2.0 * kPi * rng.uniform());
      m_amplitudes.push_back(0.5 + 0.5 * rng.uniform());
      sum += m_amplitudes.back();
    }
    for (double& a : m_amplitudes) a *= p.waviness / sum;  // peak |wobble| ≤ waviness
  }

  const int steps = std::max(16, int(std::ceil(p.turns * kTableStepsPerTurn)));
  m_dTheta = m_thetaMax / steps;
  m_tableS.resize(std::size_t(steps) + 1);
  m_tableS[0] = 0.0;
  for (int i = 0; i < steps; ++i) {
    const double mid = (i + 0.5) * m_dTheta, half = 0.5 * m_dTheta;
    double integral = 0.0;
    for (int g = 0; g < 5; ++g) integral += kGaussWeights[g] * speed(mid + half * kGaussNodes[g]);
    m_tableS[std::size_t(i) + 1] = m_tableS[std::size_t(i)] + half * integral;
  }
  m_length = m_tableS.back();
}

double SpiralSheet::wrapSpacing() const noexcept { return 2.0 * kPi * m_pitch; }

double SpiralSheet::radiusAtAngle(double theta) const {
  double r = m_params.innerRadius + m_pitch * theta;
  for (std::size_t k = 0; k < m_amplitudes.size(); ++k) {
    r += m_amplitudes[k] * std::sin(m_frequencies[k] * theta + m_phases[k]);
  }
  return r;
}

double SpiralSheet::speed(double theta) const {
  double dr = m_pitch;
  for (std::size_t k = 0; k < m_amplitudes.size(); ++k) {
    dr += m_amplitudes[k] * m_frequencies[k] * std::cos(m_frequencies[k] * theta + m_phases[k]);
  }
  const double r = radiusAtAngle(theta);
  return std::sqrt(r * r + dr * dr);
}

double SpiralSheet::arcLengthAtAngle(double theta) const {
  theta = std::clamp(theta, 0.0, m_thetaMax);
  const std::size_t i = std::min(std::size_t(theta / m_dTheta), m_tableS.size() - 2);
  const double t0 = double(i) * m_dTheta;
  const double half = 0.5 * (theta - t0), mid = t0 + half;
  double integral = 0.0;
  for (int g = 0; g < 5; ++g) integral += kGaussWeights[g] * speed(mid + half * kGaussNodes[g]);
  return m_tableS[i] + half * integral;
}

double SpiralSheet::angleAt(double s) const {
  s = std::clamp(s, 0.0, m_length);
  const auto it = std::upper_bound(m_tableS.begin(), m_tableS.end(), s);
  const std::size_t i =
      std::min<std::size_t>(std::size_t(std::max<std::ptrdiff_t>(it - m_tableS.begin() - 1, 0)), m_tableS.size() - 2);
  const double lo = double(i) * m_dTheta, hi = lo + m_dTheta;
  // Newton on arcLengthAt(θ) = s inside the bracketing table interval (monotone, smooth).
  double theta = lo + m_dTheta * (s - m_tableS[i]) / (m_tableS[i + 1] - m_tableS[i]);
  for (int iter = 0; iter < 8; ++iter) {
    const double step = (arcLengthAtAngle(theta) - s) / speed(theta);
    theta = std::clamp(theta - step, lo, hi);
    if (std::abs(step) < 1e-15 * std::max(1.0, theta)) break;
  }
  return theta;
}

Vec3d SpiralSheet::curvePoint(double theta) const {
  const double r = radiusAtAngle(theta);
  return {m_params.center.x + r * std::cos(theta), m_params.center.y + r * std::sin(theta), 0.0};
}

double SpiralSheet::bump(double s, double h) const {
  if (m_params.bumpAmplitude == 0.0) return 0.0;
  const double k = 2.0 * kPi / m_params.bumpWavelength;
  return m_params.bumpAmplitude * std::sin(k * s) * std::sin(k * h);
}

Vec3d SpiralSheet::point(double s, double h) const {
  Vec3d p = curvePoint(angleAt(s));
  p.z = m_params.center.z + h;
  if (m_params.bumpAmplitude > 0.0) p += normal(s) * bump(s, h);
  return p;
}

Vec3d SpiralSheet::normal(double s) const {
  const double theta = angleAt(s);
  double dr = m_pitch;
  for (std::size_t k = 0; k < m_amplitudes.size(); ++k) {
    dr += m_amplitudes[k] * m_frequencies[k] * std::cos(m_frequencies[k] * theta + m_phases[k]);
  }
  const double r = radiusAtAngle(theta), c = std::cos(theta), sn = std::sin(theta);
  const Vec3d tangent = normalized(Vec3d{dr * c - r * sn, dr * sn + r * c, 0.0});
  return {tangent.y, -tangent.x, 0.0};  // tangent × z: away from the axis for a counter-clockwise spiral
}

SpiralSheet::Radius SpiralSheet::radiusDerivatives(double theta) const {
  Radius out{m_params.innerRadius + m_pitch * theta, m_pitch, 0.0};
  for (std::size_t k = 0; k < m_amplitudes.size(); ++k) {
    const double a = m_amplitudes[k], f = m_frequencies[k], arg = f * theta + m_phases[k];
    const double sn = std::sin(arg), c = std::cos(arg);
    out.r += a * sn;
    out.dr += a * f * c;
    out.ddr -= a * f * f * sn;
  }
  return out;
}

SheetLocation SpiralSheet::locate(const Vec3d& p) const {
  if (!isFinite(p)) throw InvalidInputError("phantom: locate needs a finite point");
  const double qx = p.x - m_params.center.x, qy = p.y - m_params.center.y;
  const double rho = std::hypot(qx, qy);
  double phi = std::atan2(qy, qx);
  if (phi < 0.0) phi += 2.0 * kPi;

  // Candidate wraps θ = φ + 2πk: the two whose pure-spiral radius brackets ρ (the waviness moves a
  // wrap by less than a quarter of the spacing, so the nearest wrap is one of them), kept within
  // one step of the sheet's ends so that points beyond the innermost or outermost wrap still see
  // the end point and the last wrap. Angles outside [0, θmax] are clamped to the ends.
  const double turn = 2.0 * kPi;
  const double kReal = ((rho - m_params.innerRadius) / m_pitch - phi) / turn;
  const double kLast = std::floor((m_thetaMax - phi) / turn);  // last k with θ ≤ θmax (−1 if none)
  const double k0 = std::clamp(std::floor(kReal), -1.0, std::max(kLast, -1.0));

  struct Foot {
    double theta, ex, ey, dist2;  // e = q − C(θ)
  };
  const auto solve = [&](double theta) {
    theta = std::clamp(theta, 0.0, m_thetaMax);
    // Newton on f(θ) = (C(θ) − q) · C'(θ) = 0, C(θ) = r(θ) (cos θ, sin θ) (a few steps: the start
    // is the radial projection, close to the foot for points near the sheet).
    for (int iter = 0; iter < 32; ++iter) {
      const Radius r = radiusDerivatives(theta);
      const double c = std::cos(theta), sn = std::sin(theta);
      const double cx = r.r * c, cy = r.r * sn;
      const double d1x = r.dr * c - r.r * sn, d1y = r.dr * sn + r.r * c;
      const double d2x = (r.ddr - r.r) * c - 2.0 * r.dr * sn, d2y = (r.ddr - r.r) * sn + 2.0 * r.dr * c;
      const double ex = cx - qx, ey = cy - qy;
      const double f = ex * d1x + ey * d1y;
      const double speed2 = d1x * d1x + d1y * d1y;
      double fp = speed2 + ex * d2x + ey * d2y;
      // Past the centre of curvature (a maximum of the distance) fall back to a Gauss-Newton step;
      // the ±0.5 clamp guards the nearly flat minima at the centre of curvature.
      if (!(fp > 1e-9 * speed2)) fp = speed2;
      const double step = std::clamp(f / fp, -0.5, 0.5);
      const double next = std::clamp(theta - step, 0.0, m_thetaMax);
      const bool done = std::abs(next - theta) <= 1e-14 * std::max(1.0, theta);
      theta = next;
      if (done) break;
    }
    const double r = radiusAtAngle(theta);
    const double ex = qx - r * std::cos(theta), ey = qy - r * std::sin(theta);
    return Foot{theta, ex, ey, ex * ex + ey * ey};
  };
  Foot foot = solve(phi + turn * k0);
  if (const Foot b = solve(phi + turn * (k0 + 1.0)); b.dist2 < foot.dist2) foot = b;
  if (kReal < 0.0) {
    // Inside the innermost wrap the distance to the first turn has several local minima (the
    // point may be farther away than the curve's radius of curvature): start from the best of a
    // coarse scan of that turn too.
    constexpr int kScan = 32;
    const double end = std::min(turn, m_thetaMax);
    double bestTheta = 0.0, best = INFINITY;
    for (int i = 0; i <= kScan; ++i) {
      const double theta = end * i / kScan, r = radiusAtAngle(theta);
      const double dx = r * std::cos(theta) - qx, dy = r * std::sin(theta) - qy;
      if (dx * dx + dy * dy < best) best = dx * dx + dy * dy, bestTheta = theta;
    }
    if (const Foot c = solve(bestTheta); c.dist2 < foot.dist2) foot = c;
  }

  const Radius r = radiusDerivatives(foot.theta);
  const double c = std::cos(foot.theta), sn = std::sin(foot.theta);
  double tx = r.dr * c - r.r * sn, ty = r.dr * sn + r.r * c;
  const double tn = std::hypot(tx, ty);
  tx /= tn;
  ty /= tn;
  SheetLocation out;
  out.s = foot.theta >= m_thetaMax ? m_length : arcLengthAtAngle(foot.theta);
  out.h = p.z - m_params.center.z;
  out.offset = foot.ex * ty - foot.ey * tx;  // e · normal, normal = (t.y, −t.x) as in normal()
  const int lastWrap = std::max(0, int(std::ceil(m_params.turns)) - 1);
  out.wrap = std::clamp(int(std::floor(foot.theta / turn)), 0, lastWrap);
  const double along = foot.ex * tx + foot.ey * ty;
  if (foot.theta <= 0.0) out.beyond = std::max(0.0, -along);
  if (foot.theta >= m_thetaMax) out.beyond = std::max(0.0, along);
  if (m_params.bumpAmplitude > 0.0) out.offset -= bump(out.s, out.h);
  return out;
}

segment::Mesh makeSheetMesh(const SpiralSheet& sheet, double s0, double s1, double h0, double h1, int columns, int rows,
                            std::vector<Vec2d>* sheetCoords) {
  require(columns >= 2 && rows >= 2, "a sheet mesh needs at least 2 × 2 vertices");
  require(std::isfinite(s0) && std::isfinite(s1) && s0 < s1 && s0 >= 0 && s1 <= sheet.length() * (1 + 1e-12),
          "sheet range [s0, s1] must lie within [0, length]");
  require(std::isfinite(h0) && std::isfinite(h1) && h0 < h1, "sheet range [h0, h1] must be increasing");
  require(double(columns) * double(rows) < 4.0e9, "sheet mesh too large for 32-bit indices");
  segment::Mesh mesh;
  mesh.positions.resize(std::size_t(columns) * std::size_t(rows));
  if (sheetCoords) sheetCoords->resize(mesh.positions.size());
  // The curve point and normal only depend on s: evaluate them once per column (point(s, 0)
  // carries no bump, sin 0 = 0).
  std::vector<Vec3d> column(static_cast<std::size_t>(columns)), columnNormal(static_cast<std::size_t>(columns));
  std::vector<double> columnS(static_cast<std::size_t>(columns));
  const bool bumpy = sheet.params().bumpAmplitude > 0.0;
  for (int i = 0; i < columns; ++i) {
    columnS[std::size_t(i)] = s0 + (s1 - s0) * double(i) / double(columns - 1);
    column[std::size_t(i)] = sheet.point(columnS[std::size_t(i)], 0.0);
    if (bumpy) columnNormal[std::size_t(i)] = sheet.normal(columnS[std::size_t(i)]);
  }
  for (int j = 0; j < rows; ++j) {
    const double h = h0 + (h1 - h0) * double(j) / double(rows - 1);
    for (int i = 0; i < columns; ++i) {
      const std::size_t k = std::size_t(j) * std::size_t(columns) + std::size_t(i);
      mesh.positions[k] = column[std::size_t(i)] + Vec3d{0.0, 0.0, h};
      if (bumpy) mesh.positions[k] += columnNormal[std::size_t(i)] * sheet.bump(columnS[std::size_t(i)], h);
      if (sheetCoords) (*sheetCoords)[k] = {columnS[std::size_t(i)], h};
    }
  }
  mesh.faces.reserve(2 * std::size_t(columns - 1) * std::size_t(rows - 1));
  const auto id = [columns](int i, int j) { return std::uint32_t(j * columns + i); };
  for (int j = 0; j + 1 < rows; ++j) {
    for (int i = 0; i + 1 < columns; ++i) {
      mesh.faces.push_back({id(i, j), id(i + 1, j), id(i + 1, j + 1)});
      mesh.faces.push_back({id(i, j), id(i + 1, j + 1), id(i, j + 1)});
    }
  }
  return mesh;
}

std::vector<PhantomSegment> makePhantomSegments(const SpiralSheet& sheet, const PhantomSegmentOptions& options) {
  const double width = options.segmentWidth, overlap = options.overlap;
  require(std::isfinite(width) && width > 0, "segment width must be positive");
  require(std::isfinite(overlap) && overlap >= 0 && overlap < width, "overlap must be in [0, segment width)");
  require(std::isfinite(options.edgeLength) && options.edgeLength > 0, "edge length must be positive");
  const double h0 = options.marginBottom, h1 = sheet.params().height - options.marginTop;
  require(std::isfinite(h0) && std::isfinite(h1) && h0 >= 0 && h1 > h0, "margins leave no height");
  const double length = sheet.length();
  const double step = width - overlap;
  std::vector<PhantomSegment> segments;
  for (int k = 0;; ++k) {
    const double s0 = k * step;
    if (k > 0 && s0 + overlap >= length) break;  // would lie entirely inside the previous segment
    PhantomSegment seg;
    seg.s0 = s0;
    seg.s1 = std::min(s0 + width, length);
    seg.h0 = h0;
    seg.h1 = h1;
    seg.columns = std::max(2, int(std::ceil((seg.s1 - seg.s0) / options.edgeLength)) + 1);
    seg.rows = std::max(2, int(std::ceil((h1 - h0) / options.edgeLength)) + 1);
    char name[32];
    std::snprintf(name, sizeof name, "segment_%02d", k);
    seg.name = name;
    seg.mesh = makeSheetMesh(sheet, seg.s0, seg.s1, h0, h1, seg.columns, seg.rows, &seg.sheetCoords);
    segments.push_back(std::move(seg));
    if (s0 + width >= length) break;
  }
  return segments;
}

}  // namespace unfurl::phantom
