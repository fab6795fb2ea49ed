// The CLI on a zarr store written by zarr-python: `info`, and `render --volume X.zarr` giving the
// same pixels as the same data ingested to .vdb, for every interpolation; --level and a bad level;
// the same store over HTTP (a loopback server) with --cache-dir, whose second run fetches nothing.

#include <gtest/gtest.h>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>

#include "test_support.hpp"
#include "unfurl/core/tiled_image.hpp"
#include "zarr_http_server.hpp"

namespace unfurl {
namespace {

namespace fs = std::filesystem;

int run(const std::string& args, const fs::path& log) {
  const std::string cmd = std::string("'") + UNFURL_CLI + "' " + args + " >'" + log.string() + "' 2>&1";
  const int rc = std::system(cmd.c_str());
  return WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
}

// Writes scan.zarr (OME-Zarr, 2 levels), scan.nrrd (the same voxels) and plane.obj into d; false
// when /usr/bin/python3 lacks zarr-python.
bool writeZarrData(const fs::path& d) {
  if (std::system("/usr/bin/python3 -c 'import zarr, numcodecs' >/dev/null 2>&1") != 0) return false;
  EXPECT_EQ(
      std::system(("/usr/bin/python3 '" UNFURL_TEST_SOURCE_DIR "/cli_zarr_data.py' '" + d.string() + "'").c_str()), 0);
  return true;
}

/// Counts into `differ` the pixels in which `a` and `b` differ; they must have the same size.
void countDiffering(const ImageF& a, const ImageF& b, std::size_t& differ) {
  ASSERT_EQ(a.width(), b.width());
  ASSERT_EQ(a.height(), b.height());
  differ = 0;
  for (int y = 0; y < a.height(); ++y) {
    for (int x = 0; x < a.width(); ++x) differ += a.at(x, y) != b.at(x, y);
  }
}

/// A test on the zarr data written into a fresh folder d (skipped when zarr-python is missing).
class CliZarr : public testing::Test {
protected:
  void SetUp() override {
    if (!writeZarrData(d))
      GTEST_SKIP() << "/usr/bin/python3 lacks zarr / numcodecs (install python3-zarr python3-numcodecs)";
  }

