// MetaImage: "Key = Value" header lines (.mhd with a separate data file, or .mha / LOCAL with the
// data right after the header). ElementDataFile is the last key; what follows it is data. Raw,
// zlib-compressed (CompressedData = True) or ASCII (BinaryData = False) samples, either byte order.
// The voxel size comes from ElementSpacing (µm assumed). The samples are streamed slice by slice by
// RawSliceReader.

#include <cmath>
#include <map>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "raw_reader.hpp"
#include "slice_source.hpp"
#include "unfurl/core/error.hpp"
#include "unfurl/core/stream_reader.hpp"

namespace unfurl::volume::detail {
namespace {

namespace fs = std::filesystem;

/// A header with more lines than this before ElementDataFile is not a MetaImage header.
constexpr std::size_t kMaxHeaderLines = 10000;

struct Field {
  std::string key;  // as written
  std::string value;
  std::size_t line = 0;
};

struct Header {
  fs::path path;
  std::map<std::string, Field> fields;  // by lower-case key
  std::uint64_t dataOffset = 0;         // the byte after the ElementDataFile line

  const Field* find(std::string_view lowerKey) const {
    const auto it = fields.find(std::string(lowerKey));
    return it == fields.end() ? nullptr : &it->second;
  }
  [[noreturn]] void fail(const Field& field, const std::string& what) const {
    throw InvalidInputError(lineMessage(path, field.line, field.key + ": " + what));
  }
  bool boolean(std::string_view lowerKey, bool fallback) const {
    const Field* f = find(lowerKey);
    if (!f) return fallback;
    const std::string v = lowerAscii(f->value);
    if (v == "true" || v == "1") return true;
    if (v == "false" || v == "0") return false;
    fail(*f, quoteToken(f->value) + " is not True or False");
  }
};

Header readHeader(const fs::path& path) {
  Header header;
  header.path = path;
  StreamReader in(path, std::size_t(1) << 16);
  std::string_view line;
  bool sawDataFile = false;
  while (in.nextHeaderLine(line)) {
    if (in.lineNumber() > kMaxHeaderLines) {
      throw InvalidInputError(fileMessage(path, "no ElementDataFile in the first " + std::to_string(kMaxHeaderLines) +
                                                    " lines: not a MetaImage header"));
    }
    const std::string_view text = trimSpaces(line);
    if (text.empty()) continue;
    const std::size_t equals = text.find('=');
    if (equals == std::string_view::npos) {
      in.failAtLine("expected \"Key = Value\", got " + quoteToken(text) +
                    (in.lineNumber() == 1 ? " (not a MetaImage header?)" : ""));
    }
    Field field{std::string(trimSpaces(text.substr(0, equals))), std::string(trimSpaces(text.substr(equals + 1))),
                in.lineNumber()};
    const std::string key = lowerAscii(field.key);
    if (key.empty()) in.failAtLine("empty key before \"=\"");
    const auto [it, inserted] = header.fields.emplace(key, field);
    if (!inserted) {
      in.failAtLine("key " + field.key + " given twice (first on line " + std::to_string(it->second.line) + ")");
    }
    if (key == "elementdatafile") {
      header.dataOffset = in.offset();
      sawDataFile = true;
      break;
    }
  }
  if (!sawDataFile) {
    throw InvalidInputError(fileMessage(path, header.fields.empty()
                                                  ? "empty header: not a MetaImage file"
                                                  : "no ElementDataFile (the last key of a MetaImage header, naming "
                                                    "the data file or LOCAL)"));
  }
  return header;
}

const Field& required(const Header& header, std::string_view lowerKey, std::string_view name, std::string_view what) {
  const Field* f = header.find(lowerKey);
  if (!f) {
    throw InvalidInputError(fileMessage(header.path, "no " + std::string(name) + " (" + std::string(what) + ")"));
  }
  return *f;
}

template <typename T>
std::vector<T> numbers(const Header& header, const Field& field, std::size_t count, const char* expected) {
  std::vector<T> values;
  std::string_view rest = field.value;
  for (std::string_view token = nextToken(rest); !token.empty(); token = nextToken(rest)) {
    T v{};
    if (!parseNumber(token, v)) header.fail(field, quoteToken(token) + " is not " + expected);
    values.push_back(v);
  }
  if (values.size() != count) {
    header.fail(field, std::to_string(values.size()) + " values, expected " + std::to_string(count));
  }
  return values;
}

std::optional<SampleType> lookUpElementType(const std::string& name) {
  static const std::map<std::string, SampleType> kTypes{
      {"met_char", SampleType::Int8},     {"met_uchar", SampleType::UInt8},    {"met_short", SampleType::Int16},
      {"met_ushort", SampleType::UInt16}, {"met_int", SampleType::Int32},      {"met_uint", SampleType::UInt32},
      {"met_float", SampleType::Float32}, {"met_double", SampleType::Float64},
  };
  const auto it = kTypes.find(lowerAscii(name));
  if (it == kTypes.end()) return std::nullopt;
  return it->second;
}

}  // namespace

std::unique_ptr<SliceSource> openMetaImageSource(const std::filesystem::path& path) {
  const Header header = readHeader(path);

  if (const Field* objectType = header.find("objecttype")) {
    if (lowerAscii(objectType->value) != "image") {
      header.fail(*objectType, quoteToken(objectType->value) + ", expected Image");
    }
  }
  const Field& nDims = required(header, "ndims", "NDims", "3 for a volume");
  std::int64_t dims = 0;
  if (!parseNumber(nDims.value, dims) || dims != 3) {
    header.fail(nDims, quoteToken(nDims.value) + "; need 3 (a volume)");
  }
  const Field& dimSize = required(header, "dimsize", "DimSize", "the size along x, y and z");
  const std::vector<std::uint64_t> sizes = numbers<std::uint64_t>(header, dimSize, 3, "a positive integer");
  checkVolumeSize(path, sizes[0], sizes[1], sizes[2]);

  const Field& elementType = required(header, "elementtype", "ElementType", "e.g. MET_USHORT");
  const std::optional<SampleType> type = lookUpElementType(elementType.value);
  if (!type) {
    header.fail(elementType, "unsupported element type " + quoteToken(elementType.value) +
                                 " (unfurl reads MET_UCHAR, MET_CHAR, MET_USHORT, MET_SHORT, MET_UINT, MET_INT, "
                                 "MET_FLOAT, MET_DOUBLE)");
  }
  if (const Field* channels = header.find("elementnumberofchannels")) {
    std::int64_t n = 0;
    if (!parseNumber(channels->value, n) || n != 1) {
      header.fail(*channels, quoteToken(channels->value) + " channels; need 1 (greyscale)");
    }
  }

  const bool binary = header.boolean("binarydata", true);
  const bool compressed = header.boolean("compresseddata", false);
  bool bigEndian = false;
  if (header.find("binarydatabyteordermsb"))
    bigEndian = header.boolean("binarydatabyteordermsb", false);
  else if (header.find("elementbyteordermsb"))
    bigEndian = header.boolean("elementbyteordermsb", false);

  std::int64_t headerSize = 0;
  const Field* headerSizeField = header.find("headersize");
  if (headerSizeField && (!parseNumber(headerSizeField->value, headerSize) || headerSize < -1)) {
    header.fail(*headerSizeField, quoteToken(headerSizeField->value) + " is not a byte count (or -1)");
  }
  if (headerSize == -1 && (compressed || !binary)) {
    header.fail(*headerSizeField, "-1 (data at the end of the file) needs uncompressed binary data");
  }

  RawLayout layout;
  layout.headerPath = path;
  const Field& dataFile = *header.find("elementdatafile");
  const std::string dataName(dataFile.value);
  if (dataName.empty()) header.fail(dataFile, "empty file name (a data file name or LOCAL)");
  if (lowerAscii(dataName) == "local") {
    layout.dataPath = path;
    layout.offset = header.dataOffset;
  } else if (namesSeveralFiles(dataName)) {
    header.fail(dataFile, quoteToken(dataName) +
                              " names several files (LIST or a numbered pattern); unfurl reads one data file: "
                              "concatenate the slices into one file");
  } else {
    const fs::path named(dataName);
    layout.dataPath = named.is_absolute() ? named : path.parent_path() / named;
  }
  requireDataFile(layout.dataPath, path);
  layout.encoding = !binary ? DataEncoding::Ascii : compressed ? DataEncoding::Zlib : DataEncoding::Raw;
  layout.type = *type;
  layout.bigEndian = bigEndian;
  layout.width = int(sizes[0]);
  layout.height = int(sizes[1]);
  layout.depth = int(sizes[2]);
  if (headerSize == -1) {
    layout.dataAtEnd = true;
  } else {
    layout.offset += std::uint64_t(headerSize);
  }
  if (const Field* f = header.find("compresseddatasize"); f && compressed) {
    std::uint64_t size = 0;
    if (!parseNumber(f->value, size)) header.fail(*f, quoteToken(f->value) + " is not a byte count");
    if (size > 0) layout.compressedBytes = size;
  }

  SliceSourceInfo info;
  info.path = path;
  info.format = "metaimage";
  setSampleType(info, *type);
  const Field* spacing = header.find("elementspacing");
  if (!spacing) spacing = header.find("elementsize");
  if (spacing) {
    const std::vector<double> s = numbers<double>(header, *spacing, 3, "a number");
    if (std::isfinite(s[0]) && s[0] > 0.0 && std::isfinite(s[1]) && s[1] > 0.0 && std::isfinite(s[2]) && s[2] > 0.0) {
      info.voxelSizeUm = s[0];
      const auto differs = [](double a, double b) { return std::fabs(a - b) > 1e-6 * std::max(a, b); };
      if (differs(s[0], s[1]) || differs(s[0], s[2])) {
        info.warnings.push_back(lineMessage(
            path, spacing->line,
            "anisotropic voxels (" + spacing->value + " µm): using " + std::to_string(s[0]) + " µm, the size along x"));
      }
    } else {
      info.warnings.push_back(
          lineMessage(path, spacing->line,
                      "ignored " + spacing->key + " " + quoteToken(spacing->value) + ": sizes must be positive"));
    }
  }
  return makeRawSource(std::move(info), std::move(layout));
}

}  // namespace unfurl::volume::detail
