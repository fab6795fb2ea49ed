#pragma once
// A scalar CT volume (an OpenVDB grid behind a pimpl) and its samplers.
//
// Coordinates: *index space* is voxel units (voxel (i, j, k) has its centre at (i, j, k)), the space
// segment meshes live in. *World space* is the file's transform (for volumes we write: index × voxel
// size, in µm). Functions name the space they take: sampleIndex / sampleWorld.
//
// Values: out-of-bounds and inactive voxels read as the background value; non-finite voxel values
// read as the background too, so NaN never escapes a sampler.

#include <array>
#include <cstdint>
#include <filesystem>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "unfurl/core/math.hpp"
#include "unfurl/core/progress.hpp"

namespace unfurl::volume {

enum class Interpolation {
  Nearest,    ///< value of the voxel whose centre is closest
  Trilinear,  ///< 2×2×2 voxels; exact on fields linear in each axis
  Tricubic,   ///< 4×4×4 voxels, Catmull-Rom; exact on quadratic fields, C¹
};
/// "nearest", "trilinear", "tricubic".
const char* interpolationName(Interpolation interpolation) noexcept;
/// \throw InvalidInputError naming the accepted values.
Interpolation parseInterpolation(std::string_view name);

/// Intensity statistics of the stored voxels (active voxels only).
struct IntensityStats {
  double min = 0.0, max = 0.0, mean = 0.0;
  std::uint64_t count = 0;
  /// Percentiles {0.1, 1, 5, 50, 95, 99, 99.9}: exact for integer data of ≤ 16 bits, within a
  /// relative 2⁻⁸ otherwise (a histogram over the float's sign/exponent/top mantissa bits).
  std::array<double, 7> percentiles{};
  static constexpr std::array<double, 7> kPercentileLevels{0.1, 1, 5, 50, 95, 99, 99.9};
};

struct VolumeInfo {
  std::filesystem::path path;  ///< the .vdb file or zarr folder/URL (empty for a volume built in memory)
  std::string format = "vdb";  ///< "vdb" or "zarr"
  int level = 0;               ///< zarr: the multiscale level sampled (0: full resolution)
  int levelCount = 1;          ///< zarr: levels in the multiscale pyramid
  std::string gridName;
  std::string valueType;                 ///< grid value type: "float" or "double"
  bool storedAsHalf = false;             ///< the file holds 16-bit floats (read back as float)
  std::string sourceDtype;               ///< dtype of the data the volume came from ("uint16", "float32", ...)
  std::array<int, 3> indexMin{0, 0, 0};  ///< first voxel of the volume's extent (inclusive)
  std::array<int, 3> dims{0, 0, 0};      ///< extent in voxels along x, y, z (0 if empty)
  double voxelSizeUm = 1.0;
  /// True when the voxel size came from unfurl metadata; false when it was taken from the
  /// transform (world units assumed to be µm).
  bool voxelSizeFromMetadata = false;
  float background = 0.0f;
  std::uint64_t activeVoxels = 0;
  std::optional<IntensityStats> stats;          ///< from metadata, when the writer stored them
  std::string source;                           ///< where the data came from (metadata "unfurl:source")
  std::map<std::string, std::string> metadata;  ///< every grid metadata entry, as text
  /// Non-fatal findings on opening (zarr: an unknown axis unit, anisotropic voxels, a level-0
  /// translation that could not be used); the CLI prints them and lists them in --json.
  std::vector<std::string> warnings;
};

/// Per-thread sampling state: a cache of dense bricks (16³ voxels plus the apron the interpolation
/// needs) gathered from the grid's leaf nodes once a brick is visited repeatedly, so that runs of
/// nearby samples (the rendering pattern: lines along surface normals at neighbouring pixels) read
/// plain arrays, while a single line or scattered points never pay for building bricks.
///
/// Thread safety: NOT thread-safe — each thread needs its own Sampler (they are cheap to create and
/// all read the same shared grid). Results do not depend on the cache state: a sample gives the
/// same bits whether its brick was cached or not.
struct SamplerOptions {
  /// Bricks kept per sampler (direct-mapped). At most 1024 trilinear bricks take 19 MiB, tricubic
  /// 27 MiB, nearest 16 MiB; memory is touched only as bricks are built.
  int cacheBricks = 1024;
  /// A brick is built on its n-th visit (a visit: consecutive samples inside it); before that,
  /// samples gather their 2³ / 4³ voxels straight from the grid.
  int buildAfterVisits = 3;
  /// Visits count towards a build only if each comes within this many cache lookups (brick
  /// changes) of the previous one: neighbouring pixels' lines revisit a brick soon, unrelated
  /// lines crossing it now and then never make it worth building.
  int visitWindow = 256;
};

class Volume;

class Sampler {
public:
  ~Sampler();
  Sampler(Sampler&&) noexcept;
  Sampler& operator=(Sampler&&) noexcept;
  Sampler(const Sampler&) = delete;
  Sampler& operator=(const Sampler&) = delete;

