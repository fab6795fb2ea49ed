// makePhantomVolume: the phantom's slice source fed into a VolumeBuilder. Kept apart from
// phantom_source.cpp so the slice source (and its tests) do not need the builder.

#include "unfurl/phantom/phantom_volume.hpp"

#include <chrono>
#include <string>
#include <vector>

#include "phantom_slices.hpp"

namespace unfurl::phantom {

PhantomVolume makePhantomVolume(const PhantomVolumeParams& params, const Progress& progress) {
  const auto start = std::chrono::steady_clock::now();
  progress.report(0.0, "phantom volume");
  detail::PhantomSlices source(params);
  const auto dims = source.dims();

  volume::BuildOptions options;
  options.indexMin = source.indexMin();
  options.voxelSizeUm = params.voxelSizeUm;
  options.gridName = "intensity";
  options.sourceDtype = "uint16";
  options.source = "unfurl phantom seed " + std::to_string(params.seed);
  options.threshold = 1.0f;  // air is exactly 0: inactive
  options.background = 0.0f;

  volume::VolumeBuilder builder(dims[0], dims[1], options);
  std::vector<float> slice(std::size_t(dims[0]) * std::size_t(dims[1]));
  for (int z = 0; z < dims[2]; ++z) {
    progress.report(double(z) / double(dims[2]), "phantom volume");
    source.readSlice(z, slice.data());
    builder.addSlice(z, slice.data());
  }

  PhantomVolume out;
  out.volume = builder.finish();
  out.inkImage = source.inkImage();
  out.indexMin = source.indexMin();
  out.dims = dims;
  out.text = source.text().lines();
  out.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  progress.report(1.0, "phantom volume");
  return out;
}

}  // namespace unfurl::phantom
