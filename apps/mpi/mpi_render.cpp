// The distributed render: the unit plan, rank 0's work queue and reorder buffer, the workers' loop
// and the tile messages between them.

#include "mpi_render.hpp"

#include <signal.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cctype>
#include <chrono>
#include <condition_variable>
#include <cstdio>
#include <cstring>
#include <deque>
#include <exception>
#include <limits>
#include <map>
#include <mutex>
#include <numeric>
#include <optional>
#include <thread>
#include <vector>

#include "unfurl/core/error.hpp"
#include "unfurl/texture/render_output.hpp"
#include "unit_records.hpp"

namespace unfurl::cli::mpi {
namespace {

enum Tag : int { kTagRequest = 11, kTagUnit = 12, kTagTile = 13, kTagUnitDone = 14, kTagError = 15 };

// One tile as bytes: a header, the values (layerCount planes), the mask, the spacing planes.
struct TileHeader {
  std::int32_t tileX, tileY, x0, y0, width, height, layerCount, hasSpacing;
};

std::vector<char> packTile(const texture::RenderedTile& t) {
  const std::size_t n = std::size_t(t.rect.width) * std::size_t(t.rect.height);
  const TileHeader h{t.tileX,      t.tileY,       t.rect.x0,    t.rect.y0,
                     t.rect.width, t.rect.height, t.layerCount, t.spacing != nullptr};
  const std::size_t valueBytes = n * std::size_t(t.layerCount) * sizeof(float);
  std::vector<char> bytes(sizeof h + valueBytes + n + (h.hasSpacing ? 2 * n * sizeof(float) : 0));
  char* p = bytes.data();
  std::memcpy(p, &h, sizeof h);
  p += sizeof h;
  std::memcpy(p, t.values, valueBytes);
  p += valueBytes;
  std::memcpy(p, t.mask, n);
  p += n;
  if (h.hasSpacing) {
    std::memcpy(p, t.spacing, n * sizeof(float));
    std::memcpy(p + n * sizeof(float), t.spacingBack, n * sizeof(float));
  }
  return bytes;
}

// A packed tile seen as a RenderedTile (pointing into `bytes`).
texture::RenderedTile viewTile(const std::vector<char>& bytes) {
  TileHeader h;
  if (bytes.size() < sizeof h) throw InternalError("unfurl-mpi: a tile message is truncated");
  std::memcpy(&h, bytes.data(), sizeof h);
  const std::size_t n = std::size_t(h.width) * std::size_t(h.height);
  const std::size_t valueBytes = n * std::size_t(h.layerCount) * sizeof(float);
  if (bytes.size() != sizeof h + valueBytes + n + (h.hasSpacing ? 2 * n * sizeof(float) : 0)) {
    throw InternalError("unfurl-mpi: a tile message has the wrong size");
  }
  texture::RenderedTile t;
  t.tileX = h.tileX;
  t.tileY = h.tileY;
  t.rect = {h.x0, h.y0, h.width, h.height};
  const char* p = bytes.data() + sizeof h;
  t.values = reinterpret_cast<const float*>(p);
  t.mask = reinterpret_cast<const std::uint8_t*>(p + valueBytes);
  t.layerCount = h.layerCount;
  if (h.hasSpacing) {
    t.spacing = reinterpret_cast<const float*>(p + valueBytes + n);
    t.spacingBack = t.spacing + n;
  }
  return t;
}

// The options every rank renders its units with: what renderToImage / renderLayers would set.
texture::RenderOptions unitOptions(const MeshRenderJob& job) {
  texture::RenderOptions o = job.options;
  if (job.settings.stack) o.method = texture::RenderMethod::Layers;
  o.traceSpacing =
      o.traceSpacing || !job.settings.output.spacingPath.empty() || !job.settings.output.spacingBackPath.empty();
  return o;
}

// Renders `unit`, handing each tile to `sink`; its counts.
UnitCounts renderUnit(const MeshRenderJob& job, const texture::RenderOptions& base, const UnitPlan& plan, int unit,
                      const texture::TileSink& sink) {
  texture::RenderOptions o = base;
  o.progress = Progress();  // rank 0 reports per unit
  o.tileRow0 = plan.row0(unit);
  o.tileRow1 = plan.row1(unit);
  const texture::RenderResult r = texture::renderTiles(job.volume, job.mesh, job.map, o, sink);
  UnitCounts c;
  c.unit = unit;
  c.coveredPixels = r.coveredPixels;
  c.samples = r.samples;
  c.spacingHits = r.spacingHits;
  c.spacingBackHits = r.spacingBackHits;
  if (r.coveredPixels > 0) {
    c.minValue = r.minValue;
    c.maxValue = r.maxValue;
  }
  return c;
}

void maybeDie(const MpiRenderOptions& options, int rank, int unitsDone) {
  if (rank == 1 && options.failAfter >= 0 && unitsDone >= options.failAfter) {
    throw IoError("test hook UNFURL_MPI_TEST_FAIL_AFTER: rank 1 fails after " + std::to_string(unitsDone) +
                  " finished units");
  }
  if (rank == 1 && options.dieAfter >= 0 && unitsDone >= options.dieAfter) {
    std::fprintf(stderr,
                 "unfurl-mpi: test hook UNFURL_MPI_TEST_DIE_AFTER: rank 1 kills itself after %d finished units\n",
                 unitsDone);
    std::fflush(stderr);
    ::kill(::getpid(), SIGKILL);
  }
}

// --- zarr output written by every rank, and the per-unit records of --resume -------------------

namespace fs = std::filesystem;

// What a rank needs to render units into the shared store.
struct ZarrTarget {
  fs::path target, partial;
  bool layers = false;
  texture::RasterGrid grid;
  std::unique_ptr<texture::ZarrBandWriter> writer;  // opened on the first unit (rank 0: at the start)
};

// Renders a unit into the store, records it; its counts.
UnitCounts renderUnitToZarr(const MeshRenderJob& job, const texture::RenderOptions& options, const UnitPlan& plan,
                            ZarrTarget& z, int unit) {
  if (!z.writer) {
    z.writer = std::make_unique<texture::ZarrBandWriter>(job.volume, z.grid, options, z.target, job.settings.output,
                                                         z.partial, false);
  }
  const UnitCounts c = renderUnit(job, options, plan, unit, [&](const texture::RenderedTile& t) { z.writer->add(t); });
  z.writer->finishBand();
  writeUnitRecord(z.partial, unitChunkKeys(plan, z.grid, z.layers, unit), c);
  return c;
}

// --- what rank 0 prints when mpirun stops it (SIGTERM after another rank died) ---------------
// The table of units in progress, kept preformatted so the handler only write()s it.
char g_heldText[2][4096];
std::atomic<int> g_heldIndex{-1};

extern "C" void onTerm(int) {
  static const char head[] =
      "unfurl-mpi: error: the job was stopped (SIGTERM; mpirun does this when a rank dies); units in progress:";
  (void)!::write(STDERR_FILENO, head, sizeof head - 1);
  const int i = g_heldIndex.load();
  if (i >= 0) (void)!::write(STDERR_FILENO, g_heldText[i], std::strlen(g_heldText[i]));
  (void)!::write(STDERR_FILENO, "\n", 1);
  ::_exit(4);
}

void publishHeld(const std::vector<int>& held, const UnitPlan& plan) {
  const int next = g_heldIndex.load() == 0 ? 1 : 0;
  std::string text;
  for (std::size_t r = 0; r < held.size(); ++r) {
    if (held[r] < 0) continue;
    char item[96];
    std::snprintf(item, sizeof item, " rank %zu: unit %d (tile rows %d-%d);", r, held[r], plan.row0(held[r]),
                  plan.row1(held[r]) - 1);
    text += item;
  }
  if (text.empty()) text = " none";
  std::snprintf(g_heldText[next], sizeof g_heldText[next], "%s", text.c_str());
  g_heldIndex.store(next);
}

[[noreturn]] void throwWithStatus(int status, const std::string& message) { throw Error(Status(status), message); }

// --- rank 0 ------------------------------------------------------------------------------------

class Coordinator {
public:
  /// zarr: the units go into the shared store (no tiles reach rank 0); `finished` the units a
  /// resumed run found complete, with their counts.
  Coordinator(MPI_Comm comm, int ranks, const MeshRenderJob& job, const texture::RenderOptions& options,
              const UnitPlan& plan, const MpiRenderOptions& mpiOptions, MpiRenderStats& stats, ZarrTarget* zarr,
              const std::vector<UnitCounts>& finished)
      : m_comm(comm),
        m_ranks(ranks),
        m_job(job),
        m_options(options),
        m_plan(plan),
        m_mpi(mpiOptions),
        m_stats(stats),
        m_zarr(zarr),
        m_held(std::size_t(ranks), -1) {
    m_window = zarr ? plan.units : mpiOptions.window > 0 ? mpiOptions.window : 2 * ranks;
    m_stats.unitsPerRank.assign(std::size_t(ranks), 0);
    m_skip.assign(std::size_t(plan.units), 0);
    for (const UnitCounts& c : finished) {
      m_skip[std::size_t(c.unit)] = 1;
      addCounts(c, -1);
    }
  }

