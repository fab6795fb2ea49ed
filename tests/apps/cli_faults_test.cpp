// Faults through the CLI: unwritable and missing output folders, a full disk (a child whose file
// size limit is tiny, and stdout on /dev/full), SIGINT at random points of `unfurl render`,
// `unfurl flatten` and `unfurl merge` (exit 6, nothing left behind), and byte-identical outputs
// for 1 and 2 threads and across runs (flatten, render, merge).

#include <fcntl.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <map>
#include <random>
#include <regex>
#include <string>
#include <thread>
#include <vector>

#include "cli_runner.hpp"
#include "test_support.hpp"
#include "unfurl/segment/io.hpp"

extern char** environ;

namespace {

namespace fs = std::filesystem;
using namespace unfurl;

using test::RunResult;
using test::shellQuote;

/// Runs `prefix; unfurl arguments` in sh (the prefix sets limits, e.g. ulimit -f).
RunResult runCli(const std::string& arguments, const std::string& prefix = "", const std::string& stdoutTo = "") {
  return test::runCommand(shellQuote(UNFURL_CLI), arguments, prefix, stdoutTo);
}

/// Starts the CLI directly (no shell), sends SIGINT after `delay` (none if 0), returns its exit code
/// or -N when signal N ended it.
int runInterrupted(const std::vector<std::string>& arguments, std::chrono::milliseconds delay, std::string* err) {
  test::TempDir io;
  const std::string errPath = (io / "err").string();
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addopen(&actions, 0, "/dev/null", O_RDONLY, 0);
  posix_spawn_file_actions_addopen(&actions, 1, "/dev/null", O_WRONLY, 0);
  posix_spawn_file_actions_addopen(&actions, 2, errPath.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  std::vector<std::string> args{UNFURL_CLI};
  args.insert(args.end(), arguments.begin(), arguments.end());
  std::vector<char*> argv;
  for (std::string& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  pid_t pid = 0;
  const int spawned = posix_spawn(&pid, UNFURL_CLI, &actions, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&actions);
  if (spawned != 0) {
    ADD_FAILURE() << "cannot start " << UNFURL_CLI;
    return -2;
  }
  if (delay.count() > 0) {
    std::this_thread::sleep_for(delay);
    ::kill(pid, SIGINT);
  }
  int status = 0;
  ::waitpid(pid, &status, 0);
  if (err) *err = test::readFile(errPath);
  return WIFEXITED(status) ? WEXITSTATUS(status) : WIFSIGNALED(status) ? -WTERMSIG(status) : -1000;
}

std::size_t entries(const fs::path& dir) {
  return std::size_t(std::distance(fs::directory_iterator(dir), fs::directory_iterator()));
}

/// A 60 × 40 sheet bent into a cylinder patch: flattens in well under a second.
fs::path writeSheet(const test::TempDir& dir) {
  const fs::path path = dir / "sheet.obj";
  segment::writeObj(path, test::makeCylinderPatch(60, 40, 30.0, 2.0, 40.0));
  return path;
}

void expectOneErrorLineNaming(const RunResult& r, const std::string& what) {
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
  EXPECT_EQ(r.err.rfind("unfurl: error: ", 0), 0u) << r.err;
  EXPECT_NE(r.err.find(what), std::string::npos) << "'" << what << "' not in: " << r.err;
}

TEST(CliFaults, MissingOutputFolderIsAnIoErrorNamingIt) {
  test::TempDir dir;
  const fs::path mesh = writeSheet(dir);
  const fs::path target = dir / "no" / "such" / "folder" / "flat.obj";
  const RunResult r = runCli("flatten " + shellQuote(mesh.string()) + " -o " + shellQuote(target.string()));
  EXPECT_EQ(r.code, 4) << r.err;
  expectOneErrorLineNaming(r, target.string());
  EXPECT_NE(r.err.find("output folder does not exist"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(dir / "no"));
}

TEST(CliFaults, UnwritableOutputFolderIsAnIoErrorAndLeavesNothing) {
  test::TempDir dir;
  const fs::path mesh = writeSheet(dir);
  // Permission bits do not stop root: then /proc (never writable) is the unwritable folder.
  fs::path folder = dir / "read-only";
  if (::geteuid() == 0) {
    folder = "/proc";
  } else {
    fs::create_directory(folder);
    fs::permissions(folder, fs::perms::owner_read | fs::perms::owner_exec);
  }
  const fs::path target = folder / "unfurl-faults-test.obj";
  const RunResult r = runCli("flatten " + shellQuote(mesh.string()) + " -o " + shellQuote(target.string()));
  EXPECT_EQ(r.code, 4) << r.err;
  expectOneErrorLineNaming(r, target.string());
  EXPECT_FALSE(fs::exists(target));
  if (folder != "/proc") {
    EXPECT_EQ(entries(folder), 0u);
    fs::permissions(folder, fs::perms::owner_all);
  }
}

// A full disk: the child may write only 16 KiB per file (RLIMIT_FSIZE, SIGXFSZ ignored so the
// write fails with EFBIG instead of killing it). Every writer must fail with an I/O error naming
// its output and remove its temporary.
TEST(CliFaults, AFullDiskIsAnIoErrorAndLeavesNoPartialFile) {
  test::TempDir dir;
  const fs::path mesh = writeSheet(dir);
  const fs::path out = dir / "out";
  fs::create_directory(out);
  const std::string limit = "trap '' XFSZ; ulimit -f 16";
  {
    SCOPED_TRACE("flatten");
    const RunResult r = runCli(
        "flatten " + shellQuote(mesh.string()) + " --method lscm -o " + shellQuote((out / "flat.obj").string()), limit);
    EXPECT_EQ(r.code, 4) << r.err;
    expectOneErrorLineNaming(r, (out / "flat.obj").string());
    EXPECT_EQ(entries(out), 0u);
  }
  {
    SCOPED_TRACE("ingest");
    std::string nrrd = "NRRD0004\ntype: float\ndimension: 3\nsizes: 64 64 16\nendian: little\nencoding: raw\n\n";
    for (int i = 0; i < 64 * 64 * 16; ++i) {
      const float v = float(i % 977) + 0.25f;
      nrrd.append(reinterpret_cast<const char*>(&v), 4);
    }
    test::writeFile(dir / "v.nrrd", nrrd);
    const RunResult r = runCli(
        "ingest " + shellQuote((dir / "v.nrrd").string()) + " -o " + shellQuote((out / "v.vdb").string()), limit);
    EXPECT_EQ(r.code, 4) << r.err;
    expectOneErrorLineNaming(r, (out / "v.vdb").string());
    EXPECT_EQ(entries(out), 0u);
  }
  ASSERT_EQ(runCli("phantom --turns 1.5 --outer-radius 100 --height 60 -o " + shellQuote((dir / "p").string())).code,
            0);
  const std::string volume = shellQuote((dir / "p" / "volume.vdb").string());
  const std::string segment = shellQuote((dir / "p" / "segments" / "segment_00.obj").string());
  for (const char* name : {"r.tif", "r.exr"}) {
    SCOPED_TRACE(std::string("render ") + name);
    const RunResult r = runCli(
        "render --volume " + volume + " --mesh " + segment + " --method abfpp -o " + shellQuote((out / name).string()),
        limit);
    EXPECT_EQ(r.code, 4) << r.err;
    expectOneErrorLineNaming(r, (out / name).string());
    EXPECT_EQ(entries(out), 0u);
  }
  {
    SCOPED_TRACE("ppm export");
    const RunResult r =
        runCli("ppm export " + segment + " --method abfpp -o " + shellQuote((out / "m.ppm").string()), limit);
    EXPECT_EQ(r.code, 4) << r.err;
    expectOneErrorLineNaming(r, (out / "m.ppm").string());
    EXPECT_EQ(entries(out), 0u);
  }
}

// Output on /dev/full: what the CLI prints (here --json) fails to be written; that is an error,
// not a silent success.
TEST(CliFaults, StdoutOnAFullDeviceIsAnError) {
  if (!fs::exists("/dev/full")) GTEST_SKIP() << "/dev/full not available";
  test::TempDir dir;
  const fs::path mesh = writeSheet(dir);
  const RunResult r = runCli("info --json " + shellQuote(mesh.string()), "", "/dev/full");
  EXPECT_EQ(r.code, 4) << r.err;
  expectOneErrorLineNaming(r, "stdout");
}

// Interrupted at random moments (uniform over the middle of an uninterrupted run's duration), a
// render, a flatten or a merge exits with CANCELLED (6) and leaves no file, not even a temporary. A
// signal that comes before main() installs its handler ends the process before it wrote anything
// (also checked); one that comes after the end finds the full output written, equal to the reference.
TEST(CliFaults, SigintAtRandomPointsOfRenderFlattenAndMergeLeavesNothing) {
  test::TempDir dir;
  ASSERT_EQ(runCli("phantom --turns 1.5 --outer-radius 100 --height 60 -o " + shellQuote((dir / "p").string())).code,
            0);
  const fs::path segments = dir / "p" / "segments", volume = dir / "p" / "volume.vdb";
  ASSERT_TRUE(fs::exists(segments / "segment_00.obj"));
  // Big enough that the isometric flatten takes a while after the start-up.
  const fs::path sheet = dir / "big_sheet.obj";
  segment::writeObj(sheet, test::makeCylinderPatch(120, 80, 60.0, 2.0, 80.0));
  const std::vector<std::string> renderOptions{"--sampling", "composite", "--filter", "median",
                                               "-r",         "4",         "--scale",  "2"};
  const auto command = [&](const std::string& name, const fs::path& out) {
    std::vector<std::string> c{name};
    if (name == "render") {
      c.insert(c.end(), {"--volume", volume.string(), "--mesh", (segments / "segment_00.obj").string(), "--method",
                         "abfpp", "--mask", (out / "mask.tif").string()});
    } else if (name == "flatten") {
      c.insert(c.end(), {sheet.string(), "--method", "isometric"});
    } else {
      for (const char* s : {"segment_00.obj", "segment_01.obj", "segment_02.obj"}) c.push_back((segments / s).string());
      c.insert(c.end(), {"--seam-aware", "--volume", volume.string(), "--sources", (out / "from.tif").string()});
    }
    if (name != "flatten") c.insert(c.end(), renderOptions.begin(), renderOptions.end());
    c.insert(c.end(), {"-o", (out / (name == "flatten" ? "f.obj" : "r.tif")).string()});
    return c;
  };
  std::mt19937 random(20240917);
  // The process's start-up (loading its libraries, before the SIGINT handler is installed): the
  // delays fall after it, inside the work.
  double startup = 1e9;
  for (int run = 0; run < 2; ++run) {
    const auto t0 = std::chrono::steady_clock::now();
    ASSERT_EQ(runInterrupted({"--version"}, std::chrono::milliseconds(0), nullptr), 0);
    startup =
        std::min(startup, std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
  }
  for (const std::string name : {"render", "flatten", "merge"}) {
    const fs::path reference = dir / (name + "_reference");
    fs::create_directory(reference);
    // The shorter of two uninterrupted runs: a load spike during one must not push every delay past
    // the end of the work.
    double full = 0.0;
    for (int run = 0; run < 2; ++run) {
      const auto t0 = std::chrono::steady_clock::now();
      ASSERT_EQ(runInterrupted(command(name, reference), std::chrono::milliseconds(0), nullptr), 0) << name;
      const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
      full = run == 0 ? ms : std::min(full, ms);
    }
    const fs::path result = name == "flatten" ? "f.obj" : "r.tif";
    // At least 4 interruptions, and more (up to 12) until one lands in the work: on a loaded machine
    // a run can end before its delay or be stopped in its start-up.
    int cancelled = 0;
    for (int trial = 0; trial < 4 || (cancelled == 0 && trial < 12); ++trial) {
      const fs::path out = dir / (name + std::to_string(trial));
      fs::create_directory(out);
      const double work = std::max(full - startup, 0.2 * full);
      const auto delay = std::chrono::milliseconds(
          int(full - work + std::uniform_real_distribution<double>(0.1, 0.75)(random) * work));
      std::string err;
      const int code = runInterrupted(command(name, out), delay, &err);
      SCOPED_TRACE(name + " interrupted after " + std::to_string(delay.count()) + " of " + std::to_string(int(full)) +
                   " ms, exit " + std::to_string(code) + ": " + err);
      if (code == 0) {
        EXPECT_EQ(test::readFile(out / result), test::readFile(reference / result));
        for (const auto& e : fs::directory_iterator(out)) EXPECT_NE(e.path().filename().string()[0], '.') << e.path();
        continue;
      }
      EXPECT_TRUE(code == 6 || code == -SIGINT);
      EXPECT_EQ(entries(out), 0u) << "left behind in " << out;
      if (code == 6) {
        ++cancelled;
        EXPECT_EQ(err.rfind("unfurl: error: ", 0), 0u);
        EXPECT_TRUE(err.size() > 10 && err.substr(err.size() - 10) == "cancelled\n");
      }
    }
    EXPECT_GT(cancelled, 0) << name << ": no run was cancelled: the delays miss the work on this machine";
  }
}

// Runs `unfurl <arguments> --threads N` with N = 1, 2 and 2 again, each writing into its own folder
// (the arguments name it as OUT: "OUT/m.tif"), and expects every file the three runs wrote to be
// byte-identical; JSON files are compared without what a run measures of itself (timings, memory,
// threads) and with the folder's name as OUT.
void expectIdenticalFilesOnOneAndTwoThreadsAndAcrossRuns(const test::TempDir& dir, const std::string& name,
                                                         const std::string& arguments) {
  SCOPED_TRACE(name);
  const auto normalized = [](std::string text, const std::string& folder) {
    // What a run measures of itself: its timings, its memory, its thread count.
    static const std::regex measured(R"re("[a-z_]*(seconds|rss_mb|threads)": [^,\n}]*)re");
    text = std::regex_replace(text, measured, "");
    for (std::size_t k = text.find(folder); k != std::string::npos; k = text.find(folder, k))
      text.replace(k, folder.size(), "OUT");
    return text;
  };
  std::vector<std::map<std::string, std::string>> runs;
  for (const char* threads : {"1", "2", "2"}) {
    const fs::path out = dir / (name + std::to_string(runs.size()));
    fs::create_directory(out);
    std::string command = arguments;
    for (std::size_t k = command.find("OUT"); k != std::string::npos; k = command.find("OUT", k + 1))
      command.replace(k, 3, out.string());
    const RunResult r = runCli(command + " --threads " + threads);
    ASSERT_EQ(r.code, 0) << r.err;
    std::map<std::string, std::string> files;
    for (const auto& e : fs::directory_iterator(out)) {
      const std::string file = e.path().filename().string(), bytes = test::readFile(e.path());
      files[file] =
          file.size() > 5 && file.substr(file.size() - 5) == ".json" ? normalized(bytes, out.string()) : bytes;
    }
    ASSERT_FALSE(files.empty());
    runs.push_back(std::move(files));
  }
  for (std::size_t k = 1; k < runs.size(); ++k) {
    ASSERT_EQ(runs[k].size(), runs[0].size());
    for (const auto& [file, bytes] : runs[0]) EXPECT_TRUE(runs[k].at(file) == bytes) << file << ", run " << k;
  }
}

TEST(CliFaults, FlattenWritesIdenticalBytesOnOneAndTwoThreadsAndAcrossRuns) {
  test::TempDir dir;
  const std::string sheet = shellQuote(writeSheet(dir).string());
  for (const std::string method : {"abfpp", "lscm", "isometric", "mm"})
    expectIdenticalFilesOnOneAndTwoThreadsAndAcrossRuns(dir, method,
                                                        "flatten " + sheet + " --method " + method + " -o OUT/f.obj");
}

// The render (image, mask, preview, spacing maps) and the merge (canvas render, sources map, mask,
// seam report and heatmaps) of the phantom.
TEST(CliFaults, RenderAndMergeWriteIdenticalBytesOnOneAndTwoThreadsAndAcrossRuns) {
  test::TempDir dir;
  ASSERT_EQ(runCli("phantom --turns 1.5 --outer-radius 100 --height 60 -o " + shellQuote((dir / "p").string())).code,
            0);
  const std::string volume = shellQuote((dir / "p" / "volume.vdb").string());
  const fs::path segments = dir / "p" / "segments";
  const std::string segment = shellQuote((segments / "segment_00.obj").string());
  expectIdenticalFilesOnOneAndTwoThreadsAndAcrossRuns(
      dir, "render",
      "render --volume " + volume + " --mesh " + segment + " --neighbours " +
          shellQuote((segments / "segment_01.obj").string()) +
          " --sampling composite --filter median -r 3 --tile 64 --mask OUT/mask.tif --preview OUT/p.png"
          " --spacing-map OUT/front.tif --spacing-back-map OUT/back.tif -o OUT/r.tif");
  expectIdenticalFilesOnOneAndTwoThreadsAndAcrossRuns(
      dir, "render_exr",
      "render --volume " + volume + " --mesh " + segment + " --layers OUT/l.exr --layer-count 5 --tile 64");
  std::string inputs;
  for (const char* s : {"segment_00.obj", "segment_01.obj", "segment_02.obj"})
    inputs += shellQuote((segments / s).string()) + " ";
  expectIdenticalFilesOnOneAndTwoThreadsAndAcrossRuns(
      dir, "merge",
      "merge " + inputs + "--seam-aware --volume " + volume +
          " --tile 64 --sources OUT/from.tif --mask OUT/mask.tif -o OUT/m.tif");
}

}  // namespace
