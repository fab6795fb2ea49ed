// unfurl-mpi render under mpirun: every output file byte-identical to `unfurl render`'s on 1, 2 and
// 4 ranks (TIFF with mask and preview, layer stacks as zarr and TIFF folders, zarr images); a rank
// that dies stops the job with a message naming it and its unit; `batch` of a manifest equals its
// jobs run one by one.

#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <filesystem>
#include <functional>
#include <map>
#include <memory>
#include <sstream>
#include <string>

#include "cli_runner.hpp"
#include "test_support.hpp"
#include "zarr_http_server.hpp"

using namespace unfurl;
namespace fs = std::filesystem;

namespace {

using test::RunResult;
std::string quote(const std::string& s) { return test::shellQuote(s); }
RunResult runShell(const std::string& command) { return test::runCommand(command, ""); }

RunResult runCli(const std::string& arguments) { return runShell(quote(UNFURL_CLI) + " " + arguments); }

// mpirun as root needs --allow-run-as-root; --oversubscribe lets 4 ranks share 2 cores.
RunResult runMpi(int ranks, const std::string& arguments, const std::string& env = "") {
  const std::string root = ::geteuid() == 0 ? " --allow-run-as-root" : "";
  // env ("NAME=value ..."): exported for mpirun and the ranks it starts.
  return test::runCommand(quote(UNFURL_MPIEXEC) + root + " --oversubscribe -np " + std::to_string(ranks) + " " +
                              quote(UNFURL_MPI_CLI) + " " + arguments,
                          "", env.empty() ? "" : "export " + env);
}

// Every regular file under `root` (or `root` itself), by relative path, with its bytes; not a layer
// folder's sidecar layers.json (it holds the flattening's seconds).
std::map<std::string, std::string> filesUnder(const fs::path& root) {
  std::map<std::string, std::string> files;
  if (fs::is_regular_file(root)) {
    files[root.filename().string()] = test::readFile(root);
    return files;
  }
  for (const auto& e : fs::recursive_directory_iterator(root)) {
    if (e.is_regular_file() && e.path().filename() != "layers.json")
      files[fs::relative(e.path(), root).string()] = test::readFile(e.path());
  }
  return files;
}

// The small phantom of the CLI tests, made once.
class MpiRender : public ::testing::Test {
protected:
  static void SetUpTestSuite() {
    s_dir = std::make_unique<test::TempDir>();
    const RunResult r =
        runCli("phantom --turns 1.5 --outer-radius 100 --height 80 -q -o " + quote(s_dir->path().string()));
    ASSERT_EQ(r.code, 0) << r.err;
  }
  static void TearDownTestSuite() { s_dir.reset(); }

  // The render arguments for the phantom's first segment: 3 px per voxel unless `extra` says, 64-px tiles (so several
  // units of 128 px rows), with `extra` options and outputs.
  static std::string renderArgs(const std::string& extra) {
    return "render --volume " + quote((s_dir->path() / "volume.vdb").string()) + " --mesh " +
           quote((s_dir->path() / "segments" / "segment_00.obj").string()) +
           (extra.find("--scale") == std::string::npos ? " --scale 3" : "") + " --tile 64 -r 3 -q " + extra;
  }

