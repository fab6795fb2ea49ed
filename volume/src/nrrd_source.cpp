// NRRD (NRRD0001..NRRD0005): .nrrd with attached data after the header's first blank line, or a
// header (.nhdr, or .nrrd with "data file") naming a detached data file relative to its folder.
// Encodings raw, gzip and ascii; little or big endian; line skip and byte skip; the voxel size from
// "spacings" or the lengths of the "space directions" vectors (µm unless "space units" says
// otherwise). The samples are streamed slice by slice by RawSliceReader.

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

/// A header with more lines than this is not a NRRD header (binary data without a blank line).
constexpr std::size_t kMaxHeaderLines = 100000;

struct Field {
  std::string value;
  std::size_t line = 0;
};

struct Header {
  fs::path path;
  std::map<std::string, Field> fields;  // keys lower-case with single spaces
  bool attached = false;                // a blank line ended the header
  std::uint64_t attachedOffset = 0;     // the byte after the blank line

  const Field* find(std::string_view key) const {
    const auto it = fields.find(std::string(key));
    return it == fields.end() ? nullptr : &it->second;
  }
  const Field* find(std::string_view key, std::string_view alias) const {
    const Field* f = find(key);
    return f ? f : find(alias);
  }
  [[noreturn]] void fail(const Field& field, const std::string& what) const {
    throw InvalidInputError(lineMessage(path, field.line, what));
  }
};

/// Lower-case, runs of white space collapsed to one space.
std::string normalizeWords(std::string_view text) {
  std::string out;
  std::string_view rest = text;
  for (std::string_view token = nextToken(rest); !token.empty(); token = nextToken(rest)) {
    if (!out.empty()) out += ' ';
    out += lowerAscii(token);
  }
  return out;
}

Header readHeader(const fs::path& path) {
  Header header;
  header.path = path;
  StreamReader in(path, std::size_t(1) << 16);
  std::string_view line;
  if (!in.nextLine(line)) throw InvalidInputError(fileMessage(path, "empty file, not a NRRD file"));
  const std::string_view magic = trimSpaces(line);
  if (magic.size() != 8 || magic.substr(0, 7) != "NRRD000" || magic[7] < '1' || magic[7] > '5') {
    throw InvalidInputError(fileMessage(
        path, "not a NRRD file: the first line is " + quoteToken(magic) + ", expected NRRD0001 to NRRD0005"));
  }
  while (in.nextHeaderLine(line)) {
    if (in.lineNumber() > kMaxHeaderLines) {
      throw InvalidInputError(fileMessage(path, "header longer than " + std::to_string(kMaxHeaderLines) +
                                                    " lines without the blank line that ends it"));
    }
    const std::string_view text = trimSpaces(line);
    if (text.empty()) {
      header.attached = true;
      header.attachedOffset = in.offset();
      break;
    }
    if (text.front() == '#') continue;
    const std::size_t colon = text.find(':');
    if (colon == std::string_view::npos) {
      in.failAtLine("expected a field \"name: value\", a \"key:=value\" pair or a # comment, got " + quoteToken(text));
    }
    if (colon + 1 < text.size() && text[colon + 1] == '=') continue;  // key:=value pairs carry no layout
    const std::string key = normalizeWords(text.substr(0, colon));
    const std::string value(trimSpaces(text.substr(colon + 1)));
    const auto [it, inserted] = header.fields.emplace(key, Field{value, in.lineNumber()});
    if (!inserted) {
      in.failAtLine("field \"" + key + "\" given twice (first on line " + std::to_string(it->second.line) + ")");
    }
    // "data file: LIST" is the header's last field: the lines after it name the data files.
    if ((key == "data file" || key == "datafile") && (value == "LIST" || value.substr(0, 5) == "LIST ")) break;
  }
  return header;
}

const Field& required(const Header& header, std::string_view key, std::string_view what) {
  const Field* f = header.find(key);
  if (!f)
    throw InvalidInputError(
        fileMessage(header.path, "no \"" + std::string(key) + "\" field (" + std::string(what) + ")"));
  return *f;
}

std::int64_t parseInteger(const Header& header, const Field& field, std::string_view name, std::int64_t minimum) {
  std::int64_t value = 0;
  if (!parseNumber(trimSpaces(field.value), value) || value < minimum) {
    header.fail(field, std::string(name) + " is " + quoteToken(field.value) +
                           ", expected an integer >= " + std::to_string(minimum));
  }
  return value;
}

