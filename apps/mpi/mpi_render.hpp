#pragma once
// The distributed render of unfurl-mpi: the output's tile rows cut into work units, handed out by
// rank 0 over MPI messages (a work queue: a rank asks, gets the next unit), rendered by every rank
// (rank 0 too, on a worker thread) and streamed to rank 0, which feeds the tiles in tile order to
// the same output stage `unfurl render` uses, so the files are byte-identical to a one-process
// render for any number of ranks and threads.

#include <mpi.h>

#include <cstdint>
#include <filesystem>
#include <string>

#include "render_args.hpp"
#include "unfurl/texture/raster.hpp"
#include "unfurl/texture/render.hpp"

namespace unfurl::cli::mpi {

/// How the output's tile rows are cut into units.
struct UnitPlan {
  int tilesX = 0, tilesY = 0;
  int rowsPerUnit = 1;  ///< tile rows per unit: whole zarr chunks (128 px rows) in every unit
  int units = 0;
  int row0(int unit) const { return unit * rowsPerUnit; }
  int row1(int unit) const { return std::min(tilesY, (unit + 1) * rowsPerUnit); }
};
/// The smallest band of whole tile rows that also holds whole 128-pixel zarr chunk rows.
UnitPlan makeUnitPlan(const texture::RasterGrid& grid);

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
};

/// The distributed render of `job` on `comm`, called by every rank with the same job. Rank 0 writes
/// the outputs (as renderToImage / renderLayers would) and returns the whole render's result; other
/// ranks return their own units' counts. A failure on any rank throws on rank 0 naming the rank and
/// the unit; a failing worker throws too, after telling rank 0.
texture::RenderResult renderDistributed(MPI_Comm comm, const MeshRenderJob& job, const MpiRenderOptions& options,
                                        MpiRenderStats& stats);

/// Where the ranks of a distributed zarr render write: OUT.zarr.partial-mpi (renamed to OUT.zarr
/// when every unit is in; --resume continues it).
std::filesystem::path sharedPartialOf(const std::filesystem::path& target);

/// Tells rank 0 that this rank failed before or outside a unit (e.g. its volume did not open), so
/// rank 0 stops instead of waiting for it. Called by a worker's error path.
void reportWorkerFailure(MPI_Comm comm, int status, const std::string& message);

}  // namespace unfurl::cli::mpi