  // `unfurl render` into dir/single and unfurl-mpi on 1, 2 and 4 ranks into dir/ranksN: every
  // output (the paths in `outputs`, relative to each folder) has the same bytes.
  // `command` makes the arguments from the options and outputs (default: renderArgs).
  static void expectSameAsSingleProcess(const std::string& options, const std::vector<std::string>& outputs,
                                        const std::vector<std::string>& outputOptions, const std::string& threads,
                                        const std::function<std::string(const std::string&)>& command = renderArgs) {
    test::TempDir dir;
    const auto args = [&](const fs::path& where) {
      std::string a = options;
      for (std::size_t k = 0; k < outputs.size(); ++k)
        a += " " + outputOptions[k] + " " + quote((where / outputs[k]).string());
      return command(a);
    };
    fs::create_directories(dir / "single");
    const RunResult single = runCli(args(dir / "single") + " --threads 2");
    ASSERT_EQ(single.code, 0) << single.err;
    for (int ranks : {1, 2, 4}) {
      const fs::path where = dir / ("ranks" + std::to_string(ranks));
      fs::create_directories(where);
      const RunResult r = runMpi(ranks, args(where) + " --threads " + threads);
      ASSERT_EQ(r.code, 0) << ranks << " ranks: " << r.err;
      for (const std::string& output : outputs) {
        const auto want = filesUnder(dir / "single" / output);
        const auto got = filesUnder(where / output);
        ASSERT_FALSE(want.empty()) << output;
        ASSERT_EQ(got.size(), want.size()) << output << " on " << ranks << " ranks";
        for (const auto& [name, bytes] : want) {
          ASSERT_TRUE(got.count(name)) << output << "/" << name << " missing on " << ranks << " ranks";
          EXPECT_TRUE(got.at(name) == bytes) << output << "/" << name << " differs on " << ranks << " ranks";
        }
      }
      // Nothing but the outputs (and the sidecar) is left: no partial stores or temporaries.
      for (const auto& e : fs::directory_iterator(where)) {
        const std::string name = e.path().filename().string();
        const bool expected = std::any_of(outputs.begin(), outputs.end(), [&](const std::string& o) {
          // the output, its sidecar, a merge's seam report and heatmaps beside it
          return name == o || name == o + ".json" || name.rfind(o + ".seams", 0) == 0;
        });
        EXPECT_TRUE(expected) << "left over: " << name;
      }
    }
  }

  // Runs `command` with " -o <a fresh folder>/x.tif" on 2 ranks, with `env` before it, and expects
  // it to fail without leaving x.tif.
  static RunResult failsWritingNothing(const std::string& command, const std::string& env = "") {
    test::TempDir dir;
    const RunResult r = runMpi(2, command + " -o " + quote((dir / "x.tif").string()), env);
    EXPECT_NE(r.code, 0);
    EXPECT_FALSE(fs::exists(dir / "x.tif"));
    return r;
  }

  // Renders `options` into dir/want/seg.zarr in one process and sets `args` to the arguments that
  // render the same into dir/got/seg.zarr (with --json).
  static void renderWantedZarr(const test::TempDir& dir, const std::string& options, std::string& args) {
    fs::create_directories(dir / "want");
    fs::create_directories(dir / "got");
    const RunResult single = runCli(renderArgs(options + " -o " + quote((dir / "want" / "seg.zarr").string())));
    ASSERT_EQ(single.code, 0) << single.err;
    args = renderArgs(options + " -o " + quote((dir / "got" / "seg.zarr").string()) + " --json");
  }

  // Expects dir/got/seg.zarr to hold the files of dir/want/seg.zarr, byte for byte.
  static void expectTheWantedZarr(const test::TempDir& dir) {
    const auto want = filesUnder(dir / "want" / "seg.zarr");
    const auto got = filesUnder(dir / "got" / "seg.zarr");
    ASSERT_EQ(got.size(), want.size());
    for (const auto& [name, bytes] : want) EXPECT_TRUE(got.count(name) && got.at(name) == bytes) << name;
  }

