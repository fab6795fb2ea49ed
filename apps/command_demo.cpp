// unfurl demo [-o DIR]: the phantom, end to end — generated, flattened, rendered and merged, each
// stage measured against the ground truth (phantom::runDemo).
#include <cstdio>
#include <filesystem>

#include "cli.hpp"
#include "phantom_common.hpp"
#include "unfurl/phantom/demo.hpp"

namespace unfurl::cli {
namespace {

void printFlattenTable(const Output& out, const std::vector<phantom::FlattenedSegment>& flat) {
  char line[256];
  std::snprintf(line, sizeof line, "%-12s %6s %5s %8s %10s %10s %11s %10s %5s %12s", "segment", "method", "iter",
                "seconds", "L2", "Linf", "F(M) deg²", "E(M)", "flips", "vs GT (vx)");
  out.say(line);
  for (const auto& f : flat) {
    std::snprintf(line, sizeof line, "%-12s %6s %5d %8.2f %10.7f %10.7f %11.3g %10.3g %5zu %12.2e", f.name.c_str(),
                  flatten::methodName(f.result.usedMethod), f.result.iterations, f.result.seconds, f.metrics.l2,
                  f.metrics.linf, f.metrics.fDeg, f.metrics.e, f.metrics.flips, f.groundTruthRms);
    out.say(line);
  }
}

}  // namespace

int runDemo(const std::vector<std::string>& arguments) {
  Args args("demo", "[-o DIR] [phantom options]", phantomOptions());
  if (!args.parse(arguments, 0, 0)) return kExitOk;
  const Output out{args.json(), args.quiet()};
  const std::filesystem::path dir = args.value("output", "unfurl-demo");
  const phantom::PhantomSetup setup = phantomSetupFromArgs(args);
  const double start = nowSeconds();
  ProgressBar bar(!args.quiet());
  const phantom::DemoResult demo = phantom::runDemo(dir, setup, bar.progress());
  bar.finish();
  const double seconds = nowSeconds() - start;
  const phantom::PhantomRun& run = demo.phantom;
  const std::vector<phantom::FlattenedSegment>& flat = demo.flattened;
  const std::optional<phantom::DemoMerge>& merge = demo.merge;
  if (args.json()) {
    Json j = phantomJson(dir, run, flat, seconds);
    if (demo.zarr) {
      const phantom::DemoZarr& z = *demo.zarr;
      j["zarr"] = {{"store", z.store.string()},
                   {"chunks_written", z.chunksWritten},
                   {"bytes_written", z.bytesWritten},
                   {"bytes_raw", z.bytesRaw},
                   {"segment", z.segment},
                   {"pixels", z.pixels},
                   {"differing", z.differing},
                   {"max_difference", z.maxDifference},
                   {"write_seconds", z.writeSeconds},
                   {"render_seconds_vdb", z.vdbSeconds},
                   {"render_seconds_zarr", z.zarrSeconds}};
    }
    if (merge) {
      const auto rmsOf = [](const merge::MergeResult& r) { return r.seamRms; };
      Json pairs = Json::array();
      for (const auto& p : merge->merged.pairs) {
        if (p.overlaps) {
          pairs.push_back({{"a", p.a},
                           {"b", p.b},
                           {"seam_rms", p.after.rms},
                           {"ncc_before", p.nccBefore},
                           {"ncc_after", p.nccAfter}});
        }
      }
      j["merge"] = {{"texture", merge->texture.string()},
                    {"preview", merge->preview.string()},
                    {"report", merge->report.string()},
                    {"width", merge->composite.render.grid.width},
                    {"height", merge->composite.render.grid.height},
                    {"seam_rms", rmsOf(merge->merged)},
                    {"pairs", pairs},
                    {"bumped",
                     {{"bump_amplitude", merge->bumpAmplitude},
                      {"seam_rms_independent", rmsOf(merge->independent)},
                      {"seam_rms_seam_aware", rmsOf(merge->aware)},
                      {"l2_change_seam_aware", phantom::largestL2Change(merge->aware)}}},
                    {"seconds", merge->seconds}};
    }
    printJson(j);
    return kExitOk;
  }
  printPhantomSummary(out, dir, run);
  char line[400];
  out.say("");
  out.say("flattened with ABF++ (vs GT: RMS distance to the ground-truth sheet coordinates after a rigid fit):");
  printFlattenTable(out, flat);
  if (run.volume) {
    out.say("");
    std::snprintf(line, sizeof line,
                  "rendered the recto of each segment: the ink band (composite mean over +-1 voxel at %.2f voxels",
                  run.inkOffset);
    out.say(line);
    out.say("along the normal from the mid-surface), and composite max over 6 voxels from the surface; ncc =");
    out.say("correlation with the ground-truth ink through each pixel's sheet coordinates; 13 layers in layers/:");
    for (const auto& f : flat) {
      std::snprintf(line, sizeof line, "%-12s %5d x %-5d %6.2f s  ncc %.3f (max: %.3f)  %s", f.name.c_str(),
                    f.render.grid.width, f.render.grid.height, f.render.seconds, f.ncc, f.nccMax, f.preview.c_str());
      out.say(line);
    }
  }
  if (demo.zarr) {
    const phantom::DemoZarr& z = *demo.zarr;
    out.say("");
    std::snprintf(line, sizeof line, "wrote the volume as OME-Zarr: %s (%llu chunks, %.1f MB, %.1f MB raw) in %.2f s",
                  z.store.c_str(), (unsigned long long)z.chunksWritten, double(z.bytesWritten) / 1e6,
                  double(z.bytesRaw) / 1e6, z.writeSeconds);
    out.say(line);
    std::snprintf(line, sizeof line, "%s's ink band rendered from it (%.2f s) and from the .vdb (%.2f s): %s",
                  z.segment.c_str(), z.zarrSeconds, z.vdbSeconds, z.differing == 0 ? "identical" : "DIFFERENT");
    std::string text = line;
    std::snprintf(line, sizeof line, " (%llu of %llu pixels differ, max %.3g)", (unsigned long long)z.differing,
                  (unsigned long long)z.pixels, z.maxDifference);
    out.say(text + line);
  }
  out.say("");
  if (merge) {
    const phantom::DemoMerge& m = *merge;
    out.say("");
    std::snprintf(line, sizeof line,
                  "merged all segments in one canvas (rigid placement from their overlaps): %d x %d px, %s",
                  m.composite.render.grid.width, m.composite.render.grid.height, m.preview.c_str());
    out.say(line);
    for (const auto& p : m.merged.pairs) {
      if (!p.overlaps) continue;
      std::snprintf(line, sizeof line, "  %s + %s: overlap %.0f vx², seam RMS %.4f vx, ncc of the renders %.3f -> %.3f",
                    flat[p.a].name.c_str(), flat[p.b].name.c_str(), p.areaA, p.after.rms, p.nccBefore, p.nccAfter);
      out.say(line);
    }
    std::snprintf(
        line, sizeof line,
        "4 segments of the spiral with %.0f-voxel bumps (not developable) merged: seam RMS %.3f vx with independent",
        m.bumpAmplitude, m.independent.seamRms);
    out.say(line);
    std::snprintf(line, sizeof line,
                  "ABF++ flattenings, %.4f vx seam-aware (L2 stretch within %.2f %% of each segment's own); %s",
                  m.aware.seamRms, 100.0 * phantom::largestL2Change(m.aware), m.report.c_str());
    out.say(line);
  }
  out.say("");
  out.say("The demo ran the whole pipeline: phantom geometry (written as OBJ, read back and diagnosed), CT");
  out.say("volume with ground-truth ink, ABF++ flattening, rendering (from the .vdb and from OME-Zarr), and");
  out.say("merging with the seam measured.");

  std::snprintf(line, sizeof line, "done in %.2f s, wrote %s", seconds, (dir / "phantom.json").c_str());
  out.say(line);
  return kExitOk;
}

}  // namespace unfurl::cli