struct TypeSpelling {
  const char* name;
  std::optional<SampleType> type;  // nullopt: known to NRRD, not read by unfurl
};

std::optional<TypeSpelling> lookUpType(const std::string& words) {
  static const std::map<std::string, TypeSpelling> kTypes = [] {
    std::map<std::string, TypeSpelling> m;
    const auto add = [&](std::initializer_list<const char*> names, TypeSpelling t) {
      for (const char* n : names) m.emplace(n, t);
    };
    add({"signed char", "int8", "int8_t"}, {"int8", SampleType::Int8});
    add({"uchar", "unsigned char", "uint8", "uint8_t"}, {"uint8", SampleType::UInt8});
    add({"short", "short int", "signed short", "signed short int", "int16", "int16_t"}, {"int16", SampleType::Int16});
    add({"ushort", "unsigned short", "unsigned short int", "uint16", "uint16_t"}, {"uint16", SampleType::UInt16});
    add({"int", "signed int", "int32", "int32_t"}, {"int32", SampleType::Int32});
    add({"uint", "unsigned int", "uint32", "uint32_t"}, {"uint32", SampleType::UInt32});
    add({"longlong", "long long", "long long int", "signed long long", "signed long long int", "int64", "int64_t"},
        {"int64", std::nullopt});
    add({"ulonglong", "unsigned long long", "unsigned long long int", "uint64", "uint64_t"}, {"uint64", std::nullopt});
    add({"float"}, {"float32", SampleType::Float32});
    add({"double"}, {"float64", SampleType::Float64});
    add({"block"}, {"block", std::nullopt});
    return m;
  }();
  const auto it = kTypes.find(words);
  if (it == kTypes.end()) return std::nullopt;
  return it->second;
}

/// µm per unit for a length unit name; nullopt if unknown.
std::optional<double> micronsPer(std::string_view unit) {
  const std::string u = lowerAscii(unit);
  if (u == "mm" || u == "millimeter" || u == "millimeters" || u == "millimetre" || u == "millimetres") return 1000.0;
  if (u == "um" || u == "µm" || u == "micron" || u == "microns" || u == "micrometer" || u == "micrometers" ||
      u == "micrometre" || u == "micrometres")
    return 1.0;
  if (u == "nm" || u == "nanometer" || u == "nanometers") return 1e-3;
  if (u == "cm" || u == "centimeter" || u == "centimeters") return 1e4;
  if (u == "m" || u == "meter" || u == "meters" || u == "metre" || u == "metres") return 1e6;
  return std::nullopt;
}

/// The quoted strings of a "space units" / "units" value ("mm" "mm" "mm"), or its words if unquoted.
std::vector<std::string> quotedStrings(std::string_view value) {
  std::vector<std::string> out;
  std::size_t pos = 0;
  while ((pos = value.find('"', pos)) != std::string_view::npos) {
    const std::size_t end = value.find('"', pos + 1);
    if (end == std::string_view::npos) break;
    out.emplace_back(value.substr(pos + 1, end - pos - 1));
    pos = end + 1;
  }
  if (out.empty()) {  // unquoted (not the spec's form, but written by some tools)
    std::string_view rest = value;
    for (std::string_view token = nextToken(rest); !token.empty(); token = nextToken(rest)) out.emplace_back(token);
  }
  return out;
}

/// Per-axis lengths from "space directions": "(1,0,0) (0,1,0) (0,0,1)" or "none" for an axis.
std::vector<std::optional<double>> directionLengths(const Header& header, const Field& field) {
  std::vector<std::optional<double>> lengths;
  std::string_view rest = field.value;
  while (!(rest = trimSpaces(rest)).empty()) {
    if (rest.substr(0, 4) == "none") {
      lengths.push_back(std::nullopt);
      rest.remove_prefix(4);
      continue;
    }
    if (rest.front() != '(')
      header.fail(field, "space directions: expected \"(x,y,z)\" or none, got " + quoteToken(rest));
    const std::size_t close = rest.find(')');
    if (close == std::string_view::npos) header.fail(field, "space directions: unclosed \"(\"");
    std::string_view inside = rest.substr(1, close - 1);
    double sum = 0.0;
    int count = 0;
    while (!inside.empty()) {
      const std::size_t comma = inside.find(',');
      const std::string_view part = trimSpaces(inside.substr(0, comma));
      double v = 0.0;
      if (!parseNumber(part, v)) header.fail(field, "space directions: " + quoteToken(part) + " is not a number");
      sum += v * v;
      ++count;
      inside = comma == std::string_view::npos ? std::string_view() : inside.substr(comma + 1);
    }
    if (count == 0) header.fail(field, "space directions: empty vector \"()\"");
    lengths.push_back(std::sqrt(sum));
    rest.remove_prefix(close + 1);
  }
  return lengths;
}

