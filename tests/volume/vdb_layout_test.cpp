// The .vdb layout check: every file OpenVDB writes passes it, every truncation and every declared
// size the file does not hold is refused before OpenVDB reads anything.

#include "vdb_layout.hpp"

#include <gtest/gtest.h>
#include <openvdb/io/File.h>
#include <openvdb/openvdb.h>

#include <cstring>
#include <string>

#include "test_support.hpp"
#include "unfurl/core/error.hpp"
#include "unfurl/volume/volume.hpp"

namespace unfurl::volume::detail {
namespace {

using test::expectError;

/// Every layout check openVolume runs, for every scalar grid, with and without the leaf data.
void checkAll(const std::filesystem::path& path) {
  for (const VdbGridLayout& grid : checkVdbHeaders(path)) {
    if (!isScalarTree(grid) || !grid.instanceParent.empty()) continue;
    checkVdbTree(path, grid, false);
    checkVdbTree(path, grid, true);
  }
}

/// A float grid with voxels in three root children, inactive voxels of two values (mask
/// compression's metadata cases), a root tile and an internal tile.
template <typename GridT>
typename GridT::Ptr sampleGrid(const std::string& name) {
  openvdb::initialize();
  using ValueT = typename GridT::ValueType;
  auto grid = GridT::create(ValueT(0));
  grid->setName(name);
  grid->setGridClass(openvdb::GRID_FOG_VOLUME);
  auto acc = grid->getAccessor();
  for (int i = 0; i < 40; ++i) acc.setValue(openvdb::Coord(i, 2 * i, i % 7), ValueT(0.5 * i));
  acc.setValue(openvdb::Coord(5000, 17, -9000), ValueT(3));
  acc.setValueOff(openvdb::Coord(5001, 17, -9000), ValueT(7));
  acc.setValueOff(openvdb::Coord(5002, 17, -9000), ValueT(-2));
  acc.setValue(openvdb::Coord(-300, 9000, 12), ValueT(1));
  grid->fill(openvdb::CoordBBox(openvdb::Coord(-8192, 0, 0), openvdb::Coord(-4097, 4095, 4095)), ValueT(2), true);
  grid->fill(openvdb::CoordBBox(openvdb::Coord(128, 0, 0), openvdb::Coord(255, 127, 127)), ValueT(4), true);
  return grid;
}

std::filesystem::path writeSample(const std::filesystem::path& dir, std::uint32_t compression, bool half,
                                  const std::string& name = "sample.vdb") {
  auto f = sampleGrid<openvdb::FloatGrid>("density");
  f->setSaveFloatAsHalf(half);
  auto d = sampleGrid<openvdb::DoubleGrid>("doubles");
  d->setSaveFloatAsHalf(half);
  auto v = openvdb::Vec3SGrid::create();
  v->setName("velocity");
  v->getAccessor().setValue(openvdb::Coord(1, 2, 3), openvdb::Vec3s(1, 2, 3));
  auto instance = f->copyGrid();  // shares the tree: written as an instance
  instance->setName("density_copy");
  openvdb::io::File file((dir / name).string());
  file.setCompression(compression);
  file.write({f, d, v, instance});
  return dir / name;
}

/// The offset of the first occurrence of `needle` in `bytes`.
std::size_t find(const std::string& bytes, const std::string& needle) {
  const std::size_t at = bytes.find(needle);
  EXPECT_NE(at, std::string::npos) << needle;
  return at;
}

template <typename T>
std::string patched(std::string bytes, std::size_t at, T value) {
  std::memcpy(bytes.data() + at, &value, sizeof value);
  return bytes;
}

TEST(VdbLayout, AcceptsWhatOpenVdbWritesWithEveryCompressionAndHalfStorage) {
  test::TempDir dir;
  constexpr std::uint32_t zip = openvdb::io::COMPRESS_ZIP, blosc = openvdb::io::COMPRESS_BLOSC,
                          mask = openvdb::io::COMPRESS_ACTIVE_MASK;
  for (const std::uint32_t compression : {0u, zip, blosc, mask, zip | mask, blosc | mask}) {
    for (const bool half : {false, true}) {
      SCOPED_TRACE("compression " + std::to_string(compression) + (half ? ", half" : ""));
      const auto path = writeSample(dir.path(), compression, half);
      const auto grids = checkVdbHeaders(path);
      ASSERT_EQ(grids.size(), 4u);
      EXPECT_EQ(grids[0].name, "density");
      EXPECT_EQ(grids[0].treeType, "Tree_float_5_4_3");
      EXPECT_EQ(grids[0].half, half);
      // (Debian's OpenVDB writes zip-requested grids uncompressed: it prefers blosc, or none.)
      EXPECT_EQ(grids[0].compression & ~zip, compression & ~zip);
      EXPECT_EQ(grids[1].treeType, "Tree_double_5_4_3");
      EXPECT_FALSE(isScalarTree(grids[2]));
      EXPECT_EQ(grids[3].instanceParent, grids[0].uniqueName);
      EXPECT_NO_THROW(checkAll(path));
      // And OpenVDB reads the same bytes back, through openVolume's checks.
      OpenOptions full;
      full.delayedLoad = false;
      full.gridName = "doubles";
      EXPECT_EQ(openVolume(path, full).voxel(5000, 17, -9000), 3.0f);
      OpenOptions instance;
      instance.gridName = "density_copy";
      EXPECT_EQ(openVolume(path, instance).voxel(-5000, 1, 1), 2.0f);
    }
  }
}

TEST(VdbLayout, RefusesEveryTruncation) {
  test::TempDir dir;
  const std::string bytes =
      test::readFile(writeSample(dir.path(), openvdb::io::COMPRESS_BLOSC | openvdb::io::COMPRESS_ACTIVE_MASK, false));
  const auto cut = dir / "cut.vdb";
  for (std::size_t size = 0; size < bytes.size(); size += 1 + size / 64) {
    test::writeFile(cut, std::string_view(bytes).substr(0, size));
    try {
      checkAll(cut);
      ADD_FAILURE() << "a file cut to " << size << " of " << bytes.size() << " bytes was accepted";
    } catch (const Error& e) {
      EXPECT_EQ(e.status(), Status::InvalidInput) << size << ": " << e.what();
      EXPECT_NE(std::string(e.what()).find("cut.vdb"), std::string::npos) << e.what();
    }
  }
}

TEST(VdbLayout, RefusesDeclaredSizesTheFileDoesNotHold) {
  test::TempDir dir;
  const auto path = writeSample(dir.path(), openvdb::io::COMPRESS_BLOSC, false);
  const std::string bytes = test::readFile(path);
  const VdbGridLayout grid = checkVdbHeaders(path).front();
  const auto bad = dir / "bad.vdb";
  const auto expectRefused = [&](const std::string& file, std::initializer_list<std::string> parts) {
    test::writeFile(bad, file);
    expectError([&] { checkAll(bad); }, Status::InvalidInput, parts);
  };

  // A metadata string of 2 GB (OpenVDB would allocate it): the first grid metadata name's length.
  const std::size_t className = find(bytes.substr(grid.gridPos), "class") + std::size_t(grid.gridPos);
  expectRefused(patched(bytes, className - 4, std::uint32_t(0x7fffffff)),
                {"bad.vdb", "grid 'density'", "a metadata name: 2147483647 bytes, past the end"});
  // A string metadata value larger than the grid.
  expectRefused(patched(bytes, find(bytes, "fog volume") - 4, std::uint32_t(1) << 30),
                {"metadata 'class'", "1073741824 bytes"});
  // A fixed-size metadata value declaring another size.
  expectRefused(patched(bytes, find(bytes, "vec3i") + 5, std::uint32_t(4)), {"of type vec3i declares 4 bytes"});
  // 10⁹ root children (OpenVDB would allocate one node each from an ended stream).
  expectRefused(patched(bytes, std::size_t(grid.topologyPos) + 12, std::uint32_t(1000000000)),
                {"grid 'density'", "past the end of the grid's topology"});
  // A tree of two buffers (OpenVDB warns on stderr and goes on).
  expectRefused(patched(bytes, std::size_t(grid.topologyPos), std::int32_t(2)), {"a tree of 2 buffers"});
  // An unaligned root child (the first one, after the root's tiles of 12 + 4 + 1 bytes each).
  std::uint32_t tiles = 0;
  std::memcpy(&tiles, bytes.data() + grid.topologyPos + 8, 4);
  EXPECT_GE(tiles, 1u);
  expectRefused(patched(bytes, std::size_t(grid.topologyPos) + 16 + 17 * tiles, std::int32_t(1)),
                {"root child 0 at (1, ", "not aligned to 4096"});
  // Grid offsets past the end of the file.
  expectRefused(patched(bytes, std::size_t(grid.gridPos) - 8, std::int64_t(1) << 40), {"out of order or past the end"});
  // The first leaf's blosc chunk (after its 64-byte mask and the metadata byte): a size larger
  // than the file, one shorter than blosc's header, one decompressing to the wrong size.
  const std::size_t chunk = std::size_t(grid.blockPos) + 64 + 1;
  expectRefused(patched(bytes, chunk, std::int64_t(1) << 40),
                {"a leaf's values", "past the end of the grid's leaf data"});
  expectRefused(patched(bytes, chunk, std::int64_t(8)), {"shorter than its 16-byte header"});
  expectRefused(patched(bytes, chunk, std::int64_t(-100)), {"an uncompressed chunk of 100 bytes, expected 2048"});
  expectRefused(patched(bytes, chunk + 8 + 4, std::uint32_t(100)), {"a blosc chunk of 100 bytes, expected 2048"});
  // Delayed-load metadata for more leaves than the topology has.
  const std::size_t delayed = find(bytes.substr(grid.gridPos), "__delayedload") + std::size_t(grid.gridPos);
  expectRefused(patched(bytes, delayed + 13 + 4, std::uint32_t(1000000)), {"delayed-load"});
  // The first leaf's compression metadata byte out of range.
  expectRefused(patched(bytes, std::size_t(grid.blockPos) + 64, std::uint8_t(9)), {"compression metadata 9 (0-6)"});
  // Not a .vdb, or a format OpenVDB 10 does not write.
  expectRefused("not a vdb file at all", {"byte 0: not an OpenVDB file"});
  expectRefused(patched(bytes, 8, std::uint32_t(300)), {"OpenVDB file format 300"});
}

TEST(VdbLayout, OpenVolumeRefusesALyingFileBeforeOpenVdbReadsIt) {
  test::TempDir dir;
  const auto path = writeSample(dir.path(), openvdb::io::COMPRESS_BLOSC, false);
  const std::string bytes = test::readFile(path);
  const VdbGridLayout grid = checkVdbHeaders(path).front();
  test::writeFile(dir / "lying.vdb", patched(bytes, std::size_t(grid.topologyPos) + 12, std::uint32_t(1000000000)));
  for (const bool delayed : {true, false}) {
    OpenOptions options;
    options.delayedLoad = delayed;
    expectError([&] { openVolume(dir / "lying.vdb", options); }, Status::InvalidInput,
                {"lying.vdb", "grid 'density'", "root child"});
  }
  OpenOptions vectors;
  vectors.gridName = "velocity";
  expectError([&] { openVolume(path, vectors); }, Status::InvalidInput,
              {"grid 'velocity' is a Tree_vec3s_5_4_3 grid", "scalar float or double"});
}

}  // namespace
}  // namespace unfurl::volume::detail
