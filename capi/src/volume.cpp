// C API: volumes (open, ingest, create from dense values, write, info, batch sampling).

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <cmath>
#include <limits>

#include "capi_handles.hpp"
#include "unfurl/core/error.hpp"
#include "unfurl/volume/ingest.hpp"

using namespace unfurl;
using namespace unfurl::capi;

namespace {

constexpr std::size_t kSampleChunk = 4096;  // points per sampler (one brick cache each)

volume::Interpolation interpolationOf(std::int32_t value, const char* function) {
  switch (value) {
    case UNFURL_INTERPOLATION_NEAREST: return volume::Interpolation::Nearest;
    case UNFURL_INTERPOLATION_TRILINEAR: return volume::Interpolation::Trilinear;
    case UNFURL_INTERPOLATION_TRICUBIC: return volume::Interpolation::Tricubic;
    default: break;
  }
  badEnum(function, "interpolation", value, "UNFURL_INTERPOLATION_NEAREST, _TRILINEAR, _TRICUBIC");
}

}  // namespace

namespace unfurl::capi {

volume::Interpolation toInterpolation(std::int32_t value, const char* function) {
  return interpolationOf(value, function);
}

std::unique_ptr<unfurl_volume> newVolume(const unfurl_context* ctx, volume::Volume v) {
  auto h = std::make_unique<unfurl_volume>(ContextRef(const_cast<unfurl_context*>(ctx)));
  h->volume = std::move(v);
  const volume::VolumeInfo& info = h->volume.info();
  h->path = info.path.string();
  return h;
}

}  // namespace unfurl::capi

