// unfurl render --volume V.vdb --mesh SEG.obj -o OUT.tif: a flattened segment's texture;
// unfurl ppm export|import: Volume Cartographer per-pixel maps, written from a mesh or rendered from.

#include <tbb/task_arena.h>

#include <cstdio>

#include "cli.hpp"
#include "render_args.hpp"
#include "unfurl/core/atomic_file.hpp"
#include "unfurl/core/version.hpp"
#include "unfurl/flatten/uv_map.hpp"
#include "unfurl/segment/io.hpp"
#include "unfurl/texture/ppm.hpp"
#include "unfurl/texture/ppm_render.hpp"
#include "unfurl/texture/render.hpp"
#include "unfurl/volume/volume.hpp"

namespace unfurl::cli {
namespace {

// One render into s.target or the stack, from whatever geometry `renderImage` / `renderStack` use.
texture::RenderResult runRenderSettings(
    const RenderSettings& s, const std::function<texture::RenderResult(const std::filesystem::path&)>& renderImage,
    const std::function<texture::RenderResult(const std::filesystem::path&)>& renderStack) {
  return s.stack ? renderStack(s.layers) : renderImage(s.target);
}

// The end both commands share: the JSON sidecar beside the texture (inputs, options, sizes, version)
// and the summary (--json or a human line). `input` is the geometry's key and path ("mesh" or "ppm");
// the extras go after the sampling options in the sidecar and after "filter" in the summary.
void reportRender(const Args& args, const Output& out, const RenderSettings& s, const volume::Volume& vol,
                  const texture::RenderResult& r, const std::pair<std::string, std::string>& input,
                  const Json& sidecarExtras, const Json& summaryExtras, double start) {
  const texture::RenderOptions& options = s.options;
  for (const std::string& w : r.warnings) out.warn(w);
  const double seconds = nowSeconds() - start;
  Json sidecar;
  sidecar["unfurl_version"] = versionString();
  sidecar["volume"] = args.value("volume");
  sidecar[input.first] = input.second;
  sidecar["voxel_size_um"] = vol.info().voxelSizeUm;
  sidecar["width"] = r.grid.width;
  sidecar["height"] = r.grid.height;
  sidecar["scale"] = options.scale;
  sidecar["uv_min"] = {r.grid.uvMin.x, r.grid.uvMin.y};
  sidecar["uv_max"] = {r.grid.uvMax.x, r.grid.uvMax.y};
  sidecar["method"] = texture::renderMethodName(options.method);
  sidecar["filter"] = texture::filterName(options.filter);
  sidecar["radius"] = options.radius;
  sidecar["interval"] = options.interval;
  sidecar["direction"] = options.direction;
  sidecar["offset"] = options.offset;
  sidecar["interpolation"] = volume::interpolationName(options.interpolation);
  for (const auto& [key, value] : sidecarExtras.items()) sidecar[key] = value;
  sidecar["output"] = s.target.string();
  sidecar["format"] = s.exr ? "exr" : s.target.extension() == ".zarr" ? "zarr" : "tiff";
  sidecar["bit_depth"] = args.value("bit-depth", s.exr ? "half" : "uint16");
  if (s.stack) sidecar["layers"] = options.layers;
  if (!s.output.maskPath.empty()) sidecar["mask"] = s.output.maskPath.string();
  if (!s.output.spacingPath.empty()) sidecar["spacing"] = s.output.spacingPath.string();
  if (!s.output.spacingBackPath.empty()) sidecar["spacing_back"] = s.output.spacingBackPath.string();
  if (!s.output.spacingPath.empty() || !s.output.spacingBackPath.empty()) {
    sidecar["spacing_max_distance"] = options.spacingMaxDistance;
  }
  writeTextFile(s.sidecar.string(), sidecar.dump(2) + "\n");
  const double megapixels = double(r.grid.width) * double(r.grid.height) / 1e6;
  if (args.json()) {
    Json j;
    j["output"] = s.target.string();
    j["width"] = r.grid.width;
    j["height"] = r.grid.height;
    j["tiles"] = r.grid.tilesX() * r.grid.tilesY();
    j["covered_pixels"] = r.coveredPixels;
    j["pixels_valid"] = r.coveredPixels;  // FORMATS.md's name for the covered pixels
    j["threads"] = tbb::this_task_arena::max_concurrency();
    j["samples"] = r.samples;
    j["min"] = r.minValue;
    j["max"] = r.maxValue;
    j["method"] = texture::renderMethodName(options.method);
    j["filter"] = texture::filterName(options.filter);
    for (const auto& [key, value] : summaryExtras.items()) j[key] = value;
    j["render_seconds"] = r.seconds;
    j["megapixels_per_second"] = r.seconds > 0 ? megapixels / r.seconds : 0.0;
    j["seconds"] = seconds;
    j["peak_rss_mb"] = peakRssMb();
    if (!s.output.previewPath.empty()) j["preview"] = s.output.previewPath.string();
    if (!s.output.spacingPath.empty()) {
      j["spacing"] = s.output.spacingPath.string();
      j["spacing_hits"] = r.spacingHits;
    }
    if (!s.output.spacingBackPath.empty()) {
      j["spacing_back"] = s.output.spacingBackPath.string();
      j["spacing_back_hits"] = r.spacingBackHits;
    }
    printJson(j);
  } else {
    char line[300];
    std::snprintf(line, sizeof line, "%s: %d x %d px (%llu covered), %s/%s, %.2f s render (%.2f Mpx/s), %.2f s in all",
                  s.target.c_str(), r.grid.width, r.grid.height, (unsigned long long)r.coveredPixels,
                  texture::renderMethodName(options.method), texture::filterName(options.filter), r.seconds,
                  r.seconds > 0 ? megapixels / r.seconds : 0.0, seconds);
    out.say(line);
  }
}

// unfurl ppm import MAP.ppm --volume V.vdb -o OUT.tif [render options]
int runPpmImport(const std::vector<std::string>& arguments) {
  std::vector<OptionSpec> specs = {{"volume", 'v', "V.vdb", "the volume (index space = the map's points)"}};
  specs.insert(specs.end(), kRenderOptions.begin(), kRenderOptions.end());
  Args args("ppm import", "MAP.ppm --volume V.vdb -o OUT.tif|OUT.exr [options]", specs);
  if (!args.parse(arguments, 1, 1)) return kExitOk;
  if (!args.has("volume") || (!args.has("output") && !args.has("layers"))) {
    throw UsageError("ppm import needs MAP.ppm, --volume and -o (or --layers DIR|OUT.exr)");
  }
  const Output out{args.json(), args.quiet()};
  RenderSettings s = parseRenderSettings(args);
  const double start = nowSeconds();
  ProgressBar bar(!args.quiet());
  s.options.progress = bar.progress();
  const std::filesystem::path ppmPath = args.positional()[0];
  const volume::Volume vol = volume::openVolume(args.value("volume"));
  const texture::RenderResult r = runRenderSettings(
      s, [&](const auto& path) { return texture::renderPpmToImage(vol, ppmPath, s.options, path, s.output); },
      [&](const auto& path) { return texture::renderPpmLayers(vol, ppmPath, s.options, path, s.output); });
  bar.finish();
  reportRender(args, out, s, vol, r, {"ppm", ppmPath.string()}, {{"normalized_normals", r.normalizedNormals}},
               {{"normalized_normals", r.normalizedNormals}}, start);
  return kExitOk;
}

}  // namespace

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
                  const std::vector<OptionSpec>& extraOptions) {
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
  const volume::Volume vol = volume::openVolume(args.value("volume"));
  FlattenedMesh flat = loadFlattened(args, meshPath, out, progress.sub(0.0, 0.3));
  // The other surfaces the rays see (read after the segment: its errors come first).
  const std::vector<std::string> neighbourPaths = commaList(args.value("neighbours", ""));
  std::vector<segment::Mesh> neighbours;
  neighbours.reserve(neighbourPaths.size());
  for (const std::string& path : neighbourPaths) {
    segment::ReadResult neighbour = segment::readMesh(path);
    for (const auto& w : neighbour.warnings) out.warn(path + ": " + w);
    neighbours.push_back(std::move(neighbour.mesh));
  }
  for (const segment::Mesh& m : neighbours) options.neighbours.push_back(&m);
  options.progress = progress.sub(args.has("uv-from-mesh") ? 0.0 : 0.3, 1.0);
  Json backendSummary = Json::object();
  const texture::RenderResult r = backend(MeshRenderJob{vol, flat.read.mesh, flat.map, s, options, args, backendSummary});
  bar.finish();
  if (!report) return kExitOk;
  Json summary = {{"flatten", flat.flattenJson}};
  for (const auto& [key, value] : backendSummary.items()) summary[key] = value;
  reportRender(args, out, s, vol, r, {"mesh", meshPath.string()},
               {{"clamp_to_neighbours", options.clampToNeighbours},
                {"neighbours", neighbourPaths},
                {"flatten", flat.flattenJson}},
               summary, start);
  return kExitOk;
}

