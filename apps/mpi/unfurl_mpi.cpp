// unfurl-mpi: `unfurl render` and `unfurl ppm import` spread over MPI ranks, with exactly their
// options, and batches of renders.
//   mpirun -np 4 unfurl-mpi render --volume V.vdb --mesh SEG.obj -o OUT.tif [render options]
//   mpirun -np 4 unfurl-mpi ppm import MAP.ppm --volume V.vdb -o OUT.zarr [render options]
//   mpirun -np 4 unfurl-mpi batch MANIFEST.json [-o SUMMARY.json] [--json] [--resume]
// Every rank opens the volume and flattens the segment itself; rank 0 hands out bands of tile rows
// and writes the outputs; the files are byte-identical to `unfurl render`'s.

#include <mpi.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <filesystem>
#include <iostream>
#include <optional>
#include <string>
#include <vector>

#include "cli.hpp"
#include "huge_pages.hpp"
#include "mpi_batch.hpp"
#include "mpi_render.hpp"
#include "render_args.hpp"
#include "unfurl/core/atomic_file.hpp"
#include "unfurl/core/tiled_image.hpp"
#include "unfurl/merge/composite.hpp"
#include "unfurl/texture/ppm_render.hpp"
#include "unfurl/texture/render.hpp"
#include "unfurl/texture/render_units.hpp"
#include "unfurl/volume/volume.hpp"