extern "C" {

unfurl_status_t unfurl_volume_open_options_init(unfurl_volume_open_options_t* options, size_t struct_size) {
  unfurl_volume_open_options_t d{};
  d.grid_name = nullptr;
  d.delayed_load = 1;
  return initOptions(options, struct_size, d, "unfurl_volume_open_options_init");
}

unfurl_status_t unfurl_volume_open(unfurl_context_t* ctx, const char* path, const unfurl_volume_open_options_t* options,
                                   unfurl_volume_t** out) {
  constexpr const char* fn = "unfurl_volume_open";
  return entry(liveContext(ctx), [&] {
    notNull(out, fn, "out");
    *out = nullptr;
    handle<unfurl_context>(ctx, fn, "ctx");
    notNull(path, fn, "path");
    unfurl_volume_open_options_t d{};
    unfurl_volume_open_options_init(&d, sizeof d);
    const unfurl_volume_open_options_t o = readOptions(options, d, fn, "options");
    volume::OpenOptions open;
    if (o.grid_name != nullptr) open.gridName = o.grid_name;
    open.delayedLoad = flag(o.delayed_load, fn, "delayed_load");
    // A .vdb, a zarr folder or a zarr URL.
    volume::VolumeOpenOptions any;
    any.vdb = open;
    if (o.zarr_level < 0) throw ArgumentError(std::string(fn) + ": options->zarr_level is negative");
    any.zarr.level = o.zarr_level;
    if (o.zarr_voxel_size_um < 0.0 || !std::isfinite(o.zarr_voxel_size_um)) {
      throw ArgumentError(std::string(fn) + ": options->zarr_voxel_size_um must be 0 (from metadata) or positive");
    }
    if (o.zarr_voxel_size_um > 0.0) any.zarr.voxelSizeUm = o.zarr_voxel_size_um;
    if (o.zarr_cache_bytes > 0) any.zarr.cacheBytes = std::size_t(o.zarr_cache_bytes);
    any.zarr.useTranslation = !flag(o.zarr_origin_array, fn, "zarr_origin_array");
    giveOut(out, newVolume(ctx, volume::openAnyVolume(path, any)));
  });
}

unfurl_status_t unfurl_ingest_options_init(unfurl_ingest_options_t* options, size_t struct_size) {
  unfurl_ingest_options_t d{};
  d.downsample = 1;
  return initOptions(options, struct_size, d, "unfurl_ingest_options_init");
}

unfurl_status_t unfurl_volume_ingest(unfurl_context_t* ctx, const char* source_path, const char* output_vdb,
                                     const unfurl_ingest_options_t* options, unfurl_volume_t** out) {
  constexpr const char* fn = "unfurl_volume_ingest";
  return entry(liveContext(ctx), [&] {
    if (out != nullptr) *out = nullptr;
    const unfurl_context& c = handle<unfurl_context>(ctx, fn, "ctx");
    notNull(source_path, fn, "source_path");
    if (output_vdb == nullptr && out == nullptr) {
      throw ArgumentError(std::string(fn) + ": out is NULL and there is no output_vdb: nothing to do");
    }
    unfurl_ingest_options_t d{};
    unfurl_ingest_options_init(&d, sizeof d);
    const unfurl_ingest_options_t o = readOptions(options, d, fn, "options");
    volume::IngestOptions ingest;
    if (flag(o.has_threshold, fn, "has_threshold")) ingest.threshold = float(o.threshold);
    if (flag(o.has_crop, fn, "has_crop")) {
      ingest.crop = std::array<int, 6>{o.crop[0], o.crop[1], o.crop[2], o.crop[3], o.crop[4], o.crop[5]};
    }
    ingest.downsample = o.downsample;
    if (o.voxel_size_um != 0.0) ingest.voxelSizeUm = o.voxel_size_um;
    if (o.grid_name != nullptr) ingest.gridName = o.grid_name;
    ingest.write.saveAsHalf = flag(o.save_as_half, fn, "save_as_half");
    const Progress progress = progressOf(c.callbacks());
    const std::filesystem::path source = std::filesystem::u8path(source_path);
    if (output_vdb != nullptr) {
      const std::filesystem::path target = std::filesystem::u8path(output_vdb);
      volume::IngestResult r;
      c.run([&] { r = volume::ingest(source, target, ingest, progress); });
      for (const std::string& w : r.warnings) logMessage(c, UNFURL_LOG_WARNING, source.string() + ": " + w);
      if (out != nullptr) giveOut(out, newVolume(ctx, volume::openVolume(target)));
    } else {
      volume::Volume v;
      volume::SourceInfo info;
      c.run([&] { v = volume::ingestToVolume(source, ingest, progress, &info); });
      for (const std::string& w : info.warnings) logMessage(c, UNFURL_LOG_WARNING, source.string() + ": " + w);
      giveOut(out, newVolume(ctx, std::move(v)));
    }
  });
}

unfurl_status_t unfurl_volume_create_options_init(unfurl_volume_create_options_t* options, size_t struct_size) {
  unfurl_volume_create_options_t d{};
  d.voxel_size_um = 1.0;
  return initOptions(options, struct_size, d, "unfurl_volume_create_options_init");
}

unfurl_status_t unfurl_volume_create(unfurl_context_t* ctx, const int32_t dims[3], const float* values,
                                     const unfurl_volume_create_options_t* options, unfurl_volume_t** out) {
  constexpr const char* fn = "unfurl_volume_create";
  return entry(liveContext(ctx), [&] {
    notNull(out, fn, "out");
    *out = nullptr;
    const unfurl_context& c = handle<unfurl_context>(ctx, fn, "ctx");
    notNull(dims, fn, "dims");
    notNull(values, fn, "values");
    for (int a = 0; a < 3; ++a) {
      if (dims[a] < 1) {
        throw ArgumentError(std::string(fn) + ": dims[" + std::to_string(a) + "] is " + std::to_string(dims[a]) +
                            ", must be >= 1");
      }
    }
    unfurl_volume_create_options_t d{};
    unfurl_volume_create_options_init(&d, sizeof d);
    const unfurl_volume_create_options_t o = readOptions(options, d, fn, "options");
    volume::BuildOptions build;
    build.indexMin = {o.index_min[0], o.index_min[1], o.index_min[2]};
    for (int a = 0; a < 3; ++a) {
      if (std::int64_t(o.index_min[a]) + dims[a] > std::numeric_limits<std::int32_t>::max()) {
        throw ArgumentError(std::string(fn) + ": index_min[" + std::to_string(a) + "] + dims[" + std::to_string(a) +
                            "] exceeds the int32 index range");
      }
    }
    build.voxelSizeUm = o.voxel_size_um;
    build.source = o.source != nullptr ? o.source : "unfurl_volume_create";
    if (flag(o.has_threshold, fn, "has_threshold")) build.threshold = float(o.threshold);
    build.background = float(o.background);
    const Progress progress = progressOf(c.callbacks());
    volume::Volume v;
    c.run([&] {
      volume::VolumeBuilder builder(dims[0], dims[1], build);
      const std::size_t slice = std::size_t(dims[0]) * std::size_t(dims[1]);
      for (int z = 0; z < dims[2]; ++z) {
        builder.addSlice(z, values + slice * std::size_t(z));
        progress.report(double(z + 1) / double(dims[2]), "volume");
      }
      v = builder.finish();
    });
    giveOut(out, newVolume(ctx, std::move(v)));
  });
}

void unfurl_volume_retain(unfurl_volume_t* volume) {
  if (volume != nullptr && volume->kind == Kind::Volume) retainObject(volume);
}
void unfurl_volume_release(unfurl_volume_t* volume) {
  if (volume != nullptr && volume->kind == Kind::Volume) releaseObject(volume);
}

unfurl_status_t unfurl_volume_write_options_init(unfurl_volume_write_options_t* options, size_t struct_size) {
  unfurl_volume_write_options_t d{};
  d.compress = 1;
  return initOptions(options, struct_size, d, "unfurl_volume_write_options_init");
}

unfurl_status_t unfurl_volume_write(const unfurl_volume_t* volume, const char* path,
                                    const unfurl_volume_write_options_t* options) {
  constexpr const char* fn = "unfurl_volume_write";
  return entry(contextOf(volume), [&] {
    const unfurl_volume& v = handle(volume, fn, "volume");
    notNull(path, fn, "path");
    unfurl_volume_write_options_t d{};
    unfurl_volume_write_options_init(&d, sizeof d);
    const unfurl_volume_write_options_t o = readOptions(options, d, fn, "options");
    volume::WriteOptions write;
    write.saveAsHalf = flag(o.save_as_half, fn, "save_as_half");
    write.compress = flag(o.compress, fn, "compress");
    volume::writeVolume(std::filesystem::u8path(path), v.volume, write);
  });
}

unfurl_status_t unfurl_volume_get_info(const unfurl_volume_t* volume, unfurl_volume_info_t* info) {
  constexpr const char* fn = "unfurl_volume_get_info";
  return entry(contextOf(volume), [&] {
    const unfurl_volume& v = handle(volume, fn, "volume");
    const volume::VolumeInfo& i = v.volume.info();
    unfurl_volume_info_t r{};
    for (int a = 0; a < 3; ++a) {
      r.index_min[a] = i.indexMin[std::size_t(a)];
      r.dims[a] = i.dims[std::size_t(a)];
    }
    r.voxel_size_um = i.voxelSizeUm;
    r.background = i.background;
    r.active_voxels = i.activeVoxels;
    r.stored_as_half = i.storedAsHalf ? 1 : 0;
    if (i.stats) {
      r.has_stats = 1;
      r.min = i.stats->min;
      r.max = i.stats->max;
      r.mean = i.stats->mean;
      for (std::size_t k = 0; k < 7; ++k) r.percentiles[k] = i.stats->percentiles[k];
    }
    r.grid_name = i.gridName.c_str();
    r.value_type = i.valueType.c_str();
    r.source_dtype = i.sourceDtype.c_str();
    r.path = v.path.c_str();
    writeResult(info, r, fn, "info");
  });
}

unfurl_status_t unfurl_sample_options_init(unfurl_sample_options_t* options, size_t struct_size) {
  unfurl_sample_options_t d{};
  d.space = UNFURL_SPACE_INDEX;
  d.interpolation = UNFURL_INTERPOLATION_TRILINEAR;
  return initOptions(options, struct_size, d, "unfurl_sample_options_init");
}

unfurl_status_t unfurl_volume_sample(const unfurl_volume_t* volume, const unfurl_sample_options_t* options,
                                     size_t count, const double* points, float* values) {
  constexpr const char* fn = "unfurl_volume_sample";
  return entry(contextOf(volume), [&] {
    const unfurl_volume& v = handle(volume, fn, "volume");
    unfurl_sample_options_t d{};
    unfurl_sample_options_init(&d, sizeof d);
    const unfurl_sample_options_t o = readOptions(options, d, fn, "options");
    if (o.space != UNFURL_SPACE_INDEX && o.space != UNFURL_SPACE_WORLD) {
      badEnum(fn, "space", o.space, "UNFURL_SPACE_INDEX, UNFURL_SPACE_WORLD");
    }
    const volume::Interpolation interpolation = interpolationOf(o.interpolation, fn);
    if (count == 0) return;
    notNull(points, fn, "points");
    notNull(values, fn, "values");
    if (count > std::numeric_limits<std::size_t>::max() / (3 * sizeof(double))) {
      throw ArgumentError(std::string(fn) + ": count " + std::to_string(count) + " is not a number of points");
    }
    for (std::size_t i = 0; i < 3 * count; ++i) {
      if (!std::isfinite(points[i])) {
        throw ArgumentError(std::string(fn) + ": point " + std::to_string(i / 3) + " has a non-finite coordinate");
      }
    }
    const bool world = o.space == UNFURL_SPACE_WORLD;
    v.ctx->run([&] {
      tbb::parallel_for(tbb::blocked_range<std::size_t>(0, count, kSampleChunk),
                        [&](const tbb::blocked_range<std::size_t>& range) {
                          volume::Sampler sampler = v.volume.sampler(interpolation);
                          for (std::size_t i = range.begin(); i != range.end(); ++i) {
                            const Vec3d p{points[3 * i], points[3 * i + 1], points[3 * i + 2]};
                            values[i] = world ? sampler.sampleWorld(p) : sampler.sampleIndex(p);
                          }
                        });
    });
  });
}

}  // extern "C"
