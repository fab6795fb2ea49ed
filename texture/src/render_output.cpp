// The output stage of a render: the rendered tiles encoded into tiled TIFF / EXR planes (one
// image, or a layer stack as a folder of TIFFs or one multi-part EXR), the validity mask, the
// spacing maps and the PNG preview, each under a temporary name renamed when complete. The tiles
// come from the pipeline (render.cpp) or from any other renderer of a RasterGrid (the merge's
// composite).

#include "unfurl/texture/render_output.hpp"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <limits>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "unfurl/core/error.hpp"
#include "unfurl/core/image.hpp"
#include "unfurl/core/version.hpp"
#include "unfurl/texture/render.hpp"
#include "unfurl/volume/zarr_write.hpp"

namespace unfurl::texture {

namespace {

namespace fs = std::filesystem;

std::string lowerExtension(const fs::path& path) {
  std::string ext = path.extension().string();
  for (char& c : ext) c = char(std::tolower(static_cast<unsigned char>(c)));
  return ext;
}

const char* sampleTypeName(TileSampleType type) {
  switch (type) {
    case TileSampleType::UInt8: return "uint8";
    case TileSampleType::UInt16: return "uint16";
    case TileSampleType::Float32: return "float32";
    case TileSampleType::Float16: return "half";
  }
  return "unknown";
}

// The sample type of the rendered values in `format`: RenderOutput::sampleType's rule.
TileSampleType valueSampleType(ImageFormat format, const RenderOutput& output, const fs::path& path) {
  if (output.zarrLevels != 1 && format != ImageFormat::Zarr) {
    throw InvalidInputError(fileMessage(
        path, "render: pyramid levels (" + std::to_string(output.zarrLevels) + ") are for .zarr outputs only"));
  }
  if (!output.sampleType) return format == ImageFormat::Exr ? TileSampleType::Float16 : TileSampleType::UInt16;
  const TileSampleType type = *output.sampleType;
  if (format == ImageFormat::Exr && type != TileSampleType::Float16 && type != TileSampleType::Float32) {
    throw InvalidInputError(fileMessage(path, std::string("render: the sample type ") + sampleTypeName(type) +
                                                  " is not one EXR stores (half or float32)"));
  }
  if (format != ImageFormat::Exr && type == TileSampleType::Float16) {
    throw InvalidInputError(fileMessage(path,
                                        "render: the sample type half is not one TIFF or Zarr stores (uint8, "
                                        "uint16 or float32; half is for EXR)"));
  }
  return type;
}

// How float values become the output's samples: [lo, hi] → [0, maxOut], clamped (integers only).
struct SampleEncoding {
  TileSampleType type = TileSampleType::UInt16;
  double lo = 0.0, hi = 1.0, maxOut = 65535.0, gain = 0.0;
  std::vector<std::uint8_t> bytes;

