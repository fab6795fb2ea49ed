// End-to-end tests of the unfurl executable: exit codes, the --json contract, error lines.

#include <gtest/gtest.h>
#include <sys/wait.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>

#include "cli_runner.hpp"
#include "test_support.hpp"
#include "unfurl/core/tiled_image.hpp"
#include "unfurl/segment/io.hpp"
#include "unfurl/segment/tifxyz.hpp"

using namespace unfurl;
namespace fs = std::filesystem;

namespace {

using test::RunResult;
using test::shellQuote;

RunResult runCli(const std::string& arguments) { return test::runCommand(shellQuote(UNFURL_CLI), arguments); }

std::size_t lineCount(const std::string& s) { return std::size_t(std::count(s.begin(), s.end(), '\n')); }

}  // namespace

TEST(CliInfo, JsonHasEveryContractKey) {
  test::TempDir dir;
  segment::writeObj(dir / "grid.obj", test::makeGrid(4, 3));
  const RunResult r = runCli("info " + shellQuote((dir / "grid.obj").string()) + " --json");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(r.err, "");  // not a terminal: no progress bar
  const auto j = nlohmann::json::parse(r.out);
  for (const char* key : {"kind", "path", "vertices", "faces", "components", "boundary_loops", "boundary_loop_lengths",
                          "euler_characteristic", "genus", "non_manifold_edges", "non_manifold_vertices",
                          "inconsistent_edges", "degenerate_faces", "duplicate_faces", "unreferenced_vertices",
                          "nonfinite_vertices", "area", "bbox", "verdict"}) {
    EXPECT_TRUE(j.contains(key)) << key;
  }
  EXPECT_EQ(j["kind"], "mesh");
  EXPECT_EQ(j["vertices"], 20);
  EXPECT_EQ(j["faces"], 24);
  EXPECT_EQ(j["boundary_loop_lengths"], nlohmann::json::array({14}));
  EXPECT_EQ(j["euler_characteristic"], 1);
  EXPECT_EQ(j["verdict"], "disk");
  EXPECT_DOUBLE_EQ(j["area"].get<double>(), 12.0);
  EXPECT_EQ(j["bbox"], nlohmann::json::parse("[[0,0,0],[4,3,0]]"));
}

TEST(CliInfo, HumanOutputNamesTheVerdict) {
  test::TempDir dir;
  segment::writeOff(dir / "tet.off", test::makeTetrahedron());
  const RunResult r = runCli("info " + shellQuote((dir / "tet.off").string()));
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("closed"), std::string::npos) << r.out;
}

TEST(CliInfo, MissingFileExitsWithIoCodeAndOneErrorLine) {
  const RunResult r = runCli("info /nonexistent/mesh.obj");
  EXPECT_EQ(r.code, 4);
  EXPECT_EQ(lineCount(r.err), 1u) << r.err;
  EXPECT_EQ(r.err.rfind("unfurl: error: /nonexistent/mesh.obj: ", 0), 0u) << r.err;
  EXPECT_EQ(r.out, "");
}

TEST(CliInfo, MalformedFileExitsWithInvalidInputNamingTheLine) {
  test::TempDir dir;
  test::writeFile(dir / "bad.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\n");
  const RunResult r = runCli("info " + shellQuote((dir / "bad.obj").string()) + " --json");
  EXPECT_EQ(r.code, 3);
  EXPECT_EQ(lineCount(r.err), 1u) << r.err;
  EXPECT_NE(r.err.find("bad.obj: line 4"), std::string::npos) << r.err;
  EXPECT_EQ(r.out, "");
}

TEST(CliInfo, UnknownFormatIsInvalidInput) {
  test::TempDir dir;
  test::writeFile(dir / "mesh.xyz", "1 2 3\n");
  const RunResult r = runCli("info " + shellQuote((dir / "mesh.xyz").string()));
  EXPECT_EQ(r.code, 3);
  EXPECT_NE(r.err.find("unknown mesh format"), std::string::npos) << r.err;
}

TEST(Cli, UsageErrorsExitWith2) {
  EXPECT_EQ(runCli("").code, 2);
  EXPECT_EQ(runCli("frobnicate").code, 2);
  EXPECT_EQ(runCli("info").code, 2);
  const RunResult r = runCli("info a.obj --no-such-flag");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("unknown option '--no-such-flag'"), std::string::npos) << r.err;
  EXPECT_EQ(runCli("phantom").code, 2);  // needs -o
  EXPECT_EQ(runCli("phantom -o x --turns abc").code, 2);
}

TEST(Cli, HelpAndVersionSucceed) {
  EXPECT_EQ(runCli("--help").code, 0);
  EXPECT_EQ(runCli("info --help").code, 0);
  const RunResult v = runCli("version");
  EXPECT_EQ(v.code, 0);
  for (const char* lib : {"OpenVDB", "Embree", "CHOLMOD", "oneTBB", "OpenEXR", "Eigen"}) {
    EXPECT_NE(v.out.find(lib), std::string::npos) << lib;
  }
}

// The tools put large allocations on transparent huge pages by re-executing themselves with
// glibc.malloc.hugetlb=1 when the kernel's THP mode is madvise (apps/huge_pages.hpp); `version`
// says which pages this process got, and UNFURL_HUGE_PAGES=0 keeps normal pages.
TEST(Cli, VersionSaysHowLargeAllocationsArePaged) {
#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
  GTEST_SKIP() << "a sanitizer build: its allocator replaces glibc's";
#elif defined(__has_feature)
#if __has_feature(address_sanitizer) || __has_feature(thread_sanitizer)
  GTEST_SKIP() << "a sanitizer build: its allocator replaces glibc's";
#endif
#endif
  std::ifstream thp("/sys/kernel/mm/transparent_hugepage/enabled");
  std::string mode;
  std::getline(thp, mode);
  const RunResult v = runCli("version");
  ASSERT_EQ(v.code, 0) << v.err;
  if (mode.find("[madvise]") != std::string::npos) {
    EXPECT_NE(v.out.find("large allocations: transparent huge pages (GLIBC_TUNABLES=glibc.malloc.hugetlb=1)"),
              std::string::npos)
        << v.out;
    // An existing GLIBC_TUNABLES is kept and extended.
    const RunResult kept =
        test::runCommand(shellQuote(UNFURL_CLI), "version", "export GLIBC_TUNABLES=glibc.malloc.check=0");
    EXPECT_NE(kept.out.find("(GLIBC_TUNABLES=glibc.malloc.check=0:glibc.malloc.hugetlb=1)"), std::string::npos)
        << kept.out;
  } else {
    std::printf("[ skipped part ] the kernel's transparent huge page mode is not madvise: %s\n", mode.c_str());
    EXPECT_NE(v.out.find("large allocations: "), std::string::npos) << v.out;
  }
  const RunResult off = test::runCommand(shellQuote(UNFURL_CLI), "version", "export UNFURL_HUGE_PAGES=0");
  ASSERT_EQ(off.code, 0) << off.err;
  if (mode.find("[always]") == std::string::npos) {
    EXPECT_NE(off.out.find("large allocations: 4 KiB pages"), std::string::npos) << off.out;
  }
}

