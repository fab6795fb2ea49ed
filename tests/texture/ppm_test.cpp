#include "unfurl/texture/ppm.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <limits>
#include <string>
#include <vector>

#include "test_support.hpp"

namespace {

namespace fs = std::filesystem;
using unfurl::Status;
using unfurl::test::errorOf, unfurl::test::expectError, unfurl::test::readFile, unfurl::test::TempDir,
    unfurl::test::writeFile;
using namespace unfurl::texture;

const std::string kHeader = "width: 4\nheight: 3\ndim: 6\nordered: true\ntype: double\nversion: 1\n<>\n";

/// A known map: position (10x + c, 100y, x·y), normal a unit vector depending on (x, y); pixels
/// with (x + y) % 3 == 0 empty (normal 0, position still set).
PerPixelMap pattern(int width, int height) {
  PerPixelMap map;
  map.width = width;
  map.height = height;
  map.values.resize(std::size_t(width) * height * 6);
  for (int y = 0; y < height; ++y) {
    for (int x = 0; x < width; ++x) {
      double* p = map.pixel(x, y);
      p[0] = 10.0 * x + 0.25;
      p[1] = 100.0 * y - 0.5;
      p[2] = double(x) * y;
      if ((x + y) % 3 == 0) continue;
      const double a = 0.1 * x + 0.37 * y;
      p[3] = std::cos(a) * 0.6;
      p[4] = std::sin(a) * 0.6;
      p[5] = 0.8;
    }
  }
  return map;
}

std::string bytesOf(const std::vector<double>& values) {
  std::string out(values.size() * sizeof(double), '\0');
  std::memcpy(out.data(), values.data(), out.size());
  return out;
}

std::size_t filesIn(const fs::path& dir) {
  std::size_t n = 0;
  for ([[maybe_unused]] const auto& entry : fs::directory_iterator(dir)) ++n;
  return n;
}

TEST(Ppm, RoundTripsAKnownPatternWithEmptyPixelsBitForBit) {
  TempDir dir;
  const PerPixelMap map = pattern(5, 4);
  writePpm(dir / "a.ppm", map);
  const std::string bytes = readFile(dir / "a.ppm");
  const std::string header = "width: 5\nheight: 4\ndim: 6\nordered: true\ntype: double\nversion: 1\n<>\n";
  ASSERT_EQ(bytes.size(), header.size() + 5 * 4 * 48);
  EXPECT_EQ(bytes.substr(0, header.size()), header);
  EXPECT_EQ(bytes.substr(header.size()), bytesOf(map.values));

  const PerPixelMap back = readPpm(dir / "a.ppm");
  EXPECT_EQ(back.width, 5);
  EXPECT_EQ(back.height, 4);
  EXPECT_EQ(back.values, map.values);
  EXPECT_EQ(back.nonUnitNormals, 0u);
  EXPECT_TRUE(back.isEmpty(0, 0));
  EXPECT_TRUE(back.isEmpty(1, 2));
  EXPECT_FALSE(back.isEmpty(1, 0));
  EXPECT_EQ(back.pixel(3, 2)[0], 30.25);
  EXPECT_EQ(back.pixel(3, 2)[1], 199.5);
  EXPECT_EQ(back.pixel(3, 2)[2], 6.0);
  EXPECT_EQ(filesIn(dir.path()), 1u);  // no temporary left
}

TEST(Ppm, StreamsRowsInOrderThroughWriterAndReader) {
  TempDir dir;
  const PerPixelMap map = pattern(7, 5);
  {
    PpmWriter writer(dir / "s.ppm", 7, 5);
    for (int y = 0; y < 5; ++y) {
      EXPECT_EQ(writer.nextRow(), y);
      writer.writeRow(y, map.pixel(0, y));
    }
    EXPECT_FALSE(fs::exists(dir / "s.ppm"));  // only the temporary until commit
    writer.commit();
  }
  PpmReader reader(dir / "s.ppm");
  EXPECT_EQ(reader.width(), 7);
  EXPECT_EQ(reader.height(), 5);
  EXPECT_EQ(reader.rowValues(), 42u);
  EXPECT_EQ(reader.dataOffset(),
            std::string("width: 7\nheight: 5\ndim: 6\nordered: true\ntype: double\nversion: 1\n<>\n").size());
  std::vector<double> row(reader.rowValues());
  for (int y = 0; y < 5; ++y) {
    EXPECT_EQ(reader.readRow(y, row.data()), 0u);
    EXPECT_EQ(std::vector<double>(map.pixel(0, y), map.pixel(0, y) + 42), row) << "row " << y;
  }
}

TEST(Ppm, ReadsAWindowOfRowsEqualToTheSameRowsOfTheFullRead) {
  TempDir dir;
  writePpm(dir / "w.ppm", pattern(6, 9));
  const PerPixelMap full = readPpm(dir / "w.ppm");
  PpmReader reader(dir / "w.ppm");
  std::vector<double> row(reader.rowValues());
  reader.readRow(7, row.data());  // out of order: seeks
  EXPECT_EQ(std::vector<double>(full.pixel(0, 7), full.pixel(0, 8)), row);
  std::vector<double> window(3 * reader.rowValues());
  reader.readRows(2, 3, window.data());
  EXPECT_EQ(std::vector<double>(full.pixel(0, 2), full.pixel(0, 5)), window);
  reader.readRow(5, row.data());  // continues after the window
  EXPECT_EQ(std::vector<double>(full.pixel(0, 5), full.pixel(0, 6)), row);
  reader.readRows(6, 3, window.data());  // the last rows
  EXPECT_EQ(std::vector<double>(full.pixel(0, 6), full.pixel(0, 6) + 3 * 36), window);
  expectError([&] { reader.readRows(7, 3, window.data()); }, Status::InvalidInput, {"w.ppm", "rows [7, 10)", "9 rows"});
  expectError([&] { reader.readRow(-1, row.data()); }, Status::InvalidInput, {"w.ppm", "outside"});
}

TEST(Ppm, AcceptsCrlfReorderedKeysExtraWhiteSpaceCommentsAndUnknownKeys) {
  TempDir dir;
  const PerPixelMap map = pattern(4, 3);
  const std::vector<std::string> headers = {
      "width: 4\r\nheight: 3\r\ndim: 6\r\nordered: true\r\ntype: double\r\nversion: 1\r\n<>\r\n",
      "type: double\nversion: 1\nordered: true\ndim: 6\nheight: 3\nwidth: 4\n<>\n",
      "  Width :   4  \n\tHEIGHT:3\ndim:6\nordered: True\ntype:  DOUBLE \n\n# made by hand\ncreator: vc\n  <>  \n",
      "width: 4\nheight: 3\ndim: 6\nordered: true\ntype: double\n<>\n",  // no version
  };
  for (std::size_t i = 0; i < headers.size(); ++i) {
    std::string name = "h";
    name += std::to_string(i);
    name += ".ppm";
    const fs::path path = dir / name;
    writeFile(path, headers[i] + bytesOf(map.values));
    const PerPixelMap back = readPpm(path);
    EXPECT_EQ(back.width, 4) << i;
    EXPECT_EQ(back.height, 3) << i;
    EXPECT_EQ(back.values, map.values) << i;
    EXPECT_EQ(PpmReader(path).dataOffset(), headers[i].size()) << i;
  }
}

TEST(Ppm, RejectsBadHeaderValuesNamingTheFileAndTheKey) {
  TempDir dir;
  const std::string data = bytesOf(pattern(4, 3).values);
  const auto check = [&](const std::string& name, const std::string& header, std::initializer_list<std::string> parts) {
    writeFile(dir / name, header + data);
    std::vector<std::string> all(parts);
    all.push_back(name);
    const std::string message = errorOf([&] { PpmReader reader(dir / name); }, Status::InvalidInput);
    for (const std::string& part : all) EXPECT_NE(message.find(part), std::string::npos) << part << " in " << message;
  };
  check("dim.ppm", "width: 4\nheight: 3\ndim: 3\nordered: true\ntype: double\n<>\n", {"line 3", "\"dim\"", "3"});
  check("type.ppm", "width: 4\nheight: 3\ndim: 6\nordered: true\ntype: float\n<>\n", {"\"type\"", "float"});
  check("ordered.ppm", "width: 4\nheight: 3\ndim: 6\nordered: false\ntype: double\n<>\n", {"\"ordered\"", "false"});
  check("version.ppm", "width: 4\nheight: 3\ndim: 6\nordered: true\ntype: double\nversion: 2\n<>\n", {"\"version\""});
  check("nowidth.ppm", "height: 3\ndim: 6\nordered: true\ntype: double\n<>\n", {"no key \"width\""});
  check("nodim.ppm", "width: 4\nheight: 3\nordered: true\ntype: double\n<>\n", {"no key \"dim\""});
  check("badwidth.ppm", "width: four\nheight: 3\ndim: 6\nordered: true\ntype: double\n<>\n", {"\"width\"", "four"});
  check("zero.ppm", "width: 0\nheight: 3\ndim: 6\nordered: true\ntype: double\n<>\n", {"\"width\"", "positive"});
  check("twice.ppm", "width: 4\nheight: 3\nwidth: 4\ndim: 6\nordered: true\ntype: double\n<>\n",
        {"line 3", "\"width\" given twice"});
  check("nocolon.ppm", "width: 4\nheight 3\ndim: 6\nordered: true\ntype: double\n<>\n", {"line 2", "key: value"});
}

TEST(Ppm, RejectsAHeaderWithoutTheEndLine) {
  TempDir dir;
  writeFile(dir / "open.ppm", "width: 4\nheight: 3\ndim: 6\nordered: true\ntype: double\nversion: 1\n");
  expectError([&] { PpmReader reader(dir / "open.ppm"); }, Status::InvalidInput, {"open.ppm", "\"<>\""});
  writeFile(dir / "empty.ppm", "");
  expectError([&] { PpmReader reader(dir / "empty.ppm"); }, Status::InvalidInput, {"empty.ppm", "\"<>\""});
  // Binary bytes where the header should be: no "<>" within the header limit.
  std::string junk(200000, '\0');
  for (std::size_t i = 0; i < junk.size(); ++i) junk[i] = (i % 97 == 0) ? '\n' : char('a' + i % 26);
  writeFile(dir / "junk.ppm", junk);
  expectError([&] { PpmReader reader(dir / "junk.ppm"); }, Status::InvalidInput, {"junk.ppm"});
}

TEST(Ppm, ReportsTruncatedDataWithTheDeclaredAndTheActualSize) {
  TempDir dir;
  writeFile(dir / "t.ppm", kHeader + std::string(100, '\0'));
  expectError([&] { PpmReader reader(dir / "t.ppm"); }, Status::Io,
              {"t.ppm", "truncated: header says 4 x 3 (576 bytes) but the file holds 100"});
  writeFile(dir / "long.ppm", kHeader + std::string(580, '\0'));
  expectError([&] { PpmReader reader(dir / "long.ppm"); }, Status::InvalidInput,
              {"long.ppm", "header says 4 x 3 (576 bytes) but the file holds 580"});
}

TEST(Ppm, FailsFastOnAHugeDeclaredSize) {
  TempDir dir;
  writeFile(dir / "huge.ppm",
            "width: 16777216\nheight: 16777216\ndim: 6\nordered: true\ntype: double\n<>\n" + std::string(48, '\0'));
  expectError([&] { readPpm(dir / "huge.ppm"); }, Status::Io,
              {"huge.ppm", "truncated: header says 16777216 x 16777216 (13510798882111488 bytes)"});
  writeFile(dir / "wide.ppm", "width: 100000000000\nheight: 1\ndim: 6\nordered: true\ntype: double\n<>\n");
  expectError([&] { readPpm(dir / "wide.ppm"); }, Status::InvalidInput, {"wide.ppm", "\"width\"", "exceeds the limit"});
}

TEST(Ppm, ReadPpmRefusesMapsAboveItsMemoryLimit) {
  TempDir dir;
  writePpm(dir / "m.ppm", pattern(4, 3));
  PpmReadOptions options;
  options.maxBytes = 575;
  expectError([&] { readPpm(dir / "m.ppm", options); }, Status::OutOfMemory, {"m.ppm", "576 bytes", "PpmReader"});
  options.maxBytes = 576;
  EXPECT_EQ(readPpm(dir / "m.ppm", options).values.size(), 72u);
}

TEST(Ppm, RejectsNonFiniteValuesNamingThePixel) {
  TempDir dir;
  PerPixelMap map = pattern(4, 3);
  map.pixel(2, 1)[4] = std::numeric_limits<double>::quiet_NaN();
  writeFile(dir / "nan.ppm", kHeader + bytesOf(map.values));
  expectError([&] { readPpm(dir / "nan.ppm"); }, Status::InvalidInput, {"nan.ppm", "pixel (2, 1)", "ny"});
  PpmReader reader(dir / "nan.ppm");
  std::vector<double> row(reader.rowValues());
  EXPECT_NO_THROW(reader.readRow(0, row.data()));  // the rows before are fine
  expectError([&] { reader.readRow(1, row.data()); }, Status::InvalidInput, {"pixel (2, 1)"});

  map = pattern(4, 3);
  map.pixel(3, 0)[0] = std::numeric_limits<double>::infinity();
  writeFile(dir / "inf.ppm", kHeader + bytesOf(map.values));
  expectError([&] { readPpm(dir / "inf.ppm"); }, Status::InvalidInput, {"inf.ppm", "pixel (3, 0)", "x is inf"});
}

TEST(Ppm, CountsNonUnitNormalsOfNonEmptyPixelsAsAWarning) {
  TempDir dir;
  PerPixelMap map = pattern(4, 3);
  const auto setNormal = [&](int x, int y, double nx, double ny, double nz) {
    map.pixel(x, y)[3] = nx;
    map.pixel(x, y)[4] = ny;
    map.pixel(x, y)[5] = nz;
  };
  setNormal(1, 0, 0.0, 0.0, 2.0);     // too long
  setNormal(2, 2, 0.5, 0.0, 0.0);     // too short
  setNormal(3, 1, 0.0, 0.0, 1.0005);  // within 1e-3
  setNormal(0, 0, 0.0, 0.0, 0.0);     // empty: not counted
  writePpm(dir / "n.ppm", map);
  EXPECT_EQ(readPpm(dir / "n.ppm").nonUnitNormals, 2u);
  PpmReader reader(dir / "n.ppm");
  std::vector<double> row(reader.rowValues());
  EXPECT_EQ(reader.readRow(0, row.data()), 1u);
  EXPECT_EQ(reader.readRow(1, row.data()), 0u);
  EXPECT_EQ(reader.readRow(2, row.data()), 1u);
  EXPECT_EQ(reader.nonUnitNormals(), 2u);
  PpmReadOptions loose;
  loose.normalTolerance = 1.5;
  EXPECT_EQ(readPpm(dir / "n.ppm", loose).nonUnitNormals, 0u);
}

TEST(Ppm, WriterLeavesNothingBehindWithoutCommit) {
  TempDir dir;
  const PerPixelMap map = pattern(4, 3);
  {
    PpmWriter writer(dir / "x.ppm", 4, 3);
    writer.writeRow(0, map.pixel(0, 0));
    EXPECT_EQ(filesIn(dir.path()), 1u);  // the temporary
  }
  EXPECT_EQ(filesIn(dir.path()), 0u);
  {
    PpmWriter writer(dir / "x.ppm", 4, 3);
    writer.writeRow(0, map.pixel(0, 0));
    expectError([&] { writer.commit(); }, Status::InvalidInput, {"x.ppm", "commit after 1 of 3 rows"});
  }
  EXPECT_EQ(filesIn(dir.path()), 0u);
}

TEST(Ppm, WriterRejectsRowsOutOfOrderNonFiniteValuesAndBadSizes) {
  TempDir dir;
  PerPixelMap map = pattern(4, 3);
  {
    PpmWriter writer(dir / "o.ppm", 4, 3);
    expectError([&] { writer.writeRow(1, map.pixel(0, 1)); }, Status::InvalidInput,
                {"o.ppm", "row 1 written out of order, expected row 0"});
    map.pixel(1, 0)[2] = std::numeric_limits<double>::quiet_NaN();
    expectError([&] { writer.writeRow(0, map.pixel(0, 0)); }, Status::InvalidInput, {"o.ppm", "pixel (1, 0)", "z"});
  }
  EXPECT_EQ(filesIn(dir.path()), 0u);
  expectError([&] { PpmWriter writer(dir / "z.ppm", 0, 3); }, Status::InvalidInput, {"z.ppm", "width 0"});
  expectError([&] { PpmWriter writer(dir / "z.ppm", 4, -2); }, Status::InvalidInput, {"z.ppm", "height -2"});
  PerPixelMap wrong = pattern(4, 3);
  wrong.values.pop_back();
  expectError([&] { writePpm(dir / "w.ppm", wrong); }, Status::InvalidInput, {"w.ppm", "71 values, expected 72"});
  EXPECT_EQ(filesIn(dir.path()), 0u);
  expectError([&] { PpmWriter writer(dir / "missing" / "a.ppm", 4, 3); }, Status::Io, {"does not exist"});
}

}  // namespace