  texture::RenderResult run(const texture::TileSink& sink) {
    const auto t0 = std::chrono::steady_clock::now();
    std::thread local([this] { localWorker(); });
    texture::RenderResult result;
    try {
      loop(sink, t0);
    } catch (...) {
      {
        std::lock_guard<std::mutex> lock(m_mutex);
        m_abort = true;
      }
      m_cv.notify_all();
      local.join();
      throw;
    }
    local.join();
    result.coveredPixels = m_total.coveredPixels;
    result.samples = m_total.samples;
    result.spacingHits = m_total.spacingHits;
    result.spacingBackHits = m_total.spacingBackHits;
    if (m_total.coveredPixels > 0) {
      result.minValue = m_total.minValue;
      result.maxValue = m_total.maxValue;
    }
    result.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    return result;
  }

private:
  // The next unit for a rank, -1 (none left) or -2 (the window is full: ask again later). Caller
  // holds m_mutex.
  int takeLocked(int rank) {
    while (m_nextUnit < m_plan.units && m_skip[std::size_t(m_nextUnit)]) ++m_nextUnit;
    if (m_nextUnit >= m_plan.units) return -1;
    if (m_nextUnit >= m_firstUnwritten + m_window) return -2;
    const int unit = m_nextUnit++;
    m_held[std::size_t(rank)] = unit;
    ++m_stats.unitsPerRank[std::size_t(rank)];
    publishHeld(m_held, m_plan);
    return unit;
  }

