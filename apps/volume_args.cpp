#include "volume_args.hpp"

namespace unfurl::cli {

const std::vector<OptionSpec> kVolumeOpenOptions = {
    {"level", 0, "N", "zarr: multiscale level to sample (default 0; segment coordinates stay level-0 voxels)"},
    {"voxel-size", 0, "UM", "zarr: voxel size in um (default: the OME scale, else 1)"},
    {"cache-mb", 0, "MB", "zarr: decoded-chunk cache bound in MiB (default 512)"},
    {"zarr-array", 0, "PATH", "zarr: the array inside a group without OME multiscales (e.g. 'volume/0')"},
    {"zarr-origin", 0, "translation|array",
     "zarr: where index 0 is: 'translation' (default) places the array at its level-0 OME translation (a "
     "cropped store keeps the scan's coordinates); 'array': index 0 is the array's first voxel"},
    {"cache-dir", 0, "DIR", "remote zarr: keep fetched chunks in DIR across runs (checked when read back)"},
    {"transfers", 0, "N", "remote zarr: HTTP transfers in flight at most (default 16)"},
    {"insecure", 0, "", "remote zarr: do not verify HTTPS certificates (never the default)"},
};

volume::Volume openVolumeArg(const std::string& pathOrUrl, const Args& args, const Output& out,
                             std::vector<std::string>* warnings) {
  volume::VolumeOpenOptions options;
  if (args.has("level")) {
    const long long level = args.integer("level", 0);
    if (level < 0 || level > 64) throw UsageError("--level must be in [0, 64], got " + args.value("level"));
    options.zarr.level = int(level);
  }
  if (args.has("voxel-size")) {
    const double v = args.number("voxel-size", 1.0);
    if (!(v > 0.0)) throw UsageError("--voxel-size must be positive, got " + args.value("voxel-size"));
    options.zarr.voxelSizeUm = v;
  }
  if (args.has("cache-mb")) {
    const double mb = args.number("cache-mb", 512.0);
    if (!(mb >= 1.0 && mb <= 1024.0 * 1024.0)) {
      throw UsageError("--cache-mb must be in [1, 1048576], got " + args.value("cache-mb"));
    }
    options.zarr.cacheBytes = std::size_t(mb * 1024.0 * 1024.0);
  }
  options.zarr.arrayPath = args.value("zarr-array", "");
  options.zarr.cacheDir = args.value("cache-dir", "");
  if (args.has("transfers")) {
    const long long n = args.integer("transfers", 16);
    if (n < 1 || n > 256) throw UsageError("--transfers must be in [1, 256], got " + args.value("transfers"));
    options.zarr.transfersInFlight = int(n);
  }
  options.zarr.insecure = args.has("insecure");
  const std::string origin = args.value("zarr-origin", "translation");
  if (origin != "translation" && origin != "array") {
    throw UsageError("--zarr-origin must be 'translation' or 'array', got '" + origin + "'");
  }
  options.zarr.useTranslation = origin == "translation";
  volume::Volume volume = volume::openAnyVolume(pathOrUrl, options);
  // info().source names a zarr store without the credentials a URL may hold.
  const std::string& name = volume.info().format == "zarr" ? volume.info().source : pathOrUrl;
  for (const std::string& w : volume.info().warnings) {
    out.warn(name + ": " + w);
    if (warnings) warnings->push_back(name + ": " + w);
  }
  return volume;
}

}  // namespace unfurl::cli