  Interpolation interpolation() const noexcept;
  float sampleIndex(const Vec3d& p);
  float sampleWorld(const Vec3d& p);
  /// out[i] = sampleIndex(start + i·step) for i < count.
  void sampleLine(const Vec3d& start, const Vec3d& step, int count, float* out);

  struct Stats {
    std::uint64_t samples = 0;
    std::uint64_t uncachedSamples = 0;  ///< read from the grid directly (not from a cached brick)
    std::uint64_t brickBuilds = 0;
  };
  Stats stats() const noexcept;

  struct Impl;  ///< the module's implementation
  explicit Sampler(std::unique_ptr<Impl> impl);

private:
  std::unique_ptr<Impl> m_impl;
};

/// A shared, immutable handle to a loaded grid: copies share the grid. A volume opened with delayed
/// loading keeps its file open and reads leaf data on first access.
/// Thread safety: all const members may be called from several threads at once.
class Volume {
public:
  Volume();  ///< empty volume (dims 0, every sample = 0)
  ~Volume();
  Volume(const Volume&);
  Volume& operator=(const Volume&);
  Volume(Volume&&) noexcept;
  Volume& operator=(Volume&&) noexcept;

  const VolumeInfo& info() const noexcept;
  /// The extent as a box in index space (voxel centres indexMin … indexMin + dims − 1).
  Box3d indexBounds() const;

  Vec3d indexToWorld(const Vec3d& p) const;
  Vec3d worldToIndex(const Vec3d& p) const;

  /// Exact stored value of voxel (i, j, k) (background if inactive, out of bounds or non-finite).
  float voxel(int i, int j, int k) const;
  /// Convenience single samples (create a temporary accessor each call: use a Sampler in loops).
  float sampleIndex(const Vec3d& p, Interpolation interpolation = Interpolation::Trilinear) const;
  float sampleWorld(const Vec3d& p, Interpolation interpolation = Interpolation::Trilinear) const;

  /// A new per-thread sampler (see Sampler).
  Sampler sampler(Interpolation interpolation = Interpolation::Trilinear, const SamplerOptions& options = {}) const;

