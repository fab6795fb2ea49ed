// A render cut into work units rendered into one shared zarr store (render_units.hpp): the plan,
// a unit's render and record, the store's start and publication.

#include "unfurl/texture/render_units.hpp"

#include <unistd.h>

#include <chrono>
#include <fstream>
#include <nlohmann/json.hpp>
#include <numeric>

#include "unfurl/core/error.hpp"
#include "unfurl/volume/zarr_write.hpp"

namespace unfurl::texture {

namespace fs = std::filesystem;

UnitPlan planUnits(const RasterGrid& grid, int levels) {
  UnitPlan plan;
  plan.tilesX = grid.tilesX();
  plan.tilesY = grid.tilesY();
  const int effective = volume::zarrImageLevels(grid.width, grid.height, levels);
  plan.rowsPerUnit = std::lcm(grid.tileSize, kUnitChunkSide << (effective - 1)) / grid.tileSize;
  plan.units = (plan.tilesY + plan.rowsPerUnit - 1) / plan.rowsPerUnit;
  return plan;
}

void addUnitCounts(RenderResult& total, const UnitCounts& c) {
  const bool first = total.coveredPixels == 0;
  total.coveredPixels += c.coveredPixels;
  total.samples += c.samples;
  total.spacingHits += c.spacingHits;
  total.spacingBackHits += c.spacingBackHits;
  total.normalizedNormals += c.normalizedNormals;
  if (c.coveredPixels == 0) return;
  total.minValue = first ? c.minValue : std::min(total.minValue, c.minValue);
  total.maxValue = first ? c.maxValue : std::max(total.maxValue, c.maxValue);
}

BandRenderer meshBandRenderer(const volume::Volume& volume, const segment::Mesh& mesh, const flatten::UvMap& map) {
  return [&volume, &mesh, &map](const RenderOptions& options, const TileSink& sink) {
    return renderTiles(volume, mesh, map, options, sink);
  };
}

UnitCounts renderUnit(const volume::Volume& volume, const BandRenderer& render, const RenderOptions& base,
                      const UnitPlan& plan, int unit, const TileSink& sink) {
  if (unit < 0 || unit >= plan.units) {
    throw InvalidInputError("render: unit " + std::to_string(unit) + " is not one of the plan's " +
                            std::to_string(plan.units) + " units");
  }
  RenderOptions o = base;
  o.progress = Progress();
  o.tileRow0 = plan.row0(unit);
  o.tileRow1 = plan.row1(unit);
  const auto t0 = std::chrono::steady_clock::now();
  const std::uint64_t bytesBefore = volume::cacheStats(volume).storeBytes;
  const RenderResult r = render(o, sink);
  UnitCounts c;
  c.unit = unit;
  c.coveredPixels = r.coveredPixels;
  c.samples = r.samples;
  c.spacingHits = r.spacingHits;
  c.spacingBackHits = r.spacingBackHits;
  c.normalizedNormals = r.normalizedNormals;
  c.bytesFetched = volume::cacheStats(volume).storeBytes - bytesBefore;
  c.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  if (r.coveredPixels > 0) {
    c.minValue = r.minValue;
    c.maxValue = r.maxValue;
  }
  return c;
}

fs::path unitsPartialOf(const fs::path& target) {
  fs::path partial = target;
  partial += ".partial-units";
  return partial;
}

std::vector<std::string> unitChunkKeys(const UnitPlan& plan, const RasterGrid& grid, bool layers, int unit,
                                       int levels) {
  const int y0 = plan.row0(unit) * grid.tileSize, y1 = std::min(grid.height, plan.row1(unit) * grid.tileSize);
  std::vector<std::string> keys;
  for (int k = 0; k < volume::zarrImageLevels(grid.width, grid.height, levels); ++k) {
    // Level k is ceil(size / 2^k); the unit's rows there start at y0 / 2^k (y0 is aligned) and
    // end at y1 / 2^k, or at the level's last row for the last unit.
    const int width = (grid.width + (1 << k) - 1) >> k, height = (grid.height + (1 << k) - 1) >> k;
    const int end = y1 == grid.height ? height : y1 >> k;
    const int columns = (width + kUnitChunkSide - 1) / kUnitChunkSide;
    const std::string prefix = std::to_string(k) + "/" + (layers ? "0/" : "");
    for (int c1 = (y0 >> k) / kUnitChunkSide; c1 * kUnitChunkSide < end; ++c1) {
      for (int c2 = 0; c2 < columns; ++c2) keys.push_back(prefix + std::to_string(c1) + "/" + std::to_string(c2));
    }
  }
  return keys;
}

namespace {

constexpr const char* kRecordFolder = ".unfurl-units";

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
  return partial / kRecordFolder / ("unit-" + std::to_string(unit) + ".json");
}

}  // namespace