  // Rank 0's own worker: units from the same queue, tiles into the same buffer.
  void localWorker() {
    try {
      for (;;) {
        int unit;
        {
          std::unique_lock<std::mutex> lock(m_mutex);
          // Test hook: rank 1 must get the unit it dies holding, so rank 0 leaves it the first ones.
          const int hook = std::max(m_mpi.dieAfter, m_mpi.failAfter);
          if (hook >= 0 && m_ranks > 1) {
            m_cv.wait(lock, [&] { return m_abort || m_stats.unitsPerRank[1] > hook; });
          }
          m_cv.wait(lock, [&] { return m_abort || (unit = takeLocked(0)) != -2; });
          if (m_abort || unit < 0) return;
        }
        const UnitCounts c = m_zarr ? renderUnitToZarr(m_job, m_options, m_plan, *m_zarr, unit)
                                    : renderUnit(m_job, m_options, m_plan, unit, [&](const texture::RenderedTile& t) {
                                        std::vector<char> bytes = packTile(t);
                                        std::lock_guard<std::mutex> lock(m_mutex);
                                        m_localTiles.push_back(std::move(bytes));
                                      });
        std::lock_guard<std::mutex> lock(m_mutex);
        m_localDone.push_back(c);
        if (m_abort) return;
      }
    } catch (...) {
      std::lock_guard<std::mutex> lock(m_mutex);
      m_localError = std::current_exception();
    }
  }

  void addTile(std::vector<char> bytes) {
    const texture::RenderedTile t = viewTile(bytes);
    const long long index = (long long)t.tileY * m_plan.tilesX + t.tileX;
    m_buffer.emplace(index, std::move(bytes));
    m_stats.peakBufferedTiles = std::max(m_stats.peakBufferedTiles, m_buffer.size());
  }

  void addCounts(const UnitCounts& c, int rank) {
    m_total.coveredPixels += c.coveredPixels;
    m_total.samples += c.samples;
    m_total.spacingHits += c.spacingHits;
    m_total.spacingBackHits += c.spacingBackHits;
    m_total.minValue = std::min(m_total.minValue, c.minValue);
    m_total.maxValue = std::max(m_total.maxValue, c.maxValue);
    ++m_unitsDone;
    m_pixelsDone += std::uint64_t(m_plan.row1(c.unit) - m_plan.row0(c.unit)) * std::uint64_t(m_options.tileSize) *
                    std::uint64_t(m_options.tileSize) * std::uint64_t(m_plan.tilesX);
    if (rank < 0) return;  // found complete by --resume
    std::lock_guard<std::mutex> lock(m_mutex);
    if (m_held[std::size_t(rank)] == c.unit) m_held[std::size_t(rank)] = -1;
    publishHeld(m_held, m_plan);
  }

