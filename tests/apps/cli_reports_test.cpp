// End-to-end tests of issue 16's §1 and §3: tifxyz segments as VC3D writes them (a declared scale
// the grid contradicts) pass every command with a warning, --tifxyz-scale chooses the raster, and
// the reports say what actually ran (fallbacks, refused combinations, unique outputs, no NaN).

#include <gtest/gtest.h>
#include <sys/wait.h>

#include <nlohmann/json.hpp>
#include <string>

#include "cli_runner.hpp"
#include "test_support.hpp"
#include "unfurl/segment/io.hpp"
#include "unfurl/segment/tifxyz.hpp"

using namespace unfurl;
namespace fs = std::filesystem;

namespace {

using test::RunResult;
std::string q(const std::string& s) { return test::shellQuote(s); }
std::string q(const fs::path& p) { return q(p.string()); }

RunResult runCli(const std::string& arguments) { return test::runCommand(q(std::string(UNFURL_CLI)), arguments); }

bool has(const std::string& text, const std::string& part) { return text.find(part) != std::string::npos; }

bool anyHas(const nlohmann::json& list, const std::string& part) {
  for (const auto& w : list)
    if (has(w.get<std::string>(), part)) return true;
  return false;
}

// A tifxyz folder as VC3D's fixtures are: meta.json declares [0.0078125, 0.0078125] (a 128-voxel
// step) while the grid steps 88 voxels along columns and 12 along rows; the plane y = `y`,
// columns from x0, rows from z0.
void writeVcTifxyz(const fs::path& folder, int width, int height, double x0, double z0, double y = 100.0) {
  segment::TifxyzGrid grid;
  grid.width = width;
  grid.height = height;
  grid.scale = {0.0078125, 0.0078125};
  for (int r = 0; r < height; ++r)
    for (int c = 0; c < width; ++c) grid.points.push_back({x0 + 88.0 * c, y, z0 + 12.0 * r});
  grid.valid.assign(grid.points.size(), 1);
  segment::writeTifxyz(folder, grid);
}

// The warning names the declared scale and the measured steps.
void expectScaleWarning(const nlohmann::json& warnings, const std::string& err) {
  EXPECT_TRUE(anyHas(warnings, "\"scale\" [0.0078125, 0.0078125]")) << warnings.dump();
  EXPECT_TRUE(anyHas(warnings, "88 along columns, 12 along rows")) << warnings.dump();
  EXPECT_TRUE(has(err, "88 along columns, 12 along rows")) << err;
}

}  // namespace

TEST(CliTifxyzScale, InfoAcceptsAContradictingScaleWithAWarning) {
  test::TempDir dir;
  writeVcTifxyz(dir / "seg", 8, 30, 0.0, 0.0);
  const RunResult r = runCli("info " + q(dir / "seg") + " --json");
  ASSERT_EQ(r.code, 0) << r.err;
  expectScaleWarning(nlohmann::json::parse(r.out)["warnings"], r.err);
}