void writeUnitRecord(const fs::path& partial, const std::vector<std::string>& keys, const UnitCounts& c) {
  nlohmann::json record;
  record["unit"] = c.unit;
  record["covered_pixels"] = c.coveredPixels;
  record["samples"] = c.samples;
  record["spacing_hits"] = c.spacingHits;
  record["spacing_back_hits"] = c.spacingBackHits;
  record["normalized_normals"] = c.normalizedNormals;
  record["bytes_fetched"] = c.bytesFetched;
  record["seconds"] = c.seconds;
  record["min"] = c.minValue;  // JSON has no infinities: an empty unit's range is written as null
  record["max"] = c.maxValue;
  nlohmann::json chunks = nlohmann::json::array();
  for (const std::string& key : keys) {
    const auto sum = fileChecksum(partial / key);
    if (!sum) throw IoError(fileMessage(partial / key, "render: the unit's chunk cannot be read back"));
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
    if (!out) throw IoError(fileMessage(temporary, "render: cannot write the unit record"));
  }
  fs::rename(temporary, path, ec);
  if (ec) throw IoError(fileMessage(path, "render: cannot rename the unit record into place: " + ec.message()));
}

std::optional<UnitCounts> checkUnitRecord(const fs::path& partial, const std::vector<std::string>& keys, int unit,
                                          bool checksums) {
  std::ifstream in(recordPath(partial, unit));
  if (!in) return std::nullopt;
  try {
    const nlohmann::json record = nlohmann::json::parse(in);
    const auto& chunks = record.at("chunks");
    if (record.at("unit").get<int>() != unit || chunks.size() != keys.size()) return std::nullopt;
    for (std::size_t k = 0; k < keys.size(); ++k) {
      if (chunks[k].at("key").get<std::string>() != keys[k]) return std::nullopt;
      if (!checksums) {
        std::error_code ec;
        if (fs::file_size(partial / keys[k], ec) != chunks[k].at("bytes").get<std::uint64_t>() || ec)
          return std::nullopt;
        continue;
      }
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
    c.normalizedNormals = record.value("normalized_normals", std::uint64_t(0));
    c.bytesFetched = record.value("bytes_fetched", std::uint64_t(0));
    c.seconds = record.value("seconds", 0.0);
    if (record.at("min").is_number()) c.minValue = record.at("min").get<float>();
    if (record.at("max").is_number()) c.maxValue = record.at("max").get<float>();
    return c;
  } catch (const std::exception&) {
    return std::nullopt;  // a torn or foreign record: the unit is rendered again
  }
}

UnitRender makeUnitRender(const RasterGrid& grid, const RenderOptions& options, const RenderOutput& output,
                          const fs::path& target) {
  if (imageFormatOf(target) != ImageFormat::Zarr) {
    throw InvalidInputError(fileMessage(target, "render: units are rendered into a .zarr store only"));
  }
  if (!output.maskPath.empty() || !output.previewPath.empty() || !output.spacingPath.empty() ||
      !output.spacingBackPath.empty() || output.observer) {
    throw InvalidInputError(fileMessage(target,
                                        "render: a render cut into units writes the store only (a mask, preview or "
                                        "spacing map needs every tile in one process)"));
  }
  validateRenderOptions(options);
  UnitRender r;
  r.target = target;
  r.partial = unitsPartialOf(target);
  r.grid = grid;
  r.plan = planUnits(grid, output.zarrLevels);
  r.levels = volume::zarrImageLevels(grid.width, grid.height, output.zarrLevels);
  r.options = options;
  r.options.progress = Progress();
  r.output = output;
  return r;
}

std::vector<UnitCounts> startUnits(const volume::Volume& volume, const UnitRender& render, bool resume) {
  std::error_code ec;
  if (!resume) fs::remove_all(render.partial, ec);
  {  // creating the writer makes the folder and writes the metadata (keeping chunks already there)
    const ZarrBandWriter create(volume, render.grid, render.options, render.target, render.output, render.partial,
                                true);
  }
  std::vector<UnitCounts> finished;
  if (!resume) return finished;
  for (int unit = 0; unit < render.plan.units; ++unit) {
    if (auto c = checkUnitRecord(render.partial, render.chunkKeys(unit), unit)) {
      finished.push_back(*c);
    }
  }
  return finished;
}

UnitCounts renderUnitInto(const volume::Volume& volume, const BandRenderer& render, const UnitRender& u, int unit,
                          bool skipIfComplete, std::unique_ptr<ZarrBandWriter>* writer) {
  if (unit < 0 || unit >= u.plan.units) {
    throw InvalidInputError(fileMessage(u.target, "render: unit " + std::to_string(unit) + " is not one of the " +
                                                      std::to_string(u.plan.units) + " units of the plan"));
  }
  const std::vector<std::string> keys = u.chunkKeys(unit);
  if (skipIfComplete) {
    if (auto c = checkUnitRecord(u.partial, keys, unit)) return *c;
  }
  if (!fs::is_directory(u.partial)) {
    throw IoError(fileMessage(u.partial, "render: the units' partial store is missing (start the render first)"));
  }
  std::unique_ptr<ZarrBandWriter> own;
  std::unique_ptr<ZarrBandWriter>& w = writer != nullptr ? *writer : own;
  if (!w) w = std::make_unique<ZarrBandWriter>(volume, u.grid, u.options, u.target, u.output, u.partial, false);
  const UnitCounts c = renderUnit(volume, render, u.options, u.plan, unit, [&](const RenderedTile& t) { w->add(t); });
  w->finishBand();
  writeUnitRecord(u.partial, keys, c);
  return c;
}

RenderResult publishUnits(const UnitRender& u, bool checksums) {
  RenderResult total;
  total.grid = u.grid;
  std::vector<int> missing;
  for (int unit = 0; unit < u.plan.units; ++unit) {
    const auto c = checkUnitRecord(u.partial, u.chunkKeys(unit), unit, checksums);
    if (!c) {
      missing.push_back(unit);
      continue;
    }
    addUnitCounts(total, *c);
    total.seconds += c->seconds;
  }
  if (!missing.empty()) {
    std::string list;
    for (std::size_t i = 0; i < missing.size() && i < 20; ++i) list += (i ? ", " : "") + std::to_string(missing[i]);
    if (missing.size() > 20) list += ", ...";
    throw InvalidInputError(fileMessage(u.partial, std::to_string(missing.size()) + " of " +
                                                       std::to_string(u.plan.units) +
                                                       " units are not complete (no record, or a chunk that does not "
                                                       "match it): " +
                                                       list));
  }
  std::error_code ec;
  fs::remove_all(u.partial / kRecordFolder, ec);
  volume::publishZarrStore(u.partial, u.target, false);
  return total;
}

}  // namespace unfurl::texture