TEST(CliHelp, EveryCommandExplainsItselfWithGroupedOptionsAndExamples) {
  for (const char* command : {"demo", "phantom", "info", "ingest", "render", "ppm export", "ppm import", "flatten",
                              "metrics", "compare", "overlap", "merge"}) {
    SCOPED_TRACE(command);
    const RunResult help = runCli(std::string(command) + " --help");
    ASSERT_EQ(help.code, 0) << help.err;
    EXPECT_EQ(help.out.rfind(std::string("usage: unfurl ") + command, 0), 0u) << help.out;
    EXPECT_NE(help.out.find("\noutput:\n"), std::string::npos) << help.out;
    EXPECT_NE(help.out.find("\nperformance:\n"), std::string::npos) << help.out;
    EXPECT_NE(help.out.find("\nexamples:\n  unfurl "), std::string::npos) << help.out;
    // `unfurl help CMD` is the same text.
    EXPECT_EQ(runCli(std::string("help ") + command).out, help.out);
  }
  EXPECT_NE(runCli("render --help").out.find("\ninputs:\n"), std::string::npos);
  EXPECT_NE(runCli("render --help").out.find("\nmethod:\n"), std::string::npos);
}

TEST(CliHelp, HelpWinsOverOtherParseErrors) {
  const RunResult r = runCli("render --no-such-option --radius --help");
  EXPECT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(r.out.rfind("usage: unfurl render", 0), 0u);
}

TEST(CliHelp, UnknownOptionNamesTheClosestValidOne) {
  const RunResult typo = runCli("render --interpolaton nearest");
  EXPECT_EQ(typo.code, 2);
  EXPECT_NE(typo.err.find("did you mean '--interpolation'?"), std::string::npos) << typo.err;
  const RunResult prefix = runCli("flatten x.obj --gradient 1e-8");
  EXPECT_NE(prefix.err.find("did you mean '--gradient-tolerance'?"), std::string::npos) << prefix.err;
  const RunResult far = runCli("info x.obj --zzzzzzzz");
  EXPECT_EQ(far.err.find("did you mean"), std::string::npos) << far.err;
}

TEST(CliHelp, MissingArgumentsAndValuesNameWhatIsMissing) {
  EXPECT_NE(runCli("flatten").err.find("missing argument MESH"), std::string::npos);
  EXPECT_NE(runCli("overlap a.obj").err.find("missing argument B"), std::string::npos);
  const RunResult value = runCli("render --radius");
  EXPECT_EQ(value.code, 2);
  EXPECT_NE(value.err.find("option '--radius' needs a value (R)"), std::string::npos) << value.err;
}

TEST(CliHelp, OptionsMeanOneThingEverywhereAndOldSpellingsWarn) {
  // --method is the flattening everywhere; render's sampling is --sampling.
  EXPECT_NE(runCli("render --help").out.find("--sampling"), std::string::npos);
  const RunResult old = runCli("render --volume v.vdb --mesh m.obj -o x.tif --method composite");
  EXPECT_EQ(old.code, 2);
  EXPECT_NE(old.err.find("the sampling is --sampling composite now"), std::string::npos) << old.err;
  // Renamed options still work in the commands that had them, with a warning naming the new one.
  test::TempDir dir;
  segment::writeObj(dir / "a.obj", test::makeGrid(6, 6));
  const RunResult renamed = runCli("overlap " + shellQuote((dir / "a.obj").string()) + " " +
                                   shellQuote((dir / "a.obj").string()) + " --tolerance 2 --json");
  EXPECT_EQ(renamed.code, 0) << renamed.err;
  EXPECT_NE(renamed.err.find("--tolerance is now --distance-tolerance"), std::string::npos) << renamed.err;
  // ... but not in a command where the old name meant something else.
  EXPECT_EQ(runCli("info x.obj --tolerance 2").code, 2);
}

