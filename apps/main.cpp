// The unfurl command-line tool.

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <exception>
#include <iostream>
#include <new>
#include <string>
#include <vector>

#include "cli.hpp"
#include "huge_pages.hpp"
#include "unfurl/core/dependency_info.hpp"
#include "unfurl/core/version.hpp"
#include "unfurl/flatten/dependency_info.hpp"
#include "unfurl/texture/dependency_info.hpp"
#include "unfurl/volume/dependency_info.hpp"

namespace {

const char* kUsage =
    "usage: unfurl <command> [options]\n"
    "\n"
    "commands:\n"
    "  demo      run the pipeline on the built-in scroll phantom (default output ./unfurl-demo)\n"
    "  phantom   generate the synthetic scroll phantom's segment meshes\n"
    "  info      diagnostics of a segment mesh (OBJ, PLY, OFF, STL, tifxyz) or a volume (.vdb, zarr)\n"
    "  ingest    scanner data (TIFF stack, NRRD, MetaImage, .vdb) into a .vdb or an OME-Zarr store\n"
    "  render    texture of a flattened segment sampled from a volume (TIFF, EXR or zarr)\n"
    "  ppm       ppm export: a segment's per-pixel map for Volume Cartographer; ppm import: render one\n"
    "  flatten   flatten a segment (ABF, ABF++, LSCM, MM, isometric); writes an OBJ with vt + JSON sidecar\n"
    "  metrics   distortion metrics (and error images) of a mesh with texture coordinates\n"
    "  compare   every method on every mesh: the paper's tables, OBJs, error images, wireframes\n"
    "  overlap   the overlap of two segments: areas, fractions, correspondences, distances\n"
    "  merge     overlapping segments in one canvas with the seam measured (and rendered with --volume)\n"
    "  version   versions of unfurl and the libraries it uses\n"
    "\n"
    "Every command takes -o/--output, --threads N, --json, --quiet and -h/--help;\n"
    "'unfurl help CMD' is 'unfurl CMD --help'.\n"
    "Exit codes: 0 ok, 2 usage, 3 invalid input, 4 I/O, 5 solver, 6 cancelled, 1 other.\n";

int printVersions() {
  std::printf("unfurl %s\n", unfurl::versionString());
  std::vector<unfurl::DependencyVersion> all = unfurl::coreDependencyVersions();
  for (const auto& list : {unfurl::volume::dependencyVersions(), unfurl::flatten::dependencyVersions(),
                           unfurl::texture::dependencyVersions()}) {
    all.insert(all.end(), list.begin(), list.end());
  }
  for (const auto& d : all) std::printf("  %-10s %s\n", d.name.c_str(), d.version.c_str());
  std::printf("large allocations: %s\n", unfurl::cli::largeAllocationPages().c_str());
  return 0;
}

/// Runs the subcommand; every failure becomes one error line and its exit code.
int run(const std::string& command, const std::vector<std::string>& arguments) {
  using namespace unfurl::cli;
  try {
    if (command == "help" && !arguments.empty()) {
      // unfurl help CMD [SUB]: the command's --help.
      std::vector<std::string> rest(arguments.begin() + 1, arguments.end());
      rest.push_back("--help");
      return run(arguments.front(), rest);
    }
    if (command == "-h" || command == "--help" || command == "help") {
      std::printf("%s", kUsage);
      return kExitOk;
    }
    if (command == "--version" || command == "version") return printVersions();
    if (command == "info") return runInfo(arguments);
    if (command == "phantom") return runPhantom(arguments);
    if (command == "demo") return runDemo(arguments);
    if (command == "flatten") return runFlatten(arguments);
    if (command == "metrics") return runMetrics(arguments);
    if (command == "compare") return runCompare(arguments);
    if (command == "ingest") return runIngest(arguments);
    if (command == "render") return runRender(arguments);
    if (command == "ppm") return runPpm(arguments);
    if (command == "overlap") return runOverlap(arguments);
    if (command == "merge") return runMerge(arguments);
    std::fprintf(stderr, "unfurl: error: unknown command '%s'\n%s", command.c_str(), kUsage);
    return kExitUsage;
  } catch (const UsageError& e) {
    std::fprintf(stderr, "unfurl: error: %s (see 'unfurl %s --help')\n", e.what(), command.c_str());
    return kExitUsage;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "unfurl: error: %s\n", e.what());
    return exitCodeFor(unfurl::statusOf(e));
  } catch (...) {
    std::fprintf(stderr, "unfurl: error: unknown failure\n");
    return kExitOther;
  }
}

}  // namespace

int main(int argc, char** argv) {
  using namespace unfurl::cli;
  useHugePagesForLargeAllocations(argv);
  if (argc < 2) {
    std::fprintf(stderr, "%s", kUsage);
    return kExitUsage;
  }
  installInterruptHandler();
  const int code = run(argv[1], std::vector<std::string>(argv + 2, argv + argc));
  // What went to stdout (a report, --json) must have been written: a full disk or a closed pipe is
  // an I/O error, not a silent success.
  std::cout.flush();
  errno = 0;
  const bool written = std::fflush(stdout) == 0 && !std::ferror(stdout) && !std::cout.fail();
  if (!written && code == kExitOk) {
    std::fprintf(stderr, "unfurl: error: stdout: write failed: %s\n", errno ? std::strerror(errno) : "stream error");
    return kExitIo;
  }
  return code;
}
