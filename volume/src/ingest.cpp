// Ingest: slices from a SliceSource → crop → downsample → VolumeBuilder → .vdb. No OpenVDB here.

#include "unfurl/volume/ingest.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <string>
#include <vector>

#include "slice_source.hpp"
#include "unfurl/core/error.hpp"

namespace unfurl::volume {
namespace {

SourceInfo sourceInfoOf(const detail::SliceSourceInfo& s) {
  return {s.path, s.format, s.dtype, {s.width, s.height, s.depth}, s.voxelSizeUm, s.warnings};
}

// Crop and downsample resolved against the source.
struct Plan {
  std::array<int, 3> lo{}, hi{};  // source voxels [lo, hi)
  int factor = 1;
  std::array<int, 3> outDims{};
};

Plan planFor(const detail::SliceSourceInfo& s, const IngestOptions& options) {
  if (options.downsample != 1 && options.downsample != 2 && options.downsample != 4) {
    throw InvalidInputError("downsample must be 1, 2 or 4, got " + std::to_string(options.downsample));
  }
  Plan plan;
  plan.factor = options.downsample;
  const std::array<int, 3> dims{s.width, s.height, s.depth};
  for (int a = 0; a < 3; ++a) {
    plan.lo[a] = 0;
    plan.hi[a] = dims[a];
    if (options.crop) {
      const auto& c = *options.crop;
      plan.lo[a] = std::clamp(c[std::size_t(a)], 0, dims[a]);
      plan.hi[a] = std::clamp(c[std::size_t(a) + 3], 0, dims[a]);
    }
    if (plan.hi[a] <= plan.lo[a]) {
      const auto& c = *options.crop;
      throw InvalidInputError(
          fileMessage(s.path, "the crop box [" + std::to_string(c[0]) + ", " + std::to_string(c[3]) + ") x [" +
                                  std::to_string(c[1]) + ", " + std::to_string(c[4]) + ") x [" + std::to_string(c[2]) +
                                  ", " + std::to_string(c[5]) + ") misses the volume (" + std::to_string(dims[0]) +
                                  " x " + std::to_string(dims[1]) + " x " + std::to_string(dims[2]) + " voxels)"));
    }
    plan.outDims[a] = (plan.hi[a] - plan.lo[a] + plan.factor - 1) / plan.factor;
  }
  return plan;
}

Volume build(detail::SliceSource& source, const IngestOptions& options, const Progress& progress,
             std::vector<std::string>& warnings, int& slicesRead) {
  const detail::SliceSourceInfo& s = source.info();
  const Plan plan = planFor(s, options);
  const int d = plan.factor;

  BuildOptions build;
  double voxelSize = 1.0;
  if (options.voxelSizeUm) {
    if (!(*options.voxelSizeUm > 0.0)) throw InvalidInputError("the voxel size must be positive");
    voxelSize = *options.voxelSizeUm;
  } else if (s.voxelSizeUm) {
    voxelSize = *s.voxelSizeUm;
  } else {
    warnings.push_back(s.path.string() + ": the source gives no voxel size; 1 µm assumed (set it with --voxel-size)");
  }
  build.voxelSizeUm = voxelSize * d;
  // The grid keeps the source's indices (downsampled: index ⌊(origin + lo) / d⌋).
  for (int a = 0; a < 3; ++a) {
    const int first = s.indexOrigin[std::size_t(a)] + plan.lo[a];
    build.indexMin[std::size_t(a)] = first >= 0 ? first / d : -((-first + d - 1) / d);
  }
  build.gridName = options.gridName.empty() ? "intensity" : options.gridName;
  build.sourceDtype = d == 1 ? s.dtype : "float32";
  build.source = s.format + " " + s.path.string();
  if (options.crop) {
    build.source += " crop [" + std::to_string(plan.lo[0]) + "," + std::to_string(plan.hi[0]) + ")x[" +
                    std::to_string(plan.lo[1]) + "," + std::to_string(plan.hi[1]) + ")x[" + std::to_string(plan.lo[2]) +
                    "," + std::to_string(plan.hi[2]) + ")";
  }
  if (d > 1) build.source += " downsampled x" + std::to_string(d);
  build.threshold = options.threshold;

  source.restrictTo(plan.lo[0], plan.lo[1], plan.hi[0], plan.hi[1]);
  const int outW = plan.outDims[0], outH = plan.outDims[1];
  VolumeBuilder builder(outW, outH, build);
  std::vector<float> slice(std::size_t(s.width) * std::size_t(s.height));
  std::vector<float> out(std::size_t(outW) * std::size_t(outH));
  std::vector<double> sum(d > 1 ? out.size() : 0);
  const int totalSlices = plan.hi[2] - plan.lo[2];

  for (int oz = 0; oz < plan.outDims[2]; ++oz) {
    const int z0 = plan.lo[2] + oz * d, z1 = std::min(plan.hi[2], z0 + d);
    if (d > 1) std::fill(sum.begin(), sum.end(), 0.0);
    for (int z = z0; z < z1; ++z) {
      progress.report(double(z - plan.lo[2]) / double(totalSlices), "read");
      source.readSlice(z, slice.data());
      ++slicesRead;
      for (int y = plan.lo[1]; y < plan.hi[1]; ++y) {
        const float* row = slice.data() + std::size_t(y) * std::size_t(s.width);
        const int oy = (y - plan.lo[1]) / d;
        if (d == 1) {
          std::copy(row + plan.lo[0], row + plan.hi[0], out.data() + std::size_t(oy) * std::size_t(outW));
        } else {
          double* acc = sum.data() + std::size_t(oy) * std::size_t(outW);
          for (int x = plan.lo[0]; x < plan.hi[0]; ++x) acc[(x - plan.lo[0]) / d] += row[x];
        }
      }
    }
    if (d > 1) {
      // Mean over the block (a partial block at the far edge averages what it has).
      const int nz = z1 - z0;
      for (int oy = 0; oy < outH; ++oy) {
        const int ny = std::min(plan.hi[1], plan.lo[1] + (oy + 1) * d) - (plan.lo[1] + oy * d);
        for (int ox = 0; ox < outW; ++ox) {
          const int nx = std::min(plan.hi[0], plan.lo[0] + (ox + 1) * d) - (plan.lo[0] + ox * d);
          const std::size_t i = std::size_t(oy) * std::size_t(outW) + std::size_t(ox);
          out[i] = float(sum[i] / double(nx * ny * nz));
        }
      }
    }
    builder.addSlice(oz, out.data());
  }
  progress.report(1.0, "read");
  return builder.finish();
}

}  // namespace

SourceInfo probeSource(const std::filesystem::path& path) {
  return sourceInfoOf(detail::openSliceSource(path)->info());
}

Volume ingestToVolume(const std::filesystem::path& source, const IngestOptions& options, const Progress& progress,
                      SourceInfo* sourceInfo) {
  auto src = detail::openSliceSource(source);
  if (sourceInfo) *sourceInfo = sourceInfoOf(src->info());
  std::vector<std::string> warnings;
  int slices = 0;
  return build(*src, options, progress, warnings, slices);
}

IngestResult ingest(const std::filesystem::path& source, const std::filesystem::path& output,
                    const IngestOptions& options, const Progress& progress) {
  const auto t0 = std::chrono::steady_clock::now();
  auto src = detail::openSliceSource(source);
  IngestResult result;
  result.source = sourceInfoOf(src->info());
  result.warnings = result.source.warnings;
  const Volume volume = build(*src, options, progress.sub(0.0, 0.9), result.warnings, result.slicesRead);
  progress.report(0.9, "write");
  writeVolume(output, volume, options.write);
  progress.report(1.0, "write");
  result.volume = volume.info();
  result.volume.path = output;
  result.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return result;
}

}  // namespace unfurl::volume
