// The byte layout of an OpenVDB file (formats 222-224), walked as OpenVDB 10's io::File reads it:
// io::Archive::readHeader, MetaMap::readMeta, GridDescriptor::read, File::readGridPartial,
// math::Transform::read, RootNode / InternalNode / LeafNode readTopology and readBuffers,
// io::readCompressedValues, bloscFromStream / unzipFromStream, DelayedLoadMetadata::readValue.
// No OpenVDB header is included: this is plain byte reading (little-endian, as OpenVDB writes on
// every platform unfurl builds for).

#include "vdb_layout.hpp"

#include <array>
#include <bit>
#include <cstring>
#include <fstream>
#include <limits>
#include <optional>
#include <string_view>

#include "unfurl/core/error.hpp"

static_assert(std::endian::native == std::endian::little, "the .vdb layout check reads little-endian fields");

namespace unfurl::volume::detail {

namespace {

namespace fs = std::filesystem;

constexpr std::int64_t kMagic = 0x56444220;  // "VDB " as OpenVDB writes it (an int64)
constexpr std::uint32_t kOldestFormat = 222, kNewestFormat = 224;
constexpr std::uint32_t kCompressZip = 0x1, kCompressActiveMask = 0x2, kCompressBlosc = 0x4;
constexpr std::size_t kBloscHeader = 16;  // BLOSC_MAX_OVERHEAD
constexpr std::uint32_t kLeafValues = 512, kLeafMaskBytes = 64;
constexpr int kChildLog2Dim = 5, kLeafParentLog2Dim = 4;  // the 5-4-3 tree configuration
constexpr char kHalfSuffix[] = "_HalfFloat";
constexpr char kUniqueNameSeparator = '\x1e';  // GridDescriptor's "[N]" suffix marker

/// Sequential reads of one file, each checked against the end of the region being walked.
class Reader {
public:
  explicit Reader(const fs::path& path) : m_path(path), m_in(path, std::ios::binary) {
    std::error_code ec;
    const auto size = fs::file_size(path, ec);
    if (!m_in || ec) throw IoError(fileMessage(path, "cannot open for reading"));
    m_size = std::int64_t(size);
    m_end = m_size;
  }

  std::int64_t size() const { return m_size; }
  std::int64_t pos() const { return m_pos; }
  void setContext(std::string context) { m_context = std::move(context); }
  /// Walks [pos, end) next; `region` names it in messages ("the grid's topology").
  void region(std::int64_t pos, std::int64_t end, std::string region) {
    m_pos = pos;
    m_end = end;
    m_region = std::move(region);
    m_in.seekg(pos);
  }

  [[noreturn]] void fail(std::string_view what) const { failAt(m_pos, what); }
  [[noreturn]] void failAt(std::int64_t offset, std::string_view what) const {
    throw InvalidInputError(byteMessage(m_path, std::uint64_t(offset), m_context + std::string(what)));
  }