/// Sets info.voxelSizeUm from spacings / space directions and the units, when the header says.
void readVoxelSize(const Header& header, int dimension, SliceSourceInfo& info) {
  std::vector<std::optional<double>> lengths;
  const Field* directions = header.find("space directions");
  const Field* spacings = header.find("spacings");
  if (directions) {
    lengths = directionLengths(header, *directions);
  } else if (spacings) {
    std::string_view rest = spacings->value;
    for (std::string_view token = nextToken(rest); !token.empty(); token = nextToken(rest)) {
      double v = 0.0;
      if (!parseNumber(token, v)) header.fail(*spacings, "spacings: " + quoteToken(token) + " is not a number");
      lengths.push_back(std::isfinite(v) ? std::optional<double>(std::fabs(v)) : std::nullopt);
    }
  } else {
    return;
  }
  const Field& source = directions ? *directions : *spacings;
  if (int(lengths.size()) != dimension) {
    header.fail(source, (directions ? "space directions has " : "spacings has ") + std::to_string(lengths.size()) +
                            " entries, but the dimension is " + std::to_string(dimension));
  }
  if (dimension == 4) lengths.erase(lengths.begin());  // the leading axis of size 1
  for (const auto& l : lengths)
    if (!l || !(*l > 0.0)) return;  // not every spatial axis has a size: say nothing

  double scale = 1.0;
  const Field* units = header.find("space units");
  if (!units) units = header.find("units");
  if (units) {
    std::vector<std::string> names = quotedStrings(units->value);
    if (units == header.find("units") && int(names.size()) == dimension && dimension == 4) names.erase(names.begin());
    for (const std::string& name : names) {
      if (name.empty() || name == "???" || name == "none") continue;
      if (const auto microns = micronsPer(name)) {
        scale = *microns;
      } else {
        info.warnings.push_back(
            lineMessage(header.path, units->line, "unknown length unit " + quoteToken(name) + ": assuming µm"));
      }
      break;
    }
  }
  const double x = *lengths[0] * scale, y = *lengths[1] * scale, z = *lengths[2] * scale;
  info.voxelSizeUm = x;
  const auto differs = [](double a, double b) { return std::fabs(a - b) > 1e-6 * std::max(a, b); };
  if (differs(x, y) || differs(x, z)) {
    info.warnings.push_back(lineMessage(header.path, source.line,
                                        "anisotropic voxels (" + std::to_string(x) + " x " + std::to_string(y) + " x " +
                                            std::to_string(z) + " µm): using " + std::to_string(x) +
                                            " µm, the size along x"));
  }
}

}  // namespace

