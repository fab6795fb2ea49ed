// unfurl ppm export|import: Volume Cartographer per-pixel maps, written from a mesh (export) or
// rendered from a volume through render's pipeline (import).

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
#include "volume_args.hpp"

namespace unfurl::cli {

// unfurl ppm import MAP.ppm --volume V.vdb -o OUT.tif [render options]
int runPpmImportWith(const std::vector<std::string>& arguments, const PpmRenderBackend& backend, bool report,
                     const std::vector<OptionSpec>& extraOptions, Json* summaryOut) {
  std::vector<OptionSpec> specs = {{"volume", 'v', "V.vdb", "the volume (index space = the map's points)"}};
  specs.insert(specs.end(), kRenderOptions.begin(), kRenderOptions.end());
  specs.insert(specs.end(), kVolumeOpenOptions.begin(), kVolumeOpenOptions.end());
  specs.insert(specs.end(), extraOptions.begin(), extraOptions.end());
  Args args("ppm import", "MAP.ppm --volume V.vdb -o OUT.tif|OUT.exr [options]", specs);
  if (!args.parse(arguments, 1, 1)) return kExitOk;
  if (!args.has("volume") || (!args.has("output") && !args.has("layers"))) {
    throw UsageError("ppm import needs MAP.ppm, --volume and -o (or --layers DIR|OUT.exr)");
  }
  const Output out{args.json(), args.quiet()};
  RenderSettings s = parseRenderSettings(args);
  const double start = nowSeconds();
  ProgressBar bar(report && !args.quiet());
  s.options.progress = bar.progress();
  const std::filesystem::path ppmPath = args.positional()[0];
  std::vector<std::string> warnings;
  const volume::Volume vol = openVolumeArg(args.value("volume"), args, out, &warnings);
  Json backendSummary = Json::object();
  const texture::RenderResult r = backend(PpmRenderJob{vol, ppmPath, s, args, backendSummary});
  bar.finish();
  if (!report) return kExitOk;
  Json summary = {{"normalized_normals", r.normalizedNormals}, {"warnings", warnings}};
  for (const auto& [key, value] : backendSummary.items()) summary[key] = value;
  const Json reported = reportRender(args, out, s, vol, r, {"ppm", ppmPath.string()},
                                     {{"normalized_normals", r.normalizedNormals}}, summary, start);
  if (summaryOut != nullptr) *summaryOut = reported;
  return kExitOk;
}

int runPpm(const std::vector<std::string>& arguments) {
  if (!arguments.empty() && arguments.front() == "import") {
    return runPpmImportWith(
        std::vector<std::string>(arguments.begin() + 1, arguments.end()),
        [](const PpmRenderJob& job) {
          const RenderSettings& s = job.settings;
          return runRenderSettings(
              s,
              [&](const auto& path) {
                return texture::renderPpmToImage(job.volume, job.ppm, s.options, path, s.output);
              },
              [&](const auto& path) {
                return texture::renderPpmLayers(job.volume, job.ppm, s.options, path, s.output);
              });
        },
        true);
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
  // The sidecar OUT.ppm.json: what the map was made from (FORMATS.md).
  Json sidecar;
  sidecar["unfurl_version"] = versionString();
  sidecar["mesh"] = meshPath.string();
  sidecar["width"] = grid.width;
  sidecar["height"] = grid.height;
  sidecar["scale"] = scale;
  sidecar["uv_min"] = {grid.uvMin.x, grid.uvMin.y};
  sidecar["uv_max"] = {grid.uvMax.x, grid.uvMax.y};
  sidecar["uv_from_mesh"] = args.has("uv-from-mesh");
  sidecar["flatten"] = flat.flattenJson;
  sidecar["tifxyz_scale"] = flat.tifxyzScaleJson;
  sidecar["orientation"] = flat.orientationJson;
  writeTextFile(args.value("output") + ".json", sidecar.dump(2) + "\n");
  if (args.json()) {
    printJson({{"output", args.value("output")},
               {"width", grid.width},
               {"height", grid.height},
               {"flatten", flat.flattenJson},
               {"orientation", flat.orientationJson},
               {"tifxyz_scale", flat.tifxyzScaleJson},
               {"warnings", flat.warnings}});
  } else {
    out.say(args.value("output") + ": " + std::to_string(grid.width) + " x " + std::to_string(grid.height) +
            " per-pixel map (Volume Cartographer PPM)");
  }
  return kExitOk;
}

}  // namespace unfurl::cli
