// The Volume handle, its metadata, and .vdb reading (with delayed loading) and writing.

#include <openvdb/io/Archive.h>
#include <openvdb/io/File.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <limits>

#include "unfurl/core/atomic_file.hpp"
#include "unfurl/core/error.hpp"
#include "unfurl/core/version.hpp"
#include "vdb_layout.hpp"
#include "volume_impl.hpp"
#include "zarr_volume.hpp"

namespace unfurl::volume {

Volume::Volume() : m_impl(std::make_shared<Impl>()) {}
Volume::Volume(std::shared_ptr<const Impl> impl) : m_impl(std::move(impl)) {}
Volume::~Volume() = default;
Volume::Volume(const Volume&) = default;
Volume& Volume::operator=(const Volume&) = default;
Volume::Volume(Volume&&) noexcept = default;
Volume& Volume::operator=(Volume&&) noexcept = default;

const VolumeInfo& Volume::info() const noexcept { return m_impl->info; }

Volume detail::makeZarrVolume(std::shared_ptr<const zarr::ZarrVolumeData> data, VolumeInfo info,
                              const std::array<double, 12>& worldToIndex, const std::array<double, 12>& indexToWorld) {
  auto impl = std::make_shared<Volume::Impl>();
  impl->zarr = std::move(data);
  impl->info = std::move(info);
  impl->worldToIndex = worldToIndex;
  impl->indexToWorld = indexToWorld;
  return Volume(std::move(impl));
}

const zarr::ZarrVolumeData* detail::zarrData(const Volume& volume) {
  return volume.impl() ? volume.impl()->zarr.get() : nullptr;
}

Box3d Volume::indexBounds() const {
  Box3d box;
  const auto& info = m_impl->info;
  if (info.dims[0] <= 0 || info.dims[1] <= 0 || info.dims[2] <= 0) return box;
  box.add({double(info.indexMin[0]), double(info.indexMin[1]), double(info.indexMin[2])});
  box.add({double(info.indexMin[0] + info.dims[0] - 1), double(info.indexMin[1] + info.dims[1] - 1),
           double(info.indexMin[2] + info.dims[2] - 1)});
  return box;
}

namespace {

Vec3d applyAffine(const std::array<double, 12>& m, const Vec3d& p) {
  return {m[0] * p.x + m[1] * p.y + m[2] * p.z + m[3], m[4] * p.x + m[5] * p.y + m[6] * p.z + m[7],
          m[8] * p.x + m[9] * p.y + m[10] * p.z + m[11]};
}

std::array<double, 12> affineOf(const openvdb::Mat4d& m) {
  // OpenVDB multiplies row vectors: p' = p · M, translation in row 3.
  return {m(0, 0), m(1, 0), m(2, 0), m(3, 0), m(0, 1), m(1, 1), m(2, 1), m(3, 1), m(0, 2), m(1, 2), m(2, 2), m(3, 2)};
}

template <typename T>
std::optional<T> metaValue(const openvdb::GridBase& grid, const char* key) {
  const auto meta = grid.getMetadata<openvdb::TypedMetadata<T>>(key);
  if (!meta) return std::nullopt;
  return meta->value();
}

std::optional<double> metaNumber(const openvdb::GridBase& grid, const char* key) {
  if (auto d = metaValue<double>(grid, key)) return d;
  if (auto f = metaValue<float>(grid, key)) return double(*f);
  if (auto i = metaValue<openvdb::Int64>(grid, key)) return double(*i);
  if (auto i = metaValue<openvdb::Int32>(grid, key)) return double(*i);
  return std::nullopt;
}

void setNumber(openvdb::GridBase& grid, const std::string& key, double value) {
  grid.removeMeta(key);
  grid.insertMeta(key, openvdb::DoubleMetadata(value));
}

void setText(openvdb::GridBase& grid, const std::string& key, const std::string& value) {
  grid.removeMeta(key);
  grid.insertMeta(key, openvdb::StringMetadata(value));
}

void setVec3i(openvdb::GridBase& grid, const std::string& key, const std::array<int, 3>& v) {
  grid.removeMeta(key);
  grid.insertMeta(key, openvdb::Vec3IMetadata(openvdb::Vec3i(v[0], v[1], v[2])));
}

}  // namespace

Vec3d Volume::indexToWorld(const Vec3d& p) const { return applyAffine(m_impl->indexToWorld, p); }
Vec3d Volume::worldToIndex(const Vec3d& p) const { return applyAffine(m_impl->worldToIndex, p); }

namespace detail {

std::string percentileKey(double level) {
  char text[48];
  std::snprintf(text, sizeof text, "unfurl:percentile_%g", level);
  return text;
}

Volume makeVolume(openvdb::GridBase::ConstPtr grid, const std::filesystem::path& path) {
  auto impl = std::make_shared<Volume::Impl>();
  VolumeInfo& info = impl->info;
  info.path = path;
  info.gridName = grid->getName();
  if (auto g = openvdb::GridBase::constGrid<openvdb::FloatGrid>(grid)) {
    impl->floatGrid = g;
    info.valueType = "float";
    info.background = g->background();
  } else if (auto d = openvdb::GridBase::constGrid<openvdb::DoubleGrid>(grid)) {
    impl->doubleGrid = d;
    info.valueType = "double";
    info.background = float(d->background());
  } else {
    throw InvalidInputError(fileMessage(path, "grid '" + grid->getName() + "' has value type " + grid->valueType() +
                                                  "; unfurl reads scalar float or double grids"));
  }
  if (!std::isfinite(info.background)) info.background = 0.0f;

  const openvdb::math::Transform& transform = grid->transform();
  if (!transform.isLinear()) {
    throw InvalidInputError(fileMessage(path, "grid '" + info.gridName + "' has a non-linear transform (" +
                                                  transform.mapType() + "); unfurl needs an affine one"));
  }
  // A file's transform must map voxels to a finite, invertible frame (OpenVDB throws
  // ArithmeticError for a singular one, and passes NaN through).
  const auto badTransform = [&](const std::string& what) {
    return InvalidInputError(fileMessage(path, "grid '" + info.gridName + "' has " + what + " (" + transform.mapType() +
                                                   "): its voxels have no usable size or position"));
  };
  openvdb::Mat4d toWorld, toIndex;
  try {
    toWorld = transform.baseMap()->getAffineMap()->getMat4();
    toIndex = toWorld.inverse();
  } catch (const openvdb::ArithmeticError&) {
    throw badTransform("a singular transform");
  }
  impl->indexToWorld = affineOf(toWorld);
  impl->worldToIndex = affineOf(toIndex);
  for (const auto* m : {&impl->indexToWorld, &impl->worldToIndex}) {
    if (!std::all_of(m->begin(), m->end(), [](double v) { return std::isfinite(v); })) {
      throw badTransform("a transform with non-finite entries");
    }
  }

  info.storedAsHalf = grid->saveFloatAsHalf();
  if (auto v = metaNumber(*grid, kMetaVoxelSize); v && *v > 0.0) {
    info.voxelSizeUm = *v;
    info.voxelSizeFromMetadata = true;
  } else {
    const openvdb::Vec3d size = transform.voxelSize();
    info.voxelSizeUm = (size[0] + size[1] + size[2]) / 3.0;
  }
  info.sourceDtype =
      metaValue<std::string>(*grid, kMetaSourceDtype).value_or(info.valueType == "double" ? "float64" : "float32");
  info.source = metaValue<std::string>(*grid, kMetaSource).value_or("");

  const auto indexMin = metaValue<openvdb::Vec3i>(*grid, kMetaIndexMin);
  const auto dims = metaValue<openvdb::Vec3i>(*grid, kMetaDims);
  // The extent a file records must be a box of voxels within 32-bit coordinates.
  const auto setExtent = [&](const std::array<std::int64_t, 3>& lo, const std::array<std::int64_t, 3>& size,
                             const char* source) {
    for (int a = 0; a < 3; ++a) {
      if (size[a] < 1 || lo[a] + size[a] - 1 > std::numeric_limits<std::int32_t>::max()) {
        throw InvalidInputError(fileMessage(path, "grid '" + info.gridName + "': its " + source + " (from (" +
                                                      std::to_string(lo[0]) + ", " + std::to_string(lo[1]) + ", " +
                                                      std::to_string(lo[2]) + "), " + std::to_string(size[0]) + " x " +
                                                      std::to_string(size[1]) + " x " + std::to_string(size[2]) +
                                                      " voxels) is not a box of voxels within 32-bit coordinates"));
      }
    }
    info.indexMin = {int(lo[0]), int(lo[1]), int(lo[2])};
    info.dims = {int(size[0]), int(size[1]), int(size[2])};
  };
  if (indexMin && dims) {
    setExtent({(*indexMin)[0], (*indexMin)[1], (*indexMin)[2]}, {(*dims)[0], (*dims)[1], (*dims)[2]},
              "metadata unfurl:index_min and unfurl:dims");
  } else {
    // Written elsewhere: the bounding box the file records, else the active voxels' (topology
    // only: no leaf data is loaded).
    auto lo = metaValue<openvdb::Vec3i>(*grid, openvdb::GridBase::META_FILE_BBOX_MIN);
    auto hi = metaValue<openvdb::Vec3i>(*grid, openvdb::GridBase::META_FILE_BBOX_MAX);
    openvdb::CoordBBox box;
    if (lo && hi) {
      box = openvdb::CoordBBox(openvdb::Coord(*lo), openvdb::Coord(*hi));
    } else {
      box = grid->evalActiveVoxelBoundingBox();
    }
    if (!box.empty()) {
      const auto& a = box.min();
      const auto& b = box.max();
      setExtent({a.x(), a.y(), a.z()},
                {std::int64_t(b.x()) - a.x() + 1, std::int64_t(b.y()) - a.y() + 1, std::int64_t(b.z()) - a.z() + 1},
                "bounding box");
    }
  }
  if (auto count = metaValue<openvdb::Int64>(*grid, openvdb::GridBase::META_FILE_VOXEL_COUNT)) {
    info.activeVoxels = std::uint64_t(*count);
  } else {
    info.activeVoxels = grid->activeVoxelCount();
  }

  if (auto count = metaNumber(*grid, kMetaCount)) {
    IntensityStats s;
    s.count = std::uint64_t(*count);
    s.min = metaNumber(*grid, kMetaMin).value_or(0.0);
    s.max = metaNumber(*grid, kMetaMax).value_or(0.0);
    s.mean = metaNumber(*grid, kMetaMean).value_or(0.0);
    for (std::size_t i = 0; i < s.percentiles.size(); ++i) {
      s.percentiles[i] = metaNumber(*grid, percentileKey(IntensityStats::kPercentileLevels[i]).c_str()).value_or(0.0);
    }
    info.stats = s;
  }
  for (auto it = grid->beginMeta(); it != grid->endMeta(); ++it) info.metadata[it->first] = it->second->str();
  return Volume(std::move(impl));
}

}  // namespace detail

namespace {

/// detail::checkVdbTree of the grid io::File::readGrid(name) reads (an instance's parent's tree).
void checkTreeOf(const std::filesystem::path& path, const std::vector<detail::VdbGridLayout>& layouts,
                 const std::string& name, bool leafData) {
  const auto byName = [&](auto matches) { return std::find_if(layouts.begin(), layouts.end(), matches); };
  auto it = byName([&](const detail::VdbGridLayout& g) { return g.name == name || g.uniqueName == name; });
  if (it == layouts.end()) throw InvalidInputError(fileMessage(path, "no grid named '" + name + "'"));
  if (!detail::isScalarTree(*it)) {
    throw InvalidInputError(fileMessage(
        path, "grid '" + name + "' is a " + it->treeType + " grid; unfurl reads scalar float or double grids"));
  }
  if (!it->instanceParent.empty()) {
    const std::string parent = it->instanceParent;
    it = byName([&](const detail::VdbGridLayout& g) { return g.uniqueName == parent; });
    if (it == layouts.end() || !it->instanceParent.empty() || !detail::isScalarTree(*it)) {
      throw InvalidInputError(fileMessage(
          path, "grid '" + name + "' is an instance of '" + parent + "', which is not a scalar grid of this file"));
    }
  }
  detail::checkVdbTree(path, *it, leafData);
}

}  // namespace

Volume openVolume(const std::filesystem::path& path, const OpenOptions& options) {
  openvdb::initialize();
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) {
    throw IoError(fileMessage(path, std::filesystem::exists(path, ec) ? "not a regular file" : "no such file"));
  }
  // OpenVDB trusts every size the file declares: check them all before it reads anything.
  const std::vector<detail::VdbGridLayout> layouts = detail::checkVdbHeaders(path);
  openvdb::GridBase::Ptr grid;
  try {
    openvdb::io::File file(path.string());
    file.open(options.delayedLoad);
    std::string names;
    std::string chosen = options.gridName;
    for (auto it = file.beginName(); it != file.endName(); ++it) {
      names += (names.empty() ? "" : ", ") + ("'" + *it + "'");
    }
    if (chosen.empty()) {
      // The first scalar grid.
      const auto metas = file.readAllGridMetadata();
      for (const auto& meta : *metas) {
        const std::string type = meta->valueType();
        if (type == "float" || type == "double") {
          chosen = meta->getName();
          break;
        }
      }
      if (chosen.empty()) {
        throw InvalidInputError(fileMessage(
            path, names.empty() ? "holds no grids" : "holds no float or double grid (grids: " + names + ")"));
      }
    } else if (!file.hasGrid(chosen)) {
      throw InvalidInputError(fileMessage(path, "no grid named '" + chosen + "' (grids: " + names + ")"));
    }
    checkTreeOf(path, layouts, chosen, !options.delayedLoad);
    grid = file.readGrid(chosen);
    file.close();
  } catch (const openvdb::Exception& e) {
    throw IoError(fileMessage(path, std::string("cannot read as an OpenVDB file: ") + e.what()));
  }
  return detail::makeVolume(grid, path);
}

