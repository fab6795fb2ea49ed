// C API flattening: every method on a plane (an isometry: known answers), the flattening info,
// metrics and per-face arrays through a size query, uv maps from given uvs, saving, topology errors;
// the orientation options give the uvs and faces the library's orientUvMap gives (the CLI's path).

#include "unfurl/flatten/flatten.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <vector>

#include "capi_test_support.hpp"
#include "unfurl/flatten/uv_map.hpp"

namespace unfurl::capi_test {
namespace {

TEST(CApiFlatten, EveryMethodFlattensAPlaneWithoutDistortion) {
  const Context ctx = makeContext(2);
  const Mesh plane = apiMesh(ctx.get(), test::makeGrid(8, 5, 1.0));  // 8 × 5 voxels
  for (int32_t method :
       {UNFURL_FLATTEN_ABF, UNFURL_FLATTEN_ABFPP, UNFURL_FLATTEN_LSCM, UNFURL_FLATTEN_MM, UNFURL_FLATTEN_ISOMETRIC}) {
    SCOPED_TRACE(unfurl_flatten_method_string(method));
    const UvMap uv = flattenWith(plane.get(), method, ctx.get());
    ASSERT_NE(uv, nullptr);
    unfurl_flatten_info_t info;
    info.struct_size = sizeof info;
    ASSERT_EQ(unfurl_uvmap_get_info(uv.get(), &info), UNFURL_STATUS_OK);
    EXPECT_EQ(info.method, method);
    EXPECT_EQ(info.used_method, method);
    EXPECT_EQ(info.fell_back, 0);
    EXPECT_STREQ(info.fallback_reason, "");
    EXPECT_EQ(info.components, 1u);
    EXPECT_EQ(info.uv_min[0], 0.0);
    EXPECT_EQ(info.uv_min[1], 0.0);
    const double tolerance = method == UNFURL_FLATTEN_MM ? 1e-2 : 1e-6;
    EXPECT_NEAR(info.uv_max[0], 8.0, 8.0 * tolerance);  // main axis horizontal
    EXPECT_NEAR(info.uv_max[1], 5.0, 5.0 * tolerance);
    unfurl_metrics_t m;
    m.struct_size = sizeof m;
    ASSERT_EQ(unfurl_uvmap_compute_metrics(uv.get(), &m), UNFURL_STATUS_OK);
    EXPECT_NEAR(m.l2, 1.0, tolerance);
    EXPECT_NEAR(m.linf, 1.0, method == UNFURL_FLATTEN_MM ? 5e-2 : 1e-6);
    EXPECT_EQ(m.flips, 0u);
    EXPECT_EQ(m.degenerate, 0u);
    size_t count = 0;
    const double* uvs = nullptr;
    ASSERT_EQ(unfurl_uvmap_get_uvs(uv.get(), &uvs, &count), UNFURL_STATUS_OK);
    EXPECT_EQ(count, 54u);
  }
  EXPECT_STREQ(unfurl_flatten_method_string(99), "unknown");
}

TEST(CApiFlatten, PerFaceMetricsComeThroughASizeQueryAndAgreeWithTheTotals) {
  const Context ctx = makeContext(2);
  const segment::Mesh cap = test::makeSphericalCap(10, 20.0, 8.0);
  const Mesh mesh = apiMesh(ctx.get(), cap);
  const UvMap uv = flattenWith(mesh.get(), UNFURL_FLATTEN_LSCM, ctx.get());
  size_t count = 0;
  ASSERT_EQ(unfurl_uvmap_get_face_metric(uv.get(), UNFURL_FACE_L2, nullptr, 0, &count), UNFURL_STATUS_OK);
  EXPECT_EQ(count, cap.faceCount());
  std::vector<double> small(count - 1, -1.0);
  size_t needed = 0;
  expectFailure(
      outcome(
          ctx.get(),
          [&] { return unfurl_uvmap_get_face_metric(uv.get(), UNFURL_FACE_L2, small.data(), small.size(), &needed); }),
      UNFURL_STATUS_BUFFER_TOO_SMALL, {"199 doubles", "200 faces"});
  EXPECT_EQ(needed, count);
  EXPECT_EQ(small, std::vector<double>(count - 1, -1.0));
  std::vector<double> faceL2(count);
  ASSERT_EQ(unfurl_uvmap_get_face_metric(uv.get(), UNFURL_FACE_L2, faceL2.data(), faceL2.size(), &count),
            UNFURL_STATUS_OK);
  unfurl_metrics_t m;
  m.struct_size = sizeof m;
  ASSERT_EQ(unfurl_uvmap_compute_metrics(uv.get(), &m), UNFURL_STATUS_OK);
  EXPECT_GT(m.l2, 1.0);  // a cap is not developable
  // L2(M) = sqrt(Σ A3 L2(T)² / Σ A3) (METRICS.md).
  double sum = 0.0, area = 0.0;
  for (std::size_t f = 0; f < count; ++f) {
    const double a = segment::faceArea(cap, f);
    sum += a * faceL2[f] * faceL2[f];
    area += a;
  }
  EXPECT_NEAR(std::sqrt(sum / area), m.l2, 1e-12);
  std::vector<double> ratio(count);
  ASSERT_EQ(unfurl_uvmap_get_face_metric(uv.get(), UNFURL_FACE_AREA_RATIO, ratio.data(), ratio.size(), &count),
            UNFURL_STATUS_OK);
  for (double r : ratio) EXPECT_GT(r, 0.0);
  expectFailure(outcome(ctx.get(),
                        [&] { return unfurl_uvmap_get_face_metric(uv.get(), 17, ratio.data(), ratio.size(), &count); }),
                UNFURL_STATUS_INVALID_ARGUMENT, {"which is 17"});
}

TEST(CApiFlatten, AClosedMeshIsATopologyErrorWithTheCoresMessage) {
  const Context ctx = makeContext(1);
  const Mesh tetra = apiMesh(ctx.get(), test::makeTetrahedron());
  unfurl_uvmap_t* uv = nullptr;
  expectFailure(outcome(ctx.get(), [&] { return unfurl_flatten(tetra.get(), nullptr, &uv); }), UNFURL_STATUS_TOPOLOGY,
                {"cannot flatten", "closed"});
  EXPECT_EQ(uv, nullptr);
}

TEST(CApiFlatten, AUvMapFromGivenUvsMeasuresThemAsTheyAre) {
  const Context ctx = makeContext(1);
  const segment::Mesh grid = test::makeGrid(4, 4, 2.0);
  const Mesh mesh = apiMesh(ctx.get(), grid);
  std::vector<double> uvs;
  for (const Vec3d& p : grid.positions) uvs.insert(uvs.end(), {p.x + 3.0, p.y - 1.0});
  unfurl_uvmap_t* raw = nullptr;
  ASSERT_EQ(unfurl_uvmap_create(mesh.get(), uvs.data(), &raw), UNFURL_STATUS_OK) << unfurl_last_error(ctx.get());
  const UvMap uv(raw);
  unfurl_flatten_info_t info;
  info.struct_size = sizeof info;
  ASSERT_EQ(unfurl_uvmap_get_info(uv.get(), &info), UNFURL_STATUS_OK);
  EXPECT_EQ(info.method, -1);
  EXPECT_EQ(info.uv_min[0], 3.0);
  EXPECT_EQ(info.uv_min[1], -1.0);
  EXPECT_EQ(info.uv_max[0], 11.0);
  EXPECT_EQ(info.uv_max[1], 7.0);
  unfurl_metrics_t m;
  m.struct_size = sizeof m;
  ASSERT_EQ(unfurl_uvmap_compute_metrics(uv.get(), &m), UNFURL_STATUS_OK);
  EXPECT_DOUBLE_EQ(m.l2, 1.0);
  EXPECT_DOUBLE_EQ(m.scale, 1.0);
  uvs[5] = NAN;
  raw = nullptr;
  expectFailure(outcome(ctx.get(), [&] { return unfurl_uvmap_create(mesh.get(), uvs.data(), &raw); }),
                UNFURL_STATUS_INVALID_INPUT, {"vertex 2", "not finite"});
}

TEST(CApiFlatten, SavesTheFlattenedMeshWithItsSidecarAndLendsTheMesh) {
  test::TempDir dir;
  const Context ctx = makeContext(1);
  const Mesh mesh = apiMesh(ctx.get(), test::makeCylinderPatch(10, 4, 10.0, 1.5, 6.0));
  const UvMap uv = flattenWith(mesh.get(), UNFURL_FLATTEN_ABFPP, ctx.get());
  const std::string path = (dir / "flat.obj").string();
  ASSERT_EQ(unfurl_uvmap_save(uv.get(), path.c_str()), UNFURL_STATUS_OK) << unfurl_last_error(ctx.get());
  const std::string sidecar = test::readFile(path + ".json");
  EXPECT_NE(sidecar.find("\"used_method\": \"abfpp\""), std::string::npos) << sidecar;
  unfurl_mesh_t* raw = nullptr;
  ASSERT_EQ(unfurl_uvmap_get_mesh(uv.get(), &raw), UNFURL_STATUS_OK);
  const Mesh flattened(raw);
  raw = nullptr;
  ASSERT_EQ(unfurl_mesh_load(ctx.get(), path.c_str(), nullptr, &raw), UNFURL_STATUS_OK) << unfurl_last_error(ctx.get());
  const Mesh back(raw);
  size_t a = 0, b = 0, fa = 0, fb = 0;
  unfurl_mesh_get_counts(flattened.get(), &a, &fa);
  unfurl_mesh_get_counts(back.get(), &b, &fb);
  EXPECT_EQ(a, b);
  EXPECT_EQ(fa, fb);
  const double* vt = nullptr;
  ASSERT_EQ(unfurl_mesh_get_uvs(back.get(), &vt), UNFURL_STATUS_OK);
  EXPECT_NE(vt, nullptr);  // the OBJ has vt
}

// unfurl_flatten orients as `unfurl flatten` does: for each option the uvs and the faces are those
// of flatten() then orientUvMap() (the library path the CLI takes), and the info says what ran.
TEST(CApiFlatten, OrientsTheMapAsTheCliDoesWithTheSameDefaults) {
  const Context ctx = makeContext(1);
  // A cylinder patch standing along z, tilted so that every axis changes over it.
  segment::Mesh patch = test::makeCylinderPatch(12, 6, 10.0, 1.5, 8.0);
  for (Vec3d& p : patch.positions) p = {p.x + 0.3 * p.z, p.y, p.z + 0.2 * p.x};
  const Mesh mesh = apiMesh(ctx.get(), patch);
  struct Case {
    int32_t up, flip, flipNormals, lookAlong;
  };
  const Case defaults{UNFURL_UP_NEG_Z, UNFURL_FLIP_NONE, 0, 1};
  std::vector<Case> cases;
  for (int32_t up = UNFURL_UP_NONE; up <= UNFURL_UP_NEG_Z; ++up) cases.push_back({up, UNFURL_FLIP_NONE, 0, 1});
  cases.push_back({UNFURL_UP_NEG_Z, UNFURL_FLIP_HORIZONTAL, 0, 1});
  cases.push_back({UNFURL_UP_NEG_Z, UNFURL_FLIP_VERTICAL, 0, 1});
  cases.push_back({UNFURL_UP_NEG_Z, UNFURL_FLIP_NONE, 1, 1});
  cases.push_back({UNFURL_UP_POS_Z, UNFURL_FLIP_HORIZONTAL, 1, 0});
  for (const Case& c : cases) {
    SCOPED_TRACE("up " + std::to_string(c.up) + " flip " + std::to_string(c.flip) + " flip_normals " +
                 std::to_string(c.flipNormals) + " look_along " + std::to_string(c.lookAlong));
    unfurl_flatten_options_t o;
    unfurl_flatten_options_init(&o, sizeof o);
    EXPECT_EQ(o.up_axis, defaults.up);
    EXPECT_EQ(o.flip, defaults.flip);
    EXPECT_EQ(o.flip_normals, defaults.flipNormals);
    EXPECT_EQ(o.look_along_normals, defaults.lookAlong);
    o.up_axis = c.up, o.flip = c.flip, o.flip_normals = c.flipNormals, o.look_along_normals = c.lookAlong;
    unfurl_uvmap_t* raw = nullptr;
    ASSERT_EQ(unfurl_flatten(mesh.get(), &o, &raw), UNFURL_STATUS_OK) << unfurl_last_error(ctx.get());
    const UvMap uv(raw);

    segment::Mesh expectedMesh = patch;
    flatten::UvMap expected = flatten::flatten(patch).map;
    flatten::OrientOptions orient;
    orient.up = flatten::UpAxis(c.up);
    orient.flip = flatten::ImageFlip(c.flip);
    orient.flipNormals = c.flipNormals != 0;
    orient.lookAlongNormal = c.lookAlong != 0;
    const flatten::OrientResult r = flatten::orientUvMap(expectedMesh, expected, orient);

    const double* uvs = nullptr;
    size_t count = 0;
    ASSERT_EQ(unfurl_uvmap_get_uvs(uv.get(), &uvs, &count), UNFURL_STATUS_OK);
    ASSERT_EQ(count, expected.uv.size());
    for (size_t i = 0; i < count; ++i) {
      ASSERT_NEAR(uvs[2 * i], expected.uv[i].x, 1e-9) << i;
      ASSERT_NEAR(uvs[2 * i + 1], expected.uv[i].y, 1e-9) << i;
    }
    unfurl_mesh_t* m = nullptr;
    ASSERT_EQ(unfurl_uvmap_get_mesh(uv.get(), &m), UNFURL_STATUS_OK);
    const Mesh flattened(m);
    const uint32_t* faces = nullptr;
    ASSERT_EQ(unfurl_mesh_get_faces(flattened.get(), &faces), UNFURL_STATUS_OK);
    for (size_t f = 0; f < expectedMesh.faceCount(); ++f) {
      for (int k = 0; k < 3; ++k) ASSERT_EQ(faces[3 * f + k], expectedMesh.faces[f][k]) << f;
    }
    unfurl_flatten_info_t info;
    info.struct_size = sizeof info;
    ASSERT_EQ(unfurl_uvmap_get_info(uv.get(), &info), UNFURL_STATUS_OK);
    EXPECT_EQ(info.up_applied, r.upApplied ? 1 : 0);
    EXPECT_EQ(info.up_applied, c.up == UNFURL_UP_NONE ? 0 : 1);
    EXPECT_EQ(info.mirrored, r.mirrored ? 1 : 0);
    EXPECT_DOUBLE_EQ(info.orientation_rotation, r.rotation);
    unfurl_metrics_t metrics;
    metrics.struct_size = sizeof metrics;
    ASSERT_EQ(unfurl_uvmap_compute_metrics(uv.get(), &metrics), UNFURL_STATUS_OK);
    EXPECT_EQ(metrics.flips, 0u);  // a mirror reverses the faces: still counter-clockwise
  }
  // The sidecar records the orientation under the CLI's keys; bad values are refused by name.
  test::TempDir dir;
  const UvMap uv = flattenWith(mesh.get(), UNFURL_FLATTEN_ABFPP, ctx.get());
  const std::string path = (dir / "flat.obj").string();
  ASSERT_EQ(unfurl_uvmap_save(uv.get(), path.c_str()), UNFURL_STATUS_OK) << unfurl_last_error(ctx.get());
  const std::string sidecar = test::readFile(path + ".json");
  for (const char* key : {"\"orientation\"", "\"up\": \"-z\"", "\"flip\": \"none\"", "\"mirrored\""}) {
    EXPECT_NE(sidecar.find(key), std::string::npos) << key << " not in " << sidecar;
  }
  unfurl_flatten_options_t bad;
  unfurl_flatten_options_init(&bad, sizeof bad);
  bad.up_axis = 7;
  unfurl_uvmap_t* raw = nullptr;
  expectFailure(outcome(ctx.get(), [&] { return unfurl_flatten(mesh.get(), &bad, &raw); }),
                UNFURL_STATUS_INVALID_ARGUMENT, {"up_axis 7"});
  unfurl_flatten_options_init(&bad, sizeof bad);
  bad.flip = -1;
  expectFailure(outcome(ctx.get(), [&] { return unfurl_flatten(mesh.get(), &bad, &raw); }),
                UNFURL_STATUS_INVALID_ARGUMENT, {"flip -1"});
}

}  // namespace
}  // namespace unfurl::capi_test