  // Hands the tiles that are next in tile order to the sink; moves the window.
  void deliver(const texture::TileSink& sink) {
    const long long total = (long long)m_plan.tilesX * m_plan.tilesY;
    for (auto it = m_buffer.find(m_nextTile); m_nextTile < total && it != m_buffer.end();
         it = m_buffer.find(m_nextTile)) {
      sink(viewTile(it->second));
      m_buffer.erase(it);
      ++m_nextTile;
    }
    const int firstUnwritten = int(m_nextTile / ((long long)m_plan.tilesX * m_plan.rowsPerUnit));
    if (firstUnwritten != m_firstUnwritten) {
      {
        std::lock_guard<std::mutex> lock(m_mutex);
        m_firstUnwritten = firstUnwritten;
      }
      m_cv.notify_all();
    }
  }

  void answer(int rank) {
    int unit;
    {
      std::lock_guard<std::mutex> lock(m_mutex);
      unit = takeLocked(rank);
    }
    if (unit == -2) {
      m_waiting.push_back(rank);
      return;
    }
    m_cv.notify_all();
    MPI_Send(&unit, 1, MPI_INT, rank, kTagUnit, m_comm);
    if (unit < 0) ++m_stopped;
  }

  void loop(const texture::TileSink& sink, std::chrono::steady_clock::time_point t0) {
    const long long total = m_zarr ? 0 : (long long)m_plan.tilesX * m_plan.tilesY;
    while (m_nextTile < total || m_unitsDone < m_plan.units || m_stopped < m_ranks - 1) {
      bool busy = false;
      int flag = 0;
      MPI_Status status;
      MPI_Iprobe(MPI_ANY_SOURCE, MPI_ANY_TAG, m_comm, &flag, &status);
      if (flag) {
        busy = true;
        int count = 0;
        MPI_Get_count(&status, MPI_BYTE, &count);
        std::vector<char> bytes(std::size_t(std::max(count, 0)));
        MPI_Recv(bytes.data(), count, MPI_BYTE, status.MPI_SOURCE, status.MPI_TAG, m_comm, MPI_STATUS_IGNORE);
        const int from = status.MPI_SOURCE;
        if (status.MPI_TAG == kTagRequest) {
          answer(from);
        } else if (status.MPI_TAG == kTagTile) {
          addTile(std::move(bytes));
        } else if (status.MPI_TAG == kTagUnitDone) {
          UnitCounts c;
          std::memcpy(&c, bytes.data(), std::min(bytes.size(), sizeof c));
          addCounts(c, from);
        } else if (status.MPI_TAG == kTagError) {
          int code = int(Status::Internal);
          std::memcpy(&code, bytes.data(), std::min(bytes.size(), sizeof code));
          const std::string message(bytes.begin() + std::ptrdiff_t(std::min(bytes.size(), sizeof code)), bytes.end());
          int held;
          {
            std::lock_guard<std::mutex> lock(m_mutex);
            held = m_held[std::size_t(from)];
          }
          throwWithStatus(code, "rank " + std::to_string(from) +
                                    (held >= 0 ? ", unit " + std::to_string(held) + " (tile rows " +
                                                     std::to_string(m_plan.row0(held)) + "-" +
                                                     std::to_string(m_plan.row1(held) - 1) + ")"
                                               : std::string()) +
                                    ": " + message);
        }
      }
      // Rank 0's own tiles and units.
      std::deque<std::vector<char>> tiles;
      std::vector<UnitCounts> done;
      std::exception_ptr error;
      {
        std::lock_guard<std::mutex> lock(m_mutex);
        tiles.swap(m_localTiles);
        done.swap(m_localDone);
        error = m_localError;
      }
      if (error) std::rethrow_exception(error);
      for (auto& t : tiles) addTile(std::move(t));
      for (const UnitCounts& c : done) addCounts(c, 0);
      busy = busy || !tiles.empty() || !done.empty();
      const long long before = m_nextTile;
      const int unitsBefore = m_unitsDoneSeen;
      if (!m_zarr) deliver(sink);
      m_unitsDoneSeen = m_unitsDone;
      if (m_nextTile != before || m_unitsDone != unitsBefore) {
        // Deferred requests may go now that the window moved.
        std::vector<int> waiting;
        waiting.swap(m_waiting);
        for (int rank : waiting) answer(rank);
        const double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        char stage[120];
        std::snprintf(stage, sizeof stage, "render %d/%d units on %d ranks, %.2f Mpx/s", m_unitsDone, m_plan.units,
                      m_ranks, elapsed > 0 ? double(m_pixelsDone) / 1e6 / elapsed : 0.0);
        m_job.options.progress.report(
            m_zarr ? double(m_unitsDone) / double(std::max(1, m_plan.units)) : double(m_nextTile) / double(total),
            stage);
      }
      if (!busy) std::this_thread::sleep_for(std::chrono::microseconds(200));
    }
  }