  // The tile's samples in the output type; valid until the next call.
  const void* encode(const float* values, std::size_t n) {
    if (type == TileSampleType::Float32) return values;
    bytes.resize(n * (type == TileSampleType::UInt16 ? 2 : 1));
    for (std::size_t i = 0; i < n; ++i) {
      const double v = std::lround(std::clamp((double(values[i]) - lo) * gain, 0.0, maxOut));
      if (type == TileSampleType::UInt16) {
        reinterpret_cast<std::uint16_t*>(bytes.data())[i] = std::uint16_t(v);
      } else {
        bytes[i] = std::uint8_t(v);
      }
    }
    return bytes.data();
  }
  std::size_t sampleSize() const {
    return type == TileSampleType::Float32 ? 4 : (type == TileSampleType::UInt16 ? 2 : 1);
  }
};

SampleEncoding encodingFor(const volume::Volume& volume, TileSampleType type, const RenderOutput& output) {
  SampleEncoding e;
  e.type = type;
  e.lo = output.lo;
  e.hi = output.hi;
  if (e.lo == e.hi) {
    const auto& info = volume.info();
    const std::string& d = info.sourceDtype;
    if (d == "uint8" || d == "uint16" || d == "int8" || d == "int16") {
      e.lo = 0.0;
      e.hi = (type == TileSampleType::UInt8 && (d == "uint8" || d == "int8")) ? 255.0 : 65535.0;
    } else if (info.stats && info.stats->max > info.stats->min) {
      e.lo = info.stats->min;
      e.hi = info.stats->max;
    } else {
      e.lo = 0.0;
      e.hi = 1.0;
    }
  }
  e.maxOut = type == TileSampleType::UInt8 ? 255.0 : 65535.0;
  e.gain = e.hi > e.lo ? e.maxOut / (e.hi - e.lo) : 0.0;
  return e;
}

// The metadata every output of a render carries.
ImageMetadata renderMetadata(const volume::Volume& volume, const RenderOptions& options, const RenderOutput& output) {
  ImageMetadata metadata = output.metadata;
  auto& m = metadata.values;
  m["unfurl:method"] = renderMethodName(options.method);
  m["unfurl:filter"] = filterName(options.filter);
  m["unfurl:radius"] = std::to_string(options.radius);
  m["unfurl:interval"] = std::to_string(options.interval);
  m["unfurl:direction"] = std::to_string(options.direction);
  m["unfurl:offset"] = std::to_string(options.offset);
  m["unfurl:interpolation"] = volume::interpolationName(options.interpolation);
  m["unfurl:scale"] = std::to_string(options.scale);
  m["unfurl:voxel_size_um"] = std::to_string(volume.info().voxelSizeUm);
  m["unfurl:volume"] = volume.info().path.string();
  if (!options.neighbours.empty()) m["unfurl:neighbours"] = std::to_string(options.neighbours.size());
  return metadata;
}

// One output plane written tile by tile (clipped tiles, rows contiguous): a tiled TIFF (the floats
// encoded to its sample type) or a tiled EXR (the raw floats).
class PlaneWriter {
public:
  virtual ~PlaneWriter() = default;
  virtual void writeTile(int tx, int ty, const float* values, int width, int height) = 0;
  virtual void commit() = 0;
};

class TiffPlane final : public PlaneWriter {
public:
  TiffPlane(const fs::path& path, const RasterGrid& grid, const TiledTiffOptions& tiff, SampleEncoding encoding)
      : m_encoding(std::move(encoding)), m_writer(path, grid.width, grid.height, tiff) {}
  void writeTile(int tx, int ty, const float* values, int width, int height) override {
    const std::size_t n = std::size_t(width) * std::size_t(height);
    m_writer.writeTile(tx, ty, m_encoding.encode(values, n), std::size_t(width) * m_encoding.sampleSize());
  }
  void commit() override { m_writer.commit(); }

private:
  SampleEncoding m_encoding;
  TiledTiffWriter m_writer;
};

class ExrPlane final : public PlaneWriter {
public:
  ExrPlane(const fs::path& path, const RasterGrid& grid, const TiledExrOptions& exr)
      : m_writer(path, grid.width, grid.height, exr) {}
  void writeTile(int tx, int ty, const float* values, int width, int) override {
    m_writer.writeTile(tx, ty, values, std::size_t(width) * sizeof(float));
  }
  void commit() override { m_writer.commit(); }

private:
  TiledExrWriter m_writer;
};

// The options of a Zarr image output: dtype and the metadata as a JSON object (text).
volume::ZarrImageOptions zarrImageOptions(TileSampleType type, const SampleEncoding& encoding,
                                          const ImageMetadata& metadata, int levels) {
  volume::ZarrImageOptions z;
  z.levels = levels;
  z.dtype = type == TileSampleType::UInt8    ? volume::ZarrDtype::UInt8
            : type == TileSampleType::UInt16 ? volume::ZarrDtype::UInt16
                                             : volume::ZarrDtype::Float32;
  std::string json = "{";
  const auto quote = [](const std::string& text) {
    std::string q = "\"";
    for (unsigned char c : text) {
      if (c == '"' || c == '\\') {
        q += '\\';
        q += char(c);
      } else if (c < 0x20) {
        char u[8];
        std::snprintf(u, sizeof u, "\\u%04x", c);
        q += u;
      } else {
        q += char(c);
      }
    }
    return q + "\"";
  };
  ImageMetadata m = metadata;
  const auto voxel = m.values.find("unfurl:voxel_size_um"), scale = m.values.find("unfurl:scale");
  if (voxel != m.values.end() && scale != m.values.end() && std::stod(scale->second) > 0.0)
    z.pixelSizeUm = std::stod(voxel->second) / std::stod(scale->second);
  if (type != TileSampleType::Float32)
    m.values["unfurl:value_range"] = std::to_string(encoding.lo) + " " + std::to_string(encoding.hi);
  for (const auto& [key, value] : m.values) json += (json.size() > 1 ? "," : "") + quote(key) + ":" + quote(value);
  z.attributesJson = json + "}";
  return z;
}

// The options of a Zarr layer stack (options.method: Layers): one chunk holds every layer.
volume::ZarrImageOptions zarrLayerOptions(const volume::Volume& volume, const RenderOptions& options,
                                          TileSampleType type, const SampleEncoding& encoding,
                                          const ImageMetadata& metadata, int levels) {
  const std::vector<double> offsets = sampleOffsets(options);
  ImageMetadata m = metadata;
  std::string list;
  for (double o : offsets) list += (list.empty() ? "" : " ") + std::to_string(o);
  m.values["unfurl:layer_offsets"] = list;
  volume::ZarrImageOptions z = zarrImageOptions(type, encoding, m, levels);
  z.chunks = {int(offsets.size()), 128, 128};
  z.layerSpacingUm = options.interval * volume.info().voxelSizeUm;
  z.pixelSizeUm = volume.info().voxelSizeUm / options.scale;
  return z;
}

// The tile's values as the Zarr writer takes them: integers already mapped by the encoding (the
// same rule as TIFF), floats as they are.
const float* zarrValues(const SampleEncoding& e, const float* values, std::size_t n, std::vector<float>& scratch) {
  if (e.type == TileSampleType::Float32) return values;
  scratch.resize(n);
  for (std::size_t i = 0; i < n; ++i)
    scratch[i] = float(std::lround(std::clamp((double(values[i]) - e.lo) * e.gain, 0.0, e.maxOut)));
  return scratch.data();
}

// A 2-D OME-Zarr image (ZarrImageWriter), tile by tile.
class ZarrPlane final : public PlaneWriter {
public:
  ZarrPlane(const fs::path& path, const RasterGrid& grid, int tileSize, TileSampleType type, SampleEncoding encoding,
            const ImageMetadata& metadata, int levels)
      : m_encoding(std::move(encoding)),
        m_tileSize(tileSize),
        m_writer(path, grid.width, grid.height, 0, zarrImageOptions(type, m_encoding, metadata, levels)) {}
  void writeTile(int tx, int ty, const float* values, int width, int height) override {
    const float* v = zarrValues(m_encoding, values, std::size_t(width) * std::size_t(height), m_scratch);
    m_writer.writeBlock(tx * m_tileSize, ty * m_tileSize, width, height, 0, 1, v);
  }
  void commit() override { m_writer.finish(); }

private:
  SampleEncoding m_encoding;
  int m_tileSize;
  std::vector<float> m_scratch;
  volume::ZarrImageWriter m_writer;
};

// A plane of `type` in the format of `path`. TIFF integer types carry the encoding's value range;
// a zarr store has `zarrLevels` pyramid levels.
std::unique_ptr<PlaneWriter> openPlane(const fs::path& path, const RasterGrid& grid, int tileSize, TileSampleType type,
                                       const SampleEncoding& encoding, const RenderOutput& output,
                                       ImageMetadata metadata, int zarrLevels = 1) {
  if (imageFormatOf(path) == ImageFormat::Zarr) {
    return std::make_unique<ZarrPlane>(path, grid, tileSize, type, encoding, metadata, zarrLevels);
  }
  if (imageFormatOf(path) == ImageFormat::Exr) {
    TiledExrOptions exr;
    exr.tileSize = tileSize;
    exr.sampleType = type;
    exr.compression = output.exrCompression;
    exr.metadata = std::move(metadata);
    return std::make_unique<ExrPlane>(path, grid, exr);
  }
  TiledTiffOptions tiff;
  tiff.tileSize = tileSize;
  tiff.sampleType = type;
  tiff.compression = output.compression;
  tiff.metadata = std::move(metadata);
  if (type != TileSampleType::Float32) {
    tiff.metadata.values["unfurl:value_range"] = std::to_string(encoding.lo) + " " + std::to_string(encoding.hi);
  }
  return std::make_unique<TiffPlane>(path, grid, tiff, encoding);
}

// Two outputs naming the same file would overwrite each other: an error before anything is written.
void checkDistinct(const std::vector<std::pair<const char*, fs::path>>& outputs) {
  std::vector<std::pair<const char*, fs::path>> seen;
  for (const auto& [what, path] : outputs) {
    if (path.empty()) continue;
    std::error_code ec;
    fs::path key = fs::weakly_canonical(fs::absolute(path, ec), ec);
    if (ec) key = path.lexically_normal();
    for (const auto& [otherWhat, otherKey] : seen) {
      if (otherKey == key) {
        throw InvalidInputError(
            fileMessage(path, std::string("render: the ") + what + " and the " + otherWhat + " name the same file"));
      }
    }
    seen.emplace_back(what, key);
  }
}

// The outputs beside the rendered values: the validity mask and the spacing maps.
class ExtraOutputs {
public:
  ExtraOutputs(const RasterGrid& grid, const RenderOptions& options, const RenderOutput& output,
               const ImageMetadata& metadata) {
    if (!output.maskPath.empty()) {
      if (imageFormatOf(output.maskPath) != ImageFormat::Tiff) {
        throw InvalidInputError(fileMessage(output.maskPath, "render: the mask is an 8-bit TIFF (.tif or .tiff)"));
      }
      TiledTiffOptions mask;
      mask.tileSize = options.tileSize;
      mask.sampleType = TileSampleType::UInt8;
      mask.compression = TiffCompression::Deflate;
      mask.metadata = metadata;
      mask.metadata.values["unfurl:quantity"] = "validity mask: 255 = covered";
      m_mask.emplace(output.maskPath, grid.width, grid.height, mask);
    }
    SampleEncoding raw;
    raw.type = TileSampleType::Float32;
    const auto spacing = [&](const fs::path& path, const char* direction) -> std::unique_ptr<PlaneWriter> {
      if (path.empty()) return nullptr;
      ImageMetadata m = metadata;
      m.values["unfurl:quantity"] = std::string("sheet spacing along ") + direction +
                                    " (voxels): the distance to the next surface; NaN where the ray "
                                    "meets none within unfurl:spacing_max_distance or the pixel is not covered";
      m.values["unfurl:spacing_max_distance"] = std::to_string(options.spacingMaxDistance);
      return openPlane(path, grid, options.tileSize, TileSampleType::Float32, raw, output, std::move(m));
    };
    m_spacing = spacing(output.spacingPath, "+normal");
    m_spacingBack = spacing(output.spacingBackPath, "-normal");
  }

