// The malformed-input corpus (tests/data/malformed/, see its make_malformed.py and manifest.tsv)
// through the CLI: every case must exit with its code, print one error line naming the file and
// the problem, finish quickly under a memory limit (declared sizes must not be allocated) and leave
// no output file. Also: the same files under non-UTF-8 names, and the shared negative meshes
// (../shared/data/meshes/negative/), which flatten must refuse cleanly or handle.

#include <gtest/gtest.h>
#include <sys/wait.h>

#include <algorithm>
#include <chrono>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "cli_runner.hpp"
#include "test_support.hpp"
#include "unfurl/segment/io.hpp"

namespace {

namespace fs = std::filesystem;
using namespace unfurl;

#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
constexpr bool kSanitized = true;
#elif defined(__has_feature)
#if __has_feature(address_sanitizer) || __has_feature(thread_sanitizer)
constexpr bool kSanitized = true;
#else
constexpr bool kSanitized = false;
#endif
#else
constexpr bool kSanitized = false;
#endif

const fs::path kCorpus = UNFURL_MALFORMED_DIR;

using test::RunResult;
using test::shellQuote;

/// Runs the CLI with a 2 GB address-space limit (not under sanitizers: their shadow memory needs
/// far more) and a 60 s timeout: a reader that tries to allocate what a header claims fails here.
RunResult runCli(const std::string& arguments) {
  return test::runCommand("timeout -s KILL 60 " + shellQuote(UNFURL_CLI), arguments,
                          kSanitized ? "" : "ulimit -v 2097152");
}

struct Case {
  std::string path, kind;
  int code = 0;
  std::vector<std::string> fragments;
  std::string what;
};

std::vector<std::string> split(const std::string& text, char separator) {
  std::vector<std::string> parts;
  std::stringstream in(text);
  for (std::string part; std::getline(in, part, separator);) parts.push_back(part);
  return parts;
}

std::vector<Case> loadManifest() {
  std::vector<Case> cases;
  std::ifstream in(kCorpus / "manifest.tsv");
  for (std::string line; std::getline(in, line);) {
    if (line.empty() || line[0] == '#') continue;
    const std::vector<std::string> f = split(line, '\t');
    if (f.size() != 5) throw std::runtime_error("manifest.tsv: bad line: " + line);
    cases.push_back({f[0], f[1], std::stoi(f[2]), split(f[3], '|'), f[4]});
  }
  return cases;
}

std::size_t entries(const fs::path& dir) {
  return std::size_t(std::distance(fs::directory_iterator(dir), fs::directory_iterator()));
}

/// One line "unfurl: error: ..." naming the path and every fragment, after any warning lines (what
/// the command noticed before it failed); nothing on stdout.
void expectCleanFailure(const RunResult& r, int code, const std::string& path, const std::vector<std::string>& parts) {
  EXPECT_EQ(r.code, code) << r.err;
  std::string error = r.err;
  while (error.rfind("unfurl: warning: ", 0) == 0 && error.find('\n') != std::string::npos) {
    error.erase(0, error.find('\n') + 1);
  }
  EXPECT_EQ(std::count(error.begin(), error.end(), '\n'), 1) << r.err;
  EXPECT_EQ(error.rfind("unfurl: error: ", 0), 0u) << r.err;
  EXPECT_NE(error.find(path), std::string::npos) << "the message does not name " << path << ": " << r.err;
  // The problem is checked in the message without the path (a file name must not satisfy it).
  std::string message = error;
  for (std::size_t at; !path.empty() && (at = message.find(path)) != std::string::npos;) message.erase(at, path.size());
  for (const std::string& part : parts)
    EXPECT_NE(message.find(part), std::string::npos) << "'" << part << "' not in: " << r.err;
  EXPECT_EQ(r.out, "");
  EXPECT_LT(r.seconds, 20.0) << "slow to fail";
}

/// A tiny .vdb for `ppm import` (ingested from an 8³ NRRD).
fs::path tinyVolume(const test::TempDir& dir) {
  std::string nrrd = "NRRD0004\ntype: uint8\ndimension: 3\nsizes: 8 8 8\nencoding: raw\n\n";
  nrrd.append(512, char(100));
  test::writeFile(dir / "tiny.nrrd", nrrd);
  const RunResult r =
      runCli("ingest " + shellQuote((dir / "tiny.nrrd").string()) + " -o " + shellQuote((dir / "tiny.vdb").string()));
  EXPECT_EQ(r.code, 0) << r.err;
  return dir / "tiny.vdb";
}

/// The commands a case runs: `info` reads it as the CLI's first step would; the writing command
/// must leave its output folder empty.
void runCase(const Case& c, const fs::path& path) {
  const std::string p = shellQuote(path.string());
  test::TempDir out;
  if (c.kind == "mesh" || c.kind == "volume" || c.kind == "vdb") {
    SCOPED_TRACE("info");
    expectCleanFailure(runCli("info " + p), c.code, path.string(), c.fragments);
  }
  if (c.kind == "mesh") {
    SCOPED_TRACE("flatten");
    expectCleanFailure(runCli("flatten " + p + " -o " + shellQuote((out / "flat.obj").string())), c.code, path.string(),
                       c.fragments);
  } else if (c.kind == "volume" || c.kind == "volume-data") {
    SCOPED_TRACE("ingest");
    expectCleanFailure(runCli("ingest " + p + " -o " + shellQuote((out / "v.vdb").string())), c.code, path.string(),
                       c.fragments);
  } else if (c.kind == "ppm") {
    SCOPED_TRACE("ppm import");
    test::TempDir work;
    const fs::path volume = tinyVolume(work);
    expectCleanFailure(runCli("ppm import " + p + " --volume " + shellQuote(volume.string()) + " -o " +
                              shellQuote((out / "r.tif").string())),
                       c.code, path.string(), c.fragments);
  } else if (c.kind == "vdb") {
    // A volume unfurl opens (not ingests): render a valid triangle with it.
    SCOPED_TRACE("render");
    test::TempDir work;
    test::writeFile(work / "tri.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n");
    expectCleanFailure(runCli("render --volume " + p + " --mesh " + shellQuote((work / "tri.obj").string()) +
                              " --method abfpp -o " + shellQuote((out / "r.tif").string())),
                       c.code, path.string(), c.fragments);
  } else if (c.kind == "render") {
    // A surface that reads fine but whose render would be absurdly large: the output is named.
    SCOPED_TRACE("render");
    test::TempDir work;
    const fs::path volume = tinyVolume(work);
    const fs::path image = out / "r.tif";
    expectCleanFailure(runCli("render --volume " + shellQuote(volume.string()) + " --mesh " + p +
                              " --method abfpp -o " + shellQuote(image.string())),
                       c.code, image.string(), c.fragments);
  } else {
    ADD_FAILURE() << "unknown kind " << c.kind;
  }
  EXPECT_EQ(entries(out.path()), 0u) << "output left in " << out.path();
}

// gtest prints parameters in failure messages and ctest test names: the path says it all.
void PrintTo(const Case& c, std::ostream* os) { *os << c.path; }

class MalformedInput : public testing::TestWithParam<Case> {};

TEST_P(MalformedInput, FailsCleanlyNamingTheFileAndTheProblem) {
  const Case& c = GetParam();
  SCOPED_TRACE(c.path + ": " + c.what);
  runCase(c, kCorpus / c.path);
}

std::string caseName(const testing::TestParamInfo<Case>& info) {
  std::string name = info.param.path;
  for (char& ch : name)
    if (!std::isalnum(static_cast<unsigned char>(ch))) ch = '_';
  return name;
}

INSTANTIATE_TEST_SUITE_P(Corpus, MalformedInput, testing::ValuesIn(loadManifest()), caseName);

TEST(MalformedCorpus, HasAtLeastThirtyCasesOfEveryKind) {
  const std::vector<Case> cases = loadManifest();
  EXPECT_GE(cases.size(), 30u);
  for (const char* kind : {"mesh", "volume", "volume-data", "vdb", "ppm", "render"}) {
    EXPECT_TRUE(std::any_of(cases.begin(), cases.end(), [&](const Case& c) { return c.kind == kind; })) << kind;
  }
  for (const Case& c : cases) EXPECT_TRUE(fs::exists(kCorpus / c.path)) << c.path;
}

// Paths are bytes on Linux: a name that is not UTF-8 must be read, and named in messages, as is.
TEST(MalformedCorpus, NonUtf8PathsAreReadAndNamedAsGiven) {
  test::TempDir dir;
  const fs::path folder = dir / "scans \xff\xfe";
  fs::create_directories(folder);
  segment::writeObj(folder / "good \xe9.obj", test::makeGrid(2, 2));
  const RunResult good = runCli("info " + shellQuote((folder / "good \xe9.obj").string()));
  EXPECT_EQ(good.code, 0) << good.err;
  const auto byPath = [](const std::string& p) {
    const std::vector<Case> cases = loadManifest();
    return *std::find_if(cases.begin(), cases.end(), [&](const Case& c) { return c.path == p; });
  };
  const Case mesh = byPath("obj/index_out_of_range.obj");
  fs::copy_file(kCorpus / mesh.path, folder / "bad \xc3(.obj");
  runCase(mesh, folder / "bad \xc3(.obj");
  const Case surface = byPath("tifxyz/nan_coordinates");
  fs::copy(kCorpus / surface.path, folder / "surface \x80", fs::copy_options::recursive);
  runCase(surface, folder / "surface \x80");
  const Case volume = byPath("nrrd/truncated_raw.nrrd");
  fs::copy_file(kCorpus / volume.path, folder / "vol \xfe.nrrd");
  runCase(volume, folder / "vol \xfe.nrrd");
}

// The team's negative meshes (closed, several components, holes, non-manifold, Möbius...):
// `unfurl flatten` refuses each with one error line naming it (and leaves nothing), or handles it
// (holes filled, components packed, orientation fixed) and writes a readable OBJ. Never a crash.
TEST(MalformedCorpus, SharedNegativeMeshesAreRefusedCleanlyOrHandled) {
  UNFURL_REQUIRE_SHARED_DATA(shared);
  const fs::path negative = shared / "meshes" / "negative";
  if (!fs::is_directory(negative)) GTEST_SKIP() << negative << " not found: skipping";
  std::vector<fs::path> meshes;
  for (const auto& entry : fs::directory_iterator(negative)) meshes.push_back(entry.path());
  std::sort(meshes.begin(), meshes.end());
  ASSERT_FALSE(meshes.empty());
  std::size_t refused = 0;
  for (const fs::path& mesh : meshes) {
    SCOPED_TRACE(mesh.string());
    test::TempDir out;
    const RunResult r =
        runCli("flatten " + shellQuote(mesh.string()) + " --method lscm -o " + shellQuote((out / "f.obj").string()));
    ASSERT_GE(r.code, 0) << "killed: " << r.err;
    if (r.code == 0) {
      EXPECT_NO_THROW(segment::readObj(out / "f.obj"));
      continue;
    }
    ++refused;
    EXPECT_TRUE(r.code == 3 || r.code == 4 || r.code == 5) << "exit " << r.code << ": " << r.err;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
    EXPECT_NE(r.err.find(mesh.string()), std::string::npos) << r.err;
    EXPECT_EQ(entries(out.path()), 0u);
  }
  EXPECT_GT(refused, 0u) << "every negative mesh flattened: the corpus lost its point";
}

}  // namespace
