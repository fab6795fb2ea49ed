// Reading a segment with its uv map, and the render options the commands share (render_args.hpp).

#include "render_args.hpp"

#include <cctype>
#include <sstream>

#include "unfurl/flatten/flatten.hpp"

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

}  // namespace

std::vector<std::string> commaList(const std::string& text) {
  std::vector<std::string> items;
  std::istringstream list(text);
  for (std::string item; std::getline(list, item, ',');) {
    if (!item.empty()) items.push_back(item);
  }
  return items;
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
    return f;
  }
  flatten::FlattenOptions fo;
  fo.method = flatten::methodFromName(args.value("flatten", "abfpp"));
  fo.progress = progress;
  // Scrolls are scanned standing: +z up in the image keeps the text upright.
  if (!args.has("no-upright")) fo.normalize.up = {0.0, 0.0, 1.0};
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
  return f;
}

const std::vector<OptionSpec> kUvOptions = {
    {"flatten", 0, "METHOD", "flatten the mesh with METHOD first (default abfpp)"},
    {"uv-from-mesh", 0, "", "use the mesh's own texture coordinates (an OBJ from unfurl flatten)"},
    {"no-upright", 0, "", "keep the flattening's main axis horizontal instead of turning +z up"},
    {"tifxyz-scale", 0, "declared|measured",
     "with --uv-from-mesh of a tifxyz: the grid step of its raster, meta.json's scale or the measured one "
     "(default measured)"},
};

const std::vector<OptionSpec> kRenderOptions = {
    {"method", 0, "M", "intersection or composite (default composite)"},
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
    {"preview", 0, "PNG", "also write a downsampled 8-bit preview (of the centre layer with --layers)"},
    {"mask", 0, "TIF", "also write the validity mask (255 = covered)"},
    {"layers", 0, "DIR|EXR", "write a layer stack DIR/00.tif ... or one multi-part OUT.exr instead"},
    {"layer-count", 0, "N", "layers in the stack (default 65: +-32 voxels at -i 1)"},
};

RenderSettings parseRenderSettings(const Args& args) {
  RenderSettings s;
  texture::RenderOptions& options = s.options;
  options.method = texture::parseRenderMethod(args.value("method", "composite"));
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
  output.previewPath = args.value("preview", "");
  output.maskPath = args.value("mask", "");
  s.stack = args.has("layers");
  if (s.stack) {
    options.method = texture::RenderMethod::Layers;
    s.layers = args.value("layers");
    s.exr = isExrPath(s.layers);
    s.target = s.exr ? s.layers : s.layers / (options.layers > 100 ? "000.tif" : "00.tif");
    s.sidecar = s.exr ? std::filesystem::path(s.layers.string() + ".json") : s.layers / "layers.json";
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
      throw UsageError("--bit-depth half is for EXR: TIFF stores uint8, uint16 or float32");
    }
  }
  return s;
}

}  // namespace unfurl::cli