namespace unfurl::texture {
namespace {

TEST(PpmExport, WritesEachPixelsPointAndNormalAndZeroForUncoveredPixels) {
  test::TempDir dir;
  // A plane z = 7 over [0, 20] x [0, 10] with uv = (x, y), at scale 2 (40 x 20 px); one triangle
  // removed leaves uncovered pixels.
  segment::Mesh mesh = test::makeGrid(10, 5, 2.0);
  for (Vec3d& p : mesh.positions) p.z = 7.0;
  mesh.faces.pop_back();
  flatten::UvMap map;
  for (const Vec3d& p : mesh.positions) map.uv.push_back({p.x, p.y});
  map.min = {0, 0};
  map.max = {20, 10};
  exportPpm(dir / "plane.ppm", mesh, map, 2.0);
  const PerPixelMap ppm = readPpm(dir / "plane.ppm");
  ASSERT_EQ(ppm.width, 40);
  ASSERT_EQ(ppm.height, 20);
  int empty = 0;
  for (int y = 0; y < 20; ++y) {
    for (int x = 0; x < 40; ++x) {
      const double* v = ppm.values.data() + (std::size_t(y) * 40 + std::size_t(x)) * 6;
      if (v[5] == 0.0) {
        ++empty;
        continue;
      }
      ASSERT_NEAR(v[0], (x + 0.5) / 2.0, 1e-9);
      ASSERT_NEAR(v[1], 10.0 - (y + 0.5) / 2.0, 1e-9);
      ASSERT_EQ(v[2], 7.0);
      ASSERT_EQ(v[5], 1.0);
    }
  }
  EXPECT_GT(empty, 0);
  EXPECT_LT(empty, 40);
}

}  // namespace
}  // namespace unfurl::texture