  void need(std::uint64_t bytes, std::string_view what) const {
    if (bytes > std::uint64_t(m_end - m_pos)) {
      std::string message(what);
      message += ": ";
      message += std::to_string(bytes);
      message += " bytes, past the end of ";
      message += m_region;
      message += " (byte ";
      message += std::to_string(m_end);
      message += ")";
      fail(message);
    }
  }
  void read(void* dst, std::size_t bytes, std::string_view what) {
    need(bytes, what);
    if (!m_in.read(static_cast<char*>(dst), std::streamsize(bytes))) {
      throw IoError(byteMessage(m_path, std::uint64_t(m_pos), m_context + "read failed"));
    }
    m_pos += std::int64_t(bytes);
  }
  template <typename T>
  T value(std::string_view what) {
    T v;
    read(&v, sizeof v, what);
    return v;
  }
  void skip(std::uint64_t bytes, std::string_view what) {
    need(bytes, what);
    m_pos += std::int64_t(bytes);
    m_in.seekg(m_pos);
  }
  /// io::readString: a uint32 length and the bytes. Strings longer than `keep` are skipped.
  std::string string(std::string_view what, std::size_t keep = 4096) {
    const auto length = value<std::uint32_t>(what);
    if (length > keep) {
      skip(length, what);
      std::string placeholder = "<";
      placeholder += std::to_string(length);
      placeholder += " bytes>";
      return placeholder;
    }
    std::string s(length, '\0');
    read(s.data(), length, what);
    return s;
  }

private:
  fs::path m_path;
  std::ifstream m_in;
  std::int64_t m_size = 0, m_pos = 0, m_end = 0;
  std::string m_context, m_region = "the file";
};

/// Metadata types OpenVDB registers with a fixed size (TypedMetadata<T>::readValue reads
/// sizeof(T) whatever size the file declares, so the declared size must be that).
std::optional<std::uint32_t> fixedMetadataSize(std::string_view type) {
  static constexpr std::pair<std::string_view, std::uint32_t> kSizes[] = {
      {"bool", 1},   {"uint8", 1},  {"half", 2},   {"int32", 4},  {"float", 4},  {"int64", 8},  {"double", 8},
      {"vec2i", 8},  {"vec2s", 8},  {"vec2d", 16}, {"vec3i", 12}, {"vec3s", 12}, {"vec3d", 24}, {"vec4i", 16},
      {"vec4s", 16}, {"vec4d", 32}, {"mat3s", 36}, {"mat3d", 72}, {"mat4s", 64}, {"mat4d", 128}};
  for (const auto& [name, size] : kSizes) {
    if (name == type) return size;
  }
  return std::nullopt;
}

/// A blosc buffer of `bytes` bytes that must decompress to `expected` bytes: its header must lie
/// in it and agree (blosc trusts the header's compressed size when it decompresses). `padded`:
/// io::DelayedLoadMetadata's buffers, which compression::bloscCompress pads to 128 bytes.
void checkBloscBuffer(Reader& in, std::uint64_t bytes, std::uint64_t expected, std::string_view what,
                      bool padded = false) {
  in.need(bytes, what);
  if (bytes < kBloscHeader) {
    in.fail(std::string(what) + ": a blosc chunk of " + std::to_string(bytes) + " bytes, shorter than its " +
            std::to_string(kBloscHeader) + "-byte header");
  }
  std::array<std::uint8_t, kBloscHeader> header;
  const std::int64_t at = in.pos();
  in.read(header.data(), header.size(), what);
  const auto u32 = [&](std::size_t i) {  // blosc's header is little-endian, like the host
    std::uint32_t v;
    std::memcpy(&v, header.data() + i, sizeof v);
    return v;
  };

  constexpr std::uint32_t kPadBytes = 128;  // compression::BLOSC_PAD_BYTES
  if (u32(4) != expected && !(padded && u32(4) == kPadBytes && expected <= kPadBytes)) {
    in.failAt(at, std::string(what) + ": a blosc chunk of " + std::to_string(u32(4)) + " bytes, expected " +
                      std::to_string(expected));
  }
  if (u32(12) > bytes) {
    in.failAt(at, std::string(what) + ": a blosc header declaring " + std::to_string(u32(12)) +
                      " compressed bytes in a chunk of " + std::to_string(bytes));
  }
  in.skip(bytes - kBloscHeader, what);
}

/// DelayedLoadMetadata::readValue: a leaf count, the per-leaf mask bytes and compressed sizes
/// (each raw or blosc-compressed). Returns the leaf count.
std::uint32_t checkDelayedLoadMetadata(Reader& in, std::uint32_t size, std::uint64_t maxLeaves) {
  const std::int64_t end = in.pos() + size;
  const auto count = in.value<std::uint32_t>("the delayed-load leaf count");
  if (count > maxLeaves) {
    in.fail("delayed-load metadata for " + std::to_string(count) + " leaves, more than the grid's " +
            std::to_string(maxLeaves) + " bytes can hold");
  }
  const auto maskBytes = in.value<std::uint32_t>("the delayed-load mask size");
  if (maskBytes > 0) {
    checkBloscBuffer(in, maskBytes, count, "the delayed-load masks", true);
  } else {
    in.skip(count, "the delayed-load masks");
  }
  const auto sizeBytes = in.value<std::uint32_t>("the delayed-load chunk-size size");
  if (sizeBytes == std::numeric_limits<std::uint32_t>::max()) {
    // no compressed sizes stored
  } else if (sizeBytes > 0) {
    checkBloscBuffer(in, sizeBytes, std::uint64_t(count) * 8, "the delayed-load chunk sizes", true);
  } else {
    in.skip(std::uint64_t(count) * 8, "the delayed-load chunk sizes");
  }
  if (in.pos() > end) in.fail("delayed-load metadata longer than its declared " + std::to_string(size) + " bytes");
  in.skip(std::uint64_t(end - in.pos()), "the delayed-load metadata");
  return count;
}

/// MetaMap::readMeta. Returns the leaf count of a delayed-load entry, if there is one.
std::optional<std::uint32_t> checkMetaMap(Reader& in, std::uint64_t maxLeaves) {
  std::optional<std::uint32_t> delayedLoadLeaves;
  const auto count = in.value<std::uint32_t>("the metadata count");
  for (std::uint32_t i = 0; i < count; ++i) {
    const std::string name = in.string("a metadata name");
    const std::string what = "metadata '" + name + "'";
    const std::string type = in.string("the type of " + what);
    const auto size = in.value<std::uint32_t>("the size of " + what);
    in.need(size, what);
    if (type == "__delayedload") {
      if (size > 0) delayedLoadLeaves = checkDelayedLoadMetadata(in, size, maxLeaves);
    } else if (const auto fixed = fixedMetadataSize(type)) {
      if (size != *fixed) {
        in.fail(what + " of type " + type + " declares " + std::to_string(size) + " bytes; a " + type + " has " +
                std::to_string(*fixed));
      }
      in.skip(size, what);
    } else {
      in.skip(size, what);  // a string, or a type OpenVDB keeps as unknown bytes
    }
  }
  return delayedLoadLeaves;
}

/// math::Transform::read: the map's type name and its fixed-size data (a frustum holds a
/// second map).
void checkTransform(Reader& in, int depth = 0) {
  const std::string type = in.string("the transform's map type", 64);
  static constexpr std::pair<std::string_view, std::uint32_t> kMapSizes[] = {
      {"AffineMap", 128},       {"UnitaryMap", 128},        {"ScaleMap", 120},
      {"UniformScaleMap", 120}, {"ScaleTranslateMap", 144}, {"UniformScaleTranslateMap", 144},
      {"TranslationMap", 24}};
  for (const auto& [name, size] : kMapSizes) {
    if (name == type) return in.skip(size, "the transform's " + type);
  }
  if (type == "NonlinearFrustumMap" && depth == 0) {
    in.skip(48 + 8 + 8, "the frustum's bounding box, taper and depth");  // BBoxd, two doubles
    return checkTransform(in, depth + 1);
  }
  in.fail("unknown transform map type '" + type + "'");
}

using Coord = std::array<std::int32_t, 3>;

/// A grid's tree of the 5-4-3 configuration, walked node by node.
class TreeWalk {
public:
  TreeWalk(Reader& in, const VdbGridLayout& grid, bool keepLeafCounts)
      : m_in(in),
        m_grid(grid),
        m_valueSize(grid.treeType == "Tree_double_5_4_3" ? 8 : 4),
        m_dataSize(grid.half ? 2 : m_valueSize),
        m_keepLeafCounts(keepLeafCounts) {}

