// Volume Cartographer per-pixel map (.ppm): header parsing with checks before any allocation,
// row streaming with a seek only when rows are read out of order, atomic row-by-row writing.

#include "unfurl/texture/ppm.hpp"

#include <algorithm>
#include <bit>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <map>
#include <string>
#include <string_view>

#include "unfurl/core/atomic_file.hpp"
#include "unfurl/core/error.hpp"
#include "unfurl/core/stream_reader.hpp"
#include "unfurl/texture/raster.hpp"

static_assert(std::endian::native == std::endian::little,
              "PPM data is little-endian doubles; big-endian hosts are not supported");
static_assert(sizeof(double) == 8);

namespace unfurl::texture {
namespace {

namespace fs = std::filesystem;

constexpr std::uint64_t kBytesPerPixel = sizeof(double) * kPpmValuesPerPixel;
/// A header longer than this has no "<>" line (binary data or not a PPM).
constexpr std::uint64_t kMaxHeaderBytes = 64 * 1024;

std::string_view trim(std::string_view text) noexcept {
  const auto space = [](char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\n' || c == '\v' || c == '\f'; };
  while (!text.empty() && space(text.front())) text.remove_prefix(1);
  while (!text.empty() && space(text.back())) text.remove_suffix(1);
  return text;
}

std::string lower(std::string_view text) {
  std::string out(text);
  for (char& c : out) {
    if (c >= 'A' && c <= 'Z') c = char(c - 'A' + 'a');
  }
  return out;
}

struct Field {
  std::string value;
  std::size_t line = 0;
};

struct Header {
  int width = 0;
  int height = 0;
  std::uint64_t dataOffset = 0;
  std::uint64_t fileSize = 0;
};

[[noreturn]] void failKey(const fs::path& path, const Field& field, std::string_view key, const std::string& what) {
  throw InvalidInputError(lineMessage(path, field.line, "key \"" + std::string(key) + "\": " + what));
}

const Field& requiredKey(const fs::path& path, const std::map<std::string, Field>& fields, std::string_view key,
                         std::string_view expected) {
  const auto it = fields.find(std::string(key));
  if (it == fields.end()) {
    throw InvalidInputError(fileMessage(path, "the header has no key \"" + std::string(key) + "\" (expected \"" +
                                                  std::string(key) + ": " + std::string(expected) + "\")"));
  }
  return it->second;
}

int parseSide(const fs::path& path, const std::map<std::string, Field>& fields, std::string_view key) {
  const Field& field = requiredKey(path, fields, key, "a positive integer");
  std::int64_t value = 0;
  if (!parseNumber(std::string_view(field.value), value) || value < 1) {
    failKey(path, field, key, quoteToken(field.value) + " is not a positive integer");
  }
  if (value > kPpmMaxSide) {
    failKey(path, field, key, std::to_string(value) + " exceeds the limit of " + std::to_string(kPpmMaxSide));
  }
  return int(value);
}

void expectWord(const fs::path& path, const std::map<std::string, Field>& fields, std::string_view key,
                std::string_view expected, std::string_view why) {
  const Field& field = requiredKey(path, fields, key, expected);
  if (lower(field.value) != expected) {
    failKey(path, field, key,
            quoteToken(field.value) + ", expected \"" + std::string(expected) + "\" (" + std::string(why) + ")");
  }
}

Header readHeader(const fs::path& path) {
  StreamReader in(path, std::size_t(1) << 16);
  std::map<std::string, Field> fields;
  std::string_view line;
  bool ended = false;
  while (in.nextLine(line)) {
    if (in.offset() > kMaxHeaderBytes) break;
    const std::string_view text = trim(line);
    if (text == "<>") {
      ended = true;
      break;
    }
    if (text.empty() || text.front() == '#') continue;
    const std::size_t colon = text.find(':');
    if (colon == std::string_view::npos) {
      in.failAtLine("expected a header line \"key: value\" or the line \"<>\" that ends the header, got " +
                    quoteToken(text));
    }
    const std::string key = lower(trim(text.substr(0, colon)));
    const auto [it, inserted] = fields.emplace(key, Field{std::string(trim(text.substr(colon + 1))), in.lineNumber()});
    if (!inserted) {
      in.failAtLine("key \"" + key + "\" given twice (first on line " + std::to_string(it->second.line) + ")");
    }
  }
  if (!ended) {
    throw InvalidInputError(fileMessage(path, "no line \"<>\" ends the header within its first " +
                                                  std::to_string(kMaxHeaderBytes) + " bytes: not a PPM file"));
  }

  Header header;
  header.width = parseSide(path, fields, "width");
  header.height = parseSide(path, fields, "height");
  {
    const Field& dim = requiredKey(path, fields, "dim", "6");
    std::int64_t value = 0;
    if (!parseNumber(std::string_view(dim.value), value) || value != kPpmValuesPerPixel) {
      failKey(path, dim, "dim", quoteToken(dim.value) + ", expected 6 (x, y, z, nx, ny, nz per pixel)");
    }
  }
  expectWord(path, fields, "type", "double", "8-byte floating point values");
  expectWord(path, fields, "ordered", "true", "a row-major grid of pixels");
  if (const auto it = fields.find("version"); it != fields.end()) {
    std::int64_t value = 0;
    if (!parseNumber(std::string_view(it->second.value), value) || value != 1) {
      failKey(path, it->second, "version", quoteToken(it->second.value) + ", only version 1 is known");
    }
  }
  header.dataOffset = in.offset();
  header.fileSize = in.fileSize();

  const std::uint64_t expected = std::uint64_t(header.width) * std::uint64_t(header.height) * kBytesPerPixel;
  const std::uint64_t held = header.fileSize - header.dataOffset;
  const std::string declared = "header says " + std::to_string(header.width) + " x " + std::to_string(header.height) +
                               " (" + std::to_string(expected) + " bytes) but the file holds " + std::to_string(held) +
                               " bytes after the header";
  if (held < expected) throw IoError(fileMessage(path, "truncated: " + declared));
  if (held > expected) throw InvalidInputError(fileMessage(path, declared));
  return header;
}

constexpr const char* kComponentNames[kPpmValuesPerPixel] = {"x", "y", "z", "nx", "ny", "nz"};

}  // namespace

// --- PpmReader -----------------------------------------------------------------------------------

PpmReader::PpmReader(std::filesystem::path path, const PpmReadOptions& options)
    : m_path(std::move(path)), m_options(options) {
  const Header header = readHeader(m_path);
  m_width = header.width;
  m_height = header.height;
  m_dataOffset = header.dataOffset;
  m_file = std::fopen(m_path.c_str(), "rb");
  if (!m_file) throw IoError(fileMessage(m_path, std::string("cannot open: ") + std::strerror(errno)));
  std::setvbuf(m_file, nullptr, _IOFBF, std::size_t(1) << 20);
  if (::fseeko(m_file, off_t(m_dataOffset), SEEK_SET) != 0) {
    const int error = errno;
    std::fclose(m_file);
    m_file = nullptr;
    throw IoError(fileMessage(m_path, std::string("cannot seek to the pixel data: ") + std::strerror(error)));
  }
}

PpmReader::~PpmReader() {
  if (m_file) std::fclose(m_file);
}

std::size_t PpmReader::readRow(int y, double* out) { return readRows(y, 1, out); }

std::size_t PpmReader::readRows(int y0, int count, double* out) {
  if (y0 < 0 || count < 0 || y0 > m_height - count) {
    throw InvalidInputError(fileMessage(m_path, "rows [" + std::to_string(y0) + ", " +
                                                    std::to_string(std::int64_t(y0) + count) +
                                                    ") are outside the map's " + std::to_string(m_height) + " rows"));
  }
  if (count == 0) return 0;
  if (y0 != m_nextRow) {
    const std::uint64_t offset = m_dataOffset + std::uint64_t(y0) * rowValues() * sizeof(double);
    if (::fseeko(m_file, off_t(offset), SEEK_SET) != 0) {
      throw IoError(fileMessage(m_path, "cannot seek to row " + std::to_string(y0) + ": " + std::strerror(errno)));
    }
    m_nextRow = y0;
  }
  const std::size_t values = std::size_t(count) * rowValues();
  const std::size_t got = std::fread(out, sizeof(double), values, m_file);
  if (got != values) {
    const bool error = std::ferror(m_file);
    m_nextRow = -1;  // position unknown: the next read seeks
    throw IoError(fileMessage(m_path, "cannot read rows " + std::to_string(y0) + " to " +
                                          std::to_string(y0 + count - 1) + ": " +
                                          (error ? std::string(std::strerror(errno)) : "the file ended early")));
  }
  m_nextRow = y0 + count;

  std::size_t nonUnit = 0;
  for (int r = 0; r < count; ++r) {
    const double* row = out + std::size_t(r) * rowValues();
    for (int x = 0; x < m_width; ++x) {
      const double* p = row + std::size_t(x) * kPpmValuesPerPixel;
      for (int c = 0; c < kPpmValuesPerPixel; ++c) {
        if (!std::isfinite(p[c])) {
          throw InvalidInputError(fileMessage(m_path, "pixel (" + std::to_string(x) + ", " + std::to_string(y0 + r) +
                                                          "): " + kComponentNames[c] + " is " + std::to_string(p[c]) +
                                                          ", not a finite number"));
        }
      }
      if (isEmptyPpmPixel(p)) continue;
      const double length = std::sqrt(p[3] * p[3] + p[4] * p[4] + p[5] * p[5]);
      if (!(std::abs(length - 1.0) <= m_options.normalTolerance)) ++nonUnit;
    }
  }
  m_nonUnitNormals += nonUnit;
  return nonUnit;
}

// --- PpmWriter -----------------------------------------------------------------------------------

PpmWriter::PpmWriter(std::filesystem::path path, int width, int height)
    : m_path(std::move(path)), m_width(width), m_height(height) {
  for (const auto& [name, value] : {std::pair{"width", width}, std::pair{"height", height}}) {
    if (value < 1 || value > kPpmMaxSide) {
      throw InvalidInputError(fileMessage(m_path, std::string(name) + " " + std::to_string(value) + " is outside [1, " +
                                                      std::to_string(kPpmMaxSide) + "]"));
    }
  }
  m_file = std::make_unique<AtomicFile>(m_path);
  m_file->write("width: " + std::to_string(width) + "\nheight: " + std::to_string(height) +
                "\ndim: 6\nordered: true\ntype: double\nversion: 1\n<>\n");
}

PpmWriter::~PpmWriter() = default;

void PpmWriter::writeRow(int y, const double* xyzn) {
  if (!m_file) throw InvalidInputError(fileMessage(m_path, "writeRow after commit"));
  if (y != m_nextRow) {
    throw InvalidInputError(fileMessage(m_path, "row " + std::to_string(y) + " written out of order, expected row " +
                                                    std::to_string(m_nextRow) + " of " + std::to_string(m_height)));
  }
  const std::size_t values = std::size_t(m_width) * kPpmValuesPerPixel;
  for (std::size_t i = 0; i < values; ++i) {
    if (!std::isfinite(xyzn[i])) {
      throw InvalidInputError(fileMessage(m_path, "pixel (" + std::to_string(i / kPpmValuesPerPixel) + ", " +
                                                      std::to_string(y) +
                                                      "): " + kComponentNames[i % kPpmValuesPerPixel] + " is " +
                                                      std::to_string(xyzn[i]) + ", not a finite number"));
    }
  }
  m_file->write(xyzn, values * sizeof(double));
  ++m_nextRow;
}

void PpmWriter::commit() {
  if (!m_file) throw InvalidInputError(fileMessage(m_path, "commit called twice"));
  if (m_nextRow != m_height) {
    throw InvalidInputError(
        fileMessage(m_path, "commit after " + std::to_string(m_nextRow) + " of " + std::to_string(m_height) + " rows"));
  }
  m_file->commit();
  m_file.reset();
}

// --- Whole maps ----------------------------------------------------------------------------------

PerPixelMap readPpm(const std::filesystem::path& path, const PpmReadOptions& options) {
  PpmReader reader(path, options);
  const std::uint64_t bytes = std::uint64_t(reader.width()) * std::uint64_t(reader.height()) * kBytesPerPixel;
  if (bytes > options.maxBytes) {
    throw OutOfMemoryError(
        fileMessage(path, std::to_string(reader.width()) + " x " + std::to_string(reader.height()) + " pixels (" +
                              std::to_string(bytes) + " bytes) exceed the in-memory limit of " +
                              std::to_string(options.maxBytes) + " bytes; stream it with PpmReader"));
  }
  PerPixelMap map;
  map.width = reader.width();
  map.height = reader.height();
  map.values.resize(std::size_t(bytes / sizeof(double)));
  map.nonUnitNormals = reader.readRows(0, reader.height(), map.values.data());
  return map;
}

void writePpm(const std::filesystem::path& path, const PerPixelMap& map) {
  const std::uint64_t expected =
      std::uint64_t(std::max(map.width, 0)) * std::uint64_t(std::max(map.height, 0)) * kPpmValuesPerPixel;
  PpmWriter writer(path, map.width, map.height);
  if (map.values.size() != expected) {
    throw InvalidInputError(fileMessage(
        path, "the map holds " + std::to_string(map.values.size()) + " values, expected " + std::to_string(expected) +
                  " for " + std::to_string(map.width) + " x " + std::to_string(map.height) + " pixels"));
  }
  const std::size_t row = std::size_t(map.width) * kPpmValuesPerPixel;
  for (int y = 0; y < map.height; ++y) writer.writeRow(y, map.values.data() + std::size_t(y) * row);
  writer.commit();
}

}  // namespace unfurl::texture

namespace unfurl::texture {

void exportPpm(const std::filesystem::path& path, const segment::Mesh& mesh, const flatten::UvMap& map, double scale,
               const Progress& progress) {
  const RasterGrid grid = makeRasterGrid(map, scale, 256);
  const UvRasterizer rasterizer(mesh, map, grid);
  PpmWriter writer(path, grid.width, grid.height);
  std::vector<double> band;
  TileGeometry tile;
  for (int ty = 0; ty < grid.tilesY(); ++ty) {
    progress.report(double(ty) / double(grid.tilesY()), "ppm");
    const PixelRect first = grid.tile(0, ty);
    band.assign(std::size_t(grid.width) * std::size_t(first.height) * 6, 0.0);
    for (int tx = 0; tx < grid.tilesX(); ++tx) {
      rasterizer.rasterizeTile(tx, ty, tile);
      for (int y = 0; y < tile.rect.height; ++y) {
        for (int x = 0; x < tile.rect.width; ++x) {
          const std::size_t i = tile.index(x, y);
          if (tile.face[i] < 0) continue;
          double* out = band.data() + (std::size_t(y) * std::size_t(grid.width) + std::size_t(tile.rect.x0 + x)) * 6;
          const Vec3d p = tile.point[i], n = tile.normal[i];
          out[0] = p.x;
          out[1] = p.y;
          out[2] = p.z;
          out[3] = n.x;
          out[4] = n.y;
          out[5] = n.z;
        }
      }
    }
    for (int y = 0; y < first.height; ++y) {
      writer.writeRow(first.y0 + y, band.data() + std::size_t(y) * std::size_t(grid.width) * 6);
    }
  }
  writer.commit();
  progress.report(1.0, "ppm");
}

}  // namespace unfurl::texture