  void add(const RenderedTile& t) {
    const std::size_t n = std::size_t(t.rect.width) * std::size_t(t.rect.height);
    if (m_mask) {
      m_maskBytes.resize(n);
      for (std::size_t i = 0; i < n; ++i) m_maskBytes[i] = t.mask[i] ? 255 : 0;
      m_mask->writeTile(t.tileX, t.tileY, m_maskBytes.data(), std::size_t(t.rect.width));
    }
    if (m_spacing) m_spacing->writeTile(t.tileX, t.tileY, t.spacing, t.rect.width, t.rect.height);
    if (m_spacingBack) m_spacingBack->writeTile(t.tileX, t.tileY, t.spacingBack, t.rect.width, t.rect.height);
  }

  void commit() {
    if (m_mask) m_mask->commit();
    if (m_spacing) m_spacing->commit();
    if (m_spacingBack) m_spacingBack->commit();
  }

private:
  std::optional<TiledTiffWriter> m_mask;
  std::vector<std::uint8_t> m_maskBytes;
  std::unique_ptr<PlaneWriter> m_spacing, m_spacingBack;
};

// The PNG preview: block means at an integer reduction factor, stretched to their 0.5–99.5 % range.
class PreviewBuilder {
public:
  PreviewBuilder(const RasterGrid& grid, const RenderOutput& output) : m_path(output.previewPath) {
    if (m_path.empty()) return;
    const int maxSide = std::max(1, output.previewMaxSide);
    m_factor = std::max(1, (std::max(grid.width, grid.height) + maxSide - 1) / maxSide);
    m_width = (grid.width + m_factor - 1) / m_factor;
    m_height = (grid.height + m_factor - 1) / m_factor;
    m_sum.assign(std::size_t(m_width) * std::size_t(m_height), 0.0);
    m_count.assign(m_sum.size(), 0);
  }

