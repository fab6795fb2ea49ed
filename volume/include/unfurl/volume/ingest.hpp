#pragma once
// Streaming ingest of scanner data (TIFF stacks, NRRD, MetaImage) into a volume, slice by slice:
// memory is one source slice (plus one accumulator when downsampling) and the growing grid.

#include <array>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "unfurl/core/progress.hpp"
#include "unfurl/volume/volume.hpp"

namespace unfurl::volume {

/// What a source holds, read from its headers only (cheap).
struct SourceInfo {
  std::filesystem::path path;
  std::string format;  ///< "tiff-stack", "tiff-multipage", "nrrd", "metaimage"
  std::string dtype;   ///< "uint8", "uint16", "float32", ...
  std::array<int, 3> dims{0, 0, 0};
  std::optional<double> voxelSizeUm;
  std::vector<std::string> warnings;
};

/// \throw InvalidInputError / IoError naming the file and the problem.
SourceInfo probeSource(const std::filesystem::path& path);

struct IngestOptions {
  /// Source voxels below this value are left inactive (air, read as background 0).
  std::optional<float> threshold;
  /// Crop box in source voxels [min, max) per axis; empty = the whole source. Clamped to the
  /// source; an empty intersection is an InvalidInputError.
  std::optional<std::array<int, 6>> crop;  ///< x0, y0, z0, x1, y1, z1
  /// 1 (none), 2 or 4: each output voxel is the mean of a d×d×d block (a partial block at the far
  /// edge averages what it has). The voxel size grows by d. Values are then no longer exact.
  int downsample = 1;
  /// Voxel size in µm when the source does not give one (or to override it); default 1.
  std::optional<double> voxelSizeUm;
  std::string gridName = "intensity";
  WriteOptions write;  ///< half storage is refused for > 8-bit sources
};

struct IngestResult {
  SourceInfo source;
  VolumeInfo volume;  ///< of the written file
  int slicesRead = 0;
  double seconds = 0.0;
  std::vector<std::string> warnings;
};

/// Ingests `source` into a new .vdb at `output` (written atomically: a failed or cancelled ingest
/// leaves nothing). Progress stages: "read" (per slice), "write".
/// \throw InvalidInputError, IoError, CancelledError.
IngestResult ingest(const std::filesystem::path& source, const std::filesystem::path& output,
                    const IngestOptions& options = {}, const Progress& progress = {});

/// The same into memory (tests, small volumes).
Volume ingestToVolume(const std::filesystem::path& source, const IngestOptions& options = {},
                      const Progress& progress = {}, SourceInfo* sourceInfo = nullptr);

}  // namespace unfurl::volume
