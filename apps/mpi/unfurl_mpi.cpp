// unfurl-mpi: `unfurl render` spread over MPI ranks, with exactly its options, and batches of them.
//   mpirun -np 4 unfurl-mpi render --volume V.vdb --mesh SEG.obj -o OUT.tif [render options]
//   mpirun -np 4 unfurl-mpi batch MANIFEST.json [-o SUMMARY.json] [--json] [--resume]
// Every rank opens the volume and flattens the segment itself; rank 0 hands out bands of tile rows
// and writes the outputs; the files are byte-identical to `unfurl render`'s.

#include <mpi.h>

#include <cstdio>
#include <cstdlib>
#include <exception>
#include <filesystem>
#include <iostream>
#include <string>
#include <vector>

#include "cli.hpp"
#include "mpi_batch.hpp"
#include "mpi_render.hpp"
#include "render_args.hpp"
#include "unfurl/core/atomic_file.hpp"
#include "unfurl/texture/render.hpp"
#include "unfurl/volume/volume.hpp"

namespace {

using namespace unfurl;

const char* kUsage =
    "usage: mpirun [-np N] unfurl-mpi <command> [options]\n"
    "\n"
    "commands:\n"
    "  render    `unfurl render` with the same options, its tile rows spread over the MPI ranks\n"
    "  batch     MANIFEST.json [-o SUMMARY.json] [--json] [--resume]: the manifest's render jobs one after\n"
    "            another, each spread over every rank; one summary (per job: seconds, pixels, bytes read,\n"
    "            units, warnings) at the end. A manifest: {\"jobs\": [{\"name\": N, \"volume\": V, \"segment\": S,\n"
    "            \"output\": O, \"options\": {\"scale\": 2}}, ...]} (docs/FORMATS.md)\n"
    "\n"
    "The outputs are byte-identical to `unfurl render`'s for any number of ranks and threads.\n"
    "Exit codes as unfurl's: 0 ok, 2 usage, 3 invalid input, 4 I/O, 5 solver, 6 cancelled, 1 other.\n";

int g_rank = 0, g_ranks = 1;
// The communicator of the render in progress: MPI_COMM_WORLD, or a batch job's own duplicate (so a
// job's messages never reach the next job's coordinator). A worker's failure is reported on it.
MPI_Comm g_comm = MPI_COMM_WORLD;
bool g_distributing = false;  // set once every rank is in the distributed render

const unfurl::cli::OptionSpec kResumeOption{
    "resume", 0, "",
    "zarr output: keep the units a stopped run finished (their chunks checked against their records) and render the "
    "rest"};

// unfurl-mpi render ARGS on every rank; rank 0 reports (and fills `summary` with the --json summary).
int renderCommand(const std::vector<std::string>& arguments, unfurl::cli::Json* summary) {
  using namespace unfurl::cli;
  mpi::MpiRenderOptions options;
  if (const char* die = std::getenv("UNFURL_MPI_TEST_DIE_AFTER")) options.dieAfter = std::atoi(die);
  if (const char* fail = std::getenv("UNFURL_MPI_TEST_FAIL_AFTER")) options.failAfter = std::atoi(fail);
  mpi::MpiRenderStats stats;
  // Workers render only: no progress bar, summary or sidecar (and no --help text).
  return runRenderWith(
      arguments,
      [&](const MeshRenderJob& job) {
        g_distributing = true;
        options.resume = job.args.has("resume");
        texture::RenderResult r = mpi::renderDistributed(g_comm, job, options, stats);
        // Chunk bytes every rank fetched from the volume's store (0 for a .vdb, read whole by each).
        unsigned long long mine = volume::cacheStats(job.volume).storeBytes, all = 0;
        MPI_Reduce(&mine, &all, 1, MPI_UNSIGNED_LONG_LONG, MPI_SUM, 0, g_comm);
        job.summary["ranks"] = stats.ranks;
        job.summary["units"] = stats.units;
        job.summary["tile_rows_per_unit"] = stats.rowsPerUnit;
        job.summary["units_skipped"] = stats.unitsSkipped;
        job.summary["units_per_rank"] = stats.unitsPerRank;
        job.summary["zarr_written_by_every_rank"] = stats.zarrDirect;
        job.summary["peak_buffered_tiles"] = stats.peakBufferedTiles;
        job.summary["bytes_read"] = all;
        return r;
      },
      g_rank == 0, {kResumeOption}, summary);
}

// unfurl-mpi batch MANIFEST.json: every job as `unfurl-mpi render` (quiet), then one summary.
// --resume: jobs whose output exists are skipped, partial zarr jobs continue.
int runBatch(const std::vector<std::string>& arguments) {
  using namespace unfurl::cli;
  Args args("batch", "MANIFEST.json [-o SUMMARY.json] [--json] [--resume]", {kResumeOption});
  if (!args.parse(arguments, 1, 1)) return kExitOk;
  const Output out{args.json(), args.quiet()};
  const std::vector<mpi::BatchJob> jobs = mpi::readManifest(args.positional()[0]);
  const double start = nowSeconds();
  Json records = Json::array();
  for (std::size_t i = 0; i < jobs.size(); ++i) {
    std::vector<std::string> jobArguments = jobs[i].arguments;
    jobArguments.push_back("--quiet");  // the batch reports; a job's warnings come back in its summary
    if (args.has("resume")) {
      // Outputs appear only when complete: a job whose output is there is done; a zarr job a
      // stopped run left partial continues from its unit records.
      if (std::filesystem::exists(jobs[i].output)) {
        if (g_rank == 0)
          records.push_back({{"name", jobs[i].name}, {"output", jobs[i].output.string()}, {"skipped", true}});
        continue;
      }
      if (std::filesystem::exists(mpi::sharedPartialOf(jobs[i].output))) jobArguments.push_back("--resume");
    }
    if (args.has("threads")) jobArguments.insert(jobArguments.end(), {"--threads", args.value("threads")});
    Json summary;
    MPI_Comm_dup(MPI_COMM_WORLD, &g_comm);  // collective: every rank starts the job together
    try {
      renderCommand(jobArguments, &summary);
      MPI_Comm_free(&g_comm);
      g_comm = MPI_COMM_WORLD;
    } catch (const std::exception& e) {
      if (g_rank == 0) {
        std::fprintf(stderr, "unfurl-mpi: batch: job %zu of %zu (%s) failed; the jobs before it are complete\n", i + 1,
                     jobs.size(), jobs[i].name.c_str());
      }
      throw;
    }
    if (g_rank != 0) continue;
    records.push_back(mpi::batchJobRecord(jobs[i], summary));
    for (const auto& w : summary.value("warnings", Json::array())) out.warn(jobs[i].name + ": " + w.get<std::string>());
    out.say("[" + std::to_string(i + 1) + "/" + std::to_string(jobs.size()) + "] " + jobs[i].name + " done");
  }
  if (g_rank != 0) return kExitOk;
  Json j;
  j["kind"] = "batch";
  j["manifest"] = args.positional()[0];
  j["ranks"] = g_ranks;
  j["jobs"] = records;
  j["seconds"] = nowSeconds() - start;
  if (args.has("output")) writeTextFile(args.value("output"), j.dump(2) + "\n");
  if (args.json()) {
    printJson(j);
  } else {
    out.say(mpi::batchTable(records));
    char line[200];
    std::snprintf(line, sizeof line, "%zu jobs on %d ranks in %.2f s", jobs.size(), g_ranks,
                  j["seconds"].get<double>());
    out.say(line);
  }
  return kExitOk;
}

int run(const std::string& command, const std::vector<std::string>& arguments) {
  using namespace unfurl::cli;
  try {
    if (command == "-h" || command == "--help" || command == "help") {
      if (g_rank == 0) std::printf("%s", kUsage);
      return kExitOk;
    }
    if (command != "render" && command != "batch") {
      if (g_rank == 0) std::fprintf(stderr, "unfurl-mpi: error: unknown command '%s'\n%s", command.c_str(), kUsage);
      return kExitUsage;
    }
    // --help: rank 0 prints it, once.
    for (const std::string& a : arguments) {
      if ((a == "--help" || a == "-h") && g_rank != 0) return kExitOk;
    }
    if (command == "batch") return runBatch(arguments);
    return renderCommand(arguments, nullptr);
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
      mpi::reportWorkerFailure(g_comm, int(unfurl::statusOf(e)), e.what());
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