  // Adds a tile's plane `values` (rect.width × rect.height).
  void add(const RenderedTile& t, const float* values) {
    if (m_sum.empty()) return;
    for (int y = 0; y < t.rect.height; ++y) {
      for (int x = 0; x < t.rect.width; ++x) {
        const std::size_t i = std::size_t(y) * std::size_t(t.rect.width) + std::size_t(x);
        if (!t.mask[i]) continue;
        const std::size_t j =
            std::size_t((t.rect.y0 + y) / m_factor) * std::size_t(m_width) + std::size_t((t.rect.x0 + x) / m_factor);
        m_sum[j] += values[i];
        ++m_count[j];
      }
    }
  }

  void write() const {
    if (m_sum.empty()) return;
    std::vector<float> covered;
    for (std::size_t j = 0; j < m_sum.size(); ++j) {
      if (m_count[j] > 0) covered.push_back(float(m_sum[j] / m_count[j]));
    }
    float plo = 0.0f, phi = 1.0f;
    if (!covered.empty()) {
      std::sort(covered.begin(), covered.end());
      plo = covered[std::size_t(0.005 * double(covered.size() - 1))];
      phi = covered[std::size_t(0.995 * double(covered.size() - 1))];
    }
    Image8 preview(m_width, m_height, 1, 0);
    for (std::size_t j = 0; j < m_sum.size(); ++j) {
      if (m_count[j] == 0) continue;
      const double v = (m_sum[j] / m_count[j] - plo) / std::max(1e-30, double(phi - plo));
      preview.data()[j] = std::uint8_t(std::lround(std::clamp(v, 0.0, 1.0) * 255.0));
    }
    writePng(m_path, preview, {{"unfurl:preview_factor", std::to_string(m_factor)}});
  }

private:
  fs::path m_path;
  int m_factor = 1, m_width = 0, m_height = 0;
  std::vector<double> m_sum;
  std::vector<std::uint32_t> m_count;
};

// An image needs every tile: a band (RenderOptions::tileRow0 / tileRow1) is for renderTiles.
void refuseBand(const RenderOptions& options) {
  if (options.tileRow0 != 0 || options.tileRow1 >= 0) {
    throw InvalidInputError("render: an image output needs every tile row; a band of tile rows (tileRow0 = " +
                            std::to_string(options.tileRow0) + ", tileRow1 = " + std::to_string(options.tileRow1) +
                            ") is rendered with renderTiles");
  }
}

// The options with the spacing rays on when an output asks for a spacing map.
RenderOptions withSpacing(const RenderOptions& options, const RenderOutput& output) {
  RenderOptions traced = options;
  traced.traceSpacing = options.traceSpacing || !output.spacingPath.empty() || !output.spacingBackPath.empty();
  return traced;
}

}  // namespace

RenderResult renderGridToImage(const volume::Volume& volume, const RasterGrid& grid, const RenderOptions& options,
                               const fs::path& path, const RenderOutput& output, const TileRenderer& render) {
  validateRenderOptions(options);
  refuseBand(options);
  const TileSampleType type = valueSampleType(imageFormatOf(path), output, path);
  checkDistinct({{"output", path},
                 {"mask", output.maskPath},
                 {"spacing map", output.spacingPath},
                 {"back spacing map", output.spacingBackPath},
                 {"preview", output.previewPath}});
  const SampleEncoding encoding = encodingFor(volume, type, output);
  const ImageMetadata metadata = renderMetadata(volume, options, output);
  const std::unique_ptr<PlaneWriter> writer =
      openPlane(path, grid, options.tileSize, type, encoding, output, metadata, output.zarrLevels);
  ExtraOutputs extras(grid, options, output, metadata);
  PreviewBuilder preview(grid, output);
  const RenderResult result = render([&](const RenderedTile& t) {
    preview.add(t, t.values);
    if (output.observer) output.observer(t);
    extras.add(t);
    writer->writeTile(t.tileX, t.tileY, t.values, t.rect.width, t.rect.height);
  });
  writer->commit();
  extras.commit();
  preview.write();
  return result;
}

RenderResult renderGridLayers(const volume::Volume& volume, const RasterGrid& grid, const RenderOptions& options,
                              const fs::path& target, const RenderOutput& output, const TileRenderer& render) {
  validateRenderOptions(options);
  refuseBand(options);
  const std::string ext = lowerExtension(target);
  if (ext == ".tif" || ext == ".tiff") {
    throw InvalidInputError(
        fileMessage(target,
                    "render: a layer stack goes into a folder (00.tif ...), one multi-part .exr file or one "
                    ".zarr store"));
  }
  const bool exr = ext == ".exr";
  const bool zarr = ext == ".zarr";
  const TileSampleType type = valueSampleType(exr    ? ImageFormat::Exr
                                              : zarr ? ImageFormat::Zarr
                                                     : ImageFormat::Tiff,
                                              output, target);
  const std::vector<double> offsets = sampleOffsets(options);
  const int digits = options.layers > 100 ? 3 : 2;
  const auto layerName = [&](const char* prefix, std::size_t k, const char* suffix) {
    char name[48];
    std::snprintf(name, sizeof name, "%s%0*zu%s", prefix, digits, k, suffix);
    return std::string(name);
  };
  std::vector<std::pair<const char*, fs::path>> outputs{{"layer stack", target}};
  if (!exr && !zarr) {
    outputs.clear();
    for (std::size_t k = 0; k < offsets.size(); ++k) outputs.emplace_back("layer", target / layerName("", k, ".tif"));
  }
  outputs.insert(outputs.end(), {{"mask", output.maskPath},
                                 {"spacing map", output.spacingPath},
                                 {"back spacing map", output.spacingBackPath},
                                 {"preview", output.previewPath}});
  checkDistinct(outputs);

  const SampleEncoding encoding = encodingFor(volume, type, output);
  const ImageMetadata metadata = renderMetadata(volume, options, output);
  std::optional<MultiPartExrWriter> stack;
  std::optional<volume::ZarrImageWriter> zarrStack;
  std::vector<float> zarrScratch;
  std::vector<std::unique_ptr<PlaneWriter>> files;
  if (zarr) {
    zarrStack.emplace(target, grid.width, grid.height, int(offsets.size()),
                      zarrLayerOptions(volume, options, type, encoding, metadata, output.zarrLevels));
  } else if (exr) {
    std::vector<ExrPartOptions> parts(offsets.size());
    for (std::size_t k = 0; k < offsets.size(); ++k) {
      parts[k].name = layerName("layer_", k, "");
      parts[k].sampleType = type;
      parts[k].compression = output.exrCompression;
      parts[k].metadata = metadata;
      parts[k].metadata.values["unfurl:layer_offset"] = std::to_string(offsets[k]);
    }
    stack.emplace(target, grid.width, grid.height, options.tileSize, std::move(parts));
  } else {
    std::error_code ec;
    fs::create_directories(target, ec);
    if (ec) throw IoError(fileMessage(target, "cannot create the layer folder: " + ec.message()));
    for (std::size_t k = 0; k < offsets.size(); ++k) {
      ImageMetadata m = metadata;
      m.values["unfurl:layer_offset"] = std::to_string(offsets[k]);
      files.push_back(openPlane(outputs[k].second, grid, options.tileSize, type, encoding, output, std::move(m)));
    }
  }
  ExtraOutputs extras(grid, options, output, metadata);
  // The preview shows the centre layer (the surface when the offset is 0).
  PreviewBuilder preview(grid, output);
  const std::size_t centre = (offsets.size() - 1) / 2;
  const RenderResult result = render([&](const RenderedTile& t) {
    const std::size_t n = std::size_t(t.rect.width) * std::size_t(t.rect.height);
    preview.add(t, t.values + centre * n);
    if (output.observer) output.observer(t);
    extras.add(t);
    if (zarrStack) {
      zarrStack->writeBlock(t.rect.x0, t.rect.y0, t.rect.width, t.rect.height, 0, int(offsets.size()),
                            zarrValues(encoding, t.values, n * offsets.size(), zarrScratch));
      return;
    }
    for (std::size_t k = 0; k < offsets.size(); ++k) {
      if (stack) {
        stack->writeTile(int(k), t.tileX, t.tileY, t.values + k * n, std::size_t(t.rect.width) * sizeof(float));
      } else {
        files[k]->writeTile(t.tileX, t.tileY, t.values + k * n, t.rect.width, t.rect.height);
      }
    }
  });
  if (stack) stack->commit();
  if (zarrStack) zarrStack->finish();
  for (auto& f : files) f->commit();
  extras.commit();
  preview.write();
  return result;
}

namespace {

// A source's grid is cut into the output's tiles: the two tile sizes must agree.
void checkSourceTiles(const TileGeometrySource& source, const RenderOptions& options) {
  if (source.grid().tileSize != options.tileSize) {
    throw InvalidInputError("render: the geometry source's tiles are " + std::to_string(source.grid().tileSize) +
                            " px, the options' " + std::to_string(options.tileSize) + " px");
  }
}

RenderOptions layersWithSpacing(const RenderOptions& layerOptions, const RenderOutput& output) {
  RenderOptions options = withSpacing(layerOptions, output);
  options.method = RenderMethod::Layers;
  return options;
}

}  // namespace

struct ZarrBandWriter::Impl {
  SampleEncoding encoding;
  bool layers = false;
  std::vector<float> scratch;
  std::optional<volume::ZarrImageWriter> writer;
};

ZarrBandWriter::ZarrBandWriter(const volume::Volume& volume, const RasterGrid& grid, const RenderOptions& options,
                               const fs::path& target, const RenderOutput& output, const fs::path& partial, bool create)
    : m_impl(std::make_unique<Impl>()) {
  validateRenderOptions(options);
  if (imageFormatOf(target) != ImageFormat::Zarr) {
    throw InvalidInputError(fileMessage(target, "render: a band writer writes .zarr stores only"));
  }
  Impl& m = *m_impl;
  m.layers = options.method == RenderMethod::Layers;
  const TileSampleType type = valueSampleType(ImageFormat::Zarr, output, target);
  m.encoding = encodingFor(volume, type, output);
  const ImageMetadata metadata = renderMetadata(volume, options, output);
  volume::ZarrImageOptions z = m.layers
                                   ? zarrLayerOptions(volume, options, type, m.encoding, metadata, output.zarrLevels)
                                   : zarrImageOptions(type, m.encoding, metadata, output.zarrLevels);
  z.sharedPartial = partial;
  z.sharedCreate = create;
  m.writer.emplace(target, grid.width, grid.height, m.layers ? int(sampleOffsets(options).size()) : 0, z);
}

ZarrBandWriter::~ZarrBandWriter() = default;

void ZarrBandWriter::add(const RenderedTile& t) {
  Impl& m = *m_impl;
  const std::size_t n = std::size_t(t.rect.width) * std::size_t(t.rect.height);
  const int layers = m.layers ? t.layerCount : 1;
  m.writer->writeBlock(t.rect.x0, t.rect.y0, t.rect.width, t.rect.height, 0, layers,
                       zarrValues(m.encoding, t.values, n * std::size_t(layers), m.scratch));
}

volume::ZarrWriteResult ZarrBandWriter::finishBand() { return m_impl->writer->finish(); }

ImageFormat imageFormatOf(const std::filesystem::path& path) {
  const std::string ext = lowerExtension(path);
  if (ext == ".tif" || ext == ".tiff") return ImageFormat::Tiff;
  if (ext == ".exr") return ImageFormat::Exr;
  if (ext == ".zarr") return ImageFormat::Zarr;
  throw InvalidInputError(fileMessage(
      path, "unknown image extension '" + path.extension().string() + "' (use .tif, .tiff, .exr or .zarr)"));
}

RenderResult renderToImage(const volume::Volume& volume, const segment::Mesh& mesh, const flatten::UvMap& map,
                           const RenderOptions& renderOptions, const std::filesystem::path& path,
                           const RenderOutput& output) {
  const RenderOptions options = withSpacing(renderOptions, output);
  validateRenderOptions(options);
  return renderGridToImage(volume, makeRasterGrid(map, options.scale, options.tileSize), options, path, output,
                           [&](const TileSink& sink) { return renderTiles(volume, mesh, map, options, sink); });
}

RenderResult renderToImage(const volume::Volume& volume, TileGeometrySource& source, const RenderOptions& renderOptions,
                           const std::filesystem::path& path, const RenderOutput& output) {
  const RenderOptions options = withSpacing(renderOptions, output);
  checkSourceTiles(source, options);
  return renderGridToImage(volume, source.grid(), options, path, output,
                           [&](const TileSink& sink) { return renderTiles(volume, source, options, sink); });
}

RenderResult renderLayers(const volume::Volume& volume, const segment::Mesh& mesh, const flatten::UvMap& map,
                          const RenderOptions& layerOptions, const std::filesystem::path& target,
                          const RenderOutput& output) {
  const RenderOptions options = layersWithSpacing(layerOptions, output);
  validateRenderOptions(options);
  return renderGridLayers(volume, makeRasterGrid(map, options.scale, options.tileSize), options, target, output,
                          [&](const TileSink& sink) { return renderTiles(volume, mesh, map, options, sink); });
}

RenderResult renderLayers(const volume::Volume& volume, TileGeometrySource& source, const RenderOptions& layerOptions,
                          const std::filesystem::path& target, const RenderOutput& output) {
  const RenderOptions options = layersWithSpacing(layerOptions, output);
  checkSourceTiles(source, options);
  return renderGridLayers(volume, source.grid(), options, target, output,
                          [&](const TileSink& sink) { return renderTiles(volume, source, options, sink); });
}

}  // namespace unfurl::texture
