// C API meshes: arrays in and out, load / save, diagnostics, cleanup and normals into new meshes,
// and the readers' errors with their status and message.

#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "capi_test_support.hpp"
#include "unfurl/segment/io.hpp"

namespace unfurl::capi_test {
namespace {

TEST(CApiMesh, CreatesAMeshFromArraysAndLendsThemBack) {
  const Context ctx = makeContext(1);
  const std::vector<double> positions = {0, 0, 0, 2, 0, 0, 2, 3, 0, 0, 3, 1};
  const std::vector<std::uint32_t> faces = {0, 1, 2, 0, 2, 3};
  const std::vector<double> uvs = {0, 0, 1, 0, 1, 1, 0, 1};
  unfurl_mesh_t* raw = nullptr;
  ASSERT_EQ(unfurl_mesh_create(ctx.get(), 4, positions.data(), 2, faces.data(), uvs.data(), &raw), UNFURL_STATUS_OK)
      << unfurl_last_error(ctx.get());
  const Mesh mesh(raw);
  size_t v = 0, f = 0;
  ASSERT_EQ(unfurl_mesh_get_counts(mesh.get(), &v, &f), UNFURL_STATUS_OK);
  EXPECT_EQ(v, 4u);
  EXPECT_EQ(f, 2u);
  const double* p = nullptr;
  const uint32_t* fp = nullptr;
  const double* uv = nullptr;
  const double* n = reinterpret_cast<const double*>(&v);
  ASSERT_EQ(unfurl_mesh_get_positions(mesh.get(), &p), UNFURL_STATUS_OK);
  ASSERT_EQ(unfurl_mesh_get_faces(mesh.get(), &fp), UNFURL_STATUS_OK);
  ASSERT_EQ(unfurl_mesh_get_uvs(mesh.get(), &uv), UNFURL_STATUS_OK);
  ASSERT_EQ(unfurl_mesh_get_normals(mesh.get(), &n), UNFURL_STATUS_OK);
  EXPECT_EQ(std::vector<double>(p, p + 12), positions);
  EXPECT_EQ(std::vector<std::uint32_t>(fp, fp + 6), faces);
  EXPECT_EQ(std::vector<double>(uv, uv + 8), uvs);
  EXPECT_EQ(n, nullptr);  // no normals
}

TEST(CApiMesh, ABadFaceIndexIsInvalidInputWithTheCoresMessage) {
  const Context ctx = makeContext(1);
  const std::vector<double> positions = {0, 0, 0, 1, 0, 0, 0, 1, 0};
  const std::vector<std::uint32_t> faces = {0, 1, 2, 0, 2, 10};
  unfurl_mesh_t* mesh = nullptr;
  expectFailure(
      outcome(ctx.get(),
              [&] { return unfurl_mesh_create(ctx.get(), 3, positions.data(), 2, faces.data(), nullptr, &mesh); }),
      UNFURL_STATUS_INVALID_INPUT, {"unfurl_mesh_create", "face 1", "10"});
  EXPECT_EQ(mesh, nullptr);
}

TEST(CApiMesh, LoadsAnObjAndSavesAPlyThatReadsBackTheSame) {
  test::TempDir dir;
  test::writeFile(dir / "quad.obj", "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0.5\nf 1 2 3 4\n");
  const Context ctx = makeContext(1);
  unfurl_mesh_t* raw = nullptr;
  ASSERT_EQ(unfurl_mesh_load(ctx.get(), (dir / "quad.obj").c_str(), nullptr, &raw), UNFURL_STATUS_OK)
      << unfurl_last_error(ctx.get());
  const Mesh quad(raw);
  size_t v = 0, f = 0;
  unfurl_mesh_get_counts(quad.get(), &v, &f);
  EXPECT_EQ(v, 4u);
  EXPECT_EQ(f, 2u);  // the polygon fan-triangulated
  ASSERT_EQ(unfurl_mesh_save(quad.get(), (dir / "quad.ply").c_str()), UNFURL_STATUS_OK) << unfurl_last_error(ctx.get());
  unfurl_mesh_load_options_t o;
  unfurl_mesh_load_options_init(&o, sizeof o);
  o.format = UNFURL_MESH_FORMAT_PLY;
  raw = nullptr;
  ASSERT_EQ(unfurl_mesh_load(ctx.get(), (dir / "quad.ply").c_str(), &o, &raw), UNFURL_STATUS_OK)
      << unfurl_last_error(ctx.get());
  const Mesh back(raw);
  const double *a = nullptr, *b = nullptr;
  unfurl_mesh_get_positions(quad.get(), &a);
  unfurl_mesh_get_positions(back.get(), &b);
  EXPECT_EQ(std::vector<double>(a, a + 12), std::vector<double>(b, b + 12));
}

TEST(CApiMesh, ReadErrorsKeepTheirStatusAndNameTheFile) {
  test::TempDir dir;
  test::writeFile(dir / "bad.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 7\n");
  const Context ctx = makeContext(1);
  unfurl_mesh_t* mesh = nullptr;
  const std::string bad = (dir / "bad.obj").string(), missing = (dir / "missing.obj").string();
  const Outcome o = outcome(ctx.get(), [&] { return unfurl_mesh_load(ctx.get(), bad.c_str(), nullptr, &mesh); });
  expectFailure(o, UNFURL_STATUS_INVALID_INPUT, {bad, "line 4"});
  // Word for word what the C++ core says.
  EXPECT_EQ(o.message, test::errorOf([&] { segment::readMesh(bad); }));
  expectFailure(outcome(ctx.get(), [&] { return unfurl_mesh_load(ctx.get(), missing.c_str(), nullptr, &mesh); }),
                UNFURL_STATUS_IO, {missing});
  EXPECT_EQ(mesh, nullptr);
}

TEST(CApiMesh, DiagnosesADiskAndAClosedSurface) {
  const Context ctx = makeContext(1);
  const Mesh grid = apiMesh(ctx.get(), test::makeGrid(4, 3, 0.5));
  unfurl_mesh_diagnostics_t d;
  d.struct_size = sizeof d;
  ASSERT_EQ(unfurl_mesh_diagnose(grid.get(), &d), UNFURL_STATUS_OK);
  EXPECT_EQ(d.verdict, UNFURL_VERDICT_DISK);
  EXPECT_STREQ(unfurl_verdict_string(d.verdict), "disk");
  EXPECT_EQ(d.vertices, 20u);
  EXPECT_EQ(d.faces, 24u);
  EXPECT_EQ(d.boundary_loops, 1u);
  EXPECT_EQ(d.longest_boundary_loop, 14u);
  EXPECT_EQ(d.euler_characteristic, 1);
  EXPECT_EQ(d.genus, 0);
  EXPECT_DOUBLE_EQ(d.area, 2.0 * 1.5);
  EXPECT_EQ(d.bbox_max[0], 2.0);
  EXPECT_EQ(d.bbox_max[1], 1.5);
  const Mesh tetra = apiMesh(ctx.get(), test::makeTetrahedron());
  ASSERT_EQ(unfurl_mesh_diagnose(tetra.get(), &d), UNFURL_STATUS_OK);
  EXPECT_EQ(d.verdict, UNFURL_VERDICT_CLOSED);
  EXPECT_EQ(d.boundary_loops, 0u);
  EXPECT_EQ(d.euler_characteristic, 2);
  EXPECT_STREQ(unfurl_verdict_string(99), "unknown");
}

TEST(CApiMesh, CleanupWeldsDuplicatesIntoANewMeshAndLeavesTheInputAlone) {
  const Context ctx = makeContext(1);
  // Two triangles sharing an edge whose two vertices are stored twice.
  const std::vector<double> positions = {0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 0, 0, 1, 1, 0, 0, 1, 0};
  const std::vector<std::uint32_t> faces = {0, 1, 2, 3, 4, 5};
  unfurl_mesh_t* raw = nullptr;
  ASSERT_EQ(unfurl_mesh_create(ctx.get(), 6, positions.data(), 2, faces.data(), nullptr, &raw), UNFURL_STATUS_OK);
  const Mesh soup(raw);
  unfurl_cleanup_report_t report;
  report.struct_size = sizeof report;
  raw = nullptr;
  ASSERT_EQ(unfurl_mesh_clean(soup.get(), nullptr, &report, &raw), UNFURL_STATUS_OK) << unfurl_last_error(ctx.get());
  const Mesh clean(raw);
  EXPECT_EQ(report.welded_vertices, 2u);
  EXPECT_EQ(report.dropped_unreferenced_vertices, 2u);
  size_t before = 0, after = 0;
  unfurl_mesh_get_counts(soup.get(), &before, nullptr);
  unfurl_mesh_get_counts(clean.get(), &after, nullptr);
  EXPECT_EQ(before, 6u);
  EXPECT_EQ(after, 4u);
  unfurl_mesh_diagnostics_t d;
  d.struct_size = sizeof d;
  unfurl_mesh_diagnose(clean.get(), &d);
  EXPECT_EQ(d.verdict, UNFURL_VERDICT_DISK);
}

TEST(CApiMesh, NormalsOfAPlaneFacingUpArePlusZ) {
  const Context ctx = makeContext(2);
  const Mesh grid = apiMesh(ctx.get(), test::makeGrid(5, 5));
  unfurl_mesh_t* raw = nullptr;
  ASSERT_EQ(unfurl_mesh_compute_normals(grid.get(), nullptr, &raw), UNFURL_STATUS_OK) << unfurl_last_error(ctx.get());
  const Mesh withNormals(raw);
  const double* n = nullptr;
  ASSERT_EQ(unfurl_mesh_get_normals(withNormals.get(), &n), UNFURL_STATUS_OK);
  ASSERT_NE(n, nullptr);
  for (int v = 0; v < 36; ++v) {
    EXPECT_DOUBLE_EQ(n[3 * v], 0.0);
    EXPECT_DOUBLE_EQ(n[3 * v + 1], 0.0);
    EXPECT_DOUBLE_EQ(n[3 * v + 2], 1.0);
  }
  const double* none = nullptr;
  ASSERT_EQ(unfurl_mesh_get_normals(grid.get(), &none), UNFURL_STATUS_OK);
  EXPECT_EQ(none, nullptr);
  unfurl_normal_options_t o;
  unfurl_normal_options_init(&o, sizeof o);
  o.weighting = 3;
  expectFailure(outcome(ctx.get(), [&] { return unfurl_mesh_compute_normals(grid.get(), &o, &raw); }),
                UNFURL_STATUS_INVALID_ARGUMENT, {"weighting is 3"});
}

}  // namespace
}  // namespace unfurl::capi_test
