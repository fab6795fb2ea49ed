// unfurl render --volume V.vdb --mesh SEG.obj -o OUT.tif: a flattened segment's texture.

#include <tbb/task_arena.h>

#include <cstdio>

#include "cli.hpp"
#include "render_args.hpp"
#include "unfurl/core/atomic_file.hpp"
#include "unfurl/core/version.hpp"
#include "unfurl/flatten/uv_map.hpp"
#include "unfurl/segment/io.hpp"
#include "unfurl/texture/render.hpp"
#include "unfurl/volume/volume.hpp"
#include "volume_args.hpp"

namespace unfurl::cli {

int runRender(const std::vector<std::string>& arguments) {
  return runRenderWith(
      arguments,
      [](const MeshRenderJob& job) {
        return job.settings.stack ? texture::renderLayers(job.volume, job.mesh, job.map, job.options,
                                                          job.settings.layers, job.settings.output)
                                  : texture::renderToImage(job.volume, job.mesh, job.map, job.options,
                                                           job.settings.target, job.settings.output);
      },
      true);
}

int runRenderWith(const std::vector<std::string>& arguments, const MeshRenderBackend& backend, bool report,
                  const std::vector<OptionSpec>& extraOptions, Json* summaryOut) {
  std::vector<OptionSpec> specs = kUvOptions;
  const std::vector<OptionSpec> own = {
      {"volume", 'v', "V.vdb", "the volume (index space = the mesh's coordinates)"},
      {"mesh", 0, "SEG", "the segment (OBJ, PLY, OFF, STL, tifxyz)"},
      {"scale", 0, "S", "output pixels per voxel (default 1)"},
      {"clamp-to-neighbours", 0, "", "stop samples before the next wrap (Embree rays)"},
      {"margin", 0, "M", "voxels kept from the next wrap with --clamp-to-neighbours (default 1)"},
      {"neighbours", 0, "A,B", "other surfaces the rays of --spacing-map and --clamp-to-neighbours see (other wraps)"},
      {"spacing-map", 0, "TIF|EXR", "also write the sheet spacing along +normal (float32 voxels, NaN: no surface hit)"},
      {"spacing-back-map", 0, "TIF|EXR", "also write the sheet spacing along -normal"},
      {"spacing-max", 0, "VOXELS", "reach of the spacing rays (default 256)"},
  };
  specs.insert(specs.end(), own.begin(), own.end());
  specs.insert(specs.end(), kRenderOptions.begin(), kRenderOptions.end());
  specs.insert(specs.end(), kVolumeOpenOptions.begin(), kVolumeOpenOptions.end());
  specs.insert(specs.end(), extraOptions.begin(), extraOptions.end());
  Args args("render", "--volume V.vdb --mesh SEG.obj -o OUT.tif|OUT.exr [options]", specs);
  if (!args.parse(arguments, 0, 0)) return kExitOk;
  if (!args.has("volume") || !args.has("mesh") || (!args.has("output") && !args.has("layers"))) {
    throw UsageError("render needs --volume, --mesh and -o (or --layers DIR|OUT.exr)");
  }
  const Output out{args.json(), args.quiet()};
  RenderSettings s = parseRenderSettings(args);
  texture::RenderOptions& options = s.options;
  options.scale = args.number("scale", 1.0);
  options.clampToNeighbours = args.has("clamp-to-neighbours");
  options.neighbourMargin = args.number("margin", 1.0);
  options.spacingMaxDistance = args.number("spacing-max", options.spacingMaxDistance);
  s.output.spacingPath = args.value("spacing-map", "");
  s.output.spacingBackPath = args.value("spacing-back-map", "");
  for (const auto& extra : {s.output.spacingPath, s.output.spacingBackPath}) {
    if (!extra.empty()) texture::imageFormatOf(extra);
  }
  s.output.metadata.values["unfurl:mesh"] = args.value("mesh");

  const double start = nowSeconds();
  ProgressBar bar(report && !args.quiet());
  const Progress progress = bar.progress();
  const std::filesystem::path meshPath = args.value("mesh");
  std::vector<std::string> volumeWarnings;
  const volume::Volume vol = openVolumeArg(args.value("volume"), args, out, &volumeWarnings);
  FlattenedMesh flat = loadFlattened(args, meshPath, out, progress.sub(0.0, 0.3));
  flat.warnings.insert(flat.warnings.begin(), volumeWarnings.begin(), volumeWarnings.end());
  // The other surfaces the rays see (read after the segment: its errors come first).
  const std::vector<std::string> neighbourPaths = commaList(args.value("neighbours", ""));
  std::vector<segment::Mesh> neighbours;
  neighbours.reserve(neighbourPaths.size());
  for (const std::string& path : neighbourPaths) {
    segment::ReadResult neighbour = segment::readMesh(path);
    for (const auto& w : neighbour.warnings) {
      flat.warnings.push_back(path + ": " + w);
      out.warn(flat.warnings.back());
    }
    neighbours.push_back(std::move(neighbour.mesh));
  }
  for (const segment::Mesh& m : neighbours) options.neighbours.push_back(&m);
  options.progress = progress.sub(args.has("uv-from-mesh") ? 0.0 : 0.3, 1.0);
  Json backendSummary = Json::object();
  const texture::RenderResult r =
      backend(MeshRenderJob{vol, flat.read.mesh, flat.map, s, options, args, backendSummary});
  bar.finish();
  if (!report) return kExitOk;
  Json summary = {{"flatten", flat.flattenJson},
                  {"orientation", flat.orientationJson},
                  {"tifxyz_scale", flat.tifxyzScaleJson},
                  {"warnings", flat.warnings}};
  for (const auto& [key, value] : backendSummary.items()) summary[key] = value;
  const Json reported = reportRender(args, out, s, vol, r, {"mesh", meshPath.string()},
                                     {{"clamp_to_neighbours", options.clampToNeighbours},
                                      {"neighbours", neighbourPaths},
                                      {"flatten", flat.flattenJson},
                                      {"orientation", flat.orientationJson},
                                      {"tifxyz_scale", flat.tifxyzScaleJson}},
                                     summary, start);
  if (summaryOut != nullptr) *summaryOut = reported;
  return kExitOk;
}

}  // namespace unfurl::cli
