#pragma once
// The texture tests' known-answer volume: value x + 2y + 3z at voxel (x, y, z) (trilinear and
// tricubic sampling reproduce a linear field exactly).
#include <cstddef>
#include <vector>

#include "unfurl/volume/volume.hpp"

namespace unfurl::test {

inline double linearField(double x, double y, double z) { return x + 2.0 * y + 3.0 * z; }

/// nx × ny × nz voxels of linearField.
inline volume::Volume linearVolume(int nx = 40, int ny = 40, int nz = 40) {
  volume::VolumeBuilder builder(nx, ny, {});
  std::vector<float> slice(std::size_t(nx) * std::size_t(ny));
  for (int z = 0; z < nz; ++z) {
    for (int y = 0; y < ny; ++y) {
      for (int x = 0; x < nx; ++x)
        slice[std::size_t(y) * std::size_t(nx) + std::size_t(x)] = float(linearField(x, y, z));
    }
    builder.addSlice(z, slice.data());
  }
  return builder.finish();
}

}  // namespace unfurl::test
