// End-to-end: `unfurl ingest SRC -o OUT.zarr` and render outputs `-o OUT.zarr` / `--layers OUT.zarr`,
// read back by zarr-python (/usr/bin/python3; the checks skip when zarr is missing).

#include <gtest/gtest.h>
#include <sys/wait.h>

#include <nlohmann/json.hpp>
#include <string>

#include "cli_runner.hpp"
#include "test_support.hpp"

using namespace unfurl;
namespace fs = std::filesystem;
using Json = nlohmann::json;

namespace {

using test::RunResult;
using test::shellQuote;
RunResult run(const std::string& command) { return test::runCommand(command, ""); }

RunResult runCli(const std::string& arguments) { return run(shellQuote(UNFURL_CLI) + " " + arguments); }

// Runs a Python snippet with zarr; false when zarr is not installed (exit 77).
bool python(const std::string& code, std::string& out) {
  const RunResult r = run("/usr/bin/python3 -c " + shellQuote("import sys\ntry:\n import zarr, numpy as np\nexcept "
                                                              "ImportError:\n sys.exit(77)\n" +
                                                              code));
  out = r.out + r.err;
  if (r.code == 77) return false;
  EXPECT_EQ(r.code, 0) << out;
  return true;
}

TEST(CliZarr, IngestWritesAPyramidZarrPythonReads) {
  test::TempDir dir;
  // 27 × 33 × 40 uint16 voxels, value (index * 37) % 65536 in file order.
  std::string nrrd =
      "NRRD0004\ntype: uint16\ndimension: 3\nsizes: 27 33 40\nendian: little\nencoding: raw\n"
      "spacings: 2 2 2\n\n";
  for (int i = 0; i < 27 * 33 * 40; ++i) {
    const unsigned v = unsigned(i) * 37u % 65536u;
    nrrd.push_back(char(v & 0xff));
    nrrd.push_back(char(v >> 8));
  }
  test::writeFile(dir / "s.nrrd", nrrd);
  const std::string out = (dir / "s.zarr").string();
  const RunResult r = runCli("ingest " + shellQuote((dir / "s.nrrd").string()) + " -o " + shellQuote(out) +
                             " --levels 3 --chunks 16,16,32 --compressor lz4:5:byte --json --quiet");
  ASSERT_EQ(r.code, 0) << r.err;
  const Json j = Json::parse(r.out);
  EXPECT_EQ(j["kind"], "zarr");
  EXPECT_EQ(j["level_dims"], Json::parse("[[27,33,40],[14,17,20],[7,9,10]]"));
  EXPECT_EQ(j["compressor"]["codec"], "lz4");
  // A second ingest to the same store: refused (Io), the store untouched; --overwrite replaces it.
  const RunResult again = runCli("ingest " + shellQuote((dir / "s.nrrd").string()) + " -o " + shellQuote(out));
  EXPECT_EQ(again.code, 4) << again.err;
  EXPECT_NE(again.err.find("already exists"), std::string::npos) << again.err;
  const RunResult bad = runCli("ingest " + shellQuote((dir / "s.nrrd").string()) + " -o " +
                               shellQuote((dir / "d.zarr").string()) + " --downsample 2");
  EXPECT_EQ(bad.code, 3) << bad.err;
  EXPECT_FALSE(fs::exists(dir / "d.zarr"));
  std::string text;
  if (!python("g = zarr.open_group(" + Json(out).dump() +
                  ", 'r')\n"
                  "a = g['0']\n"
                  "d = (np.arange(40*33*27, dtype=np.int64) * 37 % 65536).astype('<u2').reshape(40, 33, 27)\n"
                  "assert a.chunks == (16, 16, 32), a.chunks\n"
                  "assert a.compressor.cname == 'lz4' and a.compressor.shuffle == 1, a.compressor\n"
                  "assert np.array_equal(a[:], d)\n"
                  "m = g.attrs['multiscales'][0]\n"
                  "assert [x['path'] for x in m['datasets']] == ['0', '1', '2']\n"
                  "assert m['datasets'][2]['coordinateTransformations'][0]['scale'] == [8.0, 8.0, 8.0]\n"
                  "assert g['2'].shape == (10, 9, 7)\n",
              text))
    GTEST_SKIP() << "zarr-python not available";
}

TEST(CliZarr, RenderWritesAnImageAndALayerStack) {
  test::TempDir dir;
  ASSERT_EQ(runCli("phantom --turns 1 --inner-radius 30 --outer-radius 60 --height 60 --segment-width 150 --quiet -o " +
                   shellQuote(dir.path().string()))
                .code,
            0);
  const std::string volume = shellQuote((dir / "volume.vdb").string());
  const std::string mesh = shellQuote((dir / "segments" / "segment_00.obj").string());
  const std::string image = (dir / "r.zarr").string(), layers = (dir / "l.zarr").string();
  RunResult r = runCli("render --volume " + volume + " --mesh " + mesh + " -o " + shellQuote(image) +
                       " --bit-depth float32 --levels 3 --quiet");
  ASSERT_EQ(r.code, 0) << r.err;
  // --levels is for zarr outputs: refused before any work for a TIFF.
  const RunResult tiff = runCli("render --volume " + volume + " --mesh " + mesh + " -o " +
                                shellQuote((dir / "r.tif").string()) + " --levels 2 --quiet");
  EXPECT_EQ(tiff.code, 2) << tiff.err;
  EXPECT_NE(tiff.err.find("--levels is for .zarr outputs"), std::string::npos) << tiff.err;
  r = runCli("render --volume " + volume + " --mesh " + mesh + " --layers " + shellQuote(layers) +
             " --layer-count 9 --quiet");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(Json::parse(test::readFile(dir / "l.zarr.json"))["format"], "zarr");
  std::string text;
  if (!python("g = zarr.open_group(" + Json(image).dump() +
                  ", 'r')\n"
                  "a = g['0']\n"
                  "assert a.ndim == 2 and a.dtype == np.float32 and a.chunks == (128, 128), (a.shape, a.chunks)\n"
                  "assert [g[str(k)].shape for k in range(3)] == [tuple((n + 2**k - 1) // 2**k for n in a.shape) "
                  "for k in range(3)], [g[str(k)].shape for k in range(3)]\n"
                  "assert len(g.attrs['multiscales'][0]['datasets']) == 3\n"
                  "assert g.attrs['unfurl']['unfurl:method'] == 'composite'\n"
                  "l = zarr.open_group(" +
                  Json(layers).dump() +
                  ", 'r')['0']\n"
                  "assert l.shape == (9,) + a.shape and l.dtype == np.uint16 and l.chunks == (9, 128, 128)\n"
                  "assert l[:].max() > 0\n",
              text))
    GTEST_SKIP() << "zarr-python not available";
}

}  // namespace