TEST(CliTifxyzScale, FlattenAcceptsAContradictingScaleWithAWarning) {
  test::TempDir dir;
  writeVcTifxyz(dir / "seg", 8, 30, 0.0, 0.0);
  const RunResult r = runCli("flatten " + q(dir / "seg") + " -o " + q(dir / "flat.obj") + " --json");
  ASSERT_EQ(r.code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  expectScaleWarning(j["warnings"], r.err);
  EXPECT_EQ(j["used_method"], "abfpp");
}

TEST(CliTifxyzScale, CompareAcceptsAContradictingScaleWithAWarning) {
  test::TempDir dir;
  writeVcTifxyz(dir / "seg", 8, 30, 0.0, 0.0);
  const RunResult r = runCli("compare " + q(dir / "seg") + " --methods lscm -o " + q(dir / "cmp") + " --json");
  ASSERT_EQ(r.code, 0) << r.err;
  expectScaleWarning(nlohmann::json::parse(r.out)["warnings"], r.err);
}

TEST(CliTifxyzScale, OverlapAcceptsContradictingScalesWithWarnings) {
  test::TempDir dir;
  writeVcTifxyz(dir / "a", 8, 30, 0.0, 0.0);
  writeVcTifxyz(dir / "b", 8, 30, 4 * 88.0, 0.0);  // shares columns 4..7 of a
  const RunResult r = runCli("overlap " + q(dir / "a") + " " + q(dir / "b") + " --spacing 8 --json");
  ASSERT_EQ(r.code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  expectScaleWarning(j["warnings"], r.err);
  EXPECT_TRUE(anyHas(j["warnings"], (dir / "b").string())) << j["warnings"].dump();
  EXPECT_TRUE(j["overlaps"].get<bool>());
}

// Two tifxyz folders both named "seg" (a/seg, b/seg): the merge writes one output per segment,
// the warnings are in the JSON, and without --volume no "ncc nan -> nan".
TEST(CliMerge, SegmentsWithTheSameStemKeepTheirOwnOutputsAndWarnAboutTheirScale) {
  test::TempDir dir;
  writeVcTifxyz(dir / "a" / "seg", 8, 30, 0.0, 0.0);
  writeVcTifxyz(dir / "b" / "seg", 8, 30, 4 * 88.0, 0.0);
  const std::string files = q(dir / "a" / "seg") + " " + q(dir / "b" / "seg");
  const RunResult r = runCli("merge " + files + " --spacing 8 -o " + q(dir / "out") + " --json");
  ASSERT_EQ(r.code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  expectScaleWarning(j["warnings"], r.err);
  ASSERT_EQ(j["placements"].size(), 2u);
  EXPECT_NE(j["placements"][0]["name"], j["placements"][1]["name"]);
  EXPECT_TRUE(fs::exists(dir / "out" / "a_seg_merged.obj"));
  EXPECT_TRUE(fs::exists(dir / "out" / "b_seg_merged.obj"));
  ASSERT_TRUE(j["pairs"][0]["overlaps"].get<bool>());
  EXPECT_TRUE(fs::exists(dir / "out" / "seams_a_seg_b_seg.png"));
  const RunResult human = runCli("merge " + files + " --spacing 8 -o " + q(dir / "out2"));
  ASSERT_EQ(human.code, 0) << human.err;
  EXPECT_FALSE(has(human.out, "nan")) << human.out;
  EXPECT_TRUE(has(human.out, "a_seg + b_seg")) << human.out;
}

TEST(CliMerge, WarpTogetherWithSeamAwareIsRefusedSayingWhy) {
  test::TempDir dir;
  writeVcTifxyz(dir / "a", 8, 30, 0.0, 0.0);
  writeVcTifxyz(dir / "b", 8, 30, 4 * 88.0, 0.0);
  const RunResult r =
      runCli("merge " + q(dir / "a") + " " + q(dir / "b") + " --warp --seam-aware -o " + q(dir / "out"));
  EXPECT_EQ(r.code, 2);
  EXPECT_TRUE(has(r.err, "--warp and --seam-aware cannot be combined")) << r.err;
  EXPECT_FALSE(fs::exists(dir / "out" / "seams.json"));
}

// The seam report holds a held-out figure beside the in-sample one.
TEST(CliMerge, SeamReportHasAHeldOutFigureBesideTheInSampleOne) {
  test::TempDir dir;
  writeVcTifxyz(dir / "a", 8, 30, 0.0, 0.0);
  writeVcTifxyz(dir / "b", 8, 30, 4 * 88.0, 0.0);
  const RunResult r =
      runCli("merge " + q(dir / "a") + " " + q(dir / "b") + " --spacing 8 -o " + q(dir / "out") + " --json");
  ASSERT_EQ(r.code, 0) << r.err;
  const auto pair = nlohmann::json::parse(r.out)["pairs"][0];
  ASSERT_TRUE(pair.contains("seam_held_out")) << pair.dump();
  EXPECT_GT(pair["seam_held_out"]["count"].get<int>(), 0);
  EXPECT_GT(pair["seam_held_out"]["count"].get<double>(), 0.5 * pair["seam"]["count"].get<double>());  // other points
  EXPECT_LT(pair["seam_held_out"]["rms"].get<double>(), 1.0);  // two planes: the seam closes
}

// ppm export of a tifxyz with its own grid (--uv-from-mesh): --tifxyz-scale picks the raster's
// step, measured by default, and the sidecar OUT.ppm.json records the choice.
TEST(CliTifxyzScale, PpmExportHonoursTifxyzScaleAndRecordsItInTheSidecar) {
  test::TempDir dir;
  writeVcTifxyz(dir / "seg", 3, 6, 10.0, 5.0);  // 2 x 5 cells: 176 x 60 voxels measured
  const std::string base = "ppm export " + q(dir / "seg") + " --uv-from-mesh --json -o ";
  const RunResult measured = runCli(base + q(dir / "m.ppm"));
  ASSERT_EQ(measured.code, 0) << measured.err;
  auto j = nlohmann::json::parse(measured.out);
  EXPECT_NEAR(j["width"].get<int>(), 176, 2);
  EXPECT_NEAR(j["height"].get<int>(), 60, 2);
  auto sidecar = nlohmann::json::parse(test::readFile(dir / "m.ppm.json"));
  EXPECT_EQ(sidecar["tifxyz_scale"]["choice"], "measured");
  EXPECT_TRUE(sidecar["tifxyz_scale"]["used"].get<bool>());
  EXPECT_NEAR(sidecar["tifxyz_scale"]["applied"][0].get<double>(), 1.0 / 88.0, 1e-9);
  const RunResult declared = runCli(base + q(dir / "d.ppm") + " --tifxyz-scale declared");
  ASSERT_EQ(declared.code, 0) << declared.err;
  j = nlohmann::json::parse(declared.out);
  EXPECT_NEAR(j["width"].get<int>(), 256, 2);  // 2 cells of 128 voxels
  EXPECT_NEAR(j["height"].get<int>(), 640, 2);
  sidecar = nlohmann::json::parse(test::readFile(dir / "d.ppm.json"));
  EXPECT_EQ(sidecar["tifxyz_scale"]["choice"], "declared");
  EXPECT_EQ(runCli(base + q(dir / "x.ppm") + " --tifxyz-scale auto").code, 2);
}

class CliRenderOnPhantom : public ::testing::Test {
protected:
  static void SetUpTestSuite() {
    s_dir = new test::TempDir;
    ASSERT_EQ(runCli("phantom --turns 1.5 --outer-radius 100 --height 80 -q -o " + q(s_dir->path())).code, 0);
  }
  static void TearDownTestSuite() {
    delete s_dir;
    s_dir = nullptr;
  }
  static std::string volume() { return q(*s_dir / "volume.vdb"); }
  static test::TempDir* s_dir;
};
test::TempDir* CliRenderOnPhantom::s_dir = nullptr;

TEST_F(CliRenderOnPhantom, UvFromMeshOfATifxyzHonoursTifxyzScaleAndRecordsIt) {
  test::TempDir dir;
  writeVcTifxyz(dir / "seg", 3, 6, 10.0, 5.0);
  const std::string base = "render --volume " + volume() + " --mesh " + q(dir / "seg") + " --uv-from-mesh -r 1 --json";
  const RunResult measured = runCli(base + " -o " + q(dir / "m.tif"));
  ASSERT_EQ(measured.code, 0) << measured.err;
  auto j = nlohmann::json::parse(measured.out);
  EXPECT_NEAR(j["width"].get<int>(), 176, 2);
  EXPECT_NEAR(j["height"].get<int>(), 60, 2);
  expectScaleWarning(j["warnings"], measured.err);
  auto sidecar = nlohmann::json::parse(test::readFile(dir / "m.tif.json"));
  EXPECT_EQ(sidecar["tifxyz_scale"]["choice"], "measured");
  const RunResult declared = runCli(base + " --tifxyz-scale declared -o " + q(dir / "d.tif"));
  ASSERT_EQ(declared.code, 0) << declared.err;
  j = nlohmann::json::parse(declared.out);
  EXPECT_NEAR(j["width"].get<int>(), 256, 2);
  EXPECT_NEAR(j["height"].get<int>(), 640, 2);
  sidecar = nlohmann::json::parse(test::readFile(dir / "d.tif.json"));
  EXPECT_EQ(sidecar["tifxyz_scale"]["choice"], "declared");
}

// An OBJ with normalized vt ([0, 1]) and no unfurl size header: the size comes from the surface's
// area (100 x 60 voxels here), with a warning; never a 1 x 1 pixel image.
TEST_F(CliRenderOnPhantom, UvFromMeshWithNormalizedVtTakesItsSizeFromTheArea) {
  test::TempDir dir;
  test::writeFile(dir / "vc.obj",
                  "v 50 50 40\nv 150 50 40\nv 150 110 40\nv 50 110 40\n"
                  "vt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\n"
                  "f 1/1 2/2 3/3\nf 1/1 3/3 4/4\n");
  const RunResult r = runCli("render --volume " + volume() + " --mesh " + q(dir / "vc.obj") +
                             " --uv-from-mesh -r 1 --json -o " + q(dir / "vc.tif"));
  ASSERT_EQ(r.code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  // Uniform scale keeping the vt's square shape: sqrt(6000) ≈ 77.5 voxels a side.
  EXPECT_NEAR(j["width"].get<int>(), 77, 2);
  EXPECT_NEAR(j["height"].get<int>(), 77, 2);
  EXPECT_TRUE(anyHas(j["warnings"], "carry no unfurl size header")) << j["warnings"].dump();
  EXPECT_TRUE(has(r.err, "carry no unfurl size header")) << r.err;
}

// A flattening that fell back (ABF++ on the oblong, a closed surface slit open, falls back to
// LSCM) is a warning line of the commands that flatten internally (render, ppm, merge share it).
TEST(CliPpm, ExportWarnsWhenItsFlatteningFellBack) {
  UNFURL_REQUIRE_SHARED_DATA(data);
  test::TempDir dir;
  const fs::path oblong = data / "meshes" / "negative" / "cgal_oblong-shuffled.off";
  const RunResult r = runCli("ppm export " + q(oblong) + " -o " + q(dir / "o.ppm") + " --json");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_TRUE(has(r.err, "the flattening fell back from abfpp to lscm")) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["flatten"]["method"], "lscm");
  EXPECT_EQ(j["flatten"]["fallback"], "lscm");
  EXPECT_TRUE(anyHas(j["warnings"], "fell back")) << j["warnings"].dump();
}

// compare marks a fallback in the table cell itself, with the reason under the table.
TEST(CliCompare, TablesMarkAFallbackInTheCellWithItsReason) {
  UNFURL_REQUIRE_SHARED_DATA(data);
  test::TempDir dir;
  const fs::path oblong = data / "meshes" / "negative" / "cgal_oblong-shuffled.off";
  const RunResult r = runCli("compare " + q(oblong) + " --methods abfpp,lscm -o " + q(dir / "cmp"));
  ASSERT_EQ(r.code, 0) << r.err;
  const std::string md = test::readFile(dir / "cmp" / "tables.md");
  const std::string csv = test::readFile(dir / "cmp" / "tables.csv");
  const std::size_t row = md.find("| cgal_oblong-shuffled.off |");
  ASSERT_NE(row, std::string::npos) << md;
  const std::string line = md.substr(row, md.find('\n', row) - row);
  // abfpp's cell is marked ‡ (and † : it did not converge); lscm's is not.
  const std::size_t abfCell = line.find('|', 2), lscmCell = line.find('|', abfCell + 1);
  EXPECT_TRUE(has(line.substr(abfCell, lscmCell - abfCell), "‡")) << line;
  EXPECT_FALSE(has(line.substr(lscmCell), "‡")) << line;
  EXPECT_TRUE(has(md, "cgal_oblong-shuffled.off, abfpp: ‡ the map is lscm's")) << md;
  EXPECT_TRUE(has(csv, "note,cgal_oblong-shuffled.off,abfpp,")) << csv;
  EXPECT_TRUE(has(csv, "‡")) << csv;
  const auto report = nlohmann::json::parse(test::readFile(dir / "cmp" / "report.json"));
  EXPECT_EQ(report["meshes"][0]["results"]["abfpp"]["used_method"], "lscm");
}