  /// Tree::readTopology / RootNode::readTopology (format >= 213).
  void topology() {
    const std::int64_t countAt = m_in.pos();
    if (const auto buffers = m_in.value<std::int32_t>("the tree's buffer count"); buffers != 1) {
      m_in.failAt(countAt, "a tree of " + std::to_string(buffers) + " buffers (OpenVDB writes 1)");
    }
    m_in.skip(m_valueSize, "the background value");
    const auto tiles = m_in.value<std::uint32_t>("the root's tile count");
    const auto children = m_in.value<std::uint32_t>("the root's child count");
    if (tiles == 0 && children == 0) return;
    m_in.skip(std::uint64_t(tiles) * (12 + m_valueSize + 1), std::to_string(tiles) + " root tiles");
    std::optional<Coord> previous;
    for (std::uint32_t n = 0; n < children; ++n) {
      const std::int64_t at = m_in.pos();
      Coord origin;
      m_in.read(origin.data(), sizeof origin, "a root child's origin");
      const std::int32_t span = 1 << (kChildLog2Dim + kLeafParentLog2Dim + 3);
      if (origin[0] % span != 0 || origin[1] % span != 0 || origin[2] % span != 0) {
        m_in.failAt(at, "root child " + std::to_string(n) + " at (" + std::to_string(origin[0]) + ", " +
                            std::to_string(origin[1]) + ", " + std::to_string(origin[2]) + ") is not aligned to " +
                            std::to_string(span) + " voxels");
      }
      if (previous && !(*previous < origin)) {
        m_in.failAt(at, "root child " + std::to_string(n) +
                            " is not after the one before it (OpenVDB writes them "
                            "in increasing order, each once)");
      }
      previous = origin;
      internalNode(kChildLog2Dim);
    }
  }

