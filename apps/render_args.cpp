// Reading a segment with its uv map, and the render options the commands share (render_args.hpp).

#include "render_args.hpp"

#include <tbb/task_arena.h>

#include <cctype>
#include <cmath>
#include <sstream>

#include "unfurl/core/atomic_file.hpp"
#include "unfurl/core/stream_reader.hpp"
#include "unfurl/core/version.hpp"
#include "unfurl/flatten/flatten.hpp"
#include "unfurl/segment/normals.hpp"
#include "unfurl/volume/volume.hpp"

namespace unfurl::cli {
namespace {

TileSampleType sampleTypeFromName(const std::string& name) {
  if (name == "uint8" || name == "8") return TileSampleType::UInt8;
  if (name == "uint16" || name == "16") return TileSampleType::UInt16;
  if (name == "float32" || name == "float" || name == "32") return TileSampleType::Float32;
  if (name == "half" || name == "float16") return TileSampleType::Float16;
  throw UsageError("--bit-depth wants uint8, uint16, float32 or half, got '" + name + "'");
}

TiffCompression compressionFromName(const std::string& name) {
  if (name == "none") return TiffCompression::None;
  if (name == "lzw") return TiffCompression::Lzw;
  if (name == "deflate") return TiffCompression::Deflate;
  throw UsageError("--compression wants none, lzw or deflate, got '" + name + "'");
}

ExrCompression exrCompressionFromName(const std::string& name) {
  if (name == "none") return ExrCompression::None;
  if (name == "zip") return ExrCompression::Zip;
  if (name == "piz") return ExrCompression::Piz;
  throw UsageError("--exr-compression wants none, zip or piz, got '" + name + "'");
}

// A path ending in .exr (any case): --layers then writes one multi-part EXR file.
bool isExrPath(const std::filesystem::path& path) {
  std::string ext = path.extension().string();
  for (char& c : ext) c = char(std::tolower(static_cast<unsigned char>(c)));
  return ext == ".exr";
}

// A path ending in .zarr (any case): the output (-o or --layers) is one OME-Zarr store.
bool isZarrPath(const std::filesystem::path& path) {
  std::string ext = path.extension().string();
  for (char& c : ext) c = char(std::tolower(static_cast<unsigned char>(c)));
  return ext == ".zarr";
}

}  // namespace

std::vector<std::string> commaList(const std::string& text) {
  std::vector<std::string> items;
  std::istringstream list(text);
  for (std::string item; std::getline(list, item, ',');) {
    if (!item.empty()) items.push_back(item);
  }
  return items;
}

flatten::Method flattenMethodArg(const Args& args) {
  const std::string method = args.value("method", "abfpp");
  try {
    return flatten::methodFromName(method);
  } catch (const InvalidInputError& e) {
    if (method == "intersection" || method == "composite") {
      throw UsageError("--method picks the flattening (abf, abfpp, lscm, mm, isometric); the sampling is --sampling " +
                       method + " now");
    }
    throw UsageError(e.what());
  }
}

FlattenedMesh loadFlattened(const Args& args, const std::filesystem::path& meshPath, const Output& out,
                            const Progress& progress) {
  FlattenedMesh f;
  segment::ReadOptions readOptions;
  const std::string scaleChoice = args.value("tifxyz-scale", "measured");
  try {
    readOptions.tifxyzScale = segment::parseTifxyzScale(scaleChoice);
  } catch (const InvalidInputError&) {
    throw UsageError("--tifxyz-scale wants declared or measured, got '" + scaleChoice + "'");
  }
  f.read = segment::readMesh(meshPath, readOptions);
  const auto warn = [&](const std::string& w) {
    f.warnings.push_back(meshPath.string() + ": " + w);
    out.warn(f.warnings.back());
  };
  for (const auto& w : f.read.warnings) warn(w);
  if (f.read.tifxyzScale) {
    const auto& t = *f.read.tifxyzScale;
    f.tifxyzScaleJson = {{"choice", segment::tifxyzScaleName(t.used)},
                         {"used", args.has("uv-from-mesh")},
                         {"declared", {t.declared[0], t.declared[1]}},
                         {"measured", {t.measured[0], t.measured[1]}},
                         {"applied", {t.applied[0], t.applied[1]}}};
  }
  if (args.has("uv-from-mesh")) {
    std::vector<std::string> uvWarnings;
    f.map.uv = flatten::physicalUvs(meshPath, f.read.mesh, &uvWarnings);
    for (const std::string& w : uvWarnings) {
      f.warnings.push_back(w);
      out.warn(w);
    }
    Box3d box;
    for (const Vec2d& uv : f.map.uv) box.add({uv.x, uv.y, 0.0});
    f.map.min = {box.min.x, box.min.y};
    f.map.max = {box.max.x, box.max.y};
    f.orientationJson = applyOrientation(args, true, f.read.mesh, f.map, out);
    return f;
  }
  flatten::FlattenOptions fo;
  fo.method = flattenMethodArg(args);
  fo.progress = progress;
  flatten::FlattenResult r = flatten::flatten(f.read.mesh, fo);
  if (!r.orientedFaces.empty()) f.read.mesh.faces = r.orientedFaces;
  f.map = std::move(r.map);
  f.flattenJson = {{"method", flatten::methodName(r.usedMethod)},
                   {"requested", flatten::methodName(r.method)},
                   {"converged", r.converged},
                   {"iterations", r.iterations},
                   {"fallback", r.fellBack ? Json(flatten::methodName(r.usedMethod)) : Json(nullptr)},
                   {"fallback_reason", r.fellBack ? Json(r.fallbackReason) : Json(nullptr)},
                   {"seconds", r.seconds}};
  if (r.fellBack) {
    warn(std::string("the flattening fell back from ") + flatten::methodName(r.method) + " to " +
         flatten::methodName(r.usedMethod) + ": " + r.fallbackReason);
  }
  if (!r.converged) {
    warn(std::string("the flattening (") + flatten::methodName(r.usedMethod) + ") did not converge after " +
         std::to_string(r.iterations) + " iterations (gradient norm " + std::to_string(r.gradientNorm) +
         "): the map is the last iterate");
  }
  f.orientationJson = applyOrientation(args, false, f.read.mesh, f.map, out);
  return f;
}

const std::vector<OptionSpec> kOrientOptions = {
    {"up", 0, "AXIS",
     "+x|-x|+y|-y|+z|-z: the volume axis to the top of the image (default -z: slice 0 at the top), "
     "or none for the flattening's own frame"},
    {"flip", 0, "none|h|v", "mirror the image left-right (h) or top-bottom (v), last (default none)"},
    {"flip-normals", 0, "", "turn the normals over: sample and view from the other side of the sheet"},
    {"orient-normals", 0, "outward|inward", "point the normals away from / towards the scroll's axis first"},
    {"axis", 0, "x,y,z:dx,dy,dz", "the scroll's axis for --orient-normals (default: estimated from the segment)"},
};

const std::vector<OptionSpec> kUvOptions = [] {
  std::vector<OptionSpec> specs = {
      {"method", 'm', "NAME", "flatten the mesh with abf, abfpp (default), lscm, mm or isometric first"},
      {"uv-from-mesh", 0, "", "use the mesh's own texture coordinates (an OBJ from unfurl flatten)"},
      {"no-upright", 0, "", "the same as --up none (kept for scripts)"},
      {"tifxyz-scale", 0, "declared|measured",
       "with --uv-from-mesh of a tifxyz: the grid step of its raster, meta.json's scale or the measured one "
       "(default measured)"},
  };
  specs.insert(specs.end(), kOrientOptions.begin(), kOrientOptions.end());
  return specs;
}();

namespace {

// "x,y,z:dx,dy,dz" → the axis.
segment::ScrollAxis parseAxis(const std::string& text) {
  const auto colon = text.find(':');
  std::vector<double> v;
  bool ok = colon != std::string::npos;
  if (ok) {
    for (const std::string& part : {text.substr(0, colon), text.substr(colon + 1)}) {
      const std::vector<std::string> items = commaList(part);
      if (items.size() != 3) ok = false;
      for (const std::string& item : items) {
        double x = 0.0;
        if (!parseNumber(item, x) || !std::isfinite(x)) ok = false;
        v.push_back(x);
      }
    }
  }
  if (!ok || v.size() != 6 || (v[3] == 0.0 && v[4] == 0.0 && v[5] == 0.0)) {
    throw UsageError("--axis wants x,y,z:dx,dy,dz (a point and a non-zero direction), got '" + text + "'");
  }
  return {{v[0], v[1], v[2]}, {v[3], v[4], v[5]}};
}

}  // namespace

Json applyOrientation(const Args& args, bool ownUvs, segment::Mesh& mesh, flatten::UvMap& map, const Output& out) {
  flatten::OrientOptions o;
  const bool asked = args.has("up") || args.has("flip") || args.has("flip-normals") || args.has("orient-normals");
  try {
    o.up = flatten::parseUpAxis(args.value("up", ownUvs || args.has("no-upright") ? "none" : "-z"));
  } catch (const InvalidInputError& e) {
    throw UsageError(std::string("--up: ") + e.what());
  }
  try {
    o.flip = flatten::parseImageFlip(args.value("flip", "none"));
  } catch (const InvalidInputError& e) {
    throw UsageError(std::string("--flip: ") + e.what());
  }
  // A map of one's own keeps its frame and its viewing side unless asked otherwise.
  o.lookAlongNormal = !(ownUvs && !asked);
  o.flipNormals = args.has("flip-normals");
  Json j;
  j["up"] = flatten::upAxisName(o.up);
  j["flip"] = flatten::imageFlipName(o.flip);
  j["flip_normals"] = o.flipNormals;
  j["orient_normals"] = nullptr;
  if (args.has("axis") && !args.has("orient-normals")) throw UsageError("--axis is for --orient-normals");
  if (args.has("orient-normals")) {
    const std::string want = args.value("orient-normals");
    if (want != "outward" && want != "inward") {
      throw UsageError("--orient-normals wants outward or inward, got '" + want + "'");
    }
    segment::ScrollAxis axis;
    bool estimated = !args.has("axis");
    if (estimated) {
      segment::Mesh probe = mesh;
      if (!probe.hasNormals()) segment::computeVertexNormals(probe);
      const segment::AxisEstimate e = segment::estimateScrollAxis(probe);
      axis = e.axis;
      if (!e.reliable) {
        out.warn("--orient-normals: the segment is nearly flat (flatness " + std::to_string(e.flatness) +
                 "), its estimated axis is a guess; give --axis x,y,z:dx,dy,dz to be sure");
      }
      j["axis_reliable"] = e.reliable;
    } else {
      axis = parseAxis(args.value("axis"));
    }
    segment::Mesh probe = mesh;
    if (!probe.hasNormals()) segment::computeVertexNormals(probe);
    const double outward = segment::outwardFraction(probe, axis);
    const bool isOutward = outward >= 0.5;
    const bool turn = isOutward != (want == "outward");
    o.flipNormals = o.flipNormals != turn;
    j["orient_normals"] = want;
    j["axis"] = {{"point", {axis.point.x, axis.point.y, axis.point.z}},
                 {"direction", {axis.direction.x, axis.direction.y, axis.direction.z}},
                 {"estimated", estimated}};
    j["outward_fraction"] = outward;
    j["normals_turned"] = turn;
  }
  const flatten::OrientResult r = flatten::orientUvMap(mesh, map, o);
  j["look_along_normal"] = o.lookAlongNormal;
  j["normals_flipped"] = o.flipNormals;
  j["up_applied"] = r.upApplied;
  j["rotation"] = r.rotation;
  j["mirrored"] = r.mirrored;
  if (o.up != flatten::UpAxis::None && !r.upApplied) {
    out.warn(std::string("--up ") + flatten::upAxisName(o.up) +
             ": the sheet hardly changes along that axis (gradient " + std::to_string(r.upGradient) +
             "), kept the flattening's frame");
  }
  return j;
}

const std::vector<OptionSpec> kRenderOptions = {
    {"sampling", 0, "S", "intersection (the surface voxel) or composite (along the normal; default)"},
    {"filter", 0, "F", "max, min, mean, median, trimmed-mean, integral (default max)"},
    {"radius", 'r', "R", "voxels sampled along the normal on each side (default 8)"},
    {"interval", 'i', "I", "sample spacing in voxels (default 1)"},
    {"direction", 0, "D", "-1, 0 or 1: sample behind, both sides, in front (default 0)"},
    {"offset", 0, "D", "shift the samples D voxels along +normal (default 0), e.g. from a mid-surface to the ink"},
    {"interpolation", 0, "K", "nearest, trilinear, tricubic (default trilinear)"},
    {"tile", 0, "T", "tile size in pixels, a multiple of 16 (default 256)"},
    {"bit-depth", 0, "B", "TIFF: uint8, uint16, float32 (default uint16); EXR: half, float32 (default half)"},
    {"compression", 0, "C", "TIFF: none, lzw or deflate (default deflate)"},
    {"exr-compression", 0, "C", "EXR: none, zip or piz (default zip)"},
    {"levels", 0, "N", ".zarr output: pyramid levels, each the 2x2 mean of the one above (default 1)"},
    {"preview", 0, "PNG", "also write a downsampled 8-bit preview (of the centre layer with --layers)"},
    {"mask", 0, "TIF", "also write the validity mask (255 = covered)"},
    {"layers", 0, "DIR|EXR|ZARR",
     "write a layer stack DIR/00.tif ..., one multi-part OUT.exr or one OUT.zarr (layers x H x W) instead"},
    {"layer-count", 0, "N", "layers in the stack (default 65: +-32 voxels at -i 1)"},
};

RenderSettings parseRenderSettings(const Args& args) {
  if (args.has("method")) flattenMethodArg(args);  // a bad --method before any file is opened
  RenderSettings s;
  texture::RenderOptions& options = s.options;
  options.method = texture::parseRenderMethod(args.value("sampling", "composite"));
  options.filter = texture::parseFilter(args.value("filter", "max"));
  options.radius = args.number("radius", options.radius);
  options.interval = args.number("interval", options.interval);
  options.direction = int(args.integer("direction", 0));
  options.offset = args.number("offset", 0.0);
  options.interpolation = volume::parseInterpolation(args.value("interpolation", "trilinear"));
  options.tileSize = int(args.integer("tile", 256));
  options.layers = int(args.integer("layer-count", 65));
  texture::RenderOutput& output = s.output;
  if (args.has("bit-depth")) output.sampleType = sampleTypeFromName(args.value("bit-depth"));
  output.compression = compressionFromName(args.value("compression", "deflate"));
  output.exrCompression = exrCompressionFromName(args.value("exr-compression", "zip"));
  output.zarrLevels = int(args.integer("levels", 1));
  output.previewPath = args.value("preview", "");
  output.maskPath = args.value("mask", "");
  s.stack = args.has("layers");
  if (s.stack) {
    options.method = texture::RenderMethod::Layers;
    s.layers = args.value("layers");
    s.exr = isExrPath(s.layers);
    const bool oneStore = s.exr || isZarrPath(s.layers);
    s.target = oneStore ? s.layers : s.layers / (options.layers > 100 ? "000.tif" : "00.tif");
    s.sidecar = oneStore ? std::filesystem::path(s.layers.string() + ".json") : s.layers / "layers.json";
  } else {
    s.target = args.value("output");
    s.exr = texture::imageFormatOf(s.target) == texture::ImageFormat::Exr;
    s.sidecar = s.target.string() + ".json";
  }
  if (output.sampleType) {
    const TileSampleType t = *output.sampleType;
    if (s.exr && (t == TileSampleType::UInt8 || t == TileSampleType::UInt16)) {
      throw UsageError("--bit-depth " + args.value("bit-depth") + " is for TIFF: EXR stores half or float32");
    }
    if (!s.exr && t == TileSampleType::Float16) {
      throw UsageError("--bit-depth half is for EXR: TIFF and Zarr store uint8, uint16 or float32");
    }
  }
  if (output.zarrLevels < 1 || output.zarrLevels > 16) {
    throw UsageError("--levels wants 1 to 16, got " + std::to_string(output.zarrLevels));
  }
  if (output.zarrLevels != 1 && !isZarrPath(s.stack ? s.layers : s.target)) {
    throw UsageError("--levels is for .zarr outputs: a pyramid of 2x2 means beside the full resolution");
  }
  return s;
}

// One render into s.target or the stack, from whatever geometry `renderImage` / `renderStack` use.
texture::RenderResult runRenderSettings(
    const RenderSettings& s, const std::function<texture::RenderResult(const std::filesystem::path&)>& renderImage,
    const std::function<texture::RenderResult(const std::filesystem::path&)>& renderStack) {
  return s.stack ? renderStack(s.layers) : renderImage(s.target);
}

// The end both commands share: the JSON sidecar beside the texture (inputs, options, sizes, version)
// and the summary (--json or a human line). `input` is the geometry's key and path ("mesh" or "ppm");
// the extras go after the sampling options in the sidecar and after "filter" in the summary.
Json reportRender(const Args& args, const Output& out, const RenderSettings& s, const volume::Volume& vol,
                  const texture::RenderResult& r, const std::pair<std::string, std::string>& input,
                  const Json& sidecarExtras, const Json& summaryExtras, double start) {
  const texture::RenderOptions& options = s.options;
  for (const std::string& w : r.warnings) out.warn(w);
  Json warnings = summaryExtras.contains("warnings") ? summaryExtras["warnings"] : Json::array();
  for (const std::string& w : r.warnings) warnings.push_back(w);
  const double seconds = nowSeconds() - start;
  Json sidecar;
  sidecar["unfurl_version"] = versionString();
  sidecar["volume"] = args.value("volume");
  sidecar[input.first] = input.second;
  sidecar["voxel_size_um"] = vol.info().voxelSizeUm;
  // Where the volume sat in index space (a zarr's level-0 translation, or --zarr-origin array)
  // and, for a zarr, the pyramid level sampled: what a re-render needs to give the same pixels.
  sidecar["volume_index_min"] = vol.info().indexMin;
  if (vol.info().format == "zarr") sidecar["volume_level"] = vol.info().level;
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
  if (sidecar["format"] == "zarr") sidecar["levels"] = s.output.zarrLevels;  // pyramid levels asked for
  if (!s.output.maskPath.empty()) sidecar["mask"] = s.output.maskPath.string();
  if (!s.output.spacingPath.empty()) sidecar["spacing"] = s.output.spacingPath.string();
  if (!s.output.spacingBackPath.empty()) sidecar["spacing_back"] = s.output.spacingBackPath.string();
  if (!s.output.spacingPath.empty() || !s.output.spacingBackPath.empty()) {
    sidecar["spacing_max_distance"] = options.spacingMaxDistance;
  }
  writeTextFile(s.sidecar.string(), sidecar.dump(2) + "\n");
  const double megapixels = double(r.grid.width) * double(r.grid.height) / 1e6;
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
  for (const auto& [key, value] : summaryExtras.items())
    if (key != "warnings") j[key] = value;
  j["warnings"] = warnings;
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
  if (args.json()) {
    printJson(j);
  } else {
    char line[300];
    std::snprintf(line, sizeof line, "%s: %d x %d px (%llu covered), %s/%s, %.2f s render (%.2f Mpx/s), %.2f s in all",
                  s.target.c_str(), r.grid.width, r.grid.height, (unsigned long long)r.coveredPixels,
                  texture::renderMethodName(options.method), texture::filterName(options.filter), r.seconds,
                  r.seconds > 0 ? megapixels / r.seconds : 0.0, seconds);
    out.say(line);
  }
  return j;
}

}  // namespace unfurl::cli
