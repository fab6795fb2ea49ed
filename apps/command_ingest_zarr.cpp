// unfurl ingest SRC -o OUT.zarr: the .zarr branch of `ingest` (OME-Zarr v2 with a pyramid).

#include <cstdio>

#include "cli.hpp"
#include "unfurl/volume/zarr_write.hpp"

namespace unfurl::cli {

std::string describeIngest(const volume::SourceInfo& source, const std::string& output);  // command_ingest.cpp
void addIngestSourceJson(Json& j, const volume::SourceInfo& source, int slicesRead, double seconds,
                         const std::vector<std::string>& warnings);  // command_ingest.cpp

namespace {

// "--chunks N" or "--chunks z,y,x".
std::array<int, 3> parseChunks(const std::string& text) {
  std::array<int, 3> c{};
  int n = 0;
  if (std::sscanf(text.c_str(), "%d,%d,%d%n", &c[0], &c[1], &c[2], &n) == 3 && n == int(text.size())) return c;
  if (std::sscanf(text.c_str(), "%d%n", &c[0], &n) == 1 && n == int(text.size())) return {c[0], c[0], c[0]};
  throw UsageError("--chunks wants N or z,y,x (voxels), got '" + text + "'");
}

}  // namespace

bool isZarrOutput(const std::string& output) {
  std::string o = output;
  while (o.size() > 1 && o.back() == '/') o.pop_back();
  return o.size() > 5 && o.compare(o.size() - 5, 5, ".zarr") == 0;
}

int runIngestZarr(const Args& args, const volume::IngestOptions& ingest) {
  const Output out{args.json(), args.quiet()};
  volume::ZarrVolumeOptions options;
  options.levels = int(args.integer("levels", 1));
  if (args.has("chunks")) options.chunks = parseChunks(args.value("chunks"));
  if (args.has("compressor")) options.compression = volume::parseZarrCompression(args.value("compressor"));
  options.overwrite = args.has("overwrite");
  std::string output = args.value("output");
  while (output.size() > 1 && output.back() == '/') output.pop_back();

  ProgressBar bar(!args.quiet());
  const volume::ZarrIngestResult r =
      volume::ingestToZarr(args.positional()[0], output, ingest, options, bar.progress());
  bar.finish();
  for (const auto& w : r.warnings) out.warn(w);
  const auto& z = r.zarr;
  if (args.json()) {
    Json j;
    j["kind"] = "zarr";
    j["path"] = z.path.string();
    addIngestSourceJson(j, r.source, r.slicesRead, r.seconds, r.warnings);
    j["level_dims"] = z.levelDims;
    j["index_min"] = z.indexOrigin;  // level-0 translation ÷ voxel size: where the store's first voxel sits
    j["chunks"] = options.chunks;
    j["compressor"] = options.compression.codec == "none" ? Json(nullptr)
                                                          : Json{{"codec", options.compression.codec},
                                                                 {"level", options.compression.level},
                                                                 {"shuffle", options.compression.shuffle}};
    j["chunks_written"] = z.chunksWritten;
    j["bytes_written"] = z.bytesWritten;
    j["bytes_raw"] = z.bytesRaw;
    printJson(j);
  } else {
    const auto& o = z.indexOrigin;
    out.say(describeIngest(r.source, z.path.string()) + " (OME-Zarr, " + std::to_string(z.levelDims.size()) +
            " levels" +
            (o == std::array<int, 3>{0, 0, 0} ? std::string()
                                              : ", first voxel at index (" + std::to_string(o[0]) + ", " +
                                                    std::to_string(o[1]) + ", " + std::to_string(o[2]) + ")") +
            ")");
    char line[160];
    std::snprintf(line, sizeof line,
                  "%llu chunks, %.1f MB on disk (%.1f MB raw), %d slices in %.2f s, peak RSS %.0f MB",
                  (unsigned long long)z.chunksWritten, double(z.bytesWritten) / 1e6, double(z.bytesRaw) / 1e6,
                  r.slicesRead, r.seconds, peakRssMb());
    out.say(line);
  }
  return kExitOk;
}

}  // namespace unfurl::cli
