// The internal Tutte embeddings: a disk map without flips, and the local untangling pass.
#include "untangle.hpp"

#include <gtest/gtest.h>

#include "test_support.hpp"
#include "unfurl/flatten/metrics.hpp"
#include "unfurl/flatten/uv_map.hpp"

namespace unfurl::flatten {
namespace {

std::size_t folds(const segment::Mesh& mesh, const std::vector<Vec2d>& uv) {
  std::size_t n = 0;
  for (std::size_t f = 0; f < mesh.faceCount(); ++f) n += !(signedUvArea(mesh, uv, f) > 0.0);
  return n;
}

TEST(Tutte, DiskEmbeddingHasNoFlipsAndTheMeshArea) {
  const segment::Mesh mesh = test::makeSphericalCap(12, 5.0, 3.0);
  const std::vector<Vec2d> uv = detail::tutteDisk(mesh);
  EXPECT_EQ(folds(mesh, uv), 0u);
  double area = 0.0;
  for (std::size_t f = 0; f < mesh.faceCount(); ++f) area += signedUvArea(mesh, uv, f);
  // The boundary polygon is inscribed in the circle of the mesh's area: slightly less.
  EXPECT_NEAR(area / segment::totalArea(mesh), 1.0, 0.02);
}

TEST(Tutte, UntangleUnfoldsAnInteriorFoldAndKeepsTheRestInPlace) {
  const segment::Mesh grid = test::makeGrid(10, 10);
  std::vector<Vec2d> uv(grid.positions.size());
  for (std::size_t v = 0; v < uv.size(); ++v) uv[v] = {grid.positions[v].x, grid.positions[v].y};
  const std::vector<Vec2d> straight = uv;
  uv[5 * 11 + 5] += Vec2d{2.5, 0.3};  // pushed across its neighbours: its fan folds
  ASSERT_GT(folds(grid, uv), 0u);
  const detail::UntangleReport r = detail::untangle(grid, uv, 2, 6);
  EXPECT_GT(r.flippedBefore, 0u);
  EXPECT_EQ(r.flippedAfter, 0u);
  EXPECT_EQ(folds(grid, uv), 0u);
  EXPECT_GE(r.rounds, 1);
  // A uniform grid is its own Tutte embedding: the fold is undone exactly, far vertices untouched.
  for (std::size_t v = 0; v < uv.size(); ++v) {
    EXPECT_NEAR(uv[v].x, straight[v].x, 1e-9) << v;
    EXPECT_NEAR(uv[v].y, straight[v].y, 1e-9) << v;
  }
  EXPECT_EQ(uv[0].x, straight[0].x);
}

TEST(Tutte, UntangleLeavesAFoldFreeMapAlone) {
  const segment::Mesh grid = test::makeGrid(4, 4);
  std::vector<Vec2d> uv(grid.positions.size());
  for (std::size_t v = 0; v < uv.size(); ++v) uv[v] = {grid.positions[v].x * 1.3, grid.positions[v].y};
  const std::vector<Vec2d> before = uv;
  const detail::UntangleReport r = detail::untangle(grid, uv, 2, 6);
  EXPECT_EQ(r.rounds, 0);
  EXPECT_EQ(r.flippedBefore, 0u);
  EXPECT_EQ(uv, before);
}

}  // namespace
}  // namespace unfurl::flatten