  static std::unique_ptr<test::TempDir> s_dir;
};
std::unique_ptr<test::TempDir> MpiRender::s_dir;

TEST_F(MpiRender, ATiffWithMaskAndPreviewIsByteIdenticalOnOneTwoAndFourRanks) {
  expectSameAsSingleProcess("--direction 1", {"seg.tif", "mask.tif", "seg.png"}, {"-o", "--mask", "--preview"}, "1");
}

TEST_F(MpiRender, AZarrImageIsByteIdenticalOnOneTwoAndFourRanks) {
  expectSameAsSingleProcess("--filter mean", {"seg.zarr"}, {"-o"}, "2");
}

// Pyramid levels: every rank builds the levels of its own units (a unit holds whole chunk rows of
// every level).
TEST_F(MpiRender, ZarrPyramidLevelsAreByteIdenticalOnOneTwoAndFourRanks) {
  expectSameAsSingleProcess("--scale 8 --levels 3 --filter mean", {"seg.zarr"}, {"-o"}, "1");
  expectSameAsSingleProcess("--scale 8 --levels 2 --layer-count 3", {"stack.zarr"}, {"--layers"}, "1");
}

TEST_F(MpiRender, ZarrAndTiffLayerStacksAreByteIdenticalOnOneTwoAndFourRanks) {
  expectSameAsSingleProcess("--layer-count 5 --bit-depth uint8", {"stack.zarr"}, {"--layers"}, "1");
  expectSameAsSingleProcess("--layer-count 3", {"stack"}, {"--layers"}, "1");
}

// `unfurl ppm import` of the first segment's per-pixel map: the same files from unfurl-mpi.
TEST_F(MpiRender, APpmImportIsByteIdenticalOnOneTwoAndFourRanks) {
  const fs::path ppm = s_dir->path() / "segment_00.ppm";
  if (!fs::exists(ppm)) {
    const RunResult exported = runCli("ppm export " + quote((s_dir->path() / "segments" / "segment_00.obj").string()) +
                                      " --scale 3 -q -o " + quote(ppm.string()));
    ASSERT_EQ(exported.code, 0) << exported.err;
  }
  const auto ppmImport = [&](const std::string& extra) {
    return "ppm import " + quote(ppm.string()) + " --volume " + quote((s_dir->path() / "volume.vdb").string()) +
           " --tile 64 -r 3 -q " + extra;
  };
  expectSameAsSingleProcess("--filter mean", {"seg.tif", "mask.tif"}, {"-o", "--mask"}, "1", ppmImport);
  expectSameAsSingleProcess("", {"seg.zarr"}, {"-o"}, "2", ppmImport);
  expectSameAsSingleProcess("--layer-count 3", {"stack.zarr"}, {"--layers"}, "1", ppmImport);
}

// `unfurl merge` of two segments with --volume: the merged canvas and its source image.
TEST_F(MpiRender, AMergedCanvasAndItsSourceImageAreByteIdenticalOnOneTwoAndFourRanks) {
  const auto segment = [&](int i) {
    return quote((s_dir->path() / "segments" / ("segment_0" + std::to_string(i) + ".obj")).string());
  };
  const auto mergeArgs = [&](const std::string& extra) {
    return "merge " + segment(0) + " " + segment(1) + " --volume " + quote((s_dir->path() / "volume.vdb").string()) +
           " --tile 64 -r 2 -q " + extra;
  };
  expectSameAsSingleProcess("--scale 2", {"m.tif", "src.tif"}, {"-o", "--sources"}, "1", mergeArgs);
  expectSameAsSingleProcess("--scale 2 --blend stretch", {"m.zarr"}, {"-o"}, "2", mergeArgs);
  // Without --volume there is nothing to distribute.
  test::TempDir dir;
  const RunResult r = runMpi(2, "merge " + segment(0) + " " + segment(1) + " -o " + quote((dir / "out").string()));
  EXPECT_EQ(r.code, 2) << r.err;
  EXPECT_NE(r.err.find("needs --volume"), std::string::npos) << r.err;
}

// A zarr volume: every rank reads its own chunks, and the summary counts the bytes they fetched.
TEST_F(MpiRender, TheJsonSummaryCountsTheChunkBytesTheRanksFetched) {
  test::TempDir dir;
  const fs::path store = dir / "volume.zarr";
  const RunResult ingest = runCli("ingest " + quote((s_dir->path() / "volume.vdb").string()) + " -q -o " +
                                  quote(store.string()) + " --chunks 32");
  ASSERT_EQ(ingest.code, 0) << ingest.err;
  const std::string segment = quote((s_dir->path() / "segments" / "segment_00.obj").string());
  const RunResult local = runCli("render --volume " + quote(store.string()) + " --mesh " + segment +
                                 " --tile 64 -q -o " + quote((dir / "a.tif").string()));
  ASSERT_EQ(local.code, 0) << local.err;
  const RunResult mpi = runMpi(2, "render --volume " + quote(store.string()) + " --mesh " + segment +
                                      " --tile 64 --json -o " + quote((dir / "b.tif").string()));
  ASSERT_EQ(mpi.code, 0) << mpi.err;
  EXPECT_TRUE(test::readFile(dir / "b.tif") == test::readFile(dir / "a.tif"))
      << "the image differs from unfurl render's";
  const auto number = [&](const std::string& key) {
    const std::size_t at = mpi.out.find("\"" + key + "\": ");
    return at == std::string::npos ? -1.0 : std::stod(mpi.out.substr(at + key.size() + 4));
  };
  EXPECT_GT(number("bytes_read"), 0.0) << mpi.out;
  EXPECT_GT(number("unit_seconds_mean"), 0.0) << mpi.out;
  EXPECT_GE(number("unit_seconds_max"), number("unit_seconds_mean")) << mpi.out;
  EXPECT_GE(number("coordinator_seconds_per_unit"), 0.0) << mpi.out;
}

// A volume served over HTTP whose chunks fail (HTTP 500 after every retry): the unit and the job
// fail naming the URL and the key, no output appears (a zarr output keeps only its resumable
// partial store), and once the server recovers --resume finishes it with the bytes of a local run.
TEST_F(MpiRender, AChunkThatCannotBeFetchedFailsTheJobNamingTheUrlAndKey) {
  test::TempDir dir;
  const RunResult ingest = runCli("ingest " + quote((s_dir->path() / "volume.vdb").string()) + " -q -o " +
                                  quote((dir / "volume.zarr").string()) + " --chunks 32");
  ASSERT_EQ(ingest.code, 0) << ingest.err;
  test::ZarrHttpServer server(dir.path());
  server.configure({{"fault", "500"}, {"count", -1}, {"match", "/0/1/"}});  // chunks only, not the metadata
  const std::string segment = quote((s_dir->path() / "segments" / "segment_00.obj").string());
  const std::string args =
      "render --volume " + quote(server.url("volume.zarr")) + " --mesh " + segment + " --tile 64 -q -o ";
  for (const char* name : {"x.tif", "x.zarr"}) {
    SCOPED_TRACE(name);
    const RunResult r = runMpi(2, args + quote((dir / name).string()));
    EXPECT_EQ(r.code, 4) << r.err;  // an I/O error
    EXPECT_NE(r.err.find("http://127.0.0.1:"), std::string::npos) << r.err;
    EXPECT_NE(r.err.find("/0/1/"), std::string::npos) << r.err;    // the chunk's key
    EXPECT_NE(r.err.find(", unit "), std::string::npos) << r.err;  // the unit it failed
    EXPECT_FALSE(fs::exists(dir / name));
  }
  EXPECT_TRUE(fs::exists(dir / "x.zarr.partial-units"));
  server.configure({{"fault", "none"}});
  const RunResult resumed = runMpi(2, args + quote((dir / "x.zarr").string()) + " --resume");
  ASSERT_EQ(resumed.code, 0) << resumed.err;
  const RunResult local = runCli("render --volume " + quote((dir / "volume.zarr").string()) + " --mesh " + segment +
                                 " --tile 64 -q -o " + quote((dir / "local" / "x.zarr").string()));
  ASSERT_EQ(local.code, 0) << local.err;
  // The store's metadata names the volume (a URL here, a folder there): compare the chunks.
  auto want = filesUnder(dir / "local" / "x.zarr"), got = filesUnder(dir / "x.zarr");
  want.erase(".zattrs"), got.erase(".zattrs");
  EXPECT_TRUE(got == want) << got.size() << " vs " << want.size() << " files";
}

TEST_F(MpiRender, TheJsonSummaryCountsTheWholeRender) {
  test::TempDir dir;
  const RunResult single = runCli(renderArgs("-o " + quote((dir / "a.tif").string()) + " --json"));
  ASSERT_EQ(single.code, 0) << single.err;
  const RunResult mpi = runMpi(2, renderArgs("-o " + quote((dir / "b.tif").string()) + " --json"));
  ASSERT_EQ(mpi.code, 0) << mpi.err;
  for (const char* key : {"\"covered_pixels\"", "\"samples\"", "\"width\"", "\"height\""}) {
    const auto line = [&](const std::string& out) {
      const std::size_t at = out.find(key);
      return at == std::string::npos ? std::string() : out.substr(at, out.find('\n', at) - at);
    };
    ASSERT_FALSE(line(single.out).empty()) << key;
    EXPECT_EQ(line(mpi.out), line(single.out));
  }
}

TEST_F(MpiRender, BadInputFailsOnEveryRankWithOneMessageAndTheExitCode) {
  const RunResult r = failsWritingNothing("render --volume " + quote((s_dir->path() / "none.vdb").string()) +
                                          " --mesh " + quote((s_dir->path() / "segments" / "segment_00.obj").string()));
  EXPECT_NE(r.err.find("none.vdb"), std::string::npos) << r.err;
}

TEST_F(MpiRender, ARankThatDiesStopsTheJobNamingItsUnit) {
  const RunResult r = failsWritingNothing(renderArgs("--scale 8"), "UNFURL_MPI_TEST_DIE_AFTER=1 ");
  // Rank 0 names the unit the dead rank held (mpirun names the rank and the signal).
  EXPECT_NE(r.err.find("rank 1: unit "), std::string::npos) << r.err;
}

TEST_F(MpiRender, ARankThatFailsStopsTheJobWithItsMessageRankAndUnit) {
  const RunResult r = failsWritingNothing(renderArgs("--scale 8"), "UNFURL_MPI_TEST_FAIL_AFTER=1 ");
  EXPECT_EQ(r.code, 4) << r.err;  // the I/O error's exit code
  EXPECT_NE(r.err.find("unfurl-mpi: error: rank 1, unit "), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("rank 1 fails after 1 finished units"), std::string::npos) << r.err;
}

TEST_F(MpiRender, AZarrRunKilledMidwayThenResumedGivesTheUninterruptedBytes) {
  test::TempDir dir;
  std::string args;
  ASSERT_NO_FATAL_FAILURE(renderWantedZarr(dir, " --scale 8 --filter mean --bit-depth uint8", args));
  // Rank 1 SIGKILLs itself after its first unit: the job stops, the store stays partial.
  const RunResult killed = runMpi(2, args, "UNFURL_MPI_TEST_DIE_AFTER=1 ");
  EXPECT_NE(killed.code, 0);
  EXPECT_NE(killed.err.find("rank 1: unit "), std::string::npos) << killed.err;
  EXPECT_FALSE(fs::exists(dir / "got" / "seg.zarr"));
  ASSERT_TRUE(fs::exists(dir / "got" / "seg.zarr.partial-units"));
  ASSERT_TRUE(fs::exists(dir / "got" / "seg.zarr.partial-units" / ".unfurl-units"));
  const RunResult resumed = runMpi(2, args + " --resume");
  ASSERT_EQ(resumed.code, 0) << resumed.err;
  EXPECT_EQ(resumed.out.find("\"units_skipped\": 0,"), std::string::npos) << resumed.out;  // something was kept
  EXPECT_FALSE(fs::exists(dir / "got" / "seg.zarr.partial-units"));
  expectTheWantedZarr(dir);
}

TEST_F(MpiRender, ResumeChecksTheChunksAgainstTheirRecords) {
  test::TempDir dir;
  std::string args;
  ASSERT_NO_FATAL_FAILURE(renderWantedZarr(dir, " --scale 8 --bit-depth uint8", args));
  ASSERT_NE(runMpi(2, args, "UNFURL_MPI_TEST_DIE_AFTER=1 ").code, 0);
  const fs::path partial = dir / "got" / "seg.zarr.partial-units";
  ASSERT_TRUE(fs::exists(partial / ".unfurl-units"));
  // Damage every chunk that is there: the records no longer match, every unit is rendered again.
  int damaged = 0;
  for (const auto& e : fs::recursive_directory_iterator(partial / "0")) {
    if (e.is_regular_file() && e.path().filename().string()[0] != '.') {
      test::writeFile(e.path(), "x");
      ++damaged;
    }
  }
  ASSERT_GT(damaged, 0);
  const RunResult resumed = runMpi(2, args + " --resume");
  ASSERT_EQ(resumed.code, 0) << resumed.err;
  EXPECT_NE(resumed.out.find("\"units_skipped\": 0,"), std::string::npos) << resumed.out;
  expectTheWantedZarr(dir);
}

TEST_F(MpiRender, ResumeIsRefusedForOutputsThatCannotResume) {
  test::TempDir dir;
  const RunResult r = runMpi(2, renderArgs("-o " + quote((dir / "x.tif").string()) + " --resume"));
  EXPECT_EQ(r.code, 3) << r.err;
  EXPECT_NE(r.err.find("--resume"), std::string::npos) << r.err;
}

// A manifest of the phantom's segments (TIFF, zarr image, zarr layer stack): the batch on 2 ranks
// writes what `unfurl render` writes for each job, and one summary with a record per job.
TEST_F(MpiRender, BatchOfAManifestEqualsTheJobsRunOneByOne) {
  test::TempDir dir;
  const std::string volume = (s_dir->path() / "volume.vdb").string();
  const auto segment = [&](int i) {
    return (s_dir->path() / "segments" / ("segment_0" + std::to_string(i) + ".obj")).string();
  };
  struct Job {
    std::string name, segment, outputKey, output, options, extra;
  };
  // a, b, c are small: each rendered whole by one rank; d is split into units over both.
  const std::vector<Job> jobs = {{"a", segment(0), "output", "a.tif", "--scale 2 --tile 64 -r 3", ""},
                                 {"b", segment(1), "output", "b.zarr", "--scale 2 --tile 64 --direction 1", ""},
                                 {"c", segment(0), "layers", "c.zarr", "--layer-count 3 --tile 64", ""},
                                 {"d", segment(1), "output", "d.zarr", "--scale 3 --tile 64", ", \"split\": true"}};
  std::string manifest = "{\"jobs\": [";
  fs::create_directories(dir / "single");
  for (std::size_t k = 0; k < jobs.size(); ++k) {
    const Job& j = jobs[k];
    const std::string flag = j.outputKey == "output" ? "-o" : "--layers";
    const RunResult single = runCli("render --volume " + quote(volume) + " --mesh " + quote(j.segment) + " " + flag +
                                    " " + quote((dir / "single" / j.output).string()) + " " + j.options + " -q");
    ASSERT_EQ(single.code, 0) << single.err;
    std::string options = "[";
    std::istringstream words(j.options);
    for (std::string w; words >> w;) options += (options.size() > 1 ? ", \"" : "\"") + w + "\"";
    manifest += std::string(k ? ", " : "") + "{\"name\": \"" + j.name + "\", \"volume\": \"" + volume +
                "\", \"segment\": \"" + j.segment + "\", \"" + j.outputKey + "\": \"" +
                (dir / "batch" / j.output).string() + "\", \"options\": " + options + "]" + j.extra + "}";
  }
  manifest += "]}";
  test::writeFile(dir / "manifest.json", manifest);
  fs::create_directories(dir / "batch");
  const RunResult r = runMpi(2, "batch " + quote((dir / "manifest.json").string()) + " -o " +
                                    quote((dir / "summary.json").string()) + " --json");
  ASSERT_EQ(r.code, 0) << r.err;
  for (const Job& j : jobs) {
    const auto want = filesUnder(dir / "single" / j.output);
    const auto got = filesUnder(dir / "batch" / j.output);
    ASSERT_FALSE(want.empty()) << j.output;
    ASSERT_EQ(got.size(), want.size()) << j.output;
    for (const auto& [name, bytes] : want)
      EXPECT_TRUE(got.count(name) && got.at(name) == bytes) << j.output << "/" << name;
  }
  const std::string summary = test::readFile(dir / "summary.json");
  for (const std::string key :
       {"\"kind\": \"batch\"", "\"ranks\": 2", "\"name\": \"a\"", "\"name\": \"c\"", "\"covered_pixels\"",
        "\"bytes_read\"", "\"units\"", "\"warnings\"", "\"flatten\"", "\"converged\"", "\"orientation\""}) {
    EXPECT_NE(summary.find(key), std::string::npos) << key << " not in " << summary;
  }
  // The small jobs went to both ranks (largest first, each to the least loaded), d to all of them.
  for (const std::string key : {"\"rank\": 0", "\"rank\": 1", "\"rank\": \"all\"", "\"estimated_pixels\""}) {
    EXPECT_NE(summary.find(key), std::string::npos) << key << " not in " << summary;
  }
  EXPECT_NE(r.out.find("\"kind\": \"batch\""), std::string::npos) << r.out;  // --json: the same summary
  // --resume: every output is there, so every job is skipped and nothing is rewritten.
  const RunResult again = runMpi(2, "batch " + quote((dir / "manifest.json").string()) + " --resume --json");
  ASSERT_EQ(again.code, 0) << again.err;
  int skipped = 0;
  for (std::size_t at = again.out.find("\"skipped\": true"); at != std::string::npos;
       at = again.out.find("\"skipped\": true", at + 1))
    ++skipped;
  EXPECT_EQ(skipped, 4) << again.out;
}

// A small job that fails on its rank: the batch fails naming it and the rank; the others are complete.
TEST_F(MpiRender, ABatchJobThatFailsOnItsRankStopsTheBatchNamingIt) {
  test::TempDir dir;
  const std::string segment = (s_dir->path() / "segments" / "segment_00.obj").string();
  test::writeFile(dir / "m.json",
                  "{\"jobs\": [{\"name\": \"good\", \"volume\": \"" + (s_dir->path() / "volume.vdb").string() +
                      "\", \"segment\": \"" + segment + "\", \"output\": \"" + (dir / "good.tif").string() +
                      "\"}, {\"name\": \"bad\", \"volume\": \"" + (dir / "none.vdb").string() + "\", \"segment\": \"" +
                      segment + "\", \"output\": \"" + (dir / "bad.tif").string() + "\"}]}");
  const RunResult r = runMpi(2, "batch " + quote((dir / "m.json").string()));
  EXPECT_NE(r.code, 0);
  EXPECT_NE(r.err.find("job 2 of 2 (bad) failed on rank "), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("none.vdb"), std::string::npos) << r.err;
  EXPECT_TRUE(fs::exists(dir / "good.tif"));
  EXPECT_FALSE(fs::exists(dir / "bad.tif"));
}

TEST_F(MpiRender, BatchRefusesABadManifestNamingTheJobAndTheField) {
  test::TempDir dir;
  test::writeFile(dir / "m.json",
                  "{\"jobs\": [{\"volume\": \"v.vdb\", \"segment\": \"s.obj\", \"output\": \"o.tif\"}, "
                  "{\"volume\": \"v.vdb\", \"output\": \"o.tif\"}]}");
  const RunResult r = runMpi(2, "batch " + quote((dir / "m.json").string()));
  EXPECT_EQ(r.code, 3) << r.err;
  EXPECT_NE(r.err.find("jobs[1]: \"segment\""), std::string::npos) << r.err;
  test::writeFile(dir / "n.json", "{\"jobs\": []}");
  const RunResult empty = runMpi(1, "batch " + quote((dir / "n.json").string()));
  EXPECT_EQ(empty.code, 3) << empty.err;
  EXPECT_NE(empty.err.find("no jobs"), std::string::npos) << empty.err;
}

}  // namespace
