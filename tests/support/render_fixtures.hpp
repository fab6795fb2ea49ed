#pragma once
// The texture tests' known answers: a volume of value x + 2y + 3z at voxel (x, y, z) (trilinear and
// tricubic sampling reproduce a linear field exactly) and a flat segment in it.
#include <cstddef>
#include <vector>

#include "test_support.hpp"
#include "unfurl/flatten/uv_map.hpp"
#include "unfurl/segment/mesh.hpp"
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

/// A segment with its flattening.
struct FlatSegment {
  segment::Mesh mesh;
  flatten::UvMap map;
};

/// The plane z = 20 over [2, 30]² (a 14 × 14 grid of spacing 2) with uv = (x, y).
inline FlatSegment linearPlane() {
  FlatSegment p;
  p.mesh = makeGrid(14, 14, 2.0);
  for (Vec3d& v : p.mesh.positions) v = {v.x + 2.0, v.y + 2.0, 20.0};
  for (const Vec3d& v : p.mesh.positions) p.map.uv.push_back({v.x, v.y});
  p.map.min = {2.0, 2.0};
  p.map.max = {30.0, 30.0};
  return p;
}

}  // namespace unfurl::test
