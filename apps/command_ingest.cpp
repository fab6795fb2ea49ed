// unfurl ingest SRC -o OUT.vdb|OUT.zarr: scanner data (TIFF stack, NRRD, MetaImage) or a volume
// (.vdb, zarr folder or URL: e.g. --crop of a remote scan) into a .vdb (or, in
// command_ingest_zarr.cpp, an OME-Zarr store).

#include <cstdio>

#include "cli.hpp"
#include "unfurl/volume/ingest.hpp"

namespace unfurl::cli {

Json volumeInfoJson(const volume::VolumeInfo& v) {
  Json j;
  j["kind"] = "volume";
  j["path"] = v.path.string();
  j["dims"] = v.dims;
  j["voxel_size_um"] = v.voxelSizeUm;
  j["min"] = v.stats ? Json(v.stats->min) : Json(nullptr);
  j["max"] = v.stats ? Json(v.stats->max) : Json(nullptr);
  j["source_dtype"] = v.sourceDtype;
  j["active_voxels"] = v.activeVoxels;
  // Additional keys.
  j["index_min"] = v.indexMin;
  j["grid"] = v.gridName;
  j["value_type"] = v.valueType;
  j["stored_as_half"] = v.storedAsHalf;
  j["voxel_size_from_metadata"] = v.voxelSizeFromMetadata;
  j["background"] = v.background;
  j["source"] = v.source;
  if (v.stats) {
    Json p;
    for (std::size_t i = 0; i < v.stats->percentiles.size(); ++i) {
      char key[16];
      std::snprintf(key, sizeof key, "p%g", volume::IntensityStats::kPercentileLevels[i]);
      p[key] = v.stats->percentiles[i];
    }
    j["mean"] = v.stats->mean;
    j["percentiles"] = p;
  }
  return j;
}

std::string describeVolume(const volume::VolumeInfo& v) {
  char line[512];
  std::snprintf(line, sizeof line, "%d x %d x %d voxels from (%d, %d, %d), %.6g um, %s (from %s), %llu active voxels",
                v.dims[0], v.dims[1], v.dims[2], v.indexMin[0], v.indexMin[1], v.indexMin[2], v.voxelSizeUm,
                v.valueType.c_str(), v.sourceDtype.c_str(), (unsigned long long)v.activeVoxels);
  std::string text = line;
  if (v.stats) {
    std::snprintf(line, sizeof line, "\nintensity min %.6g, p1 %.6g, median %.6g, p99 %.6g, max %.6g", v.stats->min,
                  v.stats->percentiles[1], v.stats->percentiles[3], v.stats->percentiles[5], v.stats->max);
    text += line;
  }
  return text;
}

namespace {

std::array<int, 6> parseCrop(const std::string& text) {
  std::array<int, 6> c{};
  int n = 0;
  if (std::sscanf(text.c_str(), "%d,%d,%d,%d,%d,%d%n", &c[0], &c[1], &c[2], &c[3], &c[4], &c[5], &n) != 6 ||
      n != int(text.size())) {
    throw UsageError("--crop wants x0,y0,z0,x1,y1,z1 (source voxels, max exclusive), got '" + text + "'");
  }
  return c;
}

}  // namespace

/// "SRC (format, dtype, W x H x D) -> OUT": what an ingest read and wrote, for both outputs.
std::string describeIngest(const volume::SourceInfo& source, const std::string& output) {
  return source.path.string() + " (" + source.format + ", " + source.dtype + ", " + std::to_string(source.dims[0]) +
         " x " + std::to_string(source.dims[1]) + " x " + std::to_string(source.dims[2]) + ") -> " + output;
}

/// The source's fields of ingest --json (both outputs).
void addIngestSourceJson(Json& j, const volume::SourceInfo& source, int slicesRead, double seconds,
                         const std::vector<std::string>& warnings) {
  j["source_path"] = source.path.string();
  j["source_format"] = source.format;
  j["source_dtype"] = source.dtype;
  j["source_dims"] = source.dims;
  j["slices_read"] = slicesRead;
  j["seconds"] = seconds;
  j["peak_rss_mb"] = peakRssMb();
  j["warnings"] = warnings;
}

bool isZarrOutput(const std::string& output);                               // command_ingest_zarr.cpp
int runIngestZarr(const Args& args, const volume::IngestOptions& options);  // command_ingest_zarr.cpp

int runIngest(const std::vector<std::string>& arguments) {
  Args args("ingest",
            "SRC -o OUT.vdb|OUT.zarr [options]   (SRC: TIFF folder or multi-page TIFF, .nrrd/.nhdr, .mhd/.mha, "
            "or a volume: .vdb, zarr folder or URL)",
            {
                {"threshold", 0, "T", "leave voxels below T inactive (air)"},
                {"crop", 0, "x0,y0,z0,x1,y1,z1", "keep only this box of source voxels (max exclusive)"},
                {"downsample", 0, "D", "average D x D x D blocks (1, 2 or 4; default 1)"},
                {"voxel-size", 0, "UM", "voxel size in um (default: from the source, else 1)"},
                {"grid", 0, "NAME", "grid name (default intensity)"},
                {"half", 0, "", "store 16-bit floats (8-bit sources only)"},
                {"no-compress", 0, "", "write uncompressed leaf data"},
                {"levels", 0, "N", ".zarr: pyramid levels, 2x2x2 means (default 1)"},
                {"chunks", 0, "N|z,y,x", ".zarr: chunk shape (default 64)"},
                {"compressor", 0, "C[:L[:S]]",
                 ".zarr: none, zstd, lz4, lz4hc, zlib, blosclz; level; shuffle none/byte/bit (default zstd:3:bit)"},
                {"overwrite", 0, "", ".zarr: replace an existing store once the new one is complete"},
            });
  if (!args.parse(arguments, 1, 1)) return kExitOk;
  if (!args.has("output")) throw UsageError("ingest needs -o OUT.vdb");
  const Output out{args.json(), args.quiet()};
  volume::IngestOptions options;
  if (args.has("threshold")) options.threshold = float(args.number("threshold", 0.0));
  if (args.has("crop")) options.crop = parseCrop(args.value("crop"));
  options.downsample = int(args.integer("downsample", 1));
  if (args.has("voxel-size")) options.voxelSizeUm = args.number("voxel-size", 1.0);
  options.gridName = args.value("grid", "intensity");
  options.write.saveAsHalf = args.has("half");
  options.write.compress = !args.has("no-compress");
  if (isZarrOutput(args.value("output"))) return runIngestZarr(args, options);

  ProgressBar bar(!args.quiet());
  const volume::IngestResult r = volume::ingest(args.positional()[0], args.value("output"), options, bar.progress());
  bar.finish();
  for (const auto& w : r.warnings) out.warn(w);
  if (args.json()) {
    Json j = volumeInfoJson(r.volume);
    addIngestSourceJson(j, r.source, r.slicesRead, r.seconds, r.warnings);
    printJson(j);
  } else {
    out.say(describeIngest(r.source, r.volume.path.string()));
    out.say(describeVolume(r.volume));
    char line[128];
    std::snprintf(line, sizeof line, "%d slices in %.2f s, peak RSS %.0f MB", r.slicesRead, r.seconds, peakRssMb());
    out.say(line);
  }
  return kExitOk;
}

}  // namespace unfurl::cli
