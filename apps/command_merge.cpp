// unfurl merge SEG1 SEG2 ... -o OUT: overlapping segments placed in one canvas, the seam measured;
// with --volume the merged canvas rendered (composite), else the aligned uv meshes and the report.

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <string>
#include <vector>

#include "cli.hpp"
#include "render_args.hpp"
#include "unfurl/core/atomic_file.hpp"
#include "unfurl/core/version.hpp"
#include "unfurl/merge/composite.hpp"
#include "unfurl/merge/merge.hpp"
#include "unfurl/merge/seam_report.hpp"
#include "unfurl/volume/volume.hpp"
#include "volume_args.hpp"

namespace unfurl::cli {
namespace {

namespace fs = std::filesystem;

// The name of each segment in the outputs (NAME_merged.obj, heatmaps, the report): its file stem,
// or, where two segments share a stem (a/seg.obj, b/seg.obj; tifxyz folders both named "surface"),
// the stem with its parent folder and, if that still collides, its position: one never overwrites
// another's outputs.
std::vector<std::string> segmentNames(const std::vector<fs::path>& paths) {
  std::vector<std::string> names;
  for (const fs::path& p : paths) names.push_back(p.stem().string());
  const auto count = [&](const std::string& name) { return std::count(names.begin(), names.end(), name); };
  std::vector<std::string> out = names;
  for (std::size_t i = 0; i < paths.size(); ++i) {
    if (count(names[i]) < 2) continue;
    const std::string parent = fs::absolute(paths[i]).parent_path().filename().string();
    if (!parent.empty()) out[i] = parent + '_' + names[i];
  }
  for (std::size_t i = 0; i < out.size(); ++i) {
    if (std::count(out.begin(), out.end(), out[i]) > 1) out[i] += "_" + std::to_string(i + 1);
  }
  return out;
}

}  // namespace

int runMergeWith(const std::vector<std::string>& arguments, const MergeRenderBackend& backend, bool lead,
                 const std::vector<OptionSpec>& extraOptions) {
  std::vector<OptionSpec> specs = kUvOptions;
  const std::vector<OptionSpec> own = {
      {"volume", 'v', "V.vdb", "render the merged canvas from this volume into -o OUT.tif|OUT.exr"},
      {"seam-aware", 0, "", "re-flatten each segment with its overlap held to its placed neighbours"},
      {"seam-weight", 0, "W", "seam-aware constraint weight per voxel^2 of overlap (default 10)"},
      {"model", 0, "M", "translation, rigid or similarity placement (default rigid)"},
      {"warp", 0, "", "add a thin-plate-spline residual warp per segment"},
      {"fixed", 0, "K", "index of the segment that keeps its frame (default 0)"},
      {"distance-tolerance", 0, "VOXELS", "how far overlapping surfaces may lie apart (default 2)"},
      {"sample-spacing", 0, "VOXELS", "distance between overlap samples (default 1)"},
      {"report", 0, "JSON", "seam report path (default OUT/seams.json, or OUT.seams.json with --volume)"},
      {"blend", 0, "MODE",
       "with --volume: feather or stretch, how overlapping segments are combined (default feather)"},
      {"feather-width", 0, "VOXELS", "with --volume: width of the blend across the seam (default 4)"},
      {"sources", 0, "TIF", "with --volume: also write which segment each pixel came from"},
      {"scale", 0, "S", "with --volume: output pixels per voxel (default 1)"},
  };
  specs.insert(specs.end(), own.begin(), own.end());
  specs.insert(specs.end(), kRenderOptions.begin(), kRenderOptions.end());
  specs.insert(specs.end(), kVolumeOpenOptions.begin(), kVolumeOpenOptions.end());
  specs.insert(specs.end(), extraOptions.begin(), extraOptions.end());
  Args args("merge", "SEG1 SEG2 [...] -o OUT [--volume V.vdb] [--seam-aware] [options]", specs);
  if (!args.parse(arguments, 2, 1 << 20)) return kExitOk;
  if (!args.has("output")) throw UsageError("merge needs -o (a folder, or OUT.tif|OUT.exr with --volume)");
  if (args.has("layers")) throw UsageError("merge renders one canvas: --layers is for unfurl render");
  const Output out{args.json(), args.quiet() || !lead};  // an MPI worker rank reports nothing
  const bool render = args.has("volume");
  const fs::path output = args.value("output");
  merge::MergeOptions options;
  options.overlap.tolerance = args.number("distance-tolerance", options.overlap.tolerance);
  options.overlap.spacing = args.number("sample-spacing", options.overlap.spacing);
  options.alignment.model = merge::parseAlignmentModel(args.value("model", "rigid"));
  options.alignment.warp = args.has("warp");
  options.alignment.fixedSegment = std::size_t(args.integer("fixed", 0));
  options.seamAware = args.has("seam-aware");
  if (options.seamAware && options.alignment.warp) {
    throw UsageError(
        "--warp and --seam-aware cannot be combined: seam-aware re-flattens each segment from its rigid placement, "
        "so the warp would not be applied; choose one");
  }
  options.seamWeight = args.number("seam-weight", options.seamWeight);
  RenderSettings settings;
  merge::CompositeOptions composite;
  if (render) {
    settings = parseRenderSettings(args);
    settings.options.scale = args.number("scale", 1.0);
    composite.mode = merge::parseCompositeMode(args.value("blend", "feather"));
    composite.featherWidth = args.number("feather-width", composite.featherWidth);
    composite.sourceImagePath = args.value("sources", "");
  }
  const fs::path report = args.has("report") ? fs::path(args.value("report"))
                          : render           ? fs::path(output.string() + ".seams.json")
                                             : output / "seams.json";

  const double start = nowSeconds();
  ProgressBar bar(lead && !args.quiet());
  const Progress progress = bar.progress();
  std::optional<volume::Volume> vol;
  std::vector<std::string> volumeWarnings;
  if (render) vol = openVolumeArg(args.value("volume"), args, out, &volumeWarnings);
  // Every segment with its own flattening.
  std::vector<fs::path> paths;
  for (const std::string& p : args.positional()) paths.emplace_back(p);
  const std::size_t n = paths.size();
  std::vector<FlattenedMesh> flat;
  flat.reserve(n);
  for (std::size_t i = 0; i < n; ++i) {
    flat.push_back(
        loadFlattened(args, paths[i], out, progress.sub(0.3 * double(i) / double(n), 0.3 * double(i + 1) / double(n))));
  }
  std::vector<merge::MergeInput> inputs;
  const std::vector<std::string> names = segmentNames(paths);
  for (std::size_t i = 0; i < n; ++i) inputs.push_back({names[i], &flat[i].read.mesh, flat[i].map.uv});
  options.progress = progress.sub(0.3, render ? 0.6 : 1.0);
  merge::MergeResult merged = merge::mergeSegments(inputs, options);
  for (const std::string& w : merged.warnings) out.warn(w);

  std::string written;
  std::error_code ec;
  if (!render) {
    fs::create_directories(output, ec);
    if (ec) throw IoError(fileMessage(output, "cannot create the output folder: " + ec.message()));
    // The aligned uv meshes: each segment's canvas layout as an OBJ (unfurl flatten's format).
    for (std::size_t i = 0; i < n; ++i) {
      flatten::UvMap map;
      map.uv = merged.segments[i].canvasUv;
      map.min = merged.canvasMin;
      map.max = merged.canvasMax;
      flatten::writeUvObj(output / (inputs[i].name + "_merged.obj"), *inputs[i].mesh, map, {},
                          "{\"merge\": \"canvas layout\"}");
    }
    written = output.string();
  } else {
    const texture::RenderOptions& ro = settings.options;
    if (lead) merge::measureImageAgreement(*vol, inputs, merged, ro);  // for the report only
    std::vector<merge::CompositeSource> sources;
    for (std::size_t i = 0; i < n; ++i) {
      if (merged.segments[i].placed) sources.push_back({inputs[i].mesh, merged.segments[i].canvasUv});
    }
    texture::RenderOptions co = ro;
    co.progress = progress.sub(0.6, 1.0);
    settings.output.metadata.values["unfurl:merge"] = std::to_string(sources.size()) + " segments";
    backend(MergeRenderJob{*vol, settings, sources, merged.canvasMin, merged.canvasMax, co, composite, args});
    written = settings.target.string();
  }
  if (!lead) return kExitOk;
  // Heatmaps beside the report: <report stem>_<a>_<b>.png.
  std::vector<std::string> heatmaps(merged.pairs.size());
  const double voxelSize = vol ? vol->info().voxelSizeUm : 0.0;
  for (std::size_t p = 0; p < merged.pairs.size(); ++p) {
    if (!merged.pairs[p].overlaps) continue;
    double range = 0.0;
    const Image8 heat = merge::seamHeatmap(inputs, merged, p, 0.0, &range);
    const fs::path file = report.parent_path() / (report.stem().string() + "_" + inputs[merged.pairs[p].a].name + "_" +
                                                  inputs[merged.pairs[p].b].name + ".png");
    writePng(file, heat,
             {{"unfurl:quantity", "seam displacement |d| (voxels)"}, {"unfurl:range", "0 " + std::to_string(range)}});
    heatmaps[p] = file.string();
  }
  merge::SeamReportContext context{{}, voxelSize, heatmaps, written};
  for (const fs::path& p : paths) context.segments.push_back(p.string());
  Json reportJson = Json::parse(merge::seamReportJson(inputs, merged, options, context));
  reportJson["orientation"] = Json::array();
  for (const FlattenedMesh& f : flat) reportJson["orientation"].push_back(f.orientationJson);
  const std::string reportText = reportJson.dump(2);
  writeTextFile(report.string(), reportText + "\n");
  bar.finish();
  if (args.json()) {
    Json summary = Json::parse(reportText);
    summary["report"] = report.string();
    std::vector<std::string> warnings = volumeWarnings;
    for (const FlattenedMesh& f : flat) warnings.insert(warnings.end(), f.warnings.begin(), f.warnings.end());
    warnings.insert(warnings.end(), merged.warnings.begin(), merged.warnings.end());
    summary["warnings"] = warnings;
    summary["seconds"] = nowSeconds() - start;
    summary["peak_rss_mb"] = peakRssMb();
    printJson(summary);
    return kExitOk;
  }
  char line[300];
  std::snprintf(line, sizeof line, "%zu segments, %s placement%s%s; seam RMS %.3f voxels over all overlaps", n,
                merge::alignmentModelName(options.alignment.model), options.alignment.warp ? " + warp" : "",
                options.seamAware ? ", seam-aware" : "", merged.seamRms);
  out.say(line);
  for (const auto& s : merged.pairs) {
    if (!s.overlaps) continue;
    std::snprintf(line, sizeof line,
                  "  %s + %s: overlap %.0f vx² (%.0f%% / %.0f%%), seam RMS %.3f (naive %.3f), p95 %.3f, max %.3f, "
                  "baseline shift %+.3f",
                  inputs[s.a].name.c_str(), inputs[s.b].name.c_str(), s.areaA, 100.0 * s.fractionA, 100.0 * s.fractionB,
                  s.after.rms, s.before.rms, s.after.p95, s.after.max, s.after.baselineShift);
    std::string text = line;
    // The image agreement needs the renders: measured with --volume only.
    if (std::isfinite(s.nccBefore) && std::isfinite(s.nccAfter)) {
      std::snprintf(line, sizeof line, ", ncc %.3f -> %.3f", s.nccBefore, s.nccAfter);
      text += line;
    }
    out.say(text);
  }
  std::size_t apart = 0;
  for (const auto& s : merged.pairs) apart += s.overlaps ? 0 : 1;
  if (merged.alignment.unplaced > 0) {
    out.warn(std::to_string(merged.alignment.unplaced) + " segment(s) overlap no chain to the fixed one: left out");
  }
  out.say("wrote " + written + " and " + report.string() + " (" + std::to_string(apart) + " pair(s) without overlap)");
  return kExitOk;
}

int runMerge(const std::vector<std::string>& arguments) {
  return runMergeWith(
      arguments,
      [](const MergeRenderJob& job) {
        merge::renderComposite(job.volume, job.sources, job.canvasMin, job.canvasMax, job.options, job.composite,
                               job.settings.target, job.settings.output);
      },
      true);
}

}  // namespace unfurl::cli
