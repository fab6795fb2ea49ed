// Opening a Zarr store as a Volume: find the array (an OME-Zarr multiscale level, or the root
// array), decide which axes are x, y, z, the voxel size and the level's transform.
// Spec sections: Zarr v2 "Hierarchies" / "Consolidated metadata" (zarr-python's .zmetadata),
// v3 "Node metadata", OME-NGFF 0.4 / 0.5 "multiscales" and "axes".

#include "zarr_volume.hpp"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <map>
#include <nlohmann/json.hpp>

#include "ome_zarr.hpp"
#include "unfurl/core/error.hpp"

namespace unfurl::volume {
namespace {

using nlohmann::json;

bool isUrl(const std::string& s) {
  return s.rfind("http://", 0) == 0 || s.rfind("https://", 0) == 0 || s.rfind("s3://", 0) == 0;
}

std::shared_ptr<zarr::Store> openStore(const std::string& pathOrUrl, const ZarrOpenOptions& options) {
  if (isUrl(pathOrUrl)) {
#ifdef UNFURL_ZARR_HTTP
    zarr::HttpOptions http;
    http.transfersInFlight = options.transfersInFlight;
    http.retries = options.retries;
    http.insecure = options.insecure;
    std::unique_ptr<zarr::Store> store = zarr::openHttpStore(zarr::httpUrlFor(pathOrUrl), http);
    if (!options.cacheDir.empty()) store = zarr::openCachedStore(std::move(store), options.cacheDir);
    return store;
#else
    throw IoError("cannot open a zarr URL: this unfurl was built without the HTTP zarr store");
#endif
  }
  return zarr::openLocalStore(std::filesystem::path(pathOrUrl));
}

// Metadata documents, through consolidated metadata (.zmetadata) when the store has it.
struct MetadataReader {
  zarr::Store& store;
  std::map<std::string, std::string> consolidated;