  /// RootNode / InternalNode / LeafNode readBuffers: each leaf's value mask and values, in the
  /// topology's order.
  void leafBuffers() {
    for (const std::uint16_t active : m_leafActive) {
      m_in.skip(kLeafMaskBytes, "a leaf's value mask");
      values(kLeafValues, active, "a leaf's values");
    }
  }

  std::uint64_t leaves() const { return m_leaves; }

private:
  /// InternalNode::readTopology (format >= 222): child and value masks, every value, then the
  /// children the child mask names.
  void internalNode(int log2dim) {
    const std::uint32_t count = 1u << (3 * log2dim);
    std::vector<std::uint64_t> childMask(count / 64), valueMask(count / 64);
    m_in.read(childMask.data(), count / 8, "an internal node's child mask");
    m_in.read(valueMask.data(), count / 8, "an internal node's value mask");
    std::uint32_t active = 0;
    for (const auto w : valueMask) active += std::uint32_t(std::popcount(w));
    values(count, active, "an internal node's values");
    for (std::uint32_t word = 0; word < childMask.size(); ++word) {
      for (std::uint64_t bits = childMask[word]; bits != 0; bits &= bits - 1) {
        if (log2dim > kLeafParentLog2Dim) {
          internalNode(log2dim - 1);
        } else {
          std::array<std::uint64_t, kLeafMaskBytes / 8> leafMask;
          m_in.read(leafMask.data(), kLeafMaskBytes, "a leaf's value mask");
          ++m_leaves;
          if (m_keepLeafCounts) {
            std::uint16_t on = 0;
            for (const auto w : leafMask) on += std::uint16_t(std::popcount(w));
            m_leafActive.push_back(on);
          }
        }
      }
    }
  }

  /// io::readCompressedValues of `count` values of which `active` are active.
  void values(std::uint32_t count, std::uint32_t active, const char* what) {
    const std::int64_t at = m_in.pos();
    const auto metadata = m_in.value<std::uint8_t>(what);
    if (metadata > 6)
      m_in.failAt(at, std::string(what) + ": compression metadata " + std::to_string(metadata) + " (0-6)");
    if (metadata == 2 || metadata == 4 || metadata == 5) m_in.skip(m_valueSize, "an inactive value");
    if (metadata == 5) m_in.skip(m_valueSize, "a second inactive value");
    if (metadata >= 3 && metadata <= 5) m_in.skip(count / 8, "a selection mask");
    const std::uint32_t stored = (m_grid.compression & kCompressActiveMask) && metadata != 6 ? active : count;
    if (m_grid.half && stored == 0) return;  // HalfReader reads nothing for no values
    chunk(std::uint64_t(stored) * m_dataSize, what);
  }

  /// io::readData: raw, or a zip / blosc chunk whose int64 size says how it is stored.
  void chunk(std::uint64_t bytes, const char* what) {
    if (!(m_grid.compression & (kCompressZip | kCompressBlosc))) return m_in.skip(bytes, what);
    const std::int64_t at = m_in.pos();
    const auto size = m_in.value<std::int64_t>(what);
    if (size <= 0) {
      if (std::uint64_t(0) - std::uint64_t(size) != bytes) {
        m_in.failAt(at, std::string(what) + ": an uncompressed chunk of " +
                            std::to_string(std::uint64_t(0) - std::uint64_t(size)) + " bytes, expected " +
                            std::to_string(bytes));
      }
      return m_in.skip(bytes, what);
    }
    if (m_grid.compression & kCompressBlosc) return checkBloscBuffer(m_in, std::uint64_t(size), bytes, what);
    m_in.skip(std::uint64_t(size), what);  // zlib's uncompress is bounded by both sizes
  }