namespace {

using namespace unfurl;

const char* kUsage =
    "usage: mpirun [-np N] unfurl-mpi <command> [options]\n"
    "\n"
    "commands:\n"
    "  render    `unfurl render` with the same options, its tile rows spread over the MPI ranks\n"
    "  ppm import  `unfurl ppm import` with the same options (a Volume Cartographer per-pixel map), spread\n"
    "            the same way\n"
    "  merge     `unfurl merge SEG... --volume V -o OUT` with the same options: the merged canvas's tile rows\n"
    "            spread the same way\n"
    "  batch     MANIFEST.json [-o SUMMARY.json] [--json] [--resume] [--split-pixels PX]: the manifest's\n"
    "            render jobs: small ones whole, several at once on different ranks, then large ones one\n"
    "            after another, each split over every rank; one summary (per job: seconds, pixels, bytes\n"
    "            read, units, rank, warnings) at the end. A manifest: {\"jobs\": [{\"name\": N, \"volume\": V, "
    "\"segment\": S,\n"
    "            \"output\": O, \"options\": {\"scale\": 2}, \"split\": true|false}, ...]} (docs/FORMATS.md)\n"
    "\n"
    "The outputs are byte-identical to unfurl's (render, ppm import, merge) for any number of ranks and threads.\n"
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

// Rank 0 of the render's communicator: it writes the outputs and reports (a batch's whole job
// runs on MPI_COMM_SELF, where every rank leads its own).
bool leadsTheJob() {
  int rank = 0;
  MPI_Comm_rank(g_comm, &rank);
  return rank == 0;
}

// The distributed render of `job` and its --json keys (rank 0's are the whole job's).
texture::RenderResult renderJob(const cli::mpi::DistributedJob& job, const cli::Args& args, cli::Json& summary) {
  using namespace unfurl::cli;
  mpi::MpiRenderOptions options;
  if (const char* die = std::getenv("UNFURL_MPI_TEST_DIE_AFTER")) options.dieAfter = std::atoi(die);
  if (const char* fail = std::getenv("UNFURL_MPI_TEST_FAIL_AFTER")) options.failAfter = std::atoi(fail);
  options.resume = args.has("resume");
  mpi::MpiRenderStats stats;
  g_distributing = true;
  texture::RenderResult r = mpi::renderDistributed(g_comm, job, options, stats);
  summary["ranks"] = stats.ranks;
  summary["units"] = stats.units;
  summary["tile_rows_per_unit"] = stats.rowsPerUnit;
  summary["units_skipped"] = stats.unitsSkipped;
  summary["units_per_rank"] = stats.unitsPerRank;
  summary["zarr_written_by_every_rank"] = stats.zarrDirect;
  summary["peak_buffered_tiles"] = stats.peakBufferedTiles;
  // Chunk bytes the ranks fetched from the volume's store for their units (0 for a .vdb).
  summary["bytes_read"] = stats.bytesFetched;
  const int rendered = stats.units - stats.unitsSkipped;
  summary["unit_seconds_mean"] = rendered > 0 ? stats.unitSecondsSum / rendered : 0.0;
  summary["unit_seconds_max"] = stats.unitSecondsMax;
  summary["coordinator_seconds_per_unit"] = rendered > 0 ? stats.coordinatorSeconds / rendered : 0.0;
  return r;
}

// unfurl-mpi render ARGS on every rank; rank 0 reports (and fills `summary` with the --json summary).
int renderCommand(const std::vector<std::string>& arguments, unfurl::cli::Json* summary) {
  using namespace unfurl::cli;
  // Workers render only: no progress bar, summary or sidecar (and no --help text).
  return runRenderWith(
      arguments, [&](const MeshRenderJob& job) { return renderJob(mpi::meshJob(job), job.args, job.summary); },
      leadsTheJob(), {kResumeOption}, summary);
}

// unfurl-mpi ppm import MAP.ppm ARGS: the map's tile rows spread over the ranks.
int ppmImportCommand(const std::vector<std::string>& arguments, unfurl::cli::Json* summary) {
  using namespace unfurl::cli;
  return runPpmImportWith(
      arguments,
      [&](const PpmRenderJob& job) {
        texture::RenderOptions options = job.settings.options;
        if (job.settings.stack) options.method = texture::RenderMethod::Layers;
        texture::validateRenderOptions(options);
        texture::PpmBands bands = texture::ppmBands(job.volume, job.ppm, options, job.settings.output);
        const mpi::DistributedJob distributed{job.volume,   job.settings, options,
                                              bands.output, bands.grid,   std::move(bands.render)};
        texture::RenderResult r = renderJob(distributed, job.args, job.summary);
        if (leadsTheJob()) texture::addPpmWarnings(r, job.ppm);
        return r;
      },
      leadsTheJob(), {kResumeOption}, summary);
}

// unfurl-mpi merge SEG... --volume V -o OUT: every rank merges the segments (deterministic: the
// same canvas everywhere), then the canvas's tile rows are spread over the ranks; rank 0 writes
// the image, the source image and the report.
int mergeCommand(const std::vector<std::string>& arguments) {
  using namespace unfurl::cli;
  const bool withVolume = std::any_of(arguments.begin(), arguments.end(), [](const std::string& a) {
    return a == "--volume" || a == "-v" || a.rfind("--volume=", 0) == 0;
  });
  if (!withVolume && std::find(arguments.begin(), arguments.end(), "--help") == arguments.end()) {
    throw UsageError(
        "unfurl-mpi merge distributes the merged canvas's render: it needs --volume (run `unfurl merge` "
        "for the aligned meshes alone)");
  }
  return runMergeWith(arguments,
                      [&](const MergeRenderJob& job) {
                        const merge::CompositeCanvas canvas(job.volume, job.sources, job.canvasMin, job.canvasMax,
                                                            job.options, job.composite);
                        std::optional<TiledTiffWriter> sourceImage;
                        if (leadsTheJob() && !job.composite.sourceImagePath.empty()) {
                          sourceImage.emplace(job.composite.sourceImagePath, canvas.grid().width, canvas.grid().height,
                                              merge::sourceImageOptions(job.options.tileSize));
                        }
                        mpi::DistributedJob distributed{
                            job.volume,
                            job.settings,
                            job.options,
                            job.settings.output,
                            canvas.grid(),
                            [&](const texture::RenderOptions& o, const texture::TileSink& sink) {
                              return canvas.renderTiles(o, sink);
                            }};
                        if (!job.composite.sourceImagePath.empty()) {
                          distributed.onTile = [&](const texture::RenderedTile& t) {
                            if (sourceImage)
                              sourceImage->writeTile(t.tileX, t.tileY, t.label, std::size_t(t.rect.width));
                          };
                        }
                        Json summary;
                        renderJob(distributed, job.args, summary);
                        if (sourceImage) sourceImage->commit();
                      },
                      leadsTheJob(), {});
}

// Gathers every rank's JSON array of records on rank 0 (in rank order, concatenated).
cli::Json gatherRecords(const cli::Json& mine) {
  const std::string text = mine.dump();
  int length = int(text.size());
  std::vector<int> lengths(static_cast<std::size_t>(g_ranks), 0), offsets(static_cast<std::size_t>(g_ranks), 0);
  MPI_Gather(&length, 1, MPI_INT, lengths.data(), 1, MPI_INT, 0, MPI_COMM_WORLD);
  std::string all;
  if (g_rank == 0) {
    for (int r = 1; r < g_ranks; ++r)
      offsets[std::size_t(r)] = offsets[std::size_t(r - 1)] + lengths[std::size_t(r - 1)];
    all.resize(std::size_t(offsets.back() + lengths.back()));
  }
  MPI_Gatherv(text.data(), length, MPI_CHAR, all.data(), lengths.data(), offsets.data(), MPI_CHAR, 0, MPI_COMM_WORLD);
  cli::Json records = cli::Json::array();
  if (g_rank != 0) return records;
  for (int r = 0; r < g_ranks; ++r) {
    for (const auto& record :
         cli::Json::parse(all.substr(std::size_t(offsets[std::size_t(r)]), std::size_t(lengths[std::size_t(r)])))) {
      records.push_back(record);
    }
  }
  return records;
}

const unfurl::cli::OptionSpec kSplitPixelsOption{
    "split-pixels", 0, "PX",
    "batch: a job without \"split\" whose estimated output (3D area x scale^2) reaches PX pixels is split into "
    "units over every rank; smaller ones render whole, several at once on different ranks (default 16000000)"};

// unfurl-mpi batch MANIFEST.json: the small jobs first, each whole on one rank (several at once on
// different ranks), then the large ones one after another, each split over every rank; one summary.
// --resume: jobs whose output exists are skipped, partial zarr jobs continue.
int runBatch(const std::vector<std::string>& arguments) {
  using namespace unfurl::cli;
  Args args("batch", "MANIFEST.json [-o SUMMARY.json] [--json] [--resume] [--split-pixels PX]",
            {kResumeOption, kSplitPixelsOption});
  if (!args.parse(arguments, 1, 1)) return kExitOk;
  const Output out{args.json(), args.quiet()};
  const std::vector<mpi::BatchJob> jobs = mpi::readManifest(args.positional()[0]);
  const double start = nowSeconds();
  // Rank 0 reads the segments to estimate the jobs and tells every rank which are whose.
  std::vector<int> owner(jobs.size(), -1);
  std::vector<double> estimates;
  if (g_rank == 0) owner = mpi::assignBatchJobs(jobs, g_ranks, args.number("split-pixels", 16e6), estimates);
  MPI_Bcast(owner.data(), int(owner.size()), MPI_INT, 0, MPI_COMM_WORLD);

  // The job's render arguments, or nothing when --resume finds its output complete.
  const auto jobArguments = [&](const mpi::BatchJob& job) -> std::optional<std::vector<std::string>> {
    std::vector<std::string> a = job.arguments;
    a.push_back("--quiet");  // the batch reports; a job's warnings come back in its summary
    if (args.has("resume")) {
      // Outputs appear only when complete: a job whose output is there is done; a zarr job a
      // stopped run left partial continues from its unit records.
      if (std::filesystem::exists(job.output)) return std::nullopt;
      if (std::filesystem::exists(texture::unitsPartialOf(job.output))) a.push_back("--resume");
    }
    if (args.has("threads")) a.insert(a.end(), {"--threads", args.value("threads")});
    return a;
  };
  const auto skippedRecord = [&](std::size_t i) {
    return Json{{"index", i}, {"name", jobs[i].name}, {"output", jobs[i].output.string()}, {"skipped", true}};
  };

  // 1. Every rank renders its whole jobs alone (its own communicator); a failure is recorded, and
  //    the batch stops after this phase naming it.
  Json mine = Json::array();
  for (std::size_t i = 0; i < jobs.size(); ++i) {
    if (owner[i] != g_rank) continue;
    const auto a = jobArguments(jobs[i]);
    if (!a) {
      mine.push_back(skippedRecord(i));
      continue;
    }
    Json summary;
    g_comm = MPI_COMM_SELF;
    try {
      renderCommand(*a, &summary);
      Json record = mpi::batchJobRecord(jobs[i], summary);
      record["index"] = i;
      record["rank"] = g_rank;
      mine.push_back(record);
    } catch (const std::exception& e) {
      mine.push_back({{"index", i},
                      {"name", jobs[i].name},
                      {"rank", g_rank},
                      {"error", e.what()},
                      {"status", int(unfurl::statusOf(e))}});
    }
    g_comm = MPI_COMM_WORLD;
    g_distributing = false;
  }
  Json records = gatherRecords(mine);
  int failed = kExitOk;
  if (g_rank == 0) {
    for (const Json& r : records) {
      if (!r.contains("error")) continue;
      std::fprintf(stderr, "unfurl-mpi: batch: job %d of %zu (%s) failed on rank %d: %s\n", r["index"].get<int>() + 1,
                   jobs.size(), r["name"].get<std::string>().c_str(), r["rank"].get<int>(),
                   r["error"].get<std::string>().c_str());
      if (failed == kExitOk) failed = exitCodeFor(Status(r["status"].get<int>()));
    }
    if (failed != kExitOk) std::fprintf(stderr, "unfurl-mpi: batch: the other jobs rendered whole are complete\n");
  }
  MPI_Bcast(&failed, 1, MPI_INT, 0, MPI_COMM_WORLD);
  if (failed != kExitOk) return failed;

  // 2. The large jobs one after another, each split over every rank on its own communicator.
  for (std::size_t i = 0; i < jobs.size(); ++i) {
    if (owner[i] >= 0) continue;
    const auto a = jobArguments(jobs[i]);
    if (!a) {
      if (g_rank == 0) records.push_back(skippedRecord(i));
      continue;
    }
    Json summary;
    MPI_Comm_dup(MPI_COMM_WORLD, &g_comm);  // collective: every rank starts the job together
    try {
      renderCommand(*a, &summary);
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
    Json record = mpi::batchJobRecord(jobs[i], summary);
    record["index"] = i;
    record["rank"] = "all";
    records.push_back(record);
  }
  if (g_rank != 0) return kExitOk;
  std::sort(records.begin(), records.end(),
            [](const Json& a, const Json& b) { return a["index"].get<std::size_t>() < b["index"].get<std::size_t>(); });
  for (Json& r : records) {
    const std::size_t i = r["index"].get<std::size_t>();
    r.erase("index");
    if (!estimates.empty() && !jobs[i].split.has_value()) r["estimated_pixels"] = estimates[i];
    for (const auto& w : r.value("warnings", Json::array())) out.warn(jobs[i].name + ": " + w.get<std::string>());
  }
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
    if (command != "render" && command != "batch" && command != "ppm" && command != "merge") {
      if (g_rank == 0) std::fprintf(stderr, "unfurl-mpi: error: unknown command '%s'\n%s", command.c_str(), kUsage);
      return kExitUsage;
    }
    // --help: rank 0 prints it, once.
    for (const std::string& a : arguments) {
      if ((a == "--help" || a == "-h") && g_rank != 0) return kExitOk;
    }
    if (command == "batch") return runBatch(arguments);
    if (command == "merge") return mergeCommand(arguments);
    if (command == "ppm") {
      if (arguments.empty() || arguments.front() != "import") {
        throw UsageError("unfurl-mpi ppm: only 'ppm import MAP.ppm --volume V -o OUT' is distributed");
      }
      return ppmImportCommand(std::vector<std::string>(arguments.begin() + 1, arguments.end()), nullptr);
    }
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
  unfurl::cli::useHugePagesForLargeAllocations(argv);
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