  explicit MetadataReader(zarr::Store& s) : store(s) {
    if (auto z = store.get(".zmetadata")) {
      const std::string where = store.describe(".zmetadata");
      try {
        const json j = json::parse(z->begin(), z->end());
        if (j.is_object() && j.contains("metadata") && j["metadata"].is_object()) {
          for (const auto& [k, v] : j["metadata"].items()) consolidated[k] = v.dump();
        }
      } catch (const json::exception& e) {  // parse errors, and number overflow (out_of_range 406)
        throw InvalidInputError(where + ": invalid JSON (" + e.what() + ")");
      }
    }
  }
  std::optional<std::string> get(const std::string& key) {
    zarr::checkKey(key);
    if (const auto it = consolidated.find(key); it != consolidated.end()) return it->second;
    auto b = store.get(key);
    if (!b) return std::nullopt;
    return std::string(b->begin(), b->end());
  }
};

std::string lower(std::string s) {
  for (char& c : s) c = char(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

// The array axes that are x, y, z: named axes when all three names are present, else the last
// three axes as z, y, x (the field's order: x fastest).
std::array<int, 3> spatialAxes(const std::vector<std::string>& names, std::size_t rank, const std::string& where) {
  if (rank < 3) throw InvalidInputError(where + ": a volume needs 3 dimensions, the array has " + std::to_string(rank));
  std::array<int, 3> axes{-1, -1, -1};
  if (names.size() == rank) {
    for (std::size_t i = 0; i < rank; ++i) {
      const std::string n = lower(names[i]);
      for (int k = 0; k < 3; ++k) {
        if (n == std::string(1, "xyz"[k])) axes[k] = int(i);
      }
    }
    if (axes[0] >= 0 && axes[1] >= 0 && axes[2] >= 0) return axes;
  }
  return {int(rank) - 1, int(rank) - 2, int(rank) - 3};
}

struct LevelArray {
  zarr::ArrayMeta meta;
  std::string path;  // "" or "0/"
};

LevelArray readArray(MetadataReader& md, const std::string& path, const std::string& storeName) {
  const std::string prefix = path.empty() ? "" : path + "/";
  if (!path.empty()) zarr::checkKey(path);
  if (auto v2 = md.get(prefix + ".zarray"))
    return {zarr::parseZarrayV2(*v2, md.store.describe(prefix + ".zarray")), prefix};
  if (auto v3 = md.get(prefix + "zarr.json")) {
    return {zarr::parseZarrJsonV3(*v3, md.store.describe(prefix + "zarr.json")), prefix};
  }
  throw InvalidInputError(storeName + ": no array at '" + path + "' (neither " + prefix + ".zarray nor " + prefix +
                          "zarr.json)");
}

std::string joinShape(const std::vector<std::uint64_t>& v) {
  std::string s;
  for (std::size_t i = 0; i < v.size(); ++i) {
    if (i > 0) s += ',';
    s += std::to_string(v[i]);
  }
  return s;
}

}  // namespace

bool isZarrFolder(const std::filesystem::path& path) {
  std::error_code ec;
  if (!std::filesystem::is_directory(path, ec)) return false;
  for (const char* name : {".zarray", ".zgroup", ".zattrs", "zarr.json"}) {
    if (std::filesystem::exists(path / name, ec)) return true;
  }
  return false;
}

Volume openZarrVolume(const std::string& pathOrUrl, const ZarrOpenOptions& options) {
  std::shared_ptr<zarr::Store> store = openStore(pathOrUrl, options);
  const std::string storeName = store->describe("");
  MetadataReader md(*store);

  // The root: an array, or a group whose attributes may hold OME multiscales.
  std::optional<zarr::OmeMultiscale> ome;
  std::vector<std::string> levelPaths{""};
  if (auto v3 = md.get("zarr.json")) {
    const std::string where = store->describe("zarr.json");
    json j;
    try {
      j = json::parse(*v3);
    } catch (const json::exception& e) {  // parse errors, and number overflow (out_of_range 406)
      throw InvalidInputError(where + ": invalid JSON (" + e.what() + ")");
    }
    if (!j.is_object() || !j.contains("node_type")) throw InvalidInputError(where + ": missing field 'node_type'");
    if (j["node_type"] == "group") {
      const json attrs = j.value("attributes", json::object());
      if (attrs.is_object() && attrs.contains("ome")) {
        ome = zarr::parseOmeMultiscales(attrs["ome"].dump(), where);  // 0.5
      } else if (attrs.is_object()) {
        ome = zarr::parseOmeMultiscales(attrs.dump(), where);
      }
    }
  } else if (!md.get(".zarray")) {
    if (auto attrs = md.get(".zattrs")) ome = zarr::parseOmeMultiscales(*attrs, store->describe(".zattrs"));  // 0.4
  }
  if (ome) {
    levelPaths.clear();
    for (const auto& d : ome->datasets) levelPaths.push_back(d.path);
  }
  if (!options.arrayPath.empty()) {
    levelPaths = {options.arrayPath};
    ome.reset();
  }
  const int levels = int(levelPaths.size());
  if (options.level < 0 || options.level >= levels) {
    throw InvalidInputError(storeName + ": level " + std::to_string(options.level) + " requested, the store has " +
                            std::to_string(levels) + (levels == 1 ? " level" : " levels") + " (0.." +
                            std::to_string(levels - 1) + ")");
  }
  if (!ome && md.get(".zgroup") && !md.get(".zarray") && options.arrayPath.empty()) {
    throw InvalidInputError(storeName + ": a zarr group without OME 'multiscales' metadata: name the array inside it");
  }
  LevelArray level = readArray(md, levelPaths[std::size_t(options.level)], storeName);
  const std::size_t rank = level.meta.shape.size();
  const std::string arrayWhere = store->describe(level.path + (level.meta.zarrFormat == 3 ? "zarr.json" : ".zarray"));

  std::vector<std::string> names = level.meta.dimensionNames;
  if (ome && !ome->axes.empty()) {
    if (ome->axes.size() != rank) {
      throw InvalidInputError(arrayWhere + ": OME metadata names " + std::to_string(ome->axes.size()) +
                              " axes, the array has " + std::to_string(rank));
    }
    names.clear();
    for (const auto& a : ome->axes) names.push_back(a.name);
  }
  const std::array<int, 3> axes = spatialAxes(names, rank, arrayWhere);

  VolumeInfo info;
  info.path = std::filesystem::path(pathOrUrl);
  info.format = "zarr";
  info.level = options.level;
  info.levelCount = levels;
  info.gridName = level.path.empty() ? "/" : level.path.substr(0, level.path.size() - 1);
  info.valueType = "float";
  info.sourceDtype = level.meta.dtype.name();
  info.background = 0.0f;

  auto data = std::make_shared<zarr::ZarrVolumeData>();
  // Level transform (see openZarrVolume in volume.hpp) and the level-0 voxel size.
  std::array<double, 3> s0{1, 1, 1}, t0{0, 0, 0}, sN{1, 1, 1}, tN{0, 0, 0};
  double unitToUm = 1.0;
  bool haveScale = false;
  if (ome) {
    const auto& d0 = ome->datasets[0];
    const auto& dN = ome->datasets[std::size_t(options.level)];
    for (int k = 0; k < 3; ++k) {
      const std::size_t a = std::size_t(axes[k]);
      if (!d0.scale.empty()) s0[k] = d0.scale[a], t0[k] = d0.translation[a], haveScale = true;
      if (!dN.scale.empty()) sN[k] = dN.scale[a], tN[k] = dN.translation[a];
    }
    if (!ome->axes.empty()) {
      const std::string& unit = ome->axes[std::size_t(axes[0])].unit;
      if (auto f = zarr::micrometresPerUnit(unit)) {
        unitToUm = *f;
      } else if (!unit.empty()) {
        info.warnings.push_back("unknown axis unit '" + unit + "': scale taken as micrometres");
      }
    }
    info.metadata["ome:version"] = ome->version;
  }
  // Where the array starts in index space: its level-0 translation in whole voxels (within ±2^28,
  // so that index_min + dims stays an int).
  std::array<double, 3> origin{0, 0, 0};
  for (int k = 0; k < 3; ++k) origin[k] = t0[k] / s0[k];
  const bool whole = std::all_of(origin.begin(), origin.end(), [](double o) {
    return std::fabs(o - std::round(o)) <= 1e-6 && std::fabs(o) <= double(1 << 28);
  });
  const bool shifted = origin != std::array<double, 3>{0, 0, 0};
  const std::string originText = "(" + std::to_string(origin[0]) + ", " + std::to_string(origin[1]) + ", " +
                                 std::to_string(origin[2]) + ") voxels";
  if (shifted && options.useTranslation && !whole) {
    info.warnings.push_back("the level-0 translation is " + originText +
                            ", not whole voxels (or beyond ±2^28): ignored (index 0 is the array's first voxel)");
  }
  for (int k = 0; k < 3; ++k) {
    const int o = shifted && options.useTranslation && whole ? int(std::llround(origin[k])) : 0;
    info.indexMin[k] = o;
    data->levelScale[k] = s0[k] / sN[k];
    // Level 0: exactly −o (p − o is exact, so a crop samples bit for bit like its source).
    data->levelOffset[k] = (t0[k] - tN[k]) / sN[k] - double(o) * data->levelScale[k];
    data->identity = data->identity && data->levelScale[k] == 1.0 && data->levelOffset[k] == 0.0;
  }
  if (shifted) info.metadata["zarr:translation_voxels"] = originText;
  if (options.voxelSizeUm) {
    if (!(*options.voxelSizeUm > 0.0)) throw InvalidInputError("voxel size must be positive");
    info.voxelSizeUm = *options.voxelSizeUm;
    info.voxelSizeFromMetadata = false;
  } else if (haveScale) {
    info.voxelSizeUm = s0[0] * unitToUm;
    info.voxelSizeFromMetadata = true;
    if (std::fabs(s0[1] - s0[0]) > 1e-9 * s0[0] || std::fabs(s0[2] - s0[0]) > 1e-9 * s0[0]) {
      info.warnings.push_back("anisotropic voxels (x, y, z scale " + std::to_string(s0[0]) + ", " +
                              std::to_string(s0[1]) + ", " + std::to_string(s0[2]) + "): x's is used");
    }
  }

  zarr::ChunkCacheOptions cacheOptions;
  cacheOptions.cacheBytes = options.cacheBytes;
  auto array = std::make_shared<zarr::ZarrArray>(store, level.path, level.meta, axes, cacheOptions);
  data->array = array;
  // dims: the extent in index space (level-0 voxels).
  for (int k = 0; k < 3; ++k) {
    const double n = double(array->dims()[k]);
    info.dims[k] = data->identity ? int(n) : int(std::llround(n / data->levelScale[k]));
  }
  info.activeVoxels = std::uint64_t(info.dims[0]) * std::uint64_t(info.dims[1]) * std::uint64_t(info.dims[2]);
  info.source = storeName;
  info.metadata["zarr:format"] = std::to_string(level.meta.zarrFormat);
  info.metadata["zarr:array"] = info.gridName;
  info.metadata["zarr:shape"] = joinShape(level.meta.shape);
  info.metadata["zarr:chunks"] = joinShape(level.meta.chunks);
  info.metadata["zarr:axes_xyz"] =
      std::to_string(axes[0]) + "," + std::to_string(axes[1]) + "," + std::to_string(axes[2]);
  info.metadata["zarr:fill_value"] = std::to_string(level.meta.fill);
  info.metadata["zarr:level_scale_xyz"] = std::to_string(data->levelScale[0]) + "," +
                                          std::to_string(data->levelScale[1]) + "," +
                                          std::to_string(data->levelScale[2]);
  const double v = info.voxelSizeUm;
  const std::array<double, 12> i2w{v, 0, 0, 0, 0, v, 0, 0, 0, 0, v, 0};
  const std::array<double, 12> w2i{1 / v, 0, 0, 0, 0, 1 / v, 0, 0, 0, 0, 1 / v, 0};
  return detail::makeZarrVolume(data, std::move(info), w2i, i2w);
}

Volume openAnyVolume(const std::string& pathOrUrl, const VolumeOpenOptions& options) {
  if (isUrl(pathOrUrl) || isZarrFolder(std::filesystem::path(pathOrUrl))) {
    return openZarrVolume(pathOrUrl, options.zarr);
  }
  return openVolume(std::filesystem::path(pathOrUrl), options.vdb);
}

VolumeCacheStats cacheStats(const Volume& volume) {
  VolumeCacheStats out;
  const zarr::ZarrVolumeData* d = detail::zarrData(volume);
  if (!d) return out;
  const zarr::ZarrArray& a = *d->array;
  const zarr::ChunkCacheStats c = a.cacheStats();
  const zarr::StoreStats s = a.store().stats();
  out = {c.hits,      c.misses,        c.waits, c.fillChunks, c.evictions,
         c.bytesHeld, c.peakBytesHeld, 0,       s.requests,   s.bytesFetched};
  out.cacheBytes = a.cacheBytes();
  return out;
}

void prefetch(const Volume& volume, const Box3d& indexBox) {
  const zarr::ZarrVolumeData* data = detail::zarrData(volume);
  if (!data || indexBox.empty()) return;
  const zarr::ZarrVolumeData& d = *data;
  const zarr::ZarrArray& a = *d.array;
  const double lo[3] = {indexBox.min.x, indexBox.min.y, indexBox.min.z};
  const double hi[3] = {indexBox.max.x, indexBox.max.y, indexBox.max.z};
  std::array<std::int64_t, 3> c0{}, c1{};
  for (int k = 0; k < 3; ++k) {
    // The tricubic apron: 1 voxel below floor(p), 2 above.
    const double qa = lo[k] * d.levelScale[k] + d.levelOffset[k] - 2.0;
    const double qb = hi[k] * d.levelScale[k] + d.levelOffset[k] + 3.0;
    const double n = double(a.dims()[k]);
    const double ca = std::clamp(qa, 0.0, n - 1), cb = std::clamp(qb, 0.0, n - 1);
    if (qb < 0 || qa > n - 1) return;
    c0[k] = std::int64_t(ca) / a.chunkDims()[k];
    c1[k] = std::int64_t(cb) / a.chunkDims()[k];
  }
  std::vector<std::array<std::int64_t, 3>> coords;
  for (std::int64_t x = c0[0]; x <= c1[0]; ++x) {
    for (std::int64_t y = c0[1]; y <= c1[1]; ++y) {
      for (std::int64_t z = c0[2]; z <= c1[2]; ++z) coords.push_back({x, y, z});
    }
  }
  // Never more than half the cache in one batch: a prefetch must not evict what it fetched.
  const std::size_t fit = std::max<std::size_t>(1, a.cacheBytes() / 2 / std::max<std::uint64_t>(1, a.chunkBytes()));
  if (coords.size() > fit) coords.resize(fit);
  a.prefetch(coords);
}

}  // namespace unfurl::volume
