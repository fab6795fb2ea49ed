#include "unfurl/segment/mesh.hpp"

#include <gtest/gtest.h>

#include "test_support.hpp"
#include "unfurl/core/error.hpp"

using namespace unfurl;
using namespace unfurl::segment;

TEST(Mesh, AreasOfAUnitGrid) {
  const Mesh grid = test::makeGrid(3, 2, 0.5);
  EXPECT_DOUBLE_EQ(totalArea(grid), 1.5);
  EXPECT_DOUBLE_EQ(faceArea(grid, 0), 0.125);
  const Vec3d n = faceNormalVector(grid, 0);
  EXPECT_DOUBLE_EQ(n.z, 0.25);  // counter-clockwise: +z, |n| = 2 × area
}

TEST(Mesh, ValidateNamesTheBadElement) {
  Mesh m = test::makeGrid(1, 1);
  EXPECT_NO_THROW(m.validate());
  m.faces[1][2] = 9;
  try {
    m.validate("x.obj");
    FAIL();
  } catch (const InvalidInputError& e) {
    EXPECT_STREQ(e.what(), "x.obj: face 1 references vertex 9, but there are 4 vertices");
  }
  m = test::makeGrid(1, 1);
  m.normals.resize(3);
  EXPECT_THROW(m.validate(), InvalidInputError);
  m.normals.clear();
  m.uvs.resize(5);
  EXPECT_THROW(m.validate(), InvalidInputError);
}
