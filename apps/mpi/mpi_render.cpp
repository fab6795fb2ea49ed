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

namespace unfurl::cli::mpi {
namespace {

enum Tag : int { kTagRequest = 11, kTagUnit = 12, kTagTile = 13, kTagUnitDone = 14, kTagError = 15 };

// One tile as bytes: a header, the values (layerCount planes), the mask, the spacing planes.
struct TileHeader {
  std::int32_t tileX, tileY, x0, y0, width, height, layerCount, hasSpacing, hasLabel;
};

std::size_t tileBytes(const TileHeader& h) {
  const std::size_t n = std::size_t(h.width) * std::size_t(h.height);
  return sizeof h + n * std::size_t(h.layerCount) * sizeof(float) + n + (h.hasSpacing ? 2 * n * sizeof(float) : 0) +
         (h.hasLabel ? n : 0);
}

std::vector<char> packTile(const texture::RenderedTile& t) {
  const std::size_t n = std::size_t(t.rect.width) * std::size_t(t.rect.height);
  const TileHeader h{t.tileX,           t.tileY,       t.rect.x0,    t.rect.y0,
                     t.rect.width,      t.rect.height, t.layerCount, t.spacing != nullptr,
                     t.label != nullptr};
  const std::size_t valueBytes = n * std::size_t(t.layerCount) * sizeof(float);
  std::vector<char> bytes(tileBytes(h));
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
    p += 2 * n * sizeof(float);
  }
  if (h.hasLabel) std::memcpy(p, t.label, n);
  return bytes;
}

// A packed tile seen as a RenderedTile (pointing into `bytes`).
texture::RenderedTile viewTile(const std::vector<char>& bytes) {
  TileHeader h;
  if (bytes.size() < sizeof h) throw InternalError("unfurl-mpi: a tile message is truncated");
  std::memcpy(&h, bytes.data(), sizeof h);
  const std::size_t n = std::size_t(h.width) * std::size_t(h.height);
  const std::size_t valueBytes = n * std::size_t(h.layerCount) * sizeof(float);
  if (bytes.size() != tileBytes(h)) {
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
  if (h.hasLabel)
    t.label = reinterpret_cast<const std::uint8_t*>(p + valueBytes + n + (h.hasSpacing ? 2 * n * sizeof(float) : 0));
  return t;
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

// --- zarr output written by every rank ---------------------------------------------------------

namespace fs = std::filesystem;

// What a rank needs to render units into the shared store.
struct ZarrTarget {
  texture::UnitRender render;
  std::unique_ptr<texture::ZarrBandWriter> writer;  // attached on the rank's first unit
};

texture::UnitCounts renderUnitToZarr(const DistributedJob& job, ZarrTarget& z, int unit) {
  return texture::renderUnitInto(job.volume, job.renderBand, z.render, unit, false, &z.writer);
}

texture::UnitCounts renderUnitToSink(const DistributedJob& job, const texture::UnitPlan& plan, int unit,
                                     const texture::TileSink& sink) {
  return texture::renderUnit(job.volume, job.renderBand, job.options, plan, unit, sink);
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

void publishHeld(const std::vector<int>& held, const texture::UnitPlan& plan) {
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

double secondsSince(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

class Coordinator {
public:
  /// zarr: the units go into the shared store (no tiles reach rank 0); `finished` the units a
  /// resumed run found complete, with their counts.
  Coordinator(MPI_Comm comm, int ranks, const DistributedJob& job, const texture::UnitPlan& plan,
              const MpiRenderOptions& mpiOptions, MpiRenderStats& stats, ZarrTarget* zarr,
              const std::vector<texture::UnitCounts>& finished)
      : m_comm(comm),
        m_ranks(ranks),
        m_job(job),
        m_plan(plan),
        m_mpi(mpiOptions),
        m_stats(stats),
        m_zarr(zarr),
        m_held(std::size_t(ranks), -1) {
    m_window = zarr ? plan.units : mpiOptions.window > 0 ? mpiOptions.window : 2 * ranks;
    m_stats.unitsPerRank.assign(std::size_t(ranks), 0);
    m_skip.assign(std::size_t(plan.units), 0);
    for (const texture::UnitCounts& c : finished) {
      m_skip[std::size_t(c.unit)] = 1;
      texture::addUnitCounts(m_total, c);
      ++m_unitsDone;
    }
  }

  texture::RenderResult run(const texture::TileSink& sink) {
    const auto t0 = std::chrono::steady_clock::now();
    std::thread local([this] { localWorker(); });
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
    texture::RenderResult result = m_total;
    result.seconds = secondsSince(t0);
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
        const texture::UnitCounts c = m_zarr
                                          ? renderUnitToZarr(m_job, *m_zarr, unit)
                                          : renderUnitToSink(m_job, m_plan, unit, [&](const texture::RenderedTile& t) {
                                              std::vector<char> bytes = packTile(t);
                                              std::lock_guard<std::mutex> lock(m_mutex);
                                              m_localTiles.push_back(std::move(bytes));
                                            });
        std::lock_guard<std::mutex> lock(m_mutex);
        m_localDone.push_back(c);
        if (m_abort) return;
      }
    } catch (const Error& e) {
      // Named as another rank's failure is: the rank and the unit it held.
      std::lock_guard<std::mutex> lock(m_mutex);
      m_localError = std::make_exception_ptr(Error(e.status(), heldPrefixLocked(0) + e.what()));
    } catch (...) {
      std::lock_guard<std::mutex> lock(m_mutex);
      m_localError = std::current_exception();
    }
  }

  // "rank R, unit K (tile rows a-b): " for the unit rank R holds ("rank R: " when none). Caller
  // holds m_mutex.
  std::string heldPrefixLocked(int rank) const {
    const int held = m_held[std::size_t(rank)];
    return "rank " + std::to_string(rank) +
           (held >= 0 ? ", unit " + std::to_string(held) + " (tile rows " + std::to_string(m_plan.row0(held)) + "-" +
                            std::to_string(m_plan.row1(held) - 1) + ")"
                      : std::string()) +
           ": ";
  }

  void addTile(std::vector<char> bytes) {
    const texture::RenderedTile t = viewTile(bytes);
    const long long index = (long long)t.tileY * m_plan.tilesX + t.tileX;
    m_buffer.emplace(index, std::move(bytes));
    m_stats.peakBufferedTiles = std::max(m_stats.peakBufferedTiles, m_buffer.size());
  }

  void addCounts(const texture::UnitCounts& c, int rank) {
    texture::addUnitCounts(m_total, c);
    ++m_unitsDone;
    m_stats.bytesFetched += c.bytesFetched;
    m_stats.unitSecondsSum += c.seconds;
    m_stats.unitSecondsMax = std::max(m_stats.unitSecondsMax, c.seconds);
    m_pixelsDone += std::uint64_t(m_plan.row1(c.unit) - m_plan.row0(c.unit)) * std::uint64_t(m_job.grid.tileSize) *
                    std::uint64_t(m_job.grid.tileSize) * std::uint64_t(m_plan.tilesX);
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

  [[noreturn]] void throwRankError(int from, const std::vector<char>& bytes) {
    int code = int(Status::Internal);
    std::memcpy(&code, bytes.data(), std::min(bytes.size(), sizeof code));
    const std::string message(bytes.begin() + std::ptrdiff_t(std::min(bytes.size(), sizeof code)), bytes.end());
    std::string prefix;
    {
      std::lock_guard<std::mutex> lock(m_mutex);
      prefix = heldPrefixLocked(from);
    }
    throwWithStatus(code, prefix + message);
  }

  void report(std::chrono::steady_clock::time_point t0, long long totalTiles) {
    const double elapsed = secondsSince(t0);
    char stage[160];
    std::snprintf(stage, sizeof stage, "render %d/%d units on %d ranks, %.2f Mpx/s, %.1f MB fetched", m_unitsDone,
                  m_plan.units, m_ranks, elapsed > 0 ? double(m_pixelsDone) / 1e6 / elapsed : 0.0,
                  double(m_stats.bytesFetched) / 1e6);
    m_job.options.progress.report(
        m_zarr ? double(m_unitsDone) / double(std::max(1, m_plan.units)) : double(m_nextTile) / double(totalTiles),
        stage);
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
        const auto handled = std::chrono::steady_clock::now();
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
          texture::UnitCounts c;
          std::memcpy(&c, bytes.data(), std::min(bytes.size(), sizeof c));
          addCounts(c, from);
        } else if (status.MPI_TAG == kTagError) {
          throwRankError(from, bytes);
        }
        if (status.MPI_TAG != kTagTile) m_stats.coordinatorSeconds += secondsSince(handled);
      }
      // Rank 0's own tiles and units.
      std::deque<std::vector<char>> tiles;
      std::vector<texture::UnitCounts> done;
      std::exception_ptr error;
      {
        std::lock_guard<std::mutex> lock(m_mutex);
        tiles.swap(m_localTiles);
        done.swap(m_localDone);
        error = m_localError;
      }
      if (error) std::rethrow_exception(error);
      for (auto& t : tiles) addTile(std::move(t));
      for (const texture::UnitCounts& c : done) addCounts(c, 0);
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
        report(t0, total);
      }
      if (!busy) std::this_thread::sleep_for(std::chrono::microseconds(200));
    }
  }

  MPI_Comm m_comm;
  int m_ranks;
  const DistributedJob& m_job;
  const texture::UnitPlan& m_plan;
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
  std::vector<texture::UnitCounts> m_localDone;
  std::exception_ptr m_localError;

  // The main thread's.
  std::map<long long, std::vector<char>> m_buffer;  // tiles not yet written, by tile index
  long long m_nextTile = 0;
  int m_unitsDone = 0, m_stopped = 0;
  std::uint64_t m_pixelsDone = 0;
  std::vector<int> m_waiting;  // ranks whose request waits for the window
  texture::RenderResult m_total;
};

// --- ranks 1 … N−1 ------------------------------------------------------------------------------

texture::RenderResult runWorker(MPI_Comm comm, int rank, const DistributedJob& job, const texture::UnitPlan& plan,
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
    const texture::UnitCounts c = zarr ? renderUnitToZarr(job, *zarr, unit)
                                       : renderUnitToSink(job, plan, unit, [&](const texture::RenderedTile& t) {
                                           std::vector<char> bytes = packTile(t);
                                           MPI_Send(bytes.data(), int(bytes.size()), MPI_BYTE, 0, kTagTile, comm);
                                         });
    MPI_Send(&c, int(sizeof c), MPI_BYTE, 0, kTagUnitDone, comm);
    texture::addUnitCounts(result, c);
    ++unitsDone;
  }
  return result;
}

}  // namespace

