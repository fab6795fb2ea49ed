// Diagnostics on the real meshes of ../shared/data, against the table in its README.md.

#include <gtest/gtest.h>

#include <cctype>
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "test_support.hpp"
#include "unfurl/segment/cleanup.hpp"
#include "unfurl/segment/diagnostics.hpp"
#include "unfurl/segment/io.hpp"

namespace unfurl::segment {
namespace {

struct TableRow {
  const char* file;
  std::size_t vertices;
  std::size_t faces;  ///< as in the table: polygons as stored in the file
  /// Triangles after the readers' fan triangulation: equal to `faces` except for the two quad
  /// meshes (gc_moebius.obj, igl_halftunnel.off: 2 triangles per quad). χ is unchanged by it.
  std::size_t triangles;
  std::size_t components;
  std::size_t boundaryLoops;
  std::size_t longestLoop;  ///< 0 where the table says "-"
  std::int64_t chi;
  std::size_t nonManifoldEdges;
  std::size_t nonManifoldVertices;
  std::size_t inconsistentEdges;
  bool disk;
};

// Copied from ../shared/data/README.md (V, F, cc, bl (longest), chi, nmE, nmV, inc, disk).
const TableRow kTable[] = {
    {"meshes/disk/cgal_blob.off", 138, 270, 270, 1, 1, 4, 1, 0, 0, 0, true},
    {"meshes/disk/cgal_cylinder_locally_refined.off", 8285, 16442, 16442, 1, 1, 126, 1, 0, 0, 0, true},
    {"meshes/disk/cgal_lion-head.off", 8356, 16674, 16674, 1, 1, 36, 1, 0, 0, 0, true},
    {"meshes/disk/cgal_mesh_with_border.off", 548, 1014, 1014, 1, 1, 80, 1, 0, 0, 0, true},
    {"meshes/disk/cgal_mushroom.off", 2337, 4608, 4608, 1, 1, 64, 1, 0, 0, 0, true},
    {"meshes/disk/cgal_nefertiti.off", 299, 562, 562, 1, 1, 34, 1, 0, 0, 0, true},
    {"meshes/disk/cgal_open_cube.off", 8, 10, 10, 1, 1, 4, 1, 0, 0, 0, true},
    {"meshes/disk/cgal_patch-01.off", 735, 1396, 1396, 1, 1, 72, 1, 0, 0, 0, true},
    {"meshes/disk/cgal_plane.off", 841, 1600, 1600, 1, 1, 80, 1, 0, 0, 0, true},
    {"meshes/disk/cgal_poly2x_2+y_2-0.062500.off", 1089, 2048, 2048, 1, 1, 128, 1, 0, 0, 0, true},
    {"meshes/disk/cgal_three_peaks.off", 1907, 3671, 3671, 1, 1, 141, 1, 0, 0, 0, true},
    {"meshes/disk/gc_cat_head.obj", 131, 248, 248, 1, 1, 12, 1, 0, 0, 0, true},
    {"meshes/disk/gc_lego.ply", 1649, 3072, 3072, 1, 1, 224, 1, 0, 0, 0, true},
    {"meshes/disk/gmsh_terrain_stl_data.stl", 1813, 3498, 3498, 1, 1, 126, 1, 0, 0, 0, true},
    {"meshes/disk/igl_bump-domain.obj", 4172, 8058, 8058, 1, 1, 284, 1, 0, 0, 0, true},
    {"meshes/disk/igl_camel_b.obj", 2032, 3576, 3576, 1, 1, 486, 1, 0, 0, 0, true},
    {"meshes/disk/igl_circle.obj", 5201, 10240, 10240, 1, 1, 160, 1, 0, 0, 0, true},
    {"meshes/disk/igl_grid.off", 145, 256, 256, 1, 1, 32, 1, 0, 0, 0, true},
    {"meshes/disk/igl_inspired_mesh.obj", 2244, 4288, 4288, 1, 1, 198, 1, 0, 0, 0, true},
    {"meshes/disk/igl_lilium.obj", 3389, 6590, 6590, 1, 1, 186, 1, 0, 0, 0, true},
    {"meshes/disk/igl_snail.obj", 871, 1653, 1653, 1, 1, 87, 1, 0, 0, 0, true},
    {"meshes/disk/pmp_hemisphere.off", 1861, 3600, 3600, 1, 1, 120, 1, 0, 0, 0, true},
    {"meshes/negative/cgal_ChineseDragon-10kv.off", 10000, 19994, 19994, 1, 2, 3, 0, 0, 0, 0, false},
    {"meshes/negative/cgal_bear.off", 13826, 27648, 27648, 1, 0, 0, 2, 0, 0, 0, false},
    {"meshes/negative/cgal_elephant-with-holes.off", 2798, 4463, 4463, 1, 106, 78, -110, 0, 0, 0, false},
    {"meshes/negative/cgal_head.off", 1487, 2918, 2918, 1, 3, 38, -1, 0, 0, 0, false},
    {"meshes/negative/cgal_lion.off", 7529, 14859, 14859, 1, 5, 115, -3, 0, 0, 0, false},
    {"meshes/negative/cgal_mask_cone.off", 1230, 2332, 2332, 2, 2, 90, 2, 0, 0, 0, false},
    {"meshes/negative/cgal_oblong-shuffled.off", 424, 840, 840, 1, 1, 6, 1, 0, 0, 623, true},
    {"meshes/negative/cgal_pig.stl", 8642, 16848, 16848, 1, 5, 1008, -430, 0, 421, 0, false},
    {"meshes/negative/cgal_polygon_mesh.off", 16344, 32245, 32245, 1, 14, 432, -23, 0, 2, 0, false},
    {"meshes/negative/cgal_triangular_hole.off", 6, 6, 6, 1, 2, 3, 0, 0, 0, 0, false},
    {"meshes/negative/gc_fan3.obj", 5, 3, 3, 1, 1, 6, 1, 1, 2, 0, false},
    {"meshes/negative/gc_moebius.obj", 280, 224, 448, 1, 1, 112, 0, 0, 0, 4, false},
    {"meshes/negative/gc_triple_vierbein.obj", 75, 108, 108, 1, 1, 60, 1, 20, 21, 3, false},
    {"meshes/negative/gmsh_aneurysm_data.stl", 10204, 20294, 20294, 1, 3, 42, -1, 0, 0, 0, false},
    {"meshes/negative/igl_beetle.off", 19887, 38656, 38656, 1, 11, 512, -9, 0, 0, 0, false},
    {"meshes/negative/igl_halftunnel.off", 831, 784, 1568, 1, 3, 48, -1, 0, 0, 0, false},
};

// gtest prints parameters in test listings: name the file instead of dumping the struct's bytes.
void PrintTo(const TableRow& row, std::ostream* os) { *os << row.file; }

class SharedData : public ::testing::TestWithParam<TableRow> {};

TEST_P(SharedData, DiagnosticsMatchTheDataTable) {
  UNFURL_REQUIRE_SHARED_DATA(dir);
  const TableRow& row = GetParam();
  const ReadResult read = readMesh(dir / row.file);
  const MeshDiagnostics d = diagnose(read.mesh);
  EXPECT_EQ(d.vertices, row.vertices);
  EXPECT_EQ(d.faces, row.triangles);
  EXPECT_EQ(read.sourceFaces, row.faces);  // the table's F: polygons as stored
  EXPECT_EQ(d.components, row.components);
  EXPECT_EQ(d.boundaryLoops, row.boundaryLoops);
  EXPECT_EQ(d.boundaryLoopLengths.size(), row.boundaryLoops);
  EXPECT_EQ(d.boundaryLoopLengths.empty() ? 0 : d.boundaryLoopLengths.front(), row.longestLoop);
  EXPECT_EQ(d.eulerCharacteristic, row.chi);
  EXPECT_EQ(d.nonManifoldEdges, row.nonManifoldEdges);
  EXPECT_EQ(d.nonManifoldVertices, row.nonManifoldVertices);
  EXPECT_EQ(d.inconsistentEdges, row.inconsistentEdges);
  EXPECT_EQ(d.verdict == Verdict::Disk, row.disk) << "verdict " << verdictName(d.verdict);
  if (row.disk) {
    EXPECT_EQ(d.genus, 0);
    EXPECT_TRUE(d.orientable);
  }
  EXPECT_EQ(d.unreferencedVertices, 0u);
  EXPECT_EQ(d.nonfiniteVertices, 0u);
  EXPECT_FALSE(d.bbox.empty());
  EXPECT_GT(d.area, 0.0);
}

std::string rowName(const ::testing::TestParamInfo<TableRow>& info) {
  std::string name = info.param.file;
  name = name.substr(name.find_last_of('/') + 1);
  for (char& c : name) {
    if (!std::isalnum(static_cast<unsigned char>(c))) c = '_';
  }
  return name;
}

INSTANTIATE_TEST_SUITE_P(Table, SharedData, ::testing::ValuesIn(kTable), rowName);

TEST(SharedDataVerdicts, NamedNegativeMeshesGetTheirVerdicts) {
  UNFURL_REQUIRE_SHARED_DATA(dir);
  const auto verdictOf = [&dir](const char* file) { return diagnose(readMesh(dir / file).mesh).verdict; };
  EXPECT_EQ(verdictOf("meshes/negative/cgal_bear.off"), Verdict::Closed);
  EXPECT_EQ(verdictOf("meshes/negative/cgal_mask_cone.off"), Verdict::SeveralComponents);
  EXPECT_EQ(verdictOf("meshes/negative/cgal_pig.stl"), Verdict::NonManifold);
  EXPECT_EQ(verdictOf("meshes/negative/cgal_head.off"), Verdict::DiskWithHoles);
  EXPECT_EQ(verdictOf("meshes/negative/cgal_elephant-with-holes.off"), Verdict::HigherGenus);
  const MeshDiagnostics moebius = diagnose(readMesh(dir / "meshes/negative/gc_moebius.obj").mesh);
  EXPECT_FALSE(moebius.orientable);
  EXPECT_EQ(moebius.genus, 1);  // one cross-cap
  EXPECT_EQ(moebius.verdict, Verdict::HigherGenus);
}

TEST(SharedDataCleanup, OrientsTheShuffledOblongToItsMajority) {
  UNFURL_REQUIRE_SHARED_DATA(dir);
  const Mesh stored = readMesh(dir / "meshes/negative/cgal_oblong-shuffled.off").mesh;
  Mesh mesh = stored;
  CleanupOptions orientOnly;
  orientOnly.weldVertices = false;
  const CleanupReport report = cleanup(mesh, orientOnly);
  EXPECT_GT(report.flippedFaces, 0u);
  EXPECT_LE(2 * report.flippedFaces, mesh.faceCount());  // the stored majority is kept
  EXPECT_EQ(report.nonOrientableComponents, 0u);
  EXPECT_EQ(mesh.faceCount(), stored.faceCount());
  const MeshDiagnostics d = diagnose(mesh);
  EXPECT_EQ(d.inconsistentEdges, 0u);
  EXPECT_EQ(d.verdict, Verdict::Disk);

  // Its one boundary loop of 6 edges is a slit between two pairs of coincident vertices:
  // welding closes it.
  Mesh welded = stored;
  const CleanupReport weldReport = cleanup(welded);
  EXPECT_EQ(weldReport.weldedVertices, 2u);
  const MeshDiagnostics closed = diagnose(welded);
  EXPECT_EQ(closed.inconsistentEdges, 0u);
  EXPECT_EQ(closed.verdict, Verdict::Closed);
  EXPECT_EQ(closed.eulerCharacteristic, 2);
}

}  // namespace
}  // namespace unfurl::segment