  Reader& m_in;
  const VdbGridLayout& m_grid;
  std::uint32_t m_valueSize, m_dataSize;
  bool m_keepLeafCounts;
  std::uint64_t m_leaves = 0;
  std::vector<std::uint16_t> m_leafActive;
};

std::string gridContext(const VdbGridLayout& grid) { return "grid '" + grid.name + "': "; }

}  // namespace

std::vector<VdbGridLayout> checkVdbHeaders(const fs::path& path) {
  Reader in(path);
  if (in.value<std::int64_t>("the magic number") != kMagic)
    in.failAt(0, "not an OpenVDB file (no 'VDB ' magic number)");
  const auto format = in.value<std::uint32_t>("the file format version");
  if (format < kOldestFormat || format > kNewestFormat) {
    in.failAt(8, "OpenVDB file format " + std::to_string(format) + "; unfurl reads formats " +
                     std::to_string(kOldestFormat) + " to " + std::to_string(kNewestFormat) + " (OpenVDB 2.0 to 10)");
  }
  in.skip(8, "the library version");
  if (in.value<std::uint8_t>("the grid-offsets flag") == 0) {
    in.fail("written as a stream without grid offsets; unfurl reads .vdb files written by io::File");
  }
  in.skip(36, "the file's UUID");
  in.setContext("file metadata: ");
  checkMetaMap(in, std::uint64_t(in.size()));
  in.setContext("");
  const auto count = in.value<std::int32_t>("the grid count");
  if (count < 0) in.fail("a negative grid count (" + std::to_string(count) + ")");

  std::vector<VdbGridLayout> grids;
  for (std::int32_t i = 0; i < count; ++i) {
    in.setContext("grid descriptor " + std::to_string(i) + ": ");
    VdbGridLayout grid;
    grid.uniqueName = in.string("the grid's name");
    grid.name = grid.uniqueName.substr(0, grid.uniqueName.find(kUniqueNameSeparator));
    grid.treeType = in.string("the grid's type", 256);
    const std::size_t suffix = sizeof kHalfSuffix - 1;
    if (grid.treeType.size() > suffix && grid.treeType.ends_with(kHalfSuffix)) {
      grid.half = true;
      grid.treeType.resize(grid.treeType.size() - suffix);
    }
    grid.instanceParent = in.string("the grid's instance parent");
    const std::int64_t at = in.pos();
    grid.gridPos = in.value<std::int64_t>("the grid's offset");
    grid.blockPos = in.value<std::int64_t>("the grid's leaf data offset");
    grid.endPos = in.value<std::int64_t>("the grid's end offset");
    if (!grid.instanceParent.empty()) grid.blockPos = grid.endPos;  // an instance has no leaf data (written as 0)
    if (!(in.pos() <= grid.gridPos && grid.gridPos <= grid.blockPos && grid.blockPos <= grid.endPos &&
          grid.endPos <= in.size())) {
      in.failAt(at, "grid offsets " + std::to_string(grid.gridPos) + ", " + std::to_string(grid.blockPos) + ", " +
                        std::to_string(grid.endPos) + " are out of order or past the end of the file (" +
                        std::to_string(in.size()) + " bytes)");
    }
    // File::readGridPartial: compression flags, metadata, transform; the topology follows.
    in.setContext(gridContext(grid));
    in.region(grid.gridPos, grid.blockPos, "the grid's header and topology");
    grid.compression = in.value<std::uint32_t>("the compression flags");
    if (grid.compression & ~(kCompressZip | kCompressActiveMask | kCompressBlosc)) {
      in.failAt(grid.gridPos, "unknown compression flags " + std::to_string(grid.compression));
    }
    grid.delayedLoadLeaves = checkMetaMap(in, std::uint64_t(grid.endPos - grid.gridPos));
    checkTransform(in);
    grid.topologyPos = in.pos();
    in.region(grid.endPos, in.size(), "the file");  // File::readGridDescriptors: the next one is at endPos
    grids.push_back(std::move(grid));
  }
  return grids;
}

bool isScalarTree(const VdbGridLayout& grid) {
  return grid.treeType == "Tree_float_5_4_3" || grid.treeType == "Tree_double_5_4_3";
}

void checkVdbTree(const fs::path& path, const VdbGridLayout& grid, bool leafData) {
  Reader in(path);
  in.setContext(gridContext(grid));
  in.region(grid.topologyPos, grid.blockPos, "the grid's topology");
  TreeWalk walk(in, grid, leafData);
  walk.topology();
  if (grid.delayedLoadLeaves && *grid.delayedLoadLeaves != walk.leaves()) {
    in.failAt(grid.gridPos, "its delayed-load metadata lists " + std::to_string(*grid.delayedLoadLeaves) +
                                " leaves, its topology has " + std::to_string(walk.leaves()));
  }
  if (!leafData) return;
  in.region(grid.blockPos, grid.endPos, "the grid's leaf data");
  walk.leafBuffers();
}

}  // namespace unfurl::volume::detail
