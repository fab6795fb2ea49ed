// Sampler throughput, single-threaded, on a 256³ FloatGrid (every voxel active), printed beside two
// baselines on the same points: OpenVDB's tools::BoxSampler through a ValueAccessor, and a plain
// dense float array with hand-written trilinear interpolation.
//
// Patterns:
//   render  — the rendering pattern: 64×64-pixel tiles on an oblique plane, 65 samples per pixel
//             along the plane's normal at a 1-voxel step (±32), pixel after pixel;
//   lines   — independent lines of 200 samples at a 1-voxel step in random directions;
//   random  — uniformly random points.
//
//   build/bench/bench_volume_sampler [repeats] [pattern]
//   (UNFURL_BENCH_CACHE=N and UNFURL_BENCH_VISITS=N set SamplerOptions for the trilinear run)

#include <openvdb/openvdb.h>
#include <openvdb/tools/Interpolation.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <random>
#include <string>
#include <vector>

#include "unfurl/volume/volume.hpp"
#include "volume_impl.hpp"

using namespace unfurl;
using namespace unfurl::volume;

namespace {

constexpr int kN = 256;

double now() { return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count(); }

float fieldValue(int x, int y, int z) {
  std::uint32_t h = std::uint32_t(x) * 73856093u ^ std::uint32_t(y) * 19349663u ^ std::uint32_t(z) * 83492791u;
  h ^= h >> 13;
  h *= 0x5bd1e995u;
  h ^= h >> 15;
  return float(20000 + (h % 20000));
}

struct Dense {
  std::vector<float> v = std::vector<float>(std::size_t(kN) * kN * kN);
  float at(int x, int y, int z) const { return v[(std::size_t(z) * kN + y) * kN + x]; }
  float trilinear(const Vec3d& p) const {
    const double fx = std::floor(p.x), fy = std::floor(p.y), fz = std::floor(p.z);
    const int x = int(fx), y = int(fy), z = int(fz);
    if (x < 0 || y < 0 || z < 0 || x >= kN - 1 || y >= kN - 1 || z >= kN - 1) return 0.0f;
    const float tx = float(p.x - fx), ty = float(p.y - fy), tz = float(p.z - fz);
    const float* b = v.data() + (std::size_t(z) * kN + y) * kN + x;
    const std::size_t sy = kN, sz = std::size_t(kN) * kN;
    auto lerp = [](float a, float c, float t) { return a + t * (c - a); };
    const float c00 = lerp(b[0], b[1], tx), c10 = lerp(b[sy], b[sy + 1], tx);
    const float c01 = lerp(b[sz], b[sz + 1], tx), c11 = lerp(b[sz + sy], b[sz + sy + 1], tx);
    return lerp(lerp(c00, c10, ty), lerp(c01, c11, ty), tz);
  }
};

// A pattern is a list of line starts with a step and a count (points are lines of one sample).
struct Line {
  Vec3d start, step;
  int count;
};

std::vector<Line> renderPattern() {
  const Vec3d n = normalized({0.3, 0.5, 0.81});
  const Vec3d t1 = normalized(cross(n, {0, 0, 1})), t2 = cross(n, t1);
  const Vec3d centre{128, 128, 128};
  std::vector<Line> lines;
  for (int ty = 0; ty < 2; ++ty) {
    for (int tx = 0; tx < 2; ++tx) {
      for (int y = 0; y < 64; ++y) {
        for (int x = 0; x < 64; ++x) {
          const double u = tx * 64 + x - 64.0, v = ty * 64 + y - 64.0;
          lines.push_back({centre + t1 * u + t2 * v - n * 32.0, n, 65});
        }
      }
    }
  }
  return lines;
}

std::vector<Line> linesPattern() {
  std::mt19937 rng(1);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::vector<Line> lines;
  for (int i = 0; i < 12000; ++i) {
    const double theta = std::acos(2 * u(rng) - 1), phi = 2 * kPi * u(rng);
    const Vec3d d{std::sin(theta) * std::cos(phi), std::sin(theta) * std::sin(phi), std::cos(theta)};
    const Vec3d c{101 + 53 * u(rng), 101 + 53 * u(rng), 101 + 53 * u(rng)};
    lines.push_back({c - d * 100.0, d, 200});
  }
  return lines;
}

std::vector<Line> randomPattern() {
  std::mt19937 rng(2);
  std::uniform_real_distribution<double> u(1.0, kN - 2.0);
  std::vector<Line> lines;
  for (int i = 0; i < 2000000; ++i) lines.push_back({{u(rng), u(rng), u(rng)}, {0, 0, 0}, 1});
  return lines;
}

std::size_t sampleCount(const std::vector<Line>& lines) {
  std::size_t n = 0;
  for (const Line& l : lines) n += std::size_t(l.count);
  return n;
}

// One timed pass over the pattern: samples/s, and the sum of the samples in `checksum`.
template <typename F>
double passRate(const std::vector<Line>& lines, F&& sampleLine, double& checksum) {
  std::vector<float> out(256);
  double sum = 0.0;
  const double t0 = now();
  for (const Line& l : lines) {
    sampleLine(l, out.data());
    for (int i = 0; i < l.count; ++i) sum += out[i];
  }
  checksum = sum;
  return double(sampleCount(lines)) / (now() - t0);
}

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

template <typename F>
double medianRate(const std::vector<Line>& lines, int repeats, F&& sampleLine, double& checksum) {
  std::vector<double> rates;
  for (int r = 0; r < repeats; ++r) rates.push_back(passRate(lines, sampleLine, checksum));
  return median(rates);
}

}  // namespace