std::unique_ptr<SliceSource> openNrrdSource(const std::filesystem::path& path) {
  const Header header = readHeader(path);

  const Field& dimensionField = required(header, "dimension", "3 for a volume");
  const std::int64_t dimension = parseInteger(header, dimensionField, "dimension", 1);
  if (dimension != 3 && dimension != 4) {
    header.fail(dimensionField,
                "dimension " + std::to_string(dimension) + "; need 3 (a volume) or 4 with a leading axis of size 1");
  }
  const Field& sizesField = required(header, "sizes", "the size along each axis");
  std::vector<std::uint64_t> sizes;
  {
    std::string_view rest = sizesField.value;
    for (std::string_view token = nextToken(rest); !token.empty(); token = nextToken(rest)) {
      std::uint64_t v = 0;
      if (!parseNumber(token, v)) header.fail(sizesField, "sizes: " + quoteToken(token) + " is not a positive integer");
      sizes.push_back(v);
    }
  }
  if (std::int64_t(sizes.size()) != dimension) {
    header.fail(sizesField, "sizes has " + std::to_string(sizes.size()) + " entries, but the dimension is " +
                                std::to_string(dimension));
  }
  if (dimension == 4) {
    if (sizes[0] != 1) {
      header.fail(sizesField, "4 axes with sizes " + sizesField.value +
                                  ": only a leading axis of size 1 is accepted (one value per voxel)");
    }
    sizes.erase(sizes.begin());
  }
  checkVolumeSize(path, sizes[0], sizes[1], sizes[2]);

  const Field& typeField = required(header, "type", "the sample type, e.g. ushort");
  const std::optional<TypeSpelling> spelling = lookUpType(normalizeWords(typeField.value));
  if (!spelling) header.fail(typeField, "unknown type " + quoteToken(typeField.value));
  if (!spelling->type) {
    header.fail(typeField, "type " + quoteToken(typeField.value) + " (" + spelling->name +
                               ") is not supported (unfurl reads 8, 16 and 32-bit integers, float and double)");
  }
  const SampleType type = *spelling->type;

  const Field& encodingField = required(header, "encoding", "raw, gzip or ascii");
  const std::string encodingName = normalizeWords(encodingField.value);
  DataEncoding encoding = DataEncoding::Raw;
  if (encodingName == "raw") {
    encoding = DataEncoding::Raw;
  } else if (encodingName == "gzip" || encodingName == "gz") {
    encoding = DataEncoding::Zlib;
  } else if (encodingName == "ascii" || encodingName == "text" || encodingName == "txt") {
    encoding = DataEncoding::Ascii;
  } else {
    header.fail(encodingField, "unknown encoding '" + encodingField.value + "' (unfurl reads raw, gzip, ascii)");
  }

  bool bigEndian = false;
  if (const Field* endian = header.find("endian")) {
    const std::string e = normalizeWords(endian->value);
    if (e != "little" && e != "big")
      header.fail(*endian, "endian is " + quoteToken(endian->value) + ", expected little or big");
    bigEndian = e == "big";
  } else if (sampleBytes(type) > 1 && encoding != DataEncoding::Ascii) {
    throw InvalidInputError(fileMessage(
        path, std::string("no \"endian\" field: needed for ") + sampleTypeName(type) + " data (little or big)"));
  }

  std::uint64_t lineSkip = 0;
  if (const Field* f = header.find("line skip", "lineskip"))
    lineSkip = std::uint64_t(parseInteger(header, *f, "line skip", 0));
  std::int64_t byteSkip = 0;
  const Field* byteSkipField = header.find("byte skip", "byteskip");
  if (byteSkipField) {
    byteSkip = parseInteger(header, *byteSkipField, "byte skip", -1);
    if (byteSkip == -1 && encoding != DataEncoding::Raw) {
      header.fail(*byteSkipField,
                  "byte skip -1 (data at the end of the file) needs raw encoding, not " + encodingField.value);
    }
  }

  RawLayout layout;
  layout.headerPath = path;
  if (const Field* dataFile = header.find("data file", "datafile")) {
    if (namesSeveralFiles(dataFile->value)) {
      header.fail(*dataFile, "data file " + quoteToken(dataFile->value) +
                                 " names several files (LIST or a numbered pattern); unfurl reads one data file: "
                                 "concatenate the slices into one file");
    }
    if (dataFile->value.empty()) header.fail(*dataFile, "empty data file name");
    const fs::path named(dataFile->value);
    layout.dataPath = named.is_absolute() ? named : path.parent_path() / named;
    layout.offset = 0;
  } else if (header.attached) {
    layout.dataPath = path;
    layout.offset = header.attachedOffset;
  } else {
    throw InvalidInputError(fileMessage(
        path, "no data: the header has no \"data file\" field and no blank line followed by attached data"));
  }
  requireDataFile(layout.dataPath, path);
  layout.encoding = encoding;
  layout.type = type;
  layout.bigEndian = bigEndian;
  layout.width = int(sizes[0]);
  layout.height = int(sizes[1]);
  layout.depth = int(sizes[2]);
  if (byteSkip == -1) {
    layout.dataAtEnd = true;
  } else {
    layout.offset = skipLines(layout.dataPath, layout.offset, lineSkip);
    if (encoding == DataEncoding::Zlib) {
      layout.skipDecoded = std::uint64_t(byteSkip);
    } else {
      layout.offset += std::uint64_t(byteSkip);
    }
  }

  SliceSourceInfo info;
  info.path = path;
  info.format = "nrrd";
  setSampleType(info, type);
  readVoxelSize(header, int(dimension), info);
  return makeRawSource(std::move(info), std::move(layout));
}

}  // namespace unfurl::volume::detail