DistributedJob meshJob(const MeshRenderJob& job) {
  texture::RenderOptions options = job.options;
  // What renderToImage / renderLayers would set.
  if (job.settings.stack) options.method = texture::RenderMethod::Layers;
  options.traceSpacing =
      options.traceSpacing || !job.settings.output.spacingPath.empty() || !job.settings.output.spacingBackPath.empty();
  texture::validateRenderOptions(options);
  texture::checkMeshInVolume(job.volume, job.mesh);
  return DistributedJob{job.volume,
                        job.settings,
                        options,
                        job.settings.output,
                        texture::makeRasterGrid(job.map, options.scale, options.tileSize),
                        texture::meshBandRenderer(job.volume, job.mesh, job.map)};
}

void reportWorkerFailure(MPI_Comm comm, int status, const std::string& message) {
  std::vector<char> bytes(sizeof status + message.size());
  std::memcpy(bytes.data(), &status, sizeof status);
  std::memcpy(bytes.data() + sizeof status, message.data(), message.size());
  MPI_Send(bytes.data(), int(bytes.size()), MPI_BYTE, 0, kTagError, comm);
}

texture::RenderResult renderDistributed(MPI_Comm comm, const DistributedJob& job, const MpiRenderOptions& mpiOptions,
                                        MpiRenderStats& stats) {
  int rank = 0, ranks = 1;
  MPI_Comm_rank(comm, &rank);
  MPI_Comm_size(comm, &ranks);
  // A zarr store without outputs beside it: every rank writes its own chunks. Otherwise (TIFF, EXR,
  // or a mask, spacing map or preview to build) the tiles stream to rank 0.
  const texture::RenderOutput& out = job.output;
  const fs::path target = job.settings.stack ? job.settings.layers : job.settings.target;
  std::string ext = target.extension().string();  // a TIFF layer stack is a folder: no extension
  for (char& ch : ext) ch = char(std::tolower(static_cast<unsigned char>(ch)));
  const bool zarrDirect = ext == ".zarr" && out.maskPath.empty() && out.previewPath.empty() &&
                          out.spacingPath.empty() && out.spacingBackPath.empty() && !out.observer && !job.onTile;
  stats.zarrDirect = zarrDirect;
  std::optional<ZarrTarget> zarr;
  if (zarrDirect) zarr.emplace(ZarrTarget{texture::makeUnitRender(job.grid, job.options, out, target), nullptr});
  // Units hold whole chunk rows of every pyramid level of a store the ranks write.
  const texture::UnitPlan plan = zarr ? zarr->render.plan : texture::planUnits(job.grid);
  stats.ranks = ranks;
  stats.units = plan.units;
  stats.rowsPerUnit = plan.rowsPerUnit;
  if (rank != 0) return runWorker(comm, rank, job, plan, mpiOptions, zarr ? &*zarr : nullptr);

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
    Coordinator coordinator(comm, ranks, job, plan, mpiOptions, stats, nullptr, {});
    const texture::TileRenderer render = [&](const texture::TileSink& sink) {
      texture::RenderResult r = job.onTile ? coordinator.run([&](const texture::RenderedTile& t) {
        sink(t);
        job.onTile(t);
      })
                                           : coordinator.run(sink);
      r.grid = job.grid;
      return r;
    };
    texture::RenderResult result =
        job.settings.stack
            ? texture::renderGridLayers(job.volume, job.grid, job.options, job.settings.layers, out, render)
            : texture::renderGridToImage(job.volume, job.grid, job.options, job.settings.target, out, render);
    result.grid = job.grid;
    return result;
  }
  // Rank 0 makes the shared store (metadata first) before it hands out a unit.
  const std::vector<texture::UnitCounts> finished = texture::startUnits(job.volume, zarr->render, mpiOptions.resume);
  stats.unitsSkipped = int(finished.size());
  Coordinator coordinator(comm, ranks, job, plan, mpiOptions, stats, &*zarr, finished);
  texture::RenderResult result = coordinator.run({});
  zarr->writer.reset();
  // Every unit is in (each rank said so after its record was renamed into place): publish.
  const double seconds = result.seconds;
  result = texture::publishUnits(zarr->render, false);
  result.seconds = seconds;
  return result;
}

}  // namespace unfurl::cli::mpi