  MPI_Comm m_comm;
  int m_ranks;
  const MeshRenderJob& m_job;
  const texture::RenderOptions& m_options;
  const UnitPlan& m_plan;
  const MpiRenderOptions& m_mpi;
  MpiRenderStats& m_stats;
  ZarrTarget* m_zarr;  // zarr: units into the shared store
  int m_window = 2;
  std::vector<char> m_skip;  // units found complete (--resume)
  int m_unitsDoneSeen = 0;

  // Shared with the local worker (m_mutex).
  std::mutex m_mutex;
  std::condition_variable m_cv;
  int m_nextUnit = 0, m_firstUnwritten = 0;
  bool m_abort = false;
  std::vector<int> m_held;  // the unit each rank holds, -1: none
  std::deque<std::vector<char>> m_localTiles;
  std::vector<UnitCounts> m_localDone;
  std::exception_ptr m_localError;

  // The main thread's.
  std::map<long long, std::vector<char>> m_buffer;  // tiles not yet written, by tile index
  long long m_nextTile = 0;
  int m_unitsDone = 0, m_stopped = 0;
  std::uint64_t m_pixelsDone = 0;
  std::vector<int> m_waiting;  // ranks whose request waits for the window
  UnitCounts m_total;
};

// --- ranks 1 … N−1 ------------------------------------------------------------------------------

texture::RenderResult runWorker(MPI_Comm comm, int rank, const MeshRenderJob& job,
                                const texture::RenderOptions& options, const UnitPlan& plan,
                                const MpiRenderOptions& mpiOptions, ZarrTarget* zarr) {
  texture::RenderResult result;
  int unitsDone = 0;
  for (;;) {
    char ask = 0;
    MPI_Send(&ask, 1, MPI_BYTE, 0, kTagRequest, comm);
    int unit = -1;
    MPI_Recv(&unit, 1, MPI_INT, 0, kTagUnit, comm, MPI_STATUS_IGNORE);
    if (unit < 0) break;
    maybeDie(mpiOptions, rank, unitsDone);  // holding `unit`, after unitsDone finished ones
    const UnitCounts c = zarr ? renderUnitToZarr(job, options, plan, *zarr, unit)
                              : renderUnit(job, options, plan, unit, [&](const texture::RenderedTile& t) {
                                  std::vector<char> bytes = packTile(t);
                                  MPI_Send(bytes.data(), int(bytes.size()), MPI_BYTE, 0, kTagTile, comm);
                                });
    MPI_Send(&c, int(sizeof c), MPI_BYTE, 0, kTagUnitDone, comm);
    result.coveredPixels += c.coveredPixels;
    result.samples += c.samples;
    ++unitsDone;
  }
  (void)rank;
  return result;
}

}  // namespace

UnitPlan makeUnitPlan(const texture::RasterGrid& grid) {
  UnitPlan plan;
  plan.tilesX = grid.tilesX();
  plan.tilesY = grid.tilesY();
  const int tile = grid.tileSize;
  plan.rowsPerUnit = std::lcm(tile, kZarrChunkRows) / tile;
  plan.units = (plan.tilesY + plan.rowsPerUnit - 1) / plan.rowsPerUnit;
  return plan;
}

void reportWorkerFailure(MPI_Comm comm, int status, const std::string& message) {
  std::vector<char> bytes(sizeof status + message.size());
  std::memcpy(bytes.data(), &status, sizeof status);
  std::memcpy(bytes.data() + sizeof status, message.data(), message.size());
  MPI_Send(bytes.data(), int(bytes.size()), MPI_BYTE, 0, kTagError, comm);
}

texture::RenderResult renderDistributed(MPI_Comm comm, const MeshRenderJob& job, const MpiRenderOptions& mpiOptions,
                                        MpiRenderStats& stats) {
  int rank = 0, ranks = 1;
  MPI_Comm_rank(comm, &rank);
  MPI_Comm_size(comm, &ranks);
  const texture::RenderOptions options = unitOptions(job);
  // The checks renderToImage makes, on every rank before any unit: the same error everywhere.
  texture::validateRenderOptions(options);
  texture::checkMeshInVolume(job.volume, job.mesh);
  const texture::RasterGrid grid = texture::makeRasterGrid(job.map, options.scale, options.tileSize);
  const UnitPlan plan = makeUnitPlan(grid);
  stats.ranks = ranks;
  stats.units = plan.units;
  stats.rowsPerUnit = plan.rowsPerUnit;
  // A zarr store without outputs beside it: every rank writes its own chunks. Otherwise (TIFF, EXR,
  // or a mask, spacing map or preview to build) the tiles stream to rank 0.
  const texture::RenderOutput& out = job.settings.output;
  const fs::path target = job.settings.stack ? job.settings.layers : job.settings.target;
  std::string ext = target.extension().string();
  for (char& ch : ext) ch = char(std::tolower(static_cast<unsigned char>(ch)));
  const bool zarrDirect = ext == ".zarr" && out.maskPath.empty() && out.previewPath.empty() &&
                          out.spacingPath.empty() && out.spacingBackPath.empty() && !out.observer;
  stats.zarrDirect = zarrDirect;
  std::optional<ZarrTarget> zarr;
  if (zarrDirect) {
    zarr.emplace();
    zarr->target = target;
    zarr->partial = sharedPartialOf(target);
    zarr->layers = job.settings.stack;
    zarr->grid = grid;
  }
  if (rank != 0) return runWorker(comm, rank, job, options, plan, mpiOptions, zarr ? &*zarr : nullptr);

  struct sigaction action {};
  action.sa_handler = onTerm;
  sigaction(SIGTERM, &action, nullptr);
  publishHeld(std::vector<int>(std::size_t(ranks), -1), plan);
  if (!zarrDirect) {
    if (mpiOptions.resume) {
      throw InvalidInputError(fileMessage(target,
                                          "unfurl-mpi: --resume needs a .zarr output without --mask, "
                                          "--preview or spacing maps (the units' chunks are what resumes)"));
    }
    Coordinator coordinator(comm, ranks, job, options, plan, mpiOptions, stats, nullptr, {});
    const texture::TileRenderer render = [&](const texture::TileSink& sink) {
      texture::RenderResult r = coordinator.run(sink);
      r.grid = grid;
      return r;
    };
    texture::RenderResult result =
        job.settings.stack ? texture::renderGridLayers(job.volume, grid, options, job.settings.layers, out, render)
                           : texture::renderGridToImage(job.volume, grid, options, job.settings.target, out, render);
    result.grid = grid;
    return result;
  }
  // Rank 0 makes the shared store (metadata first) before it hands out a unit.
  std::error_code ec;
  if (!mpiOptions.resume) fs::remove_all(zarr->partial, ec);
  zarr->writer = std::make_unique<texture::ZarrBandWriter>(job.volume, grid, options, target, out, zarr->partial, true);
  std::vector<UnitCounts> finished;
  if (mpiOptions.resume) {
    for (int unit = 0; unit < plan.units; ++unit) {
      if (auto c = checkUnitRecord(zarr->partial, unitChunkKeys(plan, grid, zarr->layers, unit), unit)) {
        finished.push_back(*c);
      }
    }
  }
  stats.unitsSkipped = int(finished.size());
  Coordinator coordinator(comm, ranks, job, options, plan, mpiOptions, stats, &*zarr, finished);
  texture::RenderResult result = coordinator.run({});
  zarr->writer.reset();
  // Every unit is in: the records go, the store takes its name.
  fs::remove_all(zarr->partial / ".unfurl-mpi", ec);
  volume::publishZarrStore(zarr->partial, target, false);
  result.grid = grid;
  return result;
}

fs::path sharedPartialOf(const fs::path& target) {
  fs::path partial = target;
  partial += ".partial-mpi";
  return partial;
}

}  // namespace unfurl::cli::mpi
