#pragma once
// A render cut into work units that separate processes render independently (the ranks of
// unfurl-mpi, the tasks of a Python scheduler through the C API) into one shared zarr store.
//
// A unit is a band of whole output tile rows that also holds whole rows of the store's 128-pixel
// chunks, so every chunk belongs to exactly one unit. A unit's tiles are bit-identical to the same
// tiles of a one-process render, so the published store has the bytes `renderToImage` /
// `renderLayers` write. The store is built in TARGET.partial-units (a folder every process sees:
// a local disk, NFS, Lustre); after a unit's chunks are renamed into place its record,
// `.unfurl-units/unit-K.json`, lists every chunk's key, size and FNV-1a 64 checksum and the unit's
// counts, so a later run can skip the units whose chunks are all there (resume). When every unit
// is in, publishUnits removes the records and renames the store to TARGET.
//
// Thread safety: the functions may run concurrently in any processes and threads for distinct
// units; startUnits and publishUnits once per render.

#include <cstdint>
#include <filesystem>
#include <functional>
#include <limits>
#include <optional>
#include <string>
#include <vector>

#include "unfurl/texture/raster.hpp"
#include "unfurl/texture/render.hpp"
#include "unfurl/texture/render_output.hpp"
#include "unfurl/volume/volume.hpp"

