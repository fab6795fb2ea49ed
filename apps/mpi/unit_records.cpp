// The per-unit records of --resume (unit_records.hpp).

#include "unit_records.hpp"

#include <unistd.h>

#include <fstream>
#include <nlohmann/json.hpp>

#include "unfurl/core/error.hpp"

namespace unfurl::cli::mpi {

namespace fs = std::filesystem;

// Where a unit's chunks lie, relative to the store: rows of 128-px chunks × every chunk column
// (a layer stack's chunk holds every layer: one chunk along z).
std::vector<std::string> unitChunkKeys(const UnitPlan& plan, const texture::RasterGrid& grid, bool layers, int unit) {
  const int y0 = plan.row0(unit) * grid.tileSize, y1 = std::min(grid.height, plan.row1(unit) * grid.tileSize);
  const int columns = (grid.width + kZarrChunkRows - 1) / kZarrChunkRows;
  std::vector<std::string> keys;
  for (int c1 = y0 / kZarrChunkRows; c1 * kZarrChunkRows < y1; ++c1) {
    for (int c2 = 0; c2 < columns; ++c2) {
      keys.push_back(std::string("0/") + (layers ? "0/" : "") + std::to_string(c1) + "/" + std::to_string(c2));
    }
  }
  return keys;
}

namespace {

// FNV-1a (64 bit) of a file's bytes, and its size; nullopt when it cannot be read.
std::optional<std::pair<std::uint64_t, std::uint64_t>> fileChecksum(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return std::nullopt;
  std::uint64_t hash = 1469598103934665603ull, size = 0;
  char buffer[65536];
  while (in) {
    in.read(buffer, sizeof buffer);
    const std::streamsize got = in.gcount();
    for (std::streamsize i = 0; i < got; ++i) {
      hash ^= std::uint8_t(buffer[i]);
      hash *= 1099511628211ull;
    }
    size += std::uint64_t(got);
  }
  return std::make_pair(size, hash);
}

fs::path recordPath(const fs::path& partial, int unit) {
  return partial / ".unfurl-mpi" / ("unit-" + std::to_string(unit) + ".json");
}

}  // namespace

// After a unit's chunks are renamed into place: their sizes and checksums, and the unit's counts.
void writeUnitRecord(const fs::path& partial, const std::vector<std::string>& keys, const UnitCounts& c) {
  nlohmann::json record;
  record["unit"] = c.unit;
  record["covered_pixels"] = c.coveredPixels;
  record["samples"] = c.samples;
  record["spacing_hits"] = c.spacingHits;
  record["spacing_back_hits"] = c.spacingBackHits;
  record["min"] = c.minValue;
  record["max"] = c.maxValue;
  nlohmann::json chunks = nlohmann::json::array();
  for (const std::string& key : keys) {
    const auto sum = fileChecksum(partial / key);
    if (!sum) throw IoError(fileMessage(partial / key, "unfurl-mpi: the unit's chunk cannot be read back"));
    chunks.push_back({{"key", key}, {"bytes", sum->first}, {"fnv1a64", sum->second}});
  }
  record["chunks"] = chunks;
  const fs::path path = recordPath(partial, c.unit);
  std::error_code ec;
  fs::create_directories(path.parent_path(), ec);
  fs::path temporary = path;
  temporary += ".tmp-" + std::to_string(::getpid());
  {
    std::ofstream out(temporary, std::ios::binary);
    out << record.dump() << "\n";
    if (!out) throw IoError(fileMessage(temporary, "unfurl-mpi: cannot write the unit record"));
  }
  fs::rename(temporary, path, ec);
  if (ec) throw IoError(fileMessage(path, "unfurl-mpi: cannot rename the unit record into place: " + ec.message()));
}

// A finished unit's counts when its record is there and every chunk it lists is on disk with the
// recorded size and checksum (and the record lists exactly the unit's chunks).
std::optional<UnitCounts> checkUnitRecord(const fs::path& partial, const std::vector<std::string>& keys, int unit) {
  std::ifstream in(recordPath(partial, unit));
  if (!in) return std::nullopt;
  try {
    const nlohmann::json record = nlohmann::json::parse(in);
    const auto& chunks = record.at("chunks");
    if (record.at("unit").get<int>() != unit || chunks.size() != keys.size()) return std::nullopt;
    for (std::size_t k = 0; k < keys.size(); ++k) {
      if (chunks[k].at("key").get<std::string>() != keys[k]) return std::nullopt;
      const auto sum = fileChecksum(partial / keys[k]);
      if (!sum || sum->first != chunks[k].at("bytes").get<std::uint64_t>() ||
          sum->second != chunks[k].at("fnv1a64").get<std::uint64_t>()) {
        return std::nullopt;
      }
    }
    UnitCounts c;
    c.unit = unit;
    c.coveredPixels = record.at("covered_pixels").get<std::uint64_t>();
    c.samples = record.at("samples").get<std::uint64_t>();
    c.spacingHits = record.at("spacing_hits").get<std::uint64_t>();
    c.spacingBackHits = record.at("spacing_back_hits").get<std::uint64_t>();
    // JSON has no infinities: an empty unit's range is stored as null.
    c.minValue = record.at("min").is_number() ? record.at("min").get<float>() : std::numeric_limits<float>::infinity();
    c.maxValue = record.at("max").is_number() ? record.at("max").get<float>() : -std::numeric_limits<float>::infinity();
    return c;
  } catch (const std::exception&) {
    return std::nullopt;  // a torn or foreign record: the unit is rendered again
  }
}

}  // namespace unfurl::cli::mpi