namespace {

/// io::Archive's writer (protected there) on a caller's stream, as io::File::write uses it.
class WritingArchive : public openvdb::io::Archive {
public:
  void writeSeekable(std::ostream& os, const openvdb::GridCPtrVec& grids) const {
    Archive::write(os, grids, /*seekable=*/true);
  }
};

}  // namespace

void writeVolume(const std::filesystem::path& path, const Volume& volume, const WriteOptions& options) {
  openvdb::initialize();
  const Volume::Impl& impl = *volume.impl();
  const VolumeInfo& info = impl.info;
  if (impl.zarr) {
    throw InvalidInputError(info.path.string() + ": a zarr-backed volume cannot be written as .vdb by writeVolume");
  }
  openvdb::GridBase::Ptr grid;
  if (impl.floatGrid) {
    // A new grid sharing the (unmodified) tree: metadata and flags are the copy's own.
    grid = std::const_pointer_cast<openvdb::GridBase>(impl.floatGrid->copyGrid());
  } else if (impl.doubleGrid) {
    grid = std::const_pointer_cast<openvdb::GridBase>(impl.doubleGrid->copyGrid());
  } else {
    grid = openvdb::FloatGrid::create(0.0f);
    grid->setName("intensity");
  }
  if (options.saveAsHalf) {
    const std::string& d = info.sourceDtype;
    if (d != "uint8" && d != "int8") {
      throw InvalidInputError(fileMessage(path, "half-precision storage refused: the source is " + d +
                                                    " and 16-bit floats cannot hold every such value exactly"));
    }
  }
  grid->setSaveFloatAsHalf(options.saveAsHalf);
  setNumber(*grid, detail::kMetaVoxelSize, info.voxelSizeUm);
  setText(*grid, detail::kMetaSource, options.source.empty() ? info.source : options.source);
  setText(*grid, detail::kMetaSourceDtype, info.sourceDtype);
  setText(*grid, detail::kMetaVersion, versionString());
  setVec3i(*grid, detail::kMetaIndexMin, info.indexMin);
  setVec3i(*grid, detail::kMetaDims, info.dims);
  if (info.stats) {
    const IntensityStats& s = *info.stats;
    setNumber(*grid, detail::kMetaCount, double(s.count));
    setNumber(*grid, detail::kMetaMin, s.min);
    setNumber(*grid, detail::kMetaMax, s.max);
    setNumber(*grid, detail::kMetaMean, s.mean);
    for (std::size_t i = 0; i < s.percentiles.size(); ++i) {
      setNumber(*grid, detail::percentileKey(IntensityStats::kPercentileLevels[i]), s.percentiles[i]);
    }
  }

  TemporaryOutput output(path);  // removed unless committed
  try {
    // What io::File::write does, but on a stream whose state is checked: io::File ignores write
    // errors, so a full disk would leave a truncated .vdb that reads as corrupt.
    WritingArchive archive;
    archive.setCompression(options.compress ? openvdb::io::COMPRESS_BLOSC | openvdb::io::COMPRESS_ACTIVE_MASK
                                            : openvdb::io::COMPRESS_NONE);
    std::ofstream stream(output.path(), std::ios::binary | std::ios::trunc);
    if (!stream) throw IoError(fileMessage(path, std::string("cannot write: ") + std::strerror(errno)));
    errno = 0;
    archive.writeSeekable(stream, openvdb::GridCPtrVec{grid});
    stream.flush();
    const int flushErrno = errno;
    stream.close();
    if (!stream) {
      throw IoError(fileMessage(path, std::string("write failed: ") +
                                          (flushErrno ? std::strerror(flushErrno) : "stream error (disk full?)")));
    }
  } catch (const Error&) {
    throw;
  } catch (const std::exception& e) {
    throw IoError(fileMessage(path, std::string("cannot write: ") + e.what()));
  }
  output.commit();
}

}  // namespace unfurl::volume