int runPpm(const std::vector<std::string>& arguments) {
  if (!arguments.empty() && arguments.front() == "import") {
    return runPpmImport(std::vector<std::string>(arguments.begin() + 1, arguments.end()));
  }
  if (arguments.empty() || arguments.front() != "export") {
    Args args("ppm",
              "export MESH -o OUT.ppm [--scale S] [--method NAME | --uv-from-mesh]\n"
              "       unfurl ppm import MAP.ppm --volume V.vdb -o OUT.tif [render options] (see ppm import --help)",
              {});
    if (!args.parse(arguments, 1, 1 << 20)) return kExitOk;
    throw UsageError("ppm: '" + args.positional()[0] + "' is not a subcommand (ppm export or ppm import)");
  }
  std::vector<OptionSpec> specs = kUvOptions;
  specs.push_back({"scale", 0, "S", "output pixels per voxel (default 1)"});
  Args args("ppm export", "MESH -o OUT.ppm [--scale S] [--method NAME | --uv-from-mesh]", specs);
  if (!args.parse(std::vector<std::string>(arguments.begin() + 1, arguments.end()), 1, 1)) return kExitOk;
  if (!args.has("output")) throw UsageError("ppm export needs -o OUT.ppm");
  const Output out{args.json(), args.quiet()};
  ProgressBar bar(!args.quiet());
  const Progress progress = bar.progress();
  const std::filesystem::path meshPath = args.positional()[0];
  FlattenedMesh flat = loadFlattened(args, meshPath, out, progress.sub(0.0, 0.5));
  const double scale = args.number("scale", 1.0);
  texture::exportPpm(args.value("output"), flat.read.mesh, flat.map, scale, progress.sub(0.5, 1.0));
  bar.finish();
  const texture::RasterGrid grid = texture::makeRasterGrid(flat.map, scale, 256);
  if (args.json()) {
    printJson({{"output", args.value("output")},
               {"width", grid.width},
               {"height", grid.height},
               {"flatten", flat.flattenJson}});
  } else {
    out.say(args.value("output") + ": " + std::to_string(grid.width) + " x " + std::to_string(grid.height) +
            " per-pixel map (Volume Cartographer PPM)");
  }
  return kExitOk;
}

}  // namespace unfurl::cli