int main(int argc, char** argv) {
  const int repeats = argc > 1 ? std::max(1, std::atoi(argv[1])) : 5;
  openvdb::initialize();
  std::printf("building a %d^3 volume (every voxel active) ...\n", kN);
  Dense dense;
  VolumeBuilder builder(kN, kN, {});
  std::vector<float> slice(std::size_t(kN) * kN);
  for (int z = 0; z < kN; ++z) {
    for (int y = 0; y < kN; ++y) {
      for (int x = 0; x < kN; ++x)
        slice[std::size_t(y) * kN + x] = dense.v[(std::size_t(z) * kN + y) * kN + x] = fieldValue(x, y, z);
    }
    builder.addSlice(z, slice.data());
  }
  const Volume volume = builder.finish();
  const openvdb::FloatGrid& grid = *volume.impl()->floatGrid;

  struct Pattern {
    const char* name;
    std::vector<Line> lines;
  };
  const Pattern patterns[] = {{"render", renderPattern()}, {"lines", linesPattern()}, {"random", randomPattern()}};

  std::printf("\nsingle thread, trilinear, M samples/s (median of %d runs)\n", repeats);
  std::printf("%-8s %12s %14s %12s %12s %10s %16s\n", "pattern", "samples", "unfurl warm", "unfurl cold", "BoxSampler",
              "dense", "warm/BoxSampler");
  std::printf("(warm: one sampler reused over the passes, its brick cache filled; cold: a new sampler per pass)\n");
  const std::string only = argc > 2 ? argv[2] : "";
  for (const Pattern& p : patterns) {
    if (!only.empty() && only != p.name) continue;
    double cUnfurl = 0, cBox = 0, cDense = 0;
    SamplerOptions so;
    if (const char* e = std::getenv("UNFURL_BENCH_CACHE")) so.cacheBricks = std::atoi(e);
    if (const char* e = std::getenv("UNFURL_BENCH_VISITS")) so.buildAfterVisits = std::atoi(e);
    auto accessor = grid.getConstAccessor();
    Sampler sampler = volume.sampler(Interpolation::Trilinear, so);
    auto unfurlLine = [&](const Line& l, float* out) { sampler.sampleLine(l.start, l.step, l.count, out); };
    auto boxLine = [&](const Line& l, float* out) {
      for (int i = 0; i < l.count; ++i) {
        const Vec3d q = l.start + l.step * double(i);
        out[i] = openvdb::tools::BoxSampler::sample(accessor, openvdb::Vec3R(q.x, q.y, q.z));
      }
    };
    auto denseLine = [&](const Line& l, float* out) {
      for (int i = 0; i < l.count; ++i) out[i] = dense.trilinear(l.start + l.step * double(i));
    };
    // The three methods take turns (in a rotating order), so a drift of the machine's speed or a
    // warm cache left by the previous method favours none of them; medians over the passes.
    std::vector<double> unfurlRates, boxRates, denseRates;
    passRate(p.lines, unfurlLine, cUnfurl);  // untimed: fills the warm sampler's brick cache
    for (int r = 0; r < repeats; ++r) {
      for (int k = 0; k < 3; ++k) {
        switch ((r + k) % 3) {
          case 0: unfurlRates.push_back(passRate(p.lines, unfurlLine, cUnfurl)); break;
          case 1: boxRates.push_back(passRate(p.lines, boxLine, cBox)); break;
          case 2: denseRates.push_back(passRate(p.lines, denseLine, cDense)); break;
        }
      }
    }
    // Cold: a new sampler each pass (empty brick cache), as a render's first tile sees it.
    std::vector<double> coldRates;
    double cCold = 0;
    for (int r = 0; r < repeats; ++r) {
      Sampler fresh = volume.sampler(Interpolation::Trilinear, so);
      coldRates.push_back(passRate(
          p.lines, [&](const Line& l, float* out) { fresh.sampleLine(l.start, l.step, l.count, out); }, cCold));
    }
    const double unfurlRate = median(unfurlRates), boxRate = median(boxRates), denseRate = median(denseRates);
    const double coldRate = median(coldRates);
    std::printf("%-8s %12zu %14.1f %12.1f %12.1f %10.1f %16.2f\n", p.name, sampleCount(p.lines), unfurlRate / 1e6,
                coldRate / 1e6, boxRate / 1e6, denseRate / 1e6, unfurlRate / boxRate);
    // The three must agree (same points, same data): the sums differ only by float rounding.
    if (std::fabs(cUnfurl - cBox) > 1e-5 * std::fabs(cBox) || std::fabs(cUnfurl - cDense) > 1e-5 * std::fabs(cDense)) {
      std::printf("  MISMATCH: checksums %.9g %.9g %.9g\n", cUnfurl, cBox, cDense);
      return 1;
    }
    const Sampler::Stats s = sampler.stats();
    std::printf("  (brick cache: %.1f%% of samples from bricks, %llu bricks built)\n",
                100.0 * double(s.samples - s.uncachedSamples) / double(std::max<std::uint64_t>(1, s.samples)),
                (unsigned long long)s.brickBuilds);
  }

  std::printf("\nsingle thread, other interpolations (unfurl), M samples/s\n");
  std::printf("%-8s %10s %10s\n", "pattern", "nearest", "tricubic");
  for (const Pattern& p : patterns) {
    if (!only.empty() && only != p.name) continue;
    double c = 0;
    Sampler nearest = volume.sampler(Interpolation::Nearest), cubic = volume.sampler(Interpolation::Tricubic);
    const double n = medianRate(
        p.lines, repeats, [&](const Line& l, float* out) { nearest.sampleLine(l.start, l.step, l.count, out); }, c);
    const double t = medianRate(
        p.lines, repeats, [&](const Line& l, float* out) { cubic.sampleLine(l.start, l.step, l.count, out); }, c);
    std::printf("%-8s %10.1f %10.1f\n", p.name, n / 1e6, t / 1e6);
  }
  return 0;
}
