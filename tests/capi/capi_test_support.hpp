#pragma once
// Helpers for the C API tests: owning wrappers of the handles, building meshes and volumes through
// the API, and checks of a call's status and recorded message.

#include <gtest/gtest.h>

#include <memory>
#include <string>
#include <vector>

#include "test_support.hpp"
#include "unfurl/unfurl.h"

namespace unfurl::capi_test {

template <typename T, void (*Release)(T*)>
struct Releaser {
  void operator()(T* p) const { Release(p); }
};
using Context = std::unique_ptr<unfurl_context_t, Releaser<unfurl_context_t, unfurl_context_release>>;
using Volume = std::unique_ptr<unfurl_volume_t, Releaser<unfurl_volume_t, unfurl_volume_release>>;
using Mesh = std::unique_ptr<unfurl_mesh_t, Releaser<unfurl_mesh_t, unfurl_mesh_release>>;
using UvMap = std::unique_ptr<unfurl_uvmap_t, Releaser<unfurl_uvmap_t, unfurl_uvmap_release>>;
using Phantom = std::unique_ptr<unfurl_phantom_t, Releaser<unfurl_phantom_t, unfurl_phantom_release>>;
using Merge = std::unique_ptr<unfurl_merge_t, Releaser<unfurl_merge_t, unfurl_merge_release>>;

/// A context with `threads` workers (0: all cores).
inline Context makeContext(int threads = 0) {
  unfurl_context_options_t o;
  unfurl_context_options_init(&o, sizeof o);
  o.threads = threads;
  unfurl_context_t* ctx = nullptr;
  EXPECT_EQ(unfurl_context_create(&o, &ctx), UNFURL_STATUS_OK) << unfurl_last_error(nullptr);
  return Context(ctx);
}

/// The status a call returned, with the message it recorded for `ctx` when it failed.
struct Outcome {
  unfurl_status_t status;
  std::string message;
};
template <typename Call>
Outcome outcome(const unfurl_context_t* ctx, Call&& call) {
  const unfurl_status_t status = call();
  return {status, status == UNFURL_STATUS_OK ? std::string() : std::string(unfurl_last_error(ctx))};
}

/// Expects `status` and a message containing every part.
inline void expectFailure(const Outcome& o, unfurl_status_t status, std::initializer_list<std::string> parts) {
  EXPECT_EQ(o.status, status) << unfurl_status_string(o.status) << ": " << o.message;
  for (const std::string& part : parts) {
    EXPECT_NE(o.message.find(part), std::string::npos) << "'" << part << "' not in: " << o.message;
  }
}

/// A C API mesh of a C++ test mesh (positions and faces copied).
inline Mesh apiMesh(unfurl_context_t* ctx, const segment::Mesh& m) {
  std::vector<double> positions;
  for (const Vec3d& p : m.positions) positions.insert(positions.end(), {p.x, p.y, p.z});
  std::vector<std::uint32_t> faces;
  for (const segment::Face& f : m.faces) faces.insert(faces.end(), {f[0], f[1], f[2]});
  unfurl_mesh_t* mesh = nullptr;
  EXPECT_EQ(unfurl_mesh_create(ctx, m.vertexCount(), positions.data(), m.faceCount(), faces.data(), nullptr, &mesh),
            UNFURL_STATUS_OK)
      << unfurl_last_error(ctx);
  return Mesh(mesh);
}

/// A dense volume of dims with value f(x, y, z) at voxel (x, y, z) (index_min (0, 0, 0)).
template <typename F>
Volume apiVolume(unfurl_context_t* ctx, int nx, int ny, int nz, F&& f, double voxelSize = 1.0) {
  std::vector<float> values;
  values.reserve(std::size_t(nx) * std::size_t(ny) * std::size_t(nz));
  for (int z = 0; z < nz; ++z)
    for (int y = 0; y < ny; ++y)
      for (int x = 0; x < nx; ++x) values.push_back(float(f(x, y, z)));
  const int32_t dims[3] = {nx, ny, nz};
  unfurl_volume_create_options_t o;
  unfurl_volume_create_options_init(&o, sizeof o);
  o.voxel_size_um = voxelSize;
  unfurl_volume_t* v = nullptr;
  EXPECT_EQ(unfurl_volume_create(ctx, dims, values.data(), &o, &v), UNFURL_STATUS_OK) << unfurl_last_error(ctx);
  return Volume(v);
}

/// Flattens with `method` (default options otherwise).
inline UvMap flattenWith(const unfurl_mesh_t* mesh, int32_t method, const unfurl_context_t* ctx) {
  unfurl_flatten_options_t o;
  unfurl_flatten_options_init(&o, sizeof o);
  o.method = method;
  unfurl_uvmap_t* uv = nullptr;
  EXPECT_EQ(unfurl_flatten(mesh, &o, &uv), UNFURL_STATUS_OK) << unfurl_last_error(ctx);
  return UvMap(uv);
}

}  // namespace unfurl::capi_test