TEST(CliDemo, WritesTheDiagnosedPhantomSegments) {
  test::TempDir dir;
  const RunResult r = runCli("demo -o " + shellQuote((dir / "demo").string()) + " --json");
  ASSERT_EQ(r.code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  ASSERT_GE(j["segments"].size(), 3u);
  for (const auto& s : j["segments"]) {
    EXPECT_EQ(s["verdict"], "disk") << s["name"];
    EXPECT_EQ(s["boundary_loops"], 1);
    EXPECT_TRUE(fs::exists(s["path"].get<std::string>()));
  }
  EXPECT_TRUE(fs::exists(dir / "demo" / "phantom.json"));
  const auto meta = nlohmann::json::parse(test::readFile(dir / "demo" / "phantom.json"));
  EXPECT_EQ(meta["segments"].size(), j["segments"].size());
  // The CT volume and its ground truth: the recto's ink agrees with the ground-truth image.
  ASSERT_TRUE(j.contains("volume"));
  EXPECT_TRUE(fs::exists(dir / "demo" / "volume.vdb"));
  EXPECT_TRUE(fs::exists(dir / "demo" / "ink_gt.png"));
  EXPECT_GT(j["volume"]["ink_check"]["agreement"].get<double>(), 0.99);
  EXPECT_GT(j["volume"]["ink_check"]["ink_pixels"].get<int>(), 1000);
  EXPECT_EQ(meta["volume"]["dims"], j["volume"]["dims"]);
  EXPECT_FALSE(meta["text"]["lines"].empty());
  EXPECT_TRUE(meta["ink_gt"].contains("mapping"));
  // Every segment rendered, its text correlating with the ground truth.
  for (const auto& s : j["segments"]) {
    ASSERT_TRUE(s.contains("render")) << s["name"];
    EXPECT_TRUE(fs::exists(s["render"]["texture"].get<std::string>()));
    EXPECT_TRUE(fs::exists(s["render"]["preview"].get<std::string>()));
    EXPECT_GE(s["render"]["ncc"].get<double>(), 0.95) << s["name"];  // the fidelity target
    EXPECT_TRUE(fs::exists(fs::path(s["render"]["layers"].get<std::string>()) / "12.tif")) << s["name"];
  }
  // The segments merged into one canvas, and the bumped sheet's seam closed by seam-aware flattening.
  // The volume as OME-Zarr renders the first segment exactly as the .vdb does.
  ASSERT_TRUE(j.contains("zarr"));
  EXPECT_TRUE(fs::exists(fs::path(j["zarr"]["store"].get<std::string>()) / ".zattrs"));
  EXPECT_GT(j["zarr"]["pixels"].get<int>(), 1000);
  EXPECT_EQ(j["zarr"]["differing"].get<int>(), 0);
  EXPECT_EQ(j["zarr"]["segment"], j["segments"][0]["name"]);
  ASSERT_TRUE(j.contains("merge"));
  const auto& m = j["merge"];
  EXPECT_TRUE(fs::exists(m["texture"].get<std::string>()));
  EXPECT_TRUE(fs::exists(m["report"].get<std::string>()));
  EXPECT_EQ(m["pairs"].size(), j["segments"].size() - 1);
  EXPECT_LT(m["seam_rms"].get<double>(), 0.01);  // the phantom is developable
  EXPECT_GT(m["bumped"]["seam_rms_independent"].get<double>(), 0.5);
  EXPECT_LE(m["bumped"]["seam_rms_seam_aware"].get<double>(), 0.5);  // the goal
  EXPECT_LE(m["bumped"]["l2_change_seam_aware"].get<double>(), 0.01);
}

TEST(CliPhantom, NoVolumeWritesGeometryOnly) {
  test::TempDir dir;
  const RunResult r =
      runCli("phantom --no-volume --turns 1.5 --outer-radius 100 -o " + shellQuote((dir / "p").string()));
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_TRUE(fs::exists(dir / "p" / "phantom.json"));
  EXPECT_FALSE(fs::exists(dir / "p" / "volume.vdb"));
}

TEST(CliInfo, VolumeJsonHasEveryContractKey) {
  test::TempDir dir;
  ASSERT_EQ(runCli("phantom --turns 1.5 --outer-radius 100 --height 60 -o " + shellQuote(dir.path().string())).code, 0);
  const RunResult r = runCli("info --json " + shellQuote((dir / "volume.vdb").string()));
  ASSERT_EQ(r.code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  for (const char* key : {"kind", "path", "dims", "voxel_size_um", "min", "max", "source_dtype", "active_voxels"}) {
    EXPECT_TRUE(j.contains(key)) << key;
  }
  EXPECT_EQ(j["kind"], "volume");
  EXPECT_EQ(j["source_dtype"], "uint16");
  EXPECT_DOUBLE_EQ(j["voxel_size_um"].get<double>(), 7.91);
  EXPECT_GT(j["active_voxels"].get<long long>(), 0);
  EXPECT_GT(j["max"].get<double>(), j["min"].get<double>());
  const RunResult human = runCli("info " + shellQuote((dir / "volume.vdb").string()));
  EXPECT_NE(human.out.find("voxels"), std::string::npos);
}

TEST(CliIngest, IngestsANrrdAndReportsIt) {
  test::TempDir dir;
  std::string nrrd = "NRRD0004\ntype: uint8\ndimension: 3\nsizes: 4 3 2\nencoding: raw\nspacings: 2.5 2.5 2.5\n\n";
  for (int i = 0; i < 24; ++i) nrrd.push_back(char(i * 10));
  test::writeFile(dir / "tiny.nrrd", nrrd);
  const RunResult probe = runCli("info --json " + shellQuote((dir / "tiny.nrrd").string()));
  ASSERT_EQ(probe.code, 0) << probe.err;
  EXPECT_EQ(nlohmann::json::parse(probe.out)["kind"], "volume_source");
  const RunResult r = runCli("ingest " + shellQuote((dir / "tiny.nrrd").string()) + " --threshold 1 -o " +
                             shellQuote((dir / "tiny.vdb").string()) + " --json");
  ASSERT_EQ(r.code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["dims"], nlohmann::json::array({4, 3, 2}));
  EXPECT_EQ(j["active_voxels"], 23);  // the 0 voxel is below the threshold
  EXPECT_EQ(j["source_dtype"], "uint8");
  EXPECT_DOUBLE_EQ(j["voxel_size_um"].get<double>(), 2.5);
  EXPECT_EQ(j["max"], 230.0);
  EXPECT_EQ(j["slices_read"], 2);
  EXPECT_TRUE(fs::exists(dir / "tiny.vdb"));
}

TEST(CliIngest, BadSourcesExitWith3Or4AndWriteNothing) {
  test::TempDir dir;
  test::writeFile(dir / "short.nrrd",
                  "NRRD0004\ntype: uint16\ndimension: 3\nsizes: 64 64 32\nendian: little\nencoding: raw\n\nxx");
  const RunResult r =
      runCli("ingest " + shellQuote((dir / "short.nrrd").string()) + " -o " + shellQuote((dir / "out.vdb").string()));
  EXPECT_TRUE(r.code == 3 || r.code == 4) << r.code;
  EXPECT_NE(r.err.find("short.nrrd"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("truncated"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(dir / "out.vdb"));
  EXPECT_EQ(runCli("ingest " + shellQuote((dir / "short.nrrd").string())).code, 2);  // needs -o
  EXPECT_EQ(runCli("ingest x.nrrd -o y.vdb --crop 1,2,3").code, 2);
}

TEST(CliPhantom, InvalidParametersExitWith3AndWriteNothing) {
  test::TempDir dir;
  const RunResult r = runCli("phantom -o " + shellQuote((dir / "p").string()) + " --inner-radius 200");
  EXPECT_EQ(r.code, 3);
  EXPECT_EQ(r.err.rfind("unfurl: error: phantom: ", 0), 0u) << r.err;
  EXPECT_FALSE(fs::exists(dir / "p"));
}

TEST(CliInfo, ReadsEverySharedMesh) {
  UNFURL_REQUIRE_SHARED_DATA(data);
  std::size_t n = 0;
  for (const auto& e : fs::recursive_directory_iterator(data / "meshes")) {
    if (!e.is_regular_file()) continue;
    const RunResult r = runCli("info --json " + shellQuote(e.path().string()));
    ASSERT_EQ(r.code, 0) << e.path() << ": " << r.err;
    const auto j = nlohmann::json::parse(r.out);
    const bool diskFolder = e.path().parent_path().filename() == "disk";
    if (diskFolder) {
      EXPECT_EQ(j["verdict"], "disk") << e.path();
    }
    ++n;
  }
  EXPECT_GE(n, 38u);
}

TEST(CliFlatten, JsonHasTheContractKeysAndMetricsAgreeOnTheWrittenObj) {
  test::TempDir dir;
  segment::writeObj(dir / "cap.obj", test::makeSphericalCap(10, 12.0, 5.0));
  const RunResult r =
      runCli("flatten " + shellQuote((dir / "cap.obj").string()) + " --method abfpp -o " +
             shellQuote((dir / "flat.obj").string()) + " --images " + shellQuote((dir / "img").string()) + " --json");
  ASSERT_EQ(r.code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  for (const char* key :
       {"method", "converged", "iterations", "fallback", "seconds", "peak_rss_mb", "scale", "L2", "Linf", "F_deg",
        "F_abf", "E", "flips", "degenerate", "angle_error_mean_deg", "angle_error_max_deg", "output"}) {
    EXPECT_TRUE(j.contains(key)) << key;
  }
  EXPECT_EQ(j["method"], "abfpp");
  EXPECT_EQ(j["converged"], true);
  EXPECT_TRUE(j["fallback"].is_null());
  EXPECT_EQ(j["flips"], 0);
  EXPECT_TRUE(fs::exists(dir / "flat.obj.json"));
  for (const char* png : {"l2_stretch.png", "area_error.png", "angle_error.png"})
    EXPECT_TRUE(fs::exists(dir / "img" / png));
  // `unfurl metrics` on the written OBJ measures the same map.
  const RunResult m = runCli("metrics " + shellQuote((dir / "flat.obj").string()) + " --json");
  ASSERT_EQ(m.code, 0) << m.err;
  const auto mj = nlohmann::json::parse(m.out);
  EXPECT_NEAR(mj["L2"].get<double>(), j["L2"].get<double>(), 1e-9);
  EXPECT_NEAR(mj["F_deg"].get<double>(), j["F_deg"].get<double>(), 1e-7);
  EXPECT_NEAR(mj["scale"].get<double>(), 1.0, 1e-9);  // already area-normalized
}

TEST(CliFlatten, JsonSaysHowManyFactorizationsRan) {
  test::TempDir dir;
  segment::writeObj(dir / "cap.obj", test::makeSphericalCap(10, 12.0, 5.0));
  const auto flatten = [&](const std::string& method) {
    const RunResult r = runCli("flatten " + shellQuote((dir / "cap.obj").string()) + " --method " + method + " -o " +
                               shellQuote((dir / (method + ".obj")).string()) + " --json");
    EXPECT_EQ(r.code, 0) << r.err;
    return nlohmann::json::parse(r.out);
  };
  // ABF++: Newton systems, of them chord steps; factored afresh at least once, never more than solved.
  const auto abf = flatten("abfpp");
  ASSERT_TRUE(abf["abf_newton"].is_object()) << abf.dump();
  const int systems = abf["abf_newton"]["systems"], chords = abf["abf_newton"]["chord_systems"];
  EXPECT_GE(systems, 1);
  EXPECT_GE(chords, 0);
  EXPECT_LT(chords, systems);
  EXPECT_TRUE(abf["isometric_factorizations"].is_null());
  EXPECT_TRUE(abf["isometric_newton_steps"].is_null());
  // SLIM: one factorization per SlimOptions::factorizationReuse (4) iterations, its SLIM steps and
  // the projected Newton steps of its tail counted apart; the solver's name says whether Newton steps ran.
  const auto iso = flatten("isometric");
  const int iterations = iso["iterations"], factorizations = iso["isometric_factorizations"];
  const int newtonSteps = iso["isometric_newton_steps"];
  EXPECT_EQ(iso["isometric_solver"], newtonSteps > 0 ? "slim+newton" : "slim");
  EXPECT_GE(newtonSteps, 0);
  EXPECT_LE(newtonSteps, iterations);
  EXPECT_GE(factorizations, 1);
  EXPECT_LE(factorizations, iterations + 1);  // + the one of a last, rejected step
  EXPECT_GE(factorizations, (newtonSteps + 3) / 4);
  EXPECT_TRUE(iso["abf_newton"].is_null() || iso["abf_newton"]["systems"].get<int>() >= 1);
  const auto lscm = flatten("lscm");
  EXPECT_TRUE(lscm["abf_newton"].is_null());
  EXPECT_TRUE(lscm["isometric_factorizations"].is_null());
}

TEST(CliFlatten, LscmPinChoiceSpectralIsAcceptedAndReported) {
  test::TempDir dir;
  segment::writeObj(dir / "cap.obj", test::makeSphericalCap(10, 12.0, 5.0));
  const auto flatten = [&](const std::string& pins) {
    return runCli("flatten " + shellQuote((dir / "cap.obj").string()) + " --method lscm --pins " + pins + " -o " +
                  shellQuote((dir / ("flat_" + pins + ".obj")).string()) + " --json");
  };
  const RunResult r = flatten("spectral");
  ASSERT_EQ(r.code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["lscm_pins"], "spectral");
  EXPECT_EQ(j["converged"], true);
  ASSERT_TRUE(j["lscm_spectral"].is_object());
  EXPECT_EQ(j["lscm_spectral"]["converged"], true);
  EXPECT_GE(j["lscm_spectral"]["iterations"].get<int>(), 1);
  EXPECT_EQ(j["iterations"], j["lscm_spectral"]["iterations"]);
  EXPECT_EQ(j["flips"], 0);
  // A pin pair by name: no spectral solve; the default (best) lists spectral among its candidates.
  const auto g = nlohmann::json::parse(flatten("geodesic").out);
  EXPECT_EQ(g["lscm_pins"], "geodesic");
  EXPECT_TRUE(g["lscm_spectral"].is_null());
  const auto b = nlohmann::json::parse(flatten("best").out);
  EXPECT_TRUE(b["lscm_spectral"].is_object());
  EXPECT_LE(b["L2"].get<double>(), j["L2"].get<double>() * (1.0 + 1e-9));
  // Unknown names are usage errors naming the accepted ones; --help lists spectral.
  const RunResult bad = flatten("spectrum");
  EXPECT_EQ(bad.code, 2);
  EXPECT_NE(bad.err.find("spectral"), std::string::npos) << bad.err;
  const RunResult help = runCli("flatten --help");
  EXPECT_NE(help.out.find("spectral"), std::string::npos) << help.out;
}

TEST(CliFlatten, BlasThreadsOptionIsAppliedAndReported) {
  test::TempDir dir;
  segment::writeObj(dir / "cap.obj", test::makeSphericalCap(10, 12.0, 5.0));
  const auto flatten = [&](const std::string& extra) {
    return runCli("flatten " + shellQuote((dir / "cap.obj").string()) + " -o " +
                  shellQuote((dir / "flat.obj").string()) + " --json" + extra);
  };
  const RunResult automatic = flatten("");
  ASSERT_EQ(automatic.code, 0) << automatic.err;
  const auto a = nlohmann::json::parse(automatic.out);
  ASSERT_TRUE(a["blas_library"].is_string());
  const std::string blas = a["blas_library"];
  // Only OpenBLAS (threaded), MKL and BLIS can be told a count; the others report 0.
  const bool controllable = blas == "openblas-pthreads" || blas == "openblas-openmp" || blas == "mkl" || blas == "blis";
  EXPECT_EQ(a["blas_threads"], controllable ? 1 : 0) << blas;  // a small cap: simplicial factorizations only
  const RunResult two = flatten(" --blas-threads 2");
  ASSERT_EQ(two.code, 0) << two.err;
  const auto t = nlohmann::json::parse(two.out);
  EXPECT_EQ(t["blas_threads"], controllable ? 2 : 0) << blas;
  EXPECT_EQ(t["L2"], a["L2"]);
  const RunResult bad = flatten(" --blas-threads many");
  EXPECT_EQ(bad.code, 2);
  EXPECT_NE(bad.err.find("blas-threads"), std::string::npos) << bad.err;
  const RunResult help = runCli("flatten --help");
  EXPECT_NE(help.out.find("--blas-threads"), std::string::npos) << help.out;
}

TEST(CliFlatten, ClosedMeshExitsWith3AndWritesNothing) {
  test::TempDir dir;
  segment::writeOff(dir / "tet.off", test::makeTetrahedron());
  const RunResult r =
      runCli("flatten " + shellQuote((dir / "tet.off").string()) + " -o " + shellQuote((dir / "out.obj").string()));
  EXPECT_EQ(r.code, 3);
  EXPECT_EQ(lineCount(r.err), 1u) << r.err;
  EXPECT_NE(r.err.find("tet.off: cannot flatten: the mesh is closed"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(dir / "out.obj"));
  EXPECT_EQ(runCli("flatten " + shellQuote((dir / "tet.off").string()) + " --method nope").code, 2);
}

TEST(CliFlatten, RepairCutsAClosedMeshOpenAndReportsItInJsonAndOnStderr) {
  test::TempDir dir;
  segment::writeOff(dir / "tet.off", test::makeTetrahedron());
  const RunResult r = runCli("flatten " + shellQuote((dir / "tet.off").string()) + " --repair --json -o " +
                             shellQuote((dir / "out.obj").string()));
  ASSERT_EQ(r.code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["flips"], 0);
  EXPECT_EQ(j["repair"]["changed"], true);
  ASSERT_EQ(j["repair"]["cuts"].size(), 1u);
  EXPECT_EQ(j["repair"]["cuts"][0]["reason"], "closed");
  EXPECT_EQ(j["repair"]["cuts"][0]["edges"], 2);
  EXPECT_EQ(j["repair"]["added_vertices"], 1);
  EXPECT_EQ(j["vertices"], 5);  // the repaired mesh is what was flattened and written
  EXPECT_NE(r.err.find("repair: cut a closed component open along 2 edges"), std::string::npos) << r.err;
  const segment::Mesh written = segment::readMesh(dir / "out.obj").mesh;
  EXPECT_EQ(written.vertexCount(), 5u);
  EXPECT_EQ(written.faceCount(), 4u);
}

TEST(CliCompare, WritesThePaperTablesWhoseNumbersMatchTheWrittenObjs) {
  test::TempDir dir;
  segment::writeObj(dir / "cap.obj", test::makeSphericalCap(8, 12.0, 5.0));
  segment::writeOff(dir / "closed.off", test::makeTetrahedron());
  const RunResult r =
      runCli("compare " + shellQuote((dir / "cap.obj").string()) + " " + shellQuote((dir / "closed.off").string()) +
             " --methods abfpp,lscm,isometric -o " + shellQuote((dir / "out").string()) + " --json");
  ASSERT_EQ(r.code, 0) << r.err;
  for (const char* f : {"tables.md", "tables.csv", "report.json"}) EXPECT_TRUE(fs::exists(dir / "out" / f)) << f;
  const std::string md = test::readFile(dir / "out" / "tables.md");
  EXPECT_NE(md.find("| mesh | abfpp | lscm | isometric |"), std::string::npos) << md;
  EXPECT_NE(md.find("| closed.off | — | — | — |"), std::string::npos) << md;
  EXPECT_NE(md.find("closed.off, abfpp: cannot flatten: the mesh is closed"), std::string::npos) << md;
  const auto report = nlohmann::json::parse(test::readFile(dir / "out" / "report.json"));
  ASSERT_EQ(report["meshes"].size(), 2u);
  for (const char* method : {"abfpp", "lscm", "isometric"}) {
    SCOPED_TRACE(method);
    const auto& cell = report["meshes"][0]["results"][method];
    const fs::path obj = cell["output"].get<std::string>();
    for (const char* png : {"l2_stretch.png", "area_error.png", "angle_error.png", "wireframe.png"}) {
      EXPECT_TRUE(fs::exists(obj.parent_path() / png)) << png;
    }
    // The table's numbers are the metrics of the OBJ on disk.
    const RunResult m = runCli("metrics --json " + shellQuote(obj.string()));
    ASSERT_EQ(m.code, 0) << m.err;
    const auto mj = nlohmann::json::parse(m.out);
    EXPECT_NEAR(mj["L2"].get<double>(), cell["L2"].get<double>(), 1e-9);
    EXPECT_NEAR(mj["Linf"].get<double>(), cell["Linf"].get<double>(), 1e-8);
    EXPECT_NEAR(mj["E"].get<double>(), cell["E"].get<double>(), 1e-9);
    EXPECT_NEAR(mj["F_deg"].get<double>(), cell["F_deg"].get<double>(), 1e-6);
    EXPECT_TRUE(report["meshes"][1]["results"][method].contains("error"));
  }
  const std::string csv = test::readFile(dir / "out" / "tables.csv");
  EXPECT_EQ(csv.rfind("quantity,mesh,abfpp,lscm,isometric\n", 0), 0u) << csv;
}

TEST(CliPpm, ImportRendersAnExportedMapLikeRenderRendersTheMesh) {
  test::TempDir dir;
  ASSERT_EQ(runCli("phantom --turns 1.5 --outer-radius 100 --height 80 -o " + shellQuote(dir.path().string())).code, 0);
  const std::string volume = shellQuote((dir / "volume.vdb").string());
  const std::string mesh = shellQuote((dir / "segments" / "segment_00.obj").string());
  const std::string options = " --sampling composite --filter mean -r 2 -i 0.5 --offset 1 --bit-depth float32";
  const RunResult render = runCli("render --volume " + volume + " --mesh " + mesh + options + " -o " +
                                  shellQuote((dir / "seg.tif").string()) + " --mask " +
                                  shellQuote((dir / "seg_mask.tif").string()) + " --json");
  ASSERT_EQ(render.code, 0) << render.err;
  ASSERT_EQ(runCli("ppm export " + mesh + " -o " + shellQuote((dir / "seg.ppm").string())).code, 0);
  const RunResult import =
      runCli("ppm import " + shellQuote((dir / "seg.ppm").string()) + " --volume " + volume + options + " -o " +
             shellQuote((dir / "imp.tif").string()) + " --mask " + shellQuote((dir / "imp_mask.tif").string()) +
             " --preview " + shellQuote((dir / "imp.png").string()) + " --json");
  ASSERT_EQ(import.code, 0) << import.err;
  const auto r = nlohmann::json::parse(render.out), j = nlohmann::json::parse(import.out);
  EXPECT_EQ(j["width"], r["width"]);
  EXPECT_EQ(j["height"], r["height"]);
  EXPECT_EQ(j["covered_pixels"], r["covered_pixels"]);
  EXPECT_EQ(j["samples"], r["samples"]);
  EXPECT_EQ(j["method"], "composite");
  EXPECT_EQ(j["filter"], "mean");
  EXPECT_EQ(j["normalized_normals"], 0);
  EXPECT_TRUE(fs::exists(dir / "imp.png"));
  const auto sidecar = nlohmann::json::parse(test::readFile(dir / "imp.tif.json"));
  EXPECT_EQ(sidecar["ppm"], (dir / "seg.ppm").string());
  EXPECT_EQ(sidecar["width"], r["width"]);
  EXPECT_EQ(sidecar["offset"], 1.0);
  EXPECT_TRUE(sidecar.contains("unfurl_version"));
  // The same texture and mask, pixel for pixel.
  const ImageF a = readTiffAsFloat(dir / "seg.tif"), b = readTiffAsFloat(dir / "imp.tif");
  const ImageF am = readTiffAsFloat(dir / "seg_mask.tif"), bm = readTiffAsFloat(dir / "imp_mask.tif");
  ASSERT_EQ(a.width(), b.width());
  ASSERT_EQ(a.height(), b.height());
  for (int y = 0; y < a.height(); ++y) {
    for (int x = 0; x < a.width(); ++x) {
      ASSERT_NEAR(a.at(x, y), b.at(x, y), 1e-5f * std::max(1.0f, std::abs(a.at(x, y)))) << x << " " << y;
      ASSERT_EQ(am.at(x, y), bm.at(x, y)) << x << " " << y;
    }
  }
  // A map of another space: exit 3, the pixel named, nothing written.
  const double far[6] = {5000.0, 5000.0, 5000.0, 0.0, 0.0, 1.0};
  test::writeFile(dir / "far.ppm", "width: 1\nheight: 1\ndim: 6\nordered: true\ntype: double\n<>\n" +
                                       std::string(reinterpret_cast<const char*>(far), sizeof far));
  const RunResult bad = runCli("ppm import " + shellQuote((dir / "far.ppm").string()) + " --volume " + volume + " -o " +
                               shellQuote((dir / "far.tif").string()));
  EXPECT_EQ(bad.code, 3) << bad.err;
  EXPECT_NE(bad.err.find("far.ppm: pixel (0, 0): the point (5000, 5000, 5000)"), std::string::npos) << bad.err;
  EXPECT_FALSE(fs::exists(dir / "far.tif"));
  EXPECT_FALSE(fs::exists(dir / "far.tif.json"));
  // A truncated map: exit 4.
  test::writeFile(dir / "short.ppm", "width: 2\nheight: 1\ndim: 6\nordered: true\ntype: double\n<>\n" +
                                         std::string(reinterpret_cast<const char*>(far), sizeof far));
  const RunResult truncated = runCli("ppm import " + shellQuote((dir / "short.ppm").string()) + " --volume " + volume +
                                     " -o " + shellQuote((dir / "short.tif").string()));
  EXPECT_EQ(truncated.code, 4) << truncated.err;
  EXPECT_NE(truncated.err.find("short.ppm: truncated"), std::string::npos) << truncated.err;
  // Usage: the volume is required; the help lists the shared render options.
  EXPECT_EQ(runCli("ppm import " + shellQuote((dir / "seg.ppm").string()) + " -o x.tif").code, 2);
  const RunResult help = runCli("ppm import --help");
  EXPECT_EQ(help.code, 0);
  for (const char* option : {"--sampling", "--filter", "--interval", "--direction", "--offset", "--interpolation",
                             "--bit-depth", "--compression", "--preview", "--mask"}) {
    EXPECT_NE(help.out.find(option), std::string::npos) << option;
  }
}

TEST(CliOrientation, EveryCommandRecordsUpFlipAndNormalsInItsSidecar) {
  test::TempDir dir;
  ASSERT_EQ(runCli("phantom --turns 1.5 --outer-radius 100 --height 60 -o " + shellQuote(dir.path().string())).code, 0);
  const std::string volume = shellQuote((dir / "volume.vdb").string());
  const std::string mesh = shellQuote((dir / "segments" / "segment_00.obj").string());
  // The default: -z up, seen looking along the normals, no flip.
  const RunResult plain = runCli("render --volume " + volume + " --mesh " + mesh + " -r 2 -o " +
                                 shellQuote((dir / "a.tif").string()) + " --json");
  ASSERT_EQ(plain.code, 0) << plain.err;
  const auto a = nlohmann::json::parse(test::readFile(dir / "a.tif.json"))["orientation"];
  EXPECT_EQ(a["up"], "-z");
  EXPECT_EQ(a["flip"], "none");
  EXPECT_EQ(a["flip_normals"], false);
  EXPECT_EQ(a["look_along_normal"], true);
  EXPECT_EQ(a["up_applied"], true);
  EXPECT_TRUE(a["orient_normals"].is_null());
  // Every option, spelled as documented.
  const RunResult all = runCli("render --volume " + volume + " --mesh " + mesh + " -r 2 --up +z --flip h " +
                               "--flip-normals --orient-normals inward -o " + shellQuote((dir / "b.tif").string()));
  ASSERT_EQ(all.code, 0) << all.err;
  const auto b = nlohmann::json::parse(test::readFile(dir / "b.tif.json"))["orientation"];
  EXPECT_EQ(b["up"], "+z");
  EXPECT_EQ(b["flip"], "h");
  EXPECT_EQ(b["flip_normals"], true);
  EXPECT_EQ(b["orient_normals"], "inward");
  EXPECT_EQ(b["axis"]["estimated"], true);
  // The phantom's normals point out of the roll: inward turns them (and --flip-normals again).
  EXPECT_EQ(b["normals_turned"], true);
  EXPECT_EQ(b["normals_flipped"], false);
  const RunResult given = runCli("ppm export " + mesh + " --orient-normals outward --axis 0,0,0:0,0,1 --up none -o " +
                                 shellQuote((dir / "m.ppm").string()));
  ASSERT_EQ(given.code, 0) << given.err;
  const auto c = nlohmann::json::parse(test::readFile(dir / "m.ppm.json"))["orientation"];
  EXPECT_EQ(c["up"], "none");
  EXPECT_EQ(c["axis"]["estimated"], false);
  const RunResult flat = runCli("flatten " + mesh + " --up -x --flip v -o " + shellQuote((dir / "f.obj").string()));
  ASSERT_EQ(flat.code, 0) << flat.err;
  const auto f = nlohmann::json::parse(test::readFile(dir / "f.obj.json"))["orientation"];
  EXPECT_EQ(f["up"], "-x");
  EXPECT_EQ(f["flip"], "v");
  // Misspellings are usage errors naming the option.
  const RunResult badUp = runCli("render --volume " + volume + " --mesh " + mesh + " --up z -o x.tif");
  EXPECT_EQ(badUp.code, 2);
  EXPECT_NE(badUp.err.find("--up"), std::string::npos) << badUp.err;
  const RunResult badFlip = runCli("flatten " + mesh + " --flip x -o " + shellQuote((dir / "g.obj").string()));
  EXPECT_EQ(badFlip.code, 2);
  EXPECT_NE(badFlip.err.find("--flip"), std::string::npos) << badFlip.err;
  EXPECT_EQ(runCli("flatten " + mesh + " --orient-normals sideways -o " + shellQuote((dir / "h.obj").string())).code,
            2);
  EXPECT_EQ(
      runCli("flatten " + mesh + " --orient-normals inward --axis 1,2 -o " + shellQuote((dir / "h.obj").string())).code,
      2);
}

TEST(CliRender, RendersAPhantomSegmentIntoATiledTiffAndAPreview) {
  test::TempDir dir;
  ASSERT_EQ(runCli("phantom --turns 1.5 --outer-radius 100 --height 80 -o " + shellQuote(dir.path().string())).code, 0);
  const RunResult r =
      runCli("render --volume " + shellQuote((dir / "volume.vdb").string()) + " --mesh " +
             shellQuote((dir / "segments" / "segment_00.obj").string()) + " -r 6 --direction 1 -o " +
             shellQuote((dir / "seg.tif").string()) + " --preview " + shellQuote((dir / "seg.png").string()) +
             " --mask " + shellQuote((dir / "seg_mask.tif").string()) + " --json");
  ASSERT_EQ(r.code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_GT(j["width"].get<int>(), 100);
  EXPECT_GT(j["covered_pixels"].get<long long>(), 1000);
  // FORMATS.md's render keys.
  for (const char* key : {"width", "height", "pixels_valid", "seconds", "megapixels_per_second", "threads", "output",
                          "method", "filter"}) {
    EXPECT_TRUE(j.contains(key)) << key;
  }
  EXPECT_EQ(j["pixels_valid"], j["covered_pixels"]);
  EXPECT_GT(j["max"].get<double>(), j["min"].get<double>());
  EXPECT_EQ(j["flatten"]["method"], "abfpp");
  EXPECT_TRUE(fs::exists(dir / "seg.tif"));
  EXPECT_TRUE(fs::exists(dir / "seg.png"));
  EXPECT_TRUE(fs::exists(dir / "seg_mask.tif"));
  const auto sidecar = nlohmann::json::parse(test::readFile(dir / "seg.tif.json"));
  EXPECT_EQ(sidecar["width"], j["width"]);
  EXPECT_EQ(sidecar["method"], "composite");
  EXPECT_TRUE(sidecar.contains("unfurl_version"));
  // A mesh that does not belong to the volume's space: exit 3, nothing written.
  segment::Mesh far = test::makeGrid(4, 4, 1.0);
  for (auto& p : far.positions) p = p * 5000.0;
  segment::writeObj(dir / "far.obj", far);
  const RunResult bad =
      runCli("render --volume " + shellQuote((dir / "volume.vdb").string()) + " --mesh " +
             shellQuote((dir / "far.obj").string()) + " -o " + shellQuote((dir / "far.tif").string()));
  EXPECT_EQ(bad.code, 3) << bad.err;
  EXPECT_NE(bad.err.find("outside the volume"), std::string::npos) << bad.err;
  EXPECT_FALSE(fs::exists(dir / "far.tif"));
  EXPECT_EQ(runCli("render --mesh x.obj -o y.tif").code, 2);
  // A layer stack of 5 layers.
  const RunResult layers = runCli("render --volume " + shellQuote((dir / "volume.vdb").string()) + " --mesh " +
                                  shellQuote((dir / "segments" / "segment_00.obj").string()) +
                                  " --layer-count 5 --layers " + shellQuote((dir / "layers").string()));
  ASSERT_EQ(layers.code, 0) << layers.err;
  for (const char* name : {"00.tif", "04.tif", "layers.json"}) EXPECT_TRUE(fs::exists(dir / "layers" / name)) << name;
  EXPECT_FALSE(fs::exists(dir / "layers" / "05.tif"));
  // The per-pixel map for VC tools: same size as the render.
  const RunResult ppm = runCli("ppm export " + shellQuote((dir / "segments" / "segment_00.obj").string()) + " -o " +
                               shellQuote((dir / "seg.ppm").string()) + " --json");
  ASSERT_EQ(ppm.code, 0) << ppm.err;
  EXPECT_EQ(nlohmann::json::parse(ppm.out)["width"], j["width"]);
  EXPECT_EQ(test::readFile(dir / "seg.ppm").rfind("width: ", 0), 0u);
  const RunResult frobnicate = runCli("ppm frobnicate x.obj -o y.ppm");
  EXPECT_EQ(frobnicate.code, 2);
  EXPECT_NE(frobnicate.err.find("ppm export or ppm import"), std::string::npos) << frobnicate.err;
}

TEST(CliOverlap, JsonReportsTheSharedStripOfTwoFlatSegments) {
  test::TempDir dir;
  segment::Mesh b = test::makeGrid(24, 20, 1.0);
  for (Vec3d& p : b.positions) p.x += 16.0;  // shares x ∈ [16, 24] with a: 8 × 20 voxels², a third of each
  segment::writeObj(dir / "a.obj", test::makeGrid(24, 20, 1.0));
  segment::writeObj(dir / "b.obj", b);
  const RunResult r = runCli("overlap " + shellQuote((dir / "a.obj").string()) + " " +
                             shellQuote((dir / "b.obj").string()) + " --json");
  ASSERT_EQ(r.code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["kind"], "overlap");
  EXPECT_EQ(j["overlaps"], true);
  EXPECT_NEAR(j["area_a"].get<double>(), 160.0, 1e-9);
  EXPECT_NEAR(j["area_b"].get<double>(), 160.0, 1e-9);
  EXPECT_NEAR(j["fraction_a"].get<double>(), 1.0 / 3.0, 1e-12);
  EXPECT_NEAR(j["fraction_b"].get<double>(), 1.0 / 3.0, 1e-12);
  EXPECT_EQ(j["correspondences"], 320);
  EXPECT_EQ(j["samples_a"], 960);
  EXPECT_NEAR(j["distance"]["max"].get<double>(), 0.0, 1e-9);
}

TEST(CliOverlap, SegmentsFartherApartThanTheToleranceReportNoOverlapAndSucceed) {
  test::TempDir dir;
  segment::Mesh b = test::makeGrid(10, 10, 1.0);
  for (Vec3d& p : b.positions) p.z += 3.0;
  segment::writeObj(dir / "a.obj", test::makeGrid(10, 10, 1.0));
  segment::writeObj(dir / "b.obj", b);
  const std::string files = shellQuote((dir / "a.obj").string()) + " " + shellQuote((dir / "b.obj").string());
  const RunResult r = runCli("overlap " + files);
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("no overlap"), std::string::npos) << r.out;
  const RunResult wide = runCli("overlap " + files + " --distance-tolerance 3.5 --json");
  ASSERT_EQ(wide.code, 0) << wide.err;
  EXPECT_NEAR(nlohmann::json::parse(wide.out)["distance"]["mean"].get<double>(), 3.0, 1e-9);
  EXPECT_EQ(runCli("overlap " + files + " --sample-spacing 0").code, 2);
}

TEST(CliOverlap, SegmentWithoutAreaExitsWith3NamingTheFile) {
  test::TempDir dir;
  segment::writeObj(dir / "a.obj", test::makeGrid(4, 4, 1.0));
  test::writeFile(dir / "line.obj", "v 0 0 0\nv 1 0 0\nv 2 0 0\nf 1 2 3\n");
  const RunResult r =
      runCli("overlap " + shellQuote((dir / "a.obj").string()) + " " + shellQuote((dir / "line.obj").string()));
  EXPECT_EQ(r.code, 3);
  EXPECT_EQ(lineCount(r.err), 1u) << r.err;
  EXPECT_NE(r.err.find("line.obj: no face has a non-zero area"), std::string::npos) << r.err;
}

// A tifxyz folder renders with its own grid uvs (--uv-from-mesh): one pixel per grid cell at scale 1.
TEST(CliRender, RendersATifxyzFolderWithItsGridUvs) {
  test::TempDir dir;
  ASSERT_EQ(runCli("phantom --turns 1.5 --outer-radius 100 --height 80 -o " + shellQuote(dir.path().string())).code, 0);
  segment::TifxyzGrid grid;  // a 41 x 31 cell patch of the plane z = 40, one cell per 2 voxels
  grid.width = 41;
  grid.height = 31;
  grid.scale = {0.5, 0.5};
  for (int r = 0; r < grid.height; ++r)
    for (int c = 0; c < grid.width; ++c) grid.points.push_back({60.0 + 2.0 * c, 60.0 + 2.0 * r, 40.0});
  grid.valid.assign(grid.points.size(), 1);
  segment::writeTifxyz(dir / "surface", grid);
  const RunResult r = runCli("render --volume " + shellQuote((dir / "volume.vdb").string()) + " --mesh " +
                             shellQuote((dir / "surface").string()) + " --uv-from-mesh -o " +
                             shellQuote((dir / "surface.tif").string()) + " --json");
  ASSERT_EQ(r.code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_NEAR(j["width"].get<int>(), 80, 1);  // 40 cells of 2 voxels
  EXPECT_NEAR(j["height"].get<int>(), 60, 1);
  EXPECT_TRUE(fs::exists(dir / "surface.tif"));
}

TEST(CliRender, WritesExrImagesMultiPartExrStacksAndSpacingMaps) {
  test::TempDir dir;
  // A pure spiral of 2.5 turns 24 voxels apart, cut into segments 150 long (120 apart).
  ASSERT_EQ(runCli("phantom --turns 2.5 --inner-radius 30 --outer-radius 90 --height 64 --waviness 0 "
                   "--segment-width 150 --overlap 30 --quiet -o " +
                   shellQuote(dir.path().string()))
                .code,
            0);
  const double wrapSpacing =
      nlohmann::json::parse(test::readFile(dir / "phantom.json"))["sheet"].value("wrap_spacing", 0.0);
  ASSERT_NEAR(wrapSpacing, 24.0, 1e-6);
  // Segment 2's neighbours on the other wraps: every segment it does not overlap.
  std::string neighbours;
  for (int k = 0; fs::exists(dir / "segments" / ("segment_0" + std::to_string(k) + ".obj")); ++k) {
    if (k >= 1 && k <= 3) continue;
    neighbours +=
        (neighbours.empty() ? "" : ",") + (dir / "segments" / ("segment_0" + std::to_string(k) + ".obj")).string();
  }
  const std::string base = "render --volume " + shellQuote((dir / "volume.vdb").string()) + " --mesh " +
                           shellQuote((dir / "segments" / "segment_02.obj").string()) + " --sampling intersection";
  const RunResult r = runCli(base + " --exr-compression piz --neighbours " + shellQuote(neighbours) +
                             " --spacing-map " + shellQuote((dir / "spacing.tif").string()) + " --spacing-back-map " +
                             shellQuote((dir / "back.exr").string()) + " --spacing-max 36 -o " +
                             shellQuote((dir / "seg.exr").string()) + " --json");
  ASSERT_EQ(r.code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_GT(j["spacing_hits"].get<long long>(), 0);
  EXPECT_GT(j["spacing_back_hits"].get<long long>(), 0);
  ExrInfo info;
  const ImageF image = readExr(dir / "seg.exr", &info);
  EXPECT_EQ(info.sampleType, TileSampleType::Float16);  // the EXR default
  EXPECT_EQ(info.compression, ExrCompression::Piz);
  EXPECT_EQ(image.width(), j["width"].get<int>());
  const auto sidecar = nlohmann::json::parse(test::readFile(dir / "seg.exr.json"));
  EXPECT_EQ(sidecar["format"], "exr");
  EXPECT_EQ(sidecar["bit_depth"], "half");
  EXPECT_EQ(sidecar["neighbours"].size(), std::size_t(std::count(neighbours.begin(), neighbours.end(), ',') + 1));
  EXPECT_EQ(sidecar["spacing"], (dir / "spacing.tif").string());
  EXPECT_EQ(sidecar["spacing_back"], (dir / "back.exr").string());
  EXPECT_EQ(sidecar["spacing_max_distance"], 36.0);
  // The spacing maps: the wrap spacing where the rays meet the next wrap, NaN where they miss.
  const ImageF up = readTiffAsFloat(dir / "spacing.tif"), down = readExr(dir / "back.exr");
  for (const ImageF* map : {&up, &down}) {
    std::size_t hits = 0, misses = 0, wrong = 0;
    for (std::size_t i = 0; i < map->size(); ++i) {
      const float d = map->data()[i];
      if (std::isnan(d)) {
        ++misses;
      } else {
        ++hits;
        wrong += std::abs(d - wrapSpacing) > 1.0;
      }
    }
    EXPECT_GT(hits, 2000u);
    EXPECT_GT(misses, 0u);  // outside the segment's coverage at least
    EXPECT_EQ(wrong, 0u);
  }
  // A layer stack as one multi-part EXR, float32.
  const RunResult layers =
      runCli(base + " --layer-count 3 --bit-depth float32 --layers " + shellQuote((dir / "stack.exr").string()));
  ASSERT_EQ(layers.code, 0) << layers.err;
  readExr(dir / "stack.exr", &info, 2);
  EXPECT_EQ(info.parts, 3);
  EXPECT_EQ(info.name, "layer_02");
  EXPECT_EQ(info.sampleType, TileSampleType::Float32);
  EXPECT_EQ(info.metadata.values.at("unfurl:layer_offset").rfind("1.0", 0), 0u);
  EXPECT_TRUE(fs::exists(dir / "stack.exr.json"));
  // Bad outputs: an unknown extension (exit 3), a bit depth the format cannot hold or a bad codec (exit 2).
  const RunResult png = runCli(base + " -o " + shellQuote((dir / "seg.png").string()));
  EXPECT_EQ(png.code, 3);
  EXPECT_NE(png.err.find("seg.png: unknown image extension"), std::string::npos) << png.err;
  const RunResult uint16 = runCli(base + " --bit-depth uint16 -o " + shellQuote((dir / "x.exr").string()));
  EXPECT_EQ(uint16.code, 2);
  EXPECT_NE(uint16.err.find("--bit-depth uint16"), std::string::npos) << uint16.err;
  EXPECT_EQ(runCli(base + " --bit-depth half -o " + shellQuote((dir / "x.tif").string())).code, 2);
  EXPECT_EQ(runCli(base + " --exr-compression lzw -o " + shellQuote((dir / "x.exr").string())).code, 2);
  EXPECT_FALSE(fs::exists(dir / "x.exr"));
  EXPECT_FALSE(fs::exists(dir / "x.tif"));
  EXPECT_FALSE(fs::exists(dir / "seg.png"));
}

// A small phantom (1.5 turns, 64 voxels high) into dir, with or without its volume.
std::string smallPhantom(const std::filesystem::path& dir, const std::string& extra) {
  return "phantom -o " + shellQuote(dir.string()) +
         " --turns 1.5 --inner-radius 30 --outer-radius 90 --height 64 --segment-width 150 --overlap 40 -q " + extra;
}

TEST(CliMerge, MeasuresTheSeamOfBumpySegmentsAndSeamAwareFlatteningClosesIt) {
  test::TempDir dir;
  ASSERT_EQ(runCli(smallPhantom(dir / "p", "--no-volume --bump-amplitude 4")).code, 0);
  const fs::path seg = dir / "p" / "segments";
  const std::string files = shellQuote((seg / "segment_00.obj").string()) + " " +
                            shellQuote((seg / "segment_01.obj").string()) + " " +
                            shellQuote((seg / "segment_02.obj").string());
  const RunResult r = runCli("merge " + files + " -o " + shellQuote((dir / "out").string()) + " --json");
  ASSERT_EQ(r.code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  ASSERT_EQ(j["segments"].size(), 3u);
  ASSERT_EQ(j["pairs"].size(), 3u);  // (0,1), (0,2), (1,2)
  const auto& p01 = j["pairs"][0];
  EXPECT_EQ(p01["a"], 0);
  EXPECT_EQ(p01["b"], 1);
  EXPECT_TRUE(p01["overlaps"].get<bool>());
  EXPECT_NEAR(p01["overlap_area"].get<double>(), 40.0 * 48.0, 0.05 * 40.0 * 48.0);
  EXPECT_GT(p01["correspondences"].get<int>(), 1000);
  for (const char* key : {"mean", "rms", "p95", "max", "baseline_shift"}) {
    EXPECT_TRUE(p01["seam"].contains(key)) << key;
    EXPECT_TRUE(p01["seam_line"].contains(key)) << key;
  }
  EXPECT_FALSE(j["pairs"][1]["overlaps"].get<bool>());  // segments 0 and 2 do not touch
  const double independent = p01["seam"]["rms"].get<double>();
  EXPECT_GT(independent, 0.1);  // the bumps are not developable: the flattenings disagree (0.17 here)
  EXPECT_TRUE(fs::exists(dir / "out" / "seams.json"));
  EXPECT_TRUE(fs::exists(dir / "out" / "segment_01_merged.obj"));
  EXPECT_TRUE(fs::exists(fs::path(p01["heatmap"].get<std::string>())));
  const RunResult aware =
      runCli("merge " + files + " -o " + shellQuote((dir / "aware").string()) + " --seam-aware --json");
  ASSERT_EQ(aware.code, 0) << aware.err;
  const auto a = nlohmann::json::parse(aware.out);
  EXPECT_LT(a["pairs"][0]["seam"]["rms"].get<double>(), 0.1 * independent);
  for (const auto& s : a["placements"]) {
    EXPECT_LT(s["L2"].get<double>(), 1.01 * s["independent_L2"].get<double>()) << s["name"];
  }
}

TEST(CliMerge, RendersTheMergedCanvasFromAVolume) {
  test::TempDir dir;
  ASSERT_EQ(runCli(smallPhantom(dir / "p", "")).code, 0);
  const fs::path seg = dir / "p" / "segments";
  const RunResult r = runCli(
      "merge " + shellQuote((seg / "segment_00.obj").string()) + " " + shellQuote((seg / "segment_01.obj").string()) +
      " --volume " + shellQuote((dir / "p" / "volume.vdb").string()) + " -o " +
      shellQuote((dir / "merged.tif").string()) + " --sources " + shellQuote((dir / "from.tif").string()) +
      " --preview " + shellQuote((dir / "merged.png").string()) + " -r 3 --json");
  ASSERT_EQ(r.code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["output"], (dir / "merged.tif").string());
  EXPECT_TRUE(fs::exists(dir / "merged.tif"));
  EXPECT_TRUE(fs::exists(dir / "merged.png"));
  EXPECT_TRUE(fs::exists(dir / "merged.tif.seams.json"));
  const ImageF from = readTiffAsFloat(dir / "from.tif");
  const ImageF merged = readTiffAsFloat(dir / "merged.tif");
  EXPECT_EQ(from.width(), merged.width());
  EXPECT_GT(j["pairs"][0]["ncc_after"].get<double>(), 0.9);  // the same surface, rendered twice
  // A missing volume: exit 4 naming it, and nothing written.
  const RunResult missing = runCli("merge " + shellQuote((seg / "segment_00.obj").string()) + " " +
                                   shellQuote((seg / "segment_01.obj").string()) + " --volume /nonexistent.vdb -o " +
                                   shellQuote((dir / "none.tif").string()));
  EXPECT_EQ(missing.code, 4);
  EXPECT_NE(missing.err.find("nonexistent.vdb"), std::string::npos) << missing.err;
  EXPECT_FALSE(fs::exists(dir / "none.tif"));
}