  struct Impl;
  /// For the module's own implementation files.
  explicit Volume(std::shared_ptr<const Impl> impl);
  const std::shared_ptr<const Impl>& impl() const noexcept { return m_impl; }

private:
  std::shared_ptr<const Impl> m_impl;
};

struct OpenOptions {
  std::string gridName;     ///< empty: the first scalar (float or double) grid
  bool delayedLoad = true;  ///< read leaf data on demand (volumes larger than RAM)
};

/// Opens a .vdb file. \throw IoError if unreadable or not a VDB file; InvalidInputError naming the
/// grids present if the requested grid is missing or not scalar, or the transform is not affine.
Volume openVolume(const std::filesystem::path& path, const OpenOptions& options = {});

struct WriteOptions {
  /// Store 16-bit floats. Refused (InvalidInputError) when the source dtype has more than 8 bits:
  /// half cannot hold every uint16 value exactly.
  bool saveAsHalf = false;
  /// Blosc compression (the OpenVDB default); false writes uncompressed leaf data.
  bool compress = true;
  std::string source;  ///< overrides the "unfurl:source" metadata when non-empty
};

/// Opening a Zarr store (v2 or v3, an OME-Zarr multiscale group or a plain array) as a Volume.
/// Index space is always level-0 voxels (segment coordinates), whichever level is sampled: level N
/// maps index coordinates through the levels' OME transforms (see openZarrVolume).
struct ZarrOpenOptions {
  int level = 0;                                    ///< multiscale level (0: full resolution)
  std::optional<double> voxelSizeUm;                ///< overrides the OME scale (µm per level-0 voxel)
  std::size_t cacheBytes = std::size_t(512) << 20;  ///< decoded-chunk cache bound (bytes)
  /// The array inside the store when the root is a group without OME multiscales ("" otherwise).
  std::string arrayPath;
  /// Where the array sits in the index space segments use (level-0 voxels). true: at its level-0
  /// OME translation ÷ scale (VolumeInfo::indexMin), as the spec places it — a store cropped from a
  /// scan (ingest --crop) keeps the scan's coordinates; a translation that is not a whole number of
  /// voxels is ignored with a warning. false: index 0 is the array's first voxel whatever the
  /// metadata says (for stores whose translation is a stage position, not a crop offset).
  bool useTranslation = true;
  /// Remote stores (http://, https://, s3://): fetched values are kept in this folder across runs
  /// (written atomically, checked when read back; "" = no persistent cache).
  std::filesystem::path cacheDir;
  int transfersInFlight = 16;  ///< remote stores: concurrent HTTP transfers at most
  int retries = 4;             ///< remote stores: retries of a transient failure (timeouts, 5xx, resets)
  /// Remote stores: do not verify HTTPS certificates. Off by default; only on explicit request.
  bool insecure = false;
};

/// Opens a local zarr folder (or an http(s)/s3 URL when unfurl was built with the HTTP store).
/// An index coordinate p (level-0 voxels) maps to level-N array index
///   q = p · s₀/s_N + (t₀ − t_N)/s_N − o · s₀/s_N   per axis (s, t: the levels' OME scale and
/// translation; o = t₀/s₀, the array's first voxel, or 0 without ZarrOpenOptions::useTranslation),
/// so segments (level-0 voxels) sample a coarser level without rescaling.
/// \throw InvalidInputError naming the store and key on bad metadata; IoError if unreadable.
Volume openZarrVolume(const std::string& pathOrUrl, const ZarrOpenOptions& options = {});

/// True if `path` is a folder holding Zarr metadata (.zarray, .zgroup, .zattrs or zarr.json).
bool isZarrFolder(const std::filesystem::path& path);

struct VolumeOpenOptions {
  OpenOptions vdb;
  ZarrOpenOptions zarr;
};

/// The one entry point for any volume: an http(s):// or s3:// URL or a zarr folder opens with
/// openZarrVolume, anything else with openVolume (a .vdb file).
Volume openAnyVolume(const std::string& pathOrUrl, const VolumeOpenOptions& options = {});

/// Decoded-chunk cache counters of a zarr-backed volume (all zero for a .vdb).
struct VolumeCacheStats {
  std::uint64_t hits = 0, misses = 0, waits = 0, fillChunks = 0, evictions = 0;
  std::uint64_t bytesHeld = 0, peakBytesHeld = 0, cacheBytes = 0;
  std::uint64_t storeRequests = 0, storeBytes = 0;
};
VolumeCacheStats cacheStats(const Volume& volume);

/// Fetches (in one batch) the zarr chunks that samples inside `indexBox` (level-0 index space,
/// plus the interpolation's apron of 2 voxels) need; a no-op for a .vdb.
void prefetch(const Volume& volume, const Box3d& indexBox);

/// Writes the volume with its metadata (voxel size, source, source dtype, intensity min/max and
/// percentiles, extent, unfurl version) under a temporary name, renamed when complete.
/// \throw IoError if unwritable; InvalidInputError (see WriteOptions::saveAsHalf).
void writeVolume(const std::filesystem::path& path, const Volume& volume, const WriteOptions& options = {});

/// Builds a volume in memory from dense z-slices (row-major, x fastest).
struct BuildOptions {
  std::array<int, 3> indexMin{0, 0, 0};  ///< index of the first voxel of slice 0
  double voxelSizeUm = 1.0;
  std::string gridName = "intensity";
  std::string sourceDtype = "float32";
  std::string source;  ///< free text: where the data came from
  /// Voxels with a value below this are left inactive (background); NaN always is.
  std::optional<float> threshold;
  float background = 0.0f;
};

/// A stateful builder (the growing grid): add slices in increasing z, then finish(). Memory is the
/// grid plus nothing per slice. Not thread-safe.
class VolumeBuilder {
public:
  VolumeBuilder(int width, int height, const BuildOptions& options);
  ~VolumeBuilder();
  VolumeBuilder(const VolumeBuilder&) = delete;
  VolumeBuilder& operator=(const VolumeBuilder&) = delete;

  /// Adds slice z (offset from indexMin, increasing) of width × height values.
  void addSlice(int z, const float* values);
  /// The finished volume, with intensity statistics. The builder is empty afterwards.
  Volume finish();

private:
  struct Impl;
  std::unique_ptr<Impl> m_impl;
};

}  // namespace unfurl::volume
