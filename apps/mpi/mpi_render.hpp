#pragma once
// The distributed render of unfurl-mpi: the output's tile rows cut into work units
// (texture/render_units.hpp), handed out by rank 0 over MPI messages (a work queue: a rank asks,
// gets the next unit), rendered by every rank (rank 0 too, on a worker thread) and either written
// by each rank into the shared zarr store or streamed to rank 0, which feeds the tiles in tile
// order to the same output stage `unfurl render` uses, so the files are byte-identical to a
// one-process render for any number of ranks and threads.

#include <mpi.h>

#include <cstdint>
#include <filesystem>
#include <functional>
#include <string>

#include "render_args.hpp"
#include "unfurl/texture/raster.hpp"
#include "unfurl/texture/render.hpp"
#include "unfurl/texture/render_units.hpp"

namespace unfurl::cli::mpi {

/// What every rank renders: the same grid from the same geometry (a flattened mesh, a per-pixel map).
struct DistributedJob {
  const volume::Volume& volume;
  const RenderSettings& settings;    ///< where the outputs go (settings.stack ? layers : target)
  texture::RenderOptions options;    ///< the render's options (progress: rank 0's bar)
  texture::RenderOutput output;      ///< settings.output with the geometry's metadata
  texture::RasterGrid grid;          ///< the output grid
  texture::BandRenderer renderBand;  ///< renders a band of tile rows of `grid`
  /// Rank 0: every tile, in tile order, after the output stage took it (the merge's source image,
  /// from the tiles' `label`). When set, the tiles always stream to rank 0.
  std::function<void(const texture::RenderedTile&)> onTile = {};
};
/// A mesh render's job (the checks renderToImage makes first, on every rank: the same error everywhere).
DistributedJob meshJob(const MeshRenderJob& job);

struct MpiRenderOptions {
  /// Units rank 0 may hand out ahead of the first unit not yet written (0: 2 × ranks): the bound of
  /// rank 0's reorder buffer (see docs/SCALING.md for the memory it means).
  int window = 0;
  /// Test hook: rank 1 kills itself (SIGKILL) on receiving a unit after finishing this many (from the environment
  /// variable UNFURL_MPI_TEST_DIE_AFTER; < 0: never).
  int dieAfter = -1;
  /// Test hook: the same, but rank 1 throws an IoError instead (UNFURL_MPI_TEST_FAIL_AFTER).
  int failAfter = -1;
  /// Zarr output: keep the units a killed run finished (their records and chunks checked) and
  /// render only the rest.
  bool resume = false;
};

/// What the distributed render did, besides the RenderResult.
struct MpiRenderStats {
  int ranks = 1;
  int units = 0;
  int rowsPerUnit = 1;
  std::vector<int> unitsPerRank;  ///< rank 0 only
  std::size_t peakBufferedTiles = 0;
  bool zarrDirect = false;  ///< every rank wrote its own chunks into the shared store
  int unitsSkipped = 0;     ///< --resume: units found complete
  /// Rank 0 only: chunk bytes every rank fetched from the volume's store for its units (0 for a .vdb).
  std::uint64_t bytesFetched = 0;
  /// Rank 0 only: the units' own wall times (sum and slowest), and the time rank 0's main thread
  /// spent answering requests and taking in finished units (its coordination cost).
  double unitSecondsSum = 0.0, unitSecondsMax = 0.0, coordinatorSeconds = 0.0;
};

/// The distributed render of `job` on `comm`, called by every rank with the same job. Rank 0 writes
/// the outputs (as renderToImage / renderLayers would) and returns the whole render's result; other
/// ranks return their own units' counts. A failure on any rank throws on rank 0 naming the rank and
/// the unit; a failing worker throws too, after telling rank 0.
texture::RenderResult renderDistributed(MPI_Comm comm, const DistributedJob& job, const MpiRenderOptions& options,
                                        MpiRenderStats& stats);

/// Tells rank 0 that this rank failed before or outside a unit (e.g. its volume did not open), so
/// rank 0 stops instead of waiting for it. Called by a worker's error path.
void reportWorkerFailure(MPI_Comm comm, int status, const std::string& message);

}  // namespace unfurl::cli::mpi
