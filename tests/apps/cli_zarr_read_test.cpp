// The CLI on a zarr store written by zarr-python: `info`, and `render --volume X.zarr` giving the
// same pixels as the same data ingested to .vdb, for every interpolation; --level and a bad level.

#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <string>

#include "test_support.hpp"
#include "unfurl/core/tiled_image.hpp"

namespace unfurl {
namespace {

namespace fs = std::filesystem;

int run(const std::string& args, const fs::path& log) {
  const std::string cmd = std::string("'") + UNFURL_CLI + "' " + args + " >'" + log.string() + "' 2>&1";
  const int rc = std::system(cmd.c_str());
  return WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
}

TEST(CliZarr, RenderFromZarrEqualsRenderFromVdbAndInfoReadsOme) {
  if (std::system("/usr/bin/python3 -c 'import zarr, numcodecs' >/dev/null 2>&1") != 0) {
    GTEST_SKIP() << "/usr/bin/python3 lacks zarr / numcodecs (install python3-zarr python3-numcodecs)";
  }
  test::TempDir tmp;
  const fs::path d = tmp.path();
  ASSERT_EQ(
      std::system(("/usr/bin/python3 '" UNFURL_TEST_SOURCE_DIR "/cli_zarr_data.py' '" + d.string() + "'").c_str()), 0);
  const std::string zarr = "'" + (d / "scan.zarr").string() + "'", vdb = "'" + (d / "scan.vdb").string() + "'";
  const std::string mesh = "'" + (d / "plane.obj").string() + "'";
  ASSERT_EQ(run("ingest '" + (d / "scan.nrrd").string() + "' -o " + vdb + " --quiet", d / "log"), 0)
      << test::readFile(d / "log");
  ASSERT_EQ(run("info " + zarr + " --level 1", d / "info.txt"), 0) << test::readFile(d / "info.txt");
  const std::string info = test::readFile(d / "info.txt");
  EXPECT_NE(info.find("level 1 of 2"), std::string::npos) << info;
  EXPECT_NE(info.find("56 x 48 x 40 voxels"), std::string::npos) << info;
  EXPECT_NE(info.find("7.91 um"), std::string::npos) << info;
  for (const char* interp : {"nearest", "trilinear", "tricubic"}) {
    SCOPED_TRACE(interp);
    const fs::path a = d / (std::string("v_") + interp + ".tif"), b = d / (std::string("z_") + interp + ".tif");
    const std::string common = " --mesh " + mesh + " --interpolation " + interp + " --quiet -o ";
    ASSERT_EQ(run("render --volume " + vdb + common + "'" + a.string() + "'", d / "log"), 0)
        << test::readFile(d / "log");
    ASSERT_EQ(run("render --volume " + zarr + " --cache-mb 1" + common + "'" + b.string() + "'", d / "log"), 0)
        << test::readFile(d / "log");
    const ImageF ia = readTiffAsFloat(a), ib = readTiffAsFloat(b);
    ASSERT_EQ(ia.width(), ib.width());
    ASSERT_EQ(ia.height(), ib.height());
    std::size_t differ = 0, nonzero = 0;
    for (int y = 0; y < ia.height(); ++y) {
      for (int x = 0; x < ia.width(); ++x) {
        differ += ia.at(x, y) != ib.at(x, y);
        nonzero += ia.at(x, y) != 0.0f;
      }
    }
    EXPECT_EQ(differ, 0u);
    EXPECT_GT(nonzero, std::size_t(ia.width() * ia.height() / 2));
  }
  EXPECT_EQ(
      run("render --volume " + zarr + " --mesh " + mesh + " --level 1 --quiet -o '" + (d / "l1.tif").string() + "'",
          d / "log"),
      0)
      << test::readFile(d / "log");
  EXPECT_EQ(
      run("render --volume " + zarr + " --mesh " + mesh + " --level 7 --quiet -o '" + (d / "bad.tif").string() + "'",
          d / "log"),
      3);
  EXPECT_NE(test::readFile(d / "log").find("2 levels"), std::string::npos) << test::readFile(d / "log");
  EXPECT_FALSE(fs::exists(d / "bad.tif"));
}

}  // namespace
}  // namespace unfurl
