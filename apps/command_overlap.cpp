// unfurl overlap A B: the overlap of two segments (areas, fractions, correspondences, distances).

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <string>
#include <vector>

#include "cli.hpp"
#include "unfurl/segment/io.hpp"
#include "unfurl/segment/overlap.hpp"

namespace unfurl::cli {
namespace {

struct DistanceStats {
  double min = 0, mean = 0, median = 0, p95 = 0, max = 0;
};

/// Nearest-rank statistics of the correspondence distances (there is at least one).
DistanceStats distanceStats(const std::vector<segment::Correspondence>& correspondences) {
  std::vector<double> d;
  d.reserve(correspondences.size());
  double sum = 0.0;
  for (const auto& c : correspondences) {
    d.push_back(c.distance);
    sum += c.distance;
  }
  std::sort(d.begin(), d.end());
  const auto rank = [&](double q) {
    const std::size_t k = std::size_t(std::ceil(q * double(d.size())));
    return d[std::min(d.size() - 1, k > 0 ? k - 1 : 0)];
  };
  return {d.front(), sum / double(d.size()), rank(0.5), rank(0.95), d.back()};
}

/// Puts the file's name in place of "segment A" / "segment B" at the start of an error message.
[[noreturn]] void rethrowNamingFiles(const Error& e, const std::filesystem::path& a, const std::filesystem::path& b) {
  const std::string what = e.what();
  for (const auto& [label, path] : {std::pair{std::string("segment A"), a}, std::pair{std::string("segment B"), b}}) {
    if (what.rfind(label, 0) == 0) throw Error(e.status(), path.string() + what.substr(label.size()));
  }
  const std::string prefix = "overlap: ";
  throw Error(e.status(), "overlap of " + a.string() + " and " + b.string() + ": " +
                              (what.rfind(prefix, 0) == 0 ? what.substr(prefix.size()) : what));
}

}  // namespace

int runOverlap(const std::vector<std::string>& arguments) {
  Args args("overlap", "A B [--distance-tolerance VOXELS] [--sample-spacing VOXELS] [--max-angle DEG] [--json]",
            {{"distance-tolerance", 0, "VOXELS", "how far A's points may lie from B (default 2)"},
             {"sample-spacing", 0, "VOXELS", "distance between samples (default 1)"},
             {"max-angle", 0, "DEG", "largest angle between the faces' normals, either orientation (default 30)"}});
  if (!args.parse(arguments, 2, 2)) return kExitOk;
  const Output out{args.json(), args.quiet()};
  const std::filesystem::path pathA = args.positional()[0], pathB = args.positional()[1];
  segment::OverlapOptions options;
  options.tolerance = args.number("distance-tolerance", options.tolerance);
  options.spacing = args.number("sample-spacing", options.spacing);
  options.maxNormalAngleDeg = args.number("max-angle", options.maxNormalAngleDeg);
  if (options.tolerance < 0.0) throw UsageError("--tolerance must be >= 0 voxels");
  if (!(options.spacing > 0.0)) throw UsageError("--spacing must be > 0 voxels");
  if (options.maxNormalAngleDeg < 0.0 || options.maxNormalAngleDeg > 180.0) {
    throw UsageError("--max-angle must lie in [0, 180] degrees");
  }

  ProgressBar bar(!args.quiet());
  const Progress progress = bar.progress();
  segment::ReadOptions readOptions;
  readOptions.progress = progress.sub(0.0, 0.05);
  const segment::ReadResult a = segment::readMesh(pathA, readOptions);
  for (const auto& w : a.warnings) out.warn(pathA.string() + ": " + w);
  readOptions.progress = progress.sub(0.05, 0.1);
  const segment::ReadResult b = segment::readMesh(pathB, readOptions);
  for (const auto& w : b.warnings) out.warn(pathB.string() + ": " + w);
  options.progress = progress.sub(0.1, 1.0);
  segment::OverlapResult r;
  try {
    r = segment::findOverlap(a.mesh, b.mesh, options);
  } catch (const CancelledError&) {
    throw;
  } catch (const Error& e) {
    rethrowNamingFiles(e, pathA, pathB);
  }
  bar.finish();

  if (args.json()) {
    Json j;
    j["kind"] = "overlap";
    j["a"] = pathA.string();
    j["b"] = pathB.string();
    j["tolerance"] = options.tolerance;
    j["spacing"] = options.spacing;
    j["max_normal_angle_deg"] = options.maxNormalAngleDeg;
    j["overlaps"] = r.overlaps;
    j["area_a"] = r.areaA;
    j["area_b"] = r.areaB;
    j["total_area_a"] = r.totalAreaA;
    j["total_area_b"] = r.totalAreaB;
    j["fraction_a"] = r.fractionA;
    j["fraction_b"] = r.fractionB;
    j["samples_a"] = r.samplesA;
    j["samples_b"] = r.samplesB;
    j["correspondences"] = r.correspondences.size();
    j["warnings"] = Json::array();
    for (const auto& w : a.warnings) j["warnings"].push_back(pathA.string() + ": " + w);
    for (const auto& w : b.warnings) j["warnings"].push_back(pathB.string() + ": " + w);
    if (r.overlaps) {
      const DistanceStats s = distanceStats(r.correspondences);
      j["distance"] = {{"min", s.min}, {"mean", s.mean}, {"median", s.median}, {"p95", s.p95}, {"max", s.max}};
    } else {
      j["distance"] = nullptr;
    }
    j["seconds"] = r.seconds;
    printJson(j);
    return kExitOk;
  }
  char line[400];
  if (!r.overlaps) {
    std::snprintf(
        line, sizeof line, "no overlap: none of %zu samples of %s lies within %g voxels of %s with normals within %g°",
        r.samplesA, pathA.string().c_str(), options.tolerance, pathB.string().c_str(), options.maxNormalAngleDeg);
    out.say(line);
    return kExitOk;
  }
  std::snprintf(line, sizeof line, "%s: overlap %.2f of %.2f voxels² (%.2f%%)", pathA.string().c_str(), r.areaA,
                r.totalAreaA, 100.0 * r.fractionA);
  out.say(line);
  std::snprintf(line, sizeof line, "%s: overlap %.2f of %.2f voxels² (%.2f%%)", pathB.string().c_str(), r.areaB,
                r.totalAreaB, 100.0 * r.fractionB);
  out.say(line);
  const DistanceStats s = distanceStats(r.correspondences);
  std::snprintf(line, sizeof line,
                "%zu correspondences of %zu samples; distance min %.4f mean %.4f median %.4f p95 %.4f max %.4f "
                "voxels (%.2f s)",
                r.correspondences.size(), r.samplesA, s.min, s.mean, s.median, s.p95, s.max, r.seconds);
  out.say(line);
  return kExitOk;
}

}  // namespace unfurl::cli
