// unfurl-mpi: `unfurl render` spread over MPI ranks, with exactly its options.
//   mpirun -np 4 unfurl-mpi render --volume V.vdb --mesh SEG.obj -o OUT.tif [render options]
// Every rank opens the volume and flattens the segment itself; rank 0 hands out bands of tile rows
// and writes the outputs; the files are byte-identical to `unfurl render`'s.

#include <mpi.h>

#include <cstdio>
#include <cstdlib>
#include <exception>
#include <iostream>
#include <string>
#include <vector>

#include "cli.hpp"
#include "mpi_render.hpp"
#include "render_args.hpp"
#include "unfurl/texture/render.hpp"

namespace {

using namespace unfurl;

const char* kUsage =
    "usage: mpirun [-np N] unfurl-mpi <command> [options]\n"
    "\n"
    "commands:\n"
    "  render    `unfurl render` with the same options, its tile rows spread over the MPI ranks\n"
    "\n"
    "The outputs are byte-identical to `unfurl render`'s for any number of ranks and threads.\n"
    "Exit codes as unfurl's: 0 ok, 2 usage, 3 invalid input, 4 I/O, 5 solver, 6 cancelled, 1 other.\n";

int g_rank = 0, g_ranks = 1;
bool g_distributing = false;  // set once every rank is in the distributed render

int run(const std::string& command, const std::vector<std::string>& arguments) {
  using namespace unfurl::cli;
  try {
    if (command == "-h" || command == "--help" || command == "help") {
      if (g_rank == 0) std::printf("%s", kUsage);
      return kExitOk;
    }
    if (command != "render") {
      if (g_rank == 0) std::fprintf(stderr, "unfurl-mpi: error: unknown command '%s'\n%s", command.c_str(), kUsage);
      return kExitUsage;
    }
    // --help: rank 0 prints it, once.
    for (const std::string& a : arguments) {
      if ((a == "--help" || a == "-h") && g_rank != 0) return kExitOk;
    }
    mpi::MpiRenderOptions options;
    if (const char* die = std::getenv("UNFURL_MPI_TEST_DIE_AFTER")) options.dieAfter = std::atoi(die);
    if (const char* fail = std::getenv("UNFURL_MPI_TEST_FAIL_AFTER")) options.failAfter = std::atoi(fail);
    mpi::MpiRenderStats stats;
    std::vector<std::string> args = arguments;
    // Workers render only: no progress bar, summary or sidecar (and no --help text).
    return runRenderWith(
        args,
        [&](const MeshRenderJob& job) {
          g_distributing = true;
          options.resume = job.args.has("resume");
          texture::RenderResult r = mpi::renderDistributed(MPI_COMM_WORLD, job, options, stats);
          job.summary["ranks"] = stats.ranks;
          job.summary["units"] = stats.units;
          job.summary["tile_rows_per_unit"] = stats.rowsPerUnit;
          job.summary["units_skipped"] = stats.unitsSkipped;
          job.summary["units_per_rank"] = stats.unitsPerRank;
          job.summary["zarr_written_by_every_rank"] = stats.zarrDirect;
          job.summary["peak_buffered_tiles"] = stats.peakBufferedTiles;
          return r;
        },
        g_rank == 0,
        {{"resume", 0, "",
          "zarr output: keep the units a stopped run finished (their chunks checked against their records) and "
          "render the rest"}});
  } catch (const UsageError& e) {
    if (g_rank == 0) {
      std::fprintf(stderr, "unfurl-mpi: error: %s (see 'unfurl-mpi %s --help')\n", e.what(), command.c_str());
    }
    return kExitUsage;
  } catch (const std::exception& e) {
    const int code = exitCodeFor(unfurl::statusOf(e));
    if (g_rank == 0) {
      std::fprintf(stderr, "unfurl-mpi: error: %s\n", e.what());
      std::fflush(stderr);
      // The workers may be waiting for units: stop the whole job.
      if (g_ranks > 1) MPI_Abort(MPI_COMM_WORLD, code);
    } else {
      // Rank 0 stops the job once it hears of it (naming this rank and its unit).
      mpi::reportWorkerFailure(MPI_COMM_WORLD, int(unfurl::statusOf(e)), e.what());
      if (!g_distributing) std::fprintf(stderr, "unfurl-mpi: error: rank %d: %s\n", g_rank, e.what());
    }
    return code;
  }
}

}  // namespace

int main(int argc, char** argv) {
  int provided = 0;
  MPI_Init_thread(&argc, &argv, MPI_THREAD_FUNNELED, &provided);
  MPI_Comm_rank(MPI_COMM_WORLD, &g_rank);
  MPI_Comm_size(MPI_COMM_WORLD, &g_ranks);
  int code = unfurl::cli::kExitUsage;
  if (argc < 2) {
    if (g_rank == 0) std::fprintf(stderr, "%s", kUsage);
  } else {
    if (g_rank == 0) unfurl::cli::installInterruptHandler();
    code = run(argv[1], std::vector<std::string>(argv + 2, argv + argc));
  }
  std::cout.flush();
  std::fflush(stdout);
  MPI_Finalize();
  return code;
}