  test::TempDir tmp;
  const fs::path d = tmp.path();
};

TEST_F(CliZarr, RenderFromZarrEqualsRenderFromVdbAndInfoReadsOme) {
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
    std::size_t differ = 0;
    ASSERT_NO_FATAL_FAILURE(countDiffering(ia, ib, differ));
    EXPECT_EQ(differ, 0u);
    const auto nonzero =
        std::size_t(std::count_if(ia.data(), ia.data() + ia.size(), [](float v) { return v != 0.0f; }));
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

TEST_F(CliZarr, RemoteRenderEqualsTheLocalOneAndItsCacheDirServesTheSecondRun) {
  const std::string mesh = " --mesh '" + (d / "plane.obj").string() + "' --quiet -o ";
  ASSERT_EQ(run("render --volume '" + (d / "scan.zarr").string() + "'" + mesh + "'" + (d / "local.tif").string() + "'",
                d / "log"),
            0)
      << test::readFile(d / "log");
  test::ZarrHttpServer server(d);
  const std::string remote = "render --volume '" + server.url("scan.zarr") + "' --cache-dir '" +
                             (d / "cache").string() + "' --transfers 4" + mesh;
  for (const char* name : {"first.tif", "second.tif"}) {
    SCOPED_TRACE(name);
    server.configure({{"fault", "none"}});  // resets the counters
    ASSERT_EQ(run(remote + "'" + (d / name).string() + "'", d / "log"), 0) << test::readFile(d / "log");
    // The same pixels (the TIFF's metadata names the volume, here its URL).
    const ImageF remote = readTiffAsFloat(d / name), local = readTiffAsFloat(d / "local.tif");
    std::size_t differ = 0;
    ASSERT_NO_FATAL_FAILURE(countDiffering(remote, local, differ));
    EXPECT_EQ(differ, 0u);
    if (std::string(name) == "first.tif") {
      EXPECT_GT(server.stats()["files"].get<int>(), 0);
    } else {
      EXPECT_EQ(server.stats()["files"].get<int>(), 0) << server.stats().dump();  // all from the cache
    }
  }
  EXPECT_FALSE(fs::is_empty(d / "cache"));
  // Without the cache a stopped server is an error naming the URL, and no image is left.
  server.stop();
  EXPECT_EQ(run("render --volume '" + server.url("scan.zarr") + "'" + mesh + "'" + (d / "offline.tif").string() + "'",
                d / "log"),
            4)  // an I/O error
      << test::readFile(d / "log");
  EXPECT_NE(test::readFile(d / "log").find("127.0.0.1"), std::string::npos) << test::readFile(d / "log");
  EXPECT_FALSE(fs::exists(d / "offline.tif"));
}

// `unfurl ingest SCAN.zarr --crop ... -o CROP.zarr`: the cropped store keeps the scan's coordinates
// (its level-0 OME translation), so a segment of the scan renders from it pixel for pixel as from the
// whole store, with no warning; `--zarr-origin array` reads it from its first voxel instead.
TEST_F(CliZarr, ACroppedStoreKeepsTheScansCoordinates) {
  const std::string whole = "'" + (d / "scan.zarr").string() + "'", crop = "'" + (d / "crop.zarr").string() + "'";
  ASSERT_EQ(run("ingest " + whole + " --crop 2,2,8,54,46,34 -o " + crop, d / "log"), 0) << test::readFile(d / "log");
  EXPECT_EQ(test::readFile(d / "log").find("warning"), std::string::npos) << test::readFile(d / "log");
  EXPECT_NE(test::readFile(d / "log").find("first voxel at index (2, 2, 8)"), std::string::npos)
      << test::readFile(d / "log");
  ASSERT_EQ(run("info " + crop + " --json", d / "info.json"), 0) << test::readFile(d / "info.json");
  const nlohmann::json info = nlohmann::json::parse(test::readFile(d / "info.json"));
  EXPECT_EQ(info["index_min"], nlohmann::json::array({2, 2, 8})) << info.dump();
  EXPECT_EQ(info["dims"], nlohmann::json::array({52, 44, 26})) << info.dump();
  EXPECT_TRUE(info["warnings"].empty()) << info.dump();
  const std::string mesh = " --mesh '" + (d / "plane.obj").string() + "' --interpolation tricubic --quiet -o ";
  ASSERT_EQ(run("render --volume " + whole + mesh + "'" + (d / "a.tif").string() + "'", d / "log"), 0)
      << test::readFile(d / "log");
  ASSERT_EQ(run("render --volume " + crop + mesh + "'" + (d / "b.tif").string() + "'", d / "log"), 0)
      << test::readFile(d / "log");
  ASSERT_EQ(
      run("render --volume " + crop + " --zarr-origin array" + mesh + "'" + (d / "c.tif").string() + "'", d / "log"), 0)
      << test::readFile(d / "log");
  const ImageF a = readTiffAsFloat(d / "a.tif"), b = readTiffAsFloat(d / "b.tif"), c = readTiffAsFloat(d / "c.tif");
  std::size_t differ = 0, differShifted = 0;
  ASSERT_NO_FATAL_FAILURE(countDiffering(a, b, differ));
  ASSERT_NO_FATAL_FAILURE(countDiffering(a, c, differShifted));
  EXPECT_EQ(differ, 0u);
  // The sidecars say where the volume sat in index space.
  const auto sidecar = [&](const char* name) { return nlohmann::json::parse(test::readFile(d / name)); };
  EXPECT_EQ(sidecar("b.tif.json")["volume_index_min"], nlohmann::json::array({2, 2, 8}));
  EXPECT_EQ(sidecar("c.tif.json")["volume_index_min"], nlohmann::json::array({0, 0, 0}));
  EXPECT_EQ(sidecar("a.tif.json")["volume_level"], 0);
  EXPECT_GT(differShifted, std::size_t(a.width() * a.height() / 2));  // read from the crop's first voxel
  EXPECT_EQ(run("info " + crop + " --zarr-origin middle", d / "log"), 2);
  EXPECT_NE(test::readFile(d / "log").find("--zarr-origin"), std::string::npos) << test::readFile(d / "log");
}

// `unfurl ingest URL.zarr --crop ... -o sub.vdb`: the crop of a remote store fetches only the chunks
// it needs and holds the same voxels as the crop of the local source.
TEST_F(CliZarr, IngestOfARemoteStoresCropFetchesOnlyItsChunks) {
  const std::string crop = " --crop 0,0,0,16,16,16 --quiet -o ";
  ASSERT_EQ(
      run("ingest '" + (d / "scan.nrrd").string() + "'" + crop + "'" + (d / "local.vdb").string() + "'", d / "log"), 0)
      << test::readFile(d / "log");
  test::ZarrHttpServer server(d);
  server.configure({{"fault", "none"}});
  ASSERT_EQ(run("ingest '" + server.url("scan.zarr") + "'" + crop + "'" + (d / "remote.vdb").string() + "'", d / "log"),
            0)
      << test::readFile(d / "log");
  const nlohmann::json fetched = server.stats();
  int chunks = 0;  // level 0's chunks ("scan.zarr/0/z.y.x"), not its metadata
  for (const auto& [path, count] : fetched["by_path"].items())
    chunks += path.rfind("scan.zarr/0/", 0) == 0 && path.find("/.") == std::string::npos;
  EXPECT_GT(chunks, 0) << fetched.dump();
  EXPECT_LT(chunks, 36 / 2) << fetched.dump();  // level 0 has 4 x 3 x 3 chunks of 16³
  for (const char* name : {"local.vdb", "remote.vdb"}) {
    ASSERT_EQ(run(std::string("info '") + (d / name).string() + "' --json", d / (std::string(name) + ".json")), 0);
  }
  const auto info = [&](const char* name) {
    return nlohmann::json::parse(test::readFile(d / (std::string(name) + ".json")));
  };
  const nlohmann::json local = info("local.vdb"), remote = info("remote.vdb");
  for (const char* key : {"dims", "index_min", "min", "max", "mean", "active_voxels", "percentiles", "source_dtype"})
    EXPECT_EQ(remote[key], local[key]) << key;
  EXPECT_EQ(remote["dims"], nlohmann::json::array({16, 16, 16}));
}

}  // namespace
}  // namespace unfurl