namespace unfurl::texture {

/// How an output's tile rows are cut into units.
struct UnitPlan {
  int tilesX = 0, tilesY = 0;
  /// Tile rows per unit: lcm(tile, 128 · 2^(levels − 1)) / tile, so every unit holds whole chunk
  /// rows of every pyramid level (the level-k chunks of a unit are made of its own pixels only).
  int rowsPerUnit = 1;
  int units = 0;
  int row0(int unit) const { return unit * rowsPerUnit; }
  int row1(int unit) const { return std::min(tilesY, (unit + 1) * rowsPerUnit); }
};
/// The side of the render's zarr chunks (render_output.cpp): 128 × 128 pixels (× every layer).
constexpr int kUnitChunkSide = 128;
/// The smallest band of whole tile rows that also holds whole 128-pixel chunk rows of each of the
/// zarr output's `levels` pyramid levels (as volume::zarrImageLevels counts them for the grid).
UnitPlan planUnits(const RasterGrid& grid, int levels = 1);

/// What one unit did: the counts a RenderResult sums, the chunk bytes it fetched from the volume's
/// store (0 for a .vdb, whose bricks are read at open) and its wall time.
struct UnitCounts {
  std::int32_t unit = -1;
  std::uint64_t coveredPixels = 0, samples = 0, spacingHits = 0, spacingBackHits = 0, normalizedNormals = 0;
  std::uint64_t bytesFetched = 0;
  double seconds = 0.0;
  float minValue = std::numeric_limits<float>::infinity(), maxValue = -std::numeric_limits<float>::infinity();
};
/// Adds a unit's counts into a render's result (min / max over the covered units only).
void addUnitCounts(RenderResult& total, const UnitCounts& unit);

/// Renders a band of tile rows (options.tileRow0 / tileRow1) of one geometry, handing each tile to
/// the sink: renderTiles over a mesh and its uv map, or over a TileGeometrySource.
using BandRenderer = std::function<RenderResult(const RenderOptions& options, const TileSink& sink)>;
/// renderTiles over `mesh` and `map` (both must outlive the renderer).
BandRenderer meshBandRenderer(const volume::Volume& volume, const segment::Mesh& mesh, const flatten::UvMap& map);

/// Renders unit `unit` of `plan`, handing its tiles to `sink`; its counts (bytesFetched: the
/// growth of the volume's store bytes over the unit, so one unit at a time per volume handle).
/// options.progress is not used (a coordinator reports per unit).
UnitCounts renderUnit(const volume::Volume& volume, const BandRenderer& render, const RenderOptions& options,
                      const UnitPlan& plan, int unit, const TileSink& sink);

/// TARGET.partial-units: where the units of a render into TARGET (.zarr) go until it is published.
std::filesystem::path unitsPartialOf(const std::filesystem::path& target);

/// The store-relative keys of a unit's chunks, level by level: its rows of 128-px chunks × every
/// chunk column of the level (a layer stack's chunk holds every layer: one chunk along z).
std::vector<std::string> unitChunkKeys(const UnitPlan& plan, const RasterGrid& grid, bool layers, int unit,
                                       int levels = 1);
/// Writes the unit's record (temporary name, rename) from the chunks on disk.
/// \throw IoError naming a chunk it cannot read back, or the record it cannot write.
void writeUnitRecord(const std::filesystem::path& partial, const std::vector<std::string>& keys, const UnitCounts& c);
/// The unit's counts when its record is there and lists exactly `keys`, each on disk with the
/// recorded size and (checksums) checksum; nullopt otherwise (a missing, torn or foreign record, a
/// changed chunk). Without checksums only the sizes are compared (no chunk is read).
std::optional<UnitCounts> checkUnitRecord(const std::filesystem::path& partial, const std::vector<std::string>& keys,
                                          int unit, bool checksums = true);

/// A render into a shared zarr store, cut into units: what every process needs to render its units.
struct UnitRender {
  std::filesystem::path target, partial;  ///< TARGET.zarr and TARGET.zarr.partial-units
  RasterGrid grid;
  UnitPlan plan;
  RenderOptions options;  ///< Layers for a layer stack; validated
  RenderOutput output;    ///< sample type, range, pyramid levels: no mask, preview or spacing map
  int levels = 1;         ///< the pyramid levels the store gets (output.zarrLevels, as the writer counts them)
  bool layers() const { return options.method == RenderMethod::Layers; }
  std::vector<std::string> chunkKeys(int unit) const { return unitChunkKeys(plan, grid, layers(), unit, levels); }
};
/// The unit render of `grid` into `target`. \throw InvalidInputError: not a .zarr target, an output
/// the units cannot write (a mask, preview, spacing map: they need every tile in one place), bad
/// options (named).
UnitRender makeUnitRender(const RasterGrid& grid, const RenderOptions& options, const RenderOutput& output,
                          const std::filesystem::path& target);

/// Creates the partial store with its metadata (once, before any unit is rendered). resume: keeps
/// the chunks and records a stopped run left; otherwise a stale partial store is removed first.
/// Returns the units found complete (their records match their chunks); empty without resume.
/// \throw IoError (the target exists, unwritable), InvalidInputError (a sample type Zarr does not take).
std::vector<UnitCounts> startUnits(const volume::Volume& volume, const UnitRender& render, bool resume);

/// Renders unit `unit` into the partial store (every chunk under a temporary name, renamed into
/// place) and writes its record. skipIfComplete: a unit whose record already matches its chunks is
/// not rendered again (its recorded counts come back). `writer`: a writer attached to the store,
/// kept by a caller that renders many units (nullptr: one for this call).
/// \throw InvalidInputError for a unit outside the plan; IoError (the partial store is missing,
/// unwritable); what the renderer throws (the unit's chunks may then be partly there; its record is not).
UnitCounts renderUnitInto(const volume::Volume& volume, const BandRenderer& render, const UnitRender& unitRender,
                          int unit, bool skipIfComplete = false, std::unique_ptr<ZarrBandWriter>* writer = nullptr);

/// When every unit's record matches its chunks (checksums: read back and compared; otherwise their
/// sizes, for a caller that saw every unit finish): removes the records, renames the store to its
/// target and returns the whole render's counts (seconds: the sum of the units' seconds).
/// \throw InvalidInputError naming the units still missing (nothing is renamed then); IoError.
RenderResult publishUnits(const UnitRender& render, bool checksums = true);

}  // namespace unfurl::texture
