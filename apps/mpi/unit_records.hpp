#pragma once
// The per-unit records of a distributed zarr render (--resume): after a unit's chunks are renamed
// into place, OUT.zarr.partial-mpi/.unfurl-mpi/unit-K.json holds every chunk's key, size and
// FNV-1a 64 checksum and the unit's counts; a resumed run skips the units whose records still
// match the chunks on disk.

#include <cstdint>
#include <filesystem>
#include <limits>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "mpi_render.hpp"

namespace unfurl::cli::mpi {

constexpr int kZarrChunkRows = 128;  // the render's zarr chunks (render_output.cpp): 128 × 128 px

// A unit's counts, sent to rank 0 when the unit is done.
struct UnitCounts {
  std::int32_t unit = -1;
  std::uint64_t coveredPixels = 0, samples = 0, spacingHits = 0, spacingBackHits = 0;
  float minValue = std::numeric_limits<float>::infinity(), maxValue = -std::numeric_limits<float>::infinity();
};

/// The store-relative keys of a unit's chunks: its rows of 128-px chunks × every chunk column (a
/// layer stack's chunk holds every layer: one chunk along z).
std::vector<std::string> unitChunkKeys(const UnitPlan& plan, const texture::RasterGrid& grid, bool layers, int unit);
/// Writes the unit's record (temporary name, rename). \throw IoError naming a chunk it cannot read.
void writeUnitRecord(const std::filesystem::path& partial, const std::vector<std::string>& keys, const UnitCounts& c);
/// The unit's counts when its record is there and lists exactly `keys`, each on disk with the
/// recorded size and checksum; nullopt otherwise (a missing, torn or foreign record, a changed chunk).
std::optional<UnitCounts> checkUnitRecord(const std::filesystem::path& partial, const std::vector<std::string>& keys,
                                          int unit);

}  // namespace unfurl::cli::mpi
