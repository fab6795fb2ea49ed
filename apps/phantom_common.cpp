// What `unfurl phantom` and `unfurl demo` share (phantom_common.hpp).
#include "phantom_common.hpp"

#include <cstdio>

#include "unfurl/flatten/metrics_json.hpp"

namespace unfurl::cli {
namespace {

void printSegmentTable(const Output& out, const phantom::PhantomRun& run) {
  char line[256];
  std::snprintf(line, sizeof line, "%-12s %9s %9s %12s %7s %9s  %s", "segment", "vertices", "faces", "area (vx²)",
                "loops", "longest", "verdict");
  out.say(line);
  for (const auto& s : run.segments) {
    const auto& d = s.diagnostics;
    std::snprintf(line, sizeof line, "%-12s %9zu %9zu %12.1f %7zu %9zu  %s", s.name.c_str(), d.vertices, d.faces,
                  d.area, d.boundaryLoops, d.boundaryLoopLengths.empty() ? std::size_t(0) : d.boundaryLoopLengths[0],
                  segment::verdictName(d.verdict));
    out.say(line);
  }
}

}  // namespace

std::vector<OptionSpec> phantomOptions() {
  return {
      {"turns", 0, "N", "turns of the spiral (default 3)"},
      {"inner-radius", 0, "R", "inner radius in voxels (default 40)"},
      {"outer-radius", 0, "R", "outer radius in voxels (default 180)"},
      {"height", 0, "H", "sheet height in voxels (default 200)"},
      {"waviness", 0, "A", "radial waviness amplitude in voxels (default 1.5)"},
      {"seed", 0, "S", "seed of the waviness (default 1)"},
      {"bump-amplitude", 0, "A", "bumps along the normal in voxels, not developable (default 0)"},
      {"bump-wavelength", 0, "L", "wavelength of the bumps in voxels (default 60)"},
      {"segment-width", 0, "W", "arc length of one segment in voxels (default 360)"},
      {"overlap", 0, "W", "arc length shared by neighbouring segments (default 60)"},
      {"edge-length", 0, "L", "mesh grid spacing in voxels (default 2)"},
      {"thickness", 0, "T", "sheet thickness in voxels (default 6)"},
      {"ink-thickness", 0, "T", "ink layer on the recto in voxels (default 1.5)"},
      {"noise", 0, "SIGMA", "CT noise, 16-bit units (default 1200)"},
      {"dot-size", 0, "D", "glyph dot size in voxels: glyphs are 5D x 7D (default 3)"},
      {"text", 0, "TEXT", "text written on the recto (default: the built-in passage)"},
      {"voxel-size", 0, "UM", "voxel size recorded in the volume (default 7.91)"},
      {"no-volume", 0, "", "geometry only: skip the CT volume and its ground truth"},
  };
}

phantom::PhantomSetup phantomSetupFromArgs(const Args& args) {
  phantom::PhantomSetup s;
  s.sheet.turns = args.number("turns", s.sheet.turns);
  s.sheet.innerRadius = args.number("inner-radius", s.sheet.innerRadius);
  s.sheet.outerRadius = args.number("outer-radius", s.sheet.outerRadius);
  s.sheet.height = args.number("height", s.sheet.height);
  s.sheet.waviness = args.number("waviness", s.sheet.waviness);
  s.sheet.bumpAmplitude = args.number("bump-amplitude", s.sheet.bumpAmplitude);
  s.sheet.bumpWavelength = args.number("bump-wavelength", s.sheet.bumpWavelength);
  const long long seed = args.integer("seed", 1);
  if (seed < 0) throw UsageError("--seed must be ≥ 0");
  s.sheet.seed = std::uint64_t(seed);
  s.segments.segmentWidth = args.number("segment-width", s.segments.segmentWidth);
  s.segments.overlap = args.number("overlap", s.segments.overlap);
  s.segments.edgeLength = args.number("edge-length", s.segments.edgeLength);
  s.volume = !args.has("no-volume");
  auto& v = s.volumeParams;
  v.thickness = args.number("thickness", v.thickness);
  v.inkThickness = args.number("ink-thickness", v.inkThickness);
  v.noiseSigma = args.number("noise", v.noiseSigma);
  v.text.dotSize = args.number("dot-size", v.text.dotSize);
  v.text.text = args.value("text", "");
  v.voxelSizeUm = args.number("voxel-size", v.voxelSizeUm);
  phantom::placeInIndexSpace(s);
  return s;
}

Json phantomJson(const std::filesystem::path& dir, const phantom::PhantomRun& run,
                 const std::vector<phantom::FlattenedSegment>& flat, double seconds) {
  Json j;
  j["output"] = dir.string();
  j["sheet_length"] = run.sheetLength;
  j["wrap_spacing"] = run.wrapSpacing;
  Json segs = Json::array();
  for (std::size_t i = 0; i < run.segments.size(); ++i) {
    const auto& s = run.segments[i];
    Json e;
    e["name"] = s.name;
    e["path"] = s.path.string();
    const Json diagnostics = diagnosticsJson(s.diagnostics);
    for (const auto& [key, value] : diagnostics.items()) e[key] = value;
    if (i < flat.size()) {
      const auto& f = flat[i];
      Json fl = {{"method", flatten::methodName(f.result.usedMethod)},
                 {"converged", f.result.converged},
                 {"iterations", f.result.iterations},
                 {"seconds", f.result.seconds}};
      fl.update(Json::parse(flatten::metricsJson(f.metrics)));
      fl["ground_truth_rms"] = f.groundTruthRms;
      fl["output"] = f.path.string();
      e["flatten"] = fl;
      if (!f.texture.empty()) {
        e["render"] = {
            {"texture", f.texture.string()},
            {"preview", f.preview.string()},
            {"width", f.render.grid.width},
            {"height", f.render.grid.height},
            {"seconds", f.render.seconds},
            {"ncc", f.ncc},
            {"method", "composite mean, offset " + std::to_string(run.inkOffset) + ", radius 1, interval 0.5"},
            {"ncc_composite_max", f.nccMax},
            {"layers", f.layers.string()}};
      }
    }
    segs.push_back(e);
  }
  j["segments"] = segs;
  if (run.volume) {
    Json v = volumeInfoJson(*run.volume);
    v["seconds"] = run.volumeSeconds;
    v["text_lines"] = run.textLines;
    v["ink_gt"] = (dir / "ink_gt.png").string();
    v["ink_check"] = {{"ink_mean", run.ink.inkMean},
                      {"blank_mean", run.ink.blankMean},
                      {"ink_pixels", run.ink.inkPixels},
                      {"blank_pixels", run.ink.blankPixels},
                      {"agreement", run.ink.agreement}};
    j["volume"] = v;
  }
  j["seconds"] = seconds;
  j["peak_rss_mb"] = peakRssMb();
  return j;
}

void printPhantomSummary(const Output& out, const std::filesystem::path& dir, const phantom::PhantomRun& run) {
  char line[400];
  std::snprintf(line, sizeof line, "phantom sheet: %.1f voxels long, wraps %.1f voxels apart; %zu segments in %s",
                run.sheetLength, run.wrapSpacing, run.segments.size(), (dir / "segments").c_str());
  out.say(line);
  printSegmentTable(out, run);
  if (run.volume) {
    const auto& v = *run.volume;
    out.say("");
    std::snprintf(line, sizeof line, "volume %s: %d x %d x %d voxels from (%d, %d, %d), %.2f um, %llu active, %.1f s",
                  v.path.c_str(), v.dims[0], v.dims[1], v.dims[2], v.indexMin[0], v.indexMin[1], v.indexMin[2],
                  v.voxelSizeUm, (unsigned long long)v.activeVoxels, run.volumeSeconds);
    out.say(line);
    std::snprintf(line, sizeof line,
                  "ink ground truth %s (%zu lines of text); on the recto: ink reads %.0f, blank %.0f, %.2f%% of %zu "
                  "pixels agree with the ground truth",
                  (dir / "ink_gt.png").c_str(), run.textLines, run.ink.inkMean, run.ink.blankMean,
                  100.0 * run.ink.agreement, run.ink.inkPixels + run.ink.blankPixels);
    out.say(line);
  }
}

}  // namespace unfurl::cli
