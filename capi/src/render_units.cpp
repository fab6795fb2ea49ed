// C API: a render into a zarr store cut into work units (texture/render_units.hpp) that a
// scheduler maps over: begin, one call per unit, finish.

#include "unfurl/texture/render_units.hpp"

#include <filesystem>

#include "capi_handles.hpp"
#include "unfurl/core/error.hpp"
#include "unfurl/texture/raster.hpp"

using namespace unfurl;
using namespace unfurl::capi;

namespace {

// The unit render every call makes the same way from the same map, options and path.
texture::UnitRender unitRenderOf(const unfurl_uvmap& u, const CoreRender& c, const char* path, const char* fn) {
  notNull(path, fn, "path");
  const texture::RasterGrid grid = texture::makeRasterGrid(u.map, c.options.scale, c.options.tileSize);
  return texture::makeUnitRender(grid, c.options, c.output, std::filesystem::u8path(path));
}

}  // namespace

extern "C" {

unfurl_status_t unfurl_render_units_begin(const unfurl_volume_t* volume, const unfurl_uvmap_t* uvmap,
                                          const unfurl_render_options_t* options, const char* path, int32_t resume,
                                          unfurl_unit_plan_t* plan) {
  constexpr const char* fn = "unfurl_render_units_begin";
  return entry(contextOf(uvmap), [&] {
    const unfurl_uvmap& u = handle(uvmap, fn, "uvmap");
    const unfurl_volume& v = handle(volume, fn, "volume");
    notNull(plan, fn, "plan");
    const bool keep = flag(resume, fn, "resume");
    const CoreRender c = coreRender(options, *u.ctx, fn);
    const texture::UnitRender render = unitRenderOf(u, c, path, fn);
    texture::checkMeshInVolume(v.volume, *u.mesh);
    std::vector<texture::UnitCounts> finished;
    u.ctx->run([&] { finished = texture::startUnits(v.volume, render, keep); });
    unfurl_unit_plan_t p{};
    p.units = render.plan.units;
    p.tile_rows_per_unit = render.plan.rowsPerUnit;
    p.width = render.grid.width;
    p.height = render.grid.height;
    p.tile_size = render.grid.tileSize;
    p.tiles_x = render.plan.tilesX;
    p.tiles_y = render.plan.tilesY;
    p.units_complete = int32_t(finished.size());
    writeResult(plan, p, fn, "plan");
  });
}

unfurl_status_t unfurl_render_unit(const unfurl_volume_t* volume, const unfurl_uvmap_t* uvmap,
                                   const unfurl_render_options_t* options, const char* path, int32_t unit,
                                   unfurl_unit_info_t* info) {
  constexpr const char* fn = "unfurl_render_unit";
  return entry(contextOf(uvmap), [&] {
    const unfurl_uvmap& u = handle(uvmap, fn, "uvmap");
    const unfurl_volume& v = handle(volume, fn, "volume");
    const CoreRender c = coreRender(options, *u.ctx, fn);
    const texture::UnitRender render = unitRenderOf(u, c, path, fn);
    if (unit < 0 || unit >= render.plan.units) {
      throw ArgumentError(std::string(fn) + ": unit " + std::to_string(unit) + " is not in 0 .. " +
                          std::to_string(render.plan.units - 1) + " (the plan's units)");
    }
    // A unit whose record already matches its chunks (a retried task) is not rendered again.
    const std::vector<std::string> keys = render.chunkKeys(int(unit));
    const std::optional<texture::UnitCounts> done = texture::checkUnitRecord(render.partial, keys, int(unit));
    const bool complete = done.has_value();
    texture::UnitCounts counts;
    if (complete) {
      counts = *done;
    } else {
      u.ctx->run([&] {
        counts =
            texture::renderUnitInto(v.volume, texture::meshBandRenderer(v.volume, *u.mesh, u.map), render, int(unit));
      });
    }
    if (info == nullptr) return;
    unfurl_unit_info_t i{};
    i.unit = unit;
    i.tile_row0 = render.plan.row0(unit);
    i.tile_row1 = render.plan.row1(unit);
    i.skipped = complete ? 1 : 0;
    i.covered_pixels = counts.coveredPixels;
    i.samples = counts.samples;
    i.bytes_fetched = counts.bytesFetched;
    i.min_value = counts.coveredPixels > 0 ? counts.minValue : 0.0;
    i.max_value = counts.coveredPixels > 0 ? counts.maxValue : 0.0;
    i.seconds = counts.seconds;
    writeResult(info, i, fn, "info");
  });
}

unfurl_status_t unfurl_render_units_finish(const unfurl_uvmap_t* uvmap, const unfurl_render_options_t* options,
                                           const char* path, unfurl_render_info_t* info) {
  constexpr const char* fn = "unfurl_render_units_finish";
  return entry(contextOf(uvmap), [&] {
    const unfurl_uvmap& u = handle(uvmap, fn, "uvmap");
    const CoreRender c = coreRender(options, *u.ctx, fn);
    const texture::UnitRender render = unitRenderOf(u, c, path, fn);
    texture::RenderResult r;
    u.ctx->run([&] { r = texture::publishUnits(render); });
    fillInfo(info, render.grid.width, render.grid.height, r, fn);
  });
}

}  // extern "C"
