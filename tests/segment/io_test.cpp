#include "unfurl/segment/io.hpp"

#include <gtest/gtest.h>

#include "test_support.hpp"
#include "unfurl/core/error.hpp"

using namespace unfurl;
using namespace unfurl::segment;

TEST(MeshIo, FormatFollowsTheExtensionCaseInsensitively) {
  EXPECT_EQ(formatFromPath("a.OBJ"), MeshFormat::Obj);
  EXPECT_EQ(formatFromPath("dir/b.ply"), MeshFormat::Ply);
  EXPECT_EQ(formatFromPath("c.Off"), MeshFormat::Off);
  EXPECT_EQ(formatFromPath("d.stl"), MeshFormat::Stl);
  test::TempDir dir;
  EXPECT_EQ(formatFromPath(dir.path()), MeshFormat::Tifxyz);
  EXPECT_STREQ(formatName(MeshFormat::Tifxyz), "tifxyz");
}

TEST(MeshIo, UnknownExtensionIsInvalidInputMissingFileIsIo) {
  test::TempDir dir;
  test::writeFile(dir / "m.xyz", "1 2 3\n");
  EXPECT_THROW(formatFromPath(dir / "m.xyz"), InvalidInputError);
  EXPECT_THROW(readMesh(dir / "missing.vtk"), IoError);
  EXPECT_THROW(readMesh(dir / "missing.obj"), IoError);
}

TEST(MeshIo, WriteMeshAndReadMeshRoundTripEveryFormat) {
  test::TempDir dir;
  const Mesh grid = test::makeGrid(5, 4, 0.25);
  for (const char* name : {"g.obj", "g.ply", "g.off", "g.stl"}) {
    SCOPED_TRACE(name);
    writeMesh(dir / name, grid);
    const ReadResult r = readMesh(dir / name);
    EXPECT_EQ(r.format, formatFromPath(dir / name));
    ASSERT_EQ(r.mesh.vertexCount(), grid.vertexCount());
    ASSERT_EQ(r.mesh.faceCount(), grid.faceCount());
    // STL renumbers vertices (first use); compare faces by their corner positions.
    for (std::size_t f = 0; f < grid.faceCount(); ++f) {
      for (int c = 0; c < 3; ++c) EXPECT_EQ(r.mesh.positions[r.mesh.faces[f][c]], grid.positions[grid.faces[f][c]]);
    }
  }
}
