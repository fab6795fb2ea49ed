#include "unfurl/texture/raster.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <thread>
#include <vector>

#include "test_support.hpp"

namespace unfurl::texture {
namespace {

using segment::Mesh;

/// A uv map whose bounding box is given (not recomputed), uv = (x, y) of the positions unless given.
flatten::UvMap mapOf(std::vector<Vec2d> uv, Vec2d min, Vec2d max) {
  flatten::UvMap map;
  map.uv = std::move(uv);
  map.min = min;
  map.max = max;
  return map;
}

std::vector<Vec2d> xyOf(const Mesh& mesh) {
  std::vector<Vec2d> uv;
  for (const Vec3d& p : mesh.positions) uv.push_back({p.x, p.y});
  return uv;
}

/// Every tile of the grid, rasterized in order; returns the tiles.
std::vector<TileGeometry> rasterizeAll(const UvRasterizer& raster) {
  std::vector<TileGeometry> tiles;
  for (int ty = 0; ty < raster.grid().tilesY(); ++ty) {
    for (int tx = 0; tx < raster.grid().tilesX(); ++tx) {
      tiles.emplace_back();
      raster.rasterizeTile(tx, ty, tiles.back());
    }
  }
  return tiles;
}

/// Face of image pixel (x, y) according to the tiles.
std::int32_t faceAt(const RasterGrid& grid, const std::vector<TileGeometry>& tiles, int x, int y) {
  const TileGeometry& t = tiles[static_cast<std::size_t>(y / grid.tileSize) * grid.tilesX() + x / grid.tileSize];
  return t.face[t.index(x - t.rect.x0, y - t.rect.y0)];
}

/// Faces whose uv triangle covers pixel (x, y) by the brute-force rule.
std::vector<std::int32_t> coveringFaces(const Mesh& mesh, const flatten::UvMap& map, const RasterGrid& grid, int x,
                                        int y) {
  std::vector<std::int32_t> faces;
  for (std::size_t f = 0; f < mesh.faceCount(); ++f) {
    const segment::Face& t = mesh.faces[f];
    if (coversPixelCentre(grid, map.uv[t[0]], map.uv[t[1]], map.uv[t[2]], x, y)) {
      faces.push_back(static_cast<std::int32_t>(f));
    }
  }
  return faces;
}

/// Checks that every pixel is covered by exactly one face (brute force) and that the rasterizer
/// found that face; returns the covered pixel count summed over the tiles.
std::size_t expectEveryPixelExactlyOnce(const Mesh& mesh, const flatten::UvMap& map, const RasterGrid& grid) {
  const UvRasterizer raster(mesh, map, grid);
  const std::vector<TileGeometry> tiles = rasterizeAll(raster);
  for (int y = 0; y < grid.height; ++y) {
    for (int x = 0; x < grid.width; ++x) {
      const std::vector<std::int32_t> faces = coveringFaces(mesh, map, grid, x, y);
      EXPECT_EQ(faces.size(), 1u) << "pixel (" << x << ", " << y << ")";
      if (faces.size() == 1) {
        EXPECT_EQ(faceAt(grid, tiles, x, y), faces[0]) << "pixel (" << x << ", " << y << ")";
      }
    }
  }
  std::size_t covered = 0;
  for (const TileGeometry& t : tiles) covered += t.coveredCount;
  return covered;
}

/// A triangulated square [0, n·h]² from a grid of vertex coordinates, diagonals chosen at random.
Mesh squareMesh(const std::vector<double>& xs, const std::vector<double>& ys, std::mt19937& rng) {
  Mesh mesh;
  const int nx = static_cast<int>(xs.size()), ny = static_cast<int>(ys.size());
  for (int j = 0; j < ny; ++j) {
    for (int i = 0; i < nx; ++i) mesh.positions.push_back({xs[i], ys[j], 0.0});
  }
  std::bernoulli_distribution flip(0.5);
  for (int j = 0; j + 1 < ny; ++j) {
    for (int i = 0; i + 1 < nx; ++i) {
      const auto v = [&](int a, int b) { return static_cast<std::uint32_t>((j + b) * nx + i + a); };
      if (flip(rng)) {
        mesh.faces.push_back({v(0, 0), v(1, 0), v(1, 1)});
        mesh.faces.push_back({v(0, 0), v(1, 1), v(0, 1)});
      } else {
        mesh.faces.push_back({v(0, 0), v(1, 0), v(0, 1)});
        mesh.faces.push_back({v(1, 0), v(1, 1), v(0, 1)});
      }
    }
  }
  return mesh;
}

/// The square [0, n]² on an n × n grid with every interior vertex moved at random by up to 0.3
/// (boundary vertices slide along their side), diagonals at random.
Mesh jitteredSquare(int n, std::uint32_t seed) {
  std::mt19937 rng(seed);
  std::vector<double> coords;
  for (int i = 0; i <= n; ++i) coords.push_back(i);
  Mesh mesh = squareMesh(coords, coords, rng);
  std::uniform_real_distribution<double> jitter(-0.3, 0.3);
  for (Vec3d& p : mesh.positions) {
    const bool onX = p.x == 0.0 || p.x == n, onY = p.y == 0.0 || p.y == n;
    if (!onX) p.x += jitter(rng);
    if (!onY) p.y += jitter(rng);
  }
  return mesh;
}

TEST(RasterGrid, FollowsTheImageConvention) {
  const flatten::UvMap map = mapOf({{1.0, 2.0}, {14.0, 7.0}}, {1.0, 2.0}, {14.0, 7.0});
  const RasterGrid grid = makeRasterGrid(map, 2.5, 16);
  EXPECT_EQ(grid.width, 33);   // ceil(13 · 2.5)
  EXPECT_EQ(grid.height, 13);  // ceil(5 · 2.5)
  EXPECT_EQ(grid.tilesX(), 3);
  EXPECT_EQ(grid.tilesY(), 1);
  const Vec2d c = grid.pixelCentre(0, 0);
  EXPECT_DOUBLE_EQ(c.x, 1.0 + 0.5 / 2.5);
  EXPECT_DOUBLE_EQ(c.y, 7.0 - 0.5 / 2.5);
  const PixelRect last = grid.tile(2, 0);
  EXPECT_EQ(last.x0, 32);
  EXPECT_EQ(last.y0, 0);
  EXPECT_EQ(last.width, 1);
  EXPECT_EQ(last.height, 13);
}

TEST(RasterGrid, RejectsBadScalesTileSizesAndHugeOrEmptyImages) {
  const flatten::UvMap map = mapOf({{0, 0}, {10, 5}}, {0, 0}, {10, 5});
  using test::errorOf;
  EXPECT_NE(errorOf([&] { makeRasterGrid(map, 0.0); }).find("scale"), std::string::npos);
  EXPECT_NE(errorOf([&] { makeRasterGrid(map, -1.0); }).find("scale"), std::string::npos);
  EXPECT_NE(errorOf([&] { makeRasterGrid(map, NAN); }).find("scale"), std::string::npos);
  EXPECT_NE(errorOf([&] { makeRasterGrid(map, INFINITY); }).find("scale"), std::string::npos);
  EXPECT_NE(errorOf([&] { makeRasterGrid(map, 1.0, 0); }).find("tile size"), std::string::npos);
  EXPECT_NE(errorOf([&] { makeRasterGrid(map, 1.0, -4); }).find("tile size"), std::string::npos);
  EXPECT_NE(errorOf([&] { makeRasterGrid(map, 1.0, kMaxTileSize + 1); }).find("tile size"), std::string::npos);
  EXPECT_NE(errorOf([&] { makeRasterGrid(map, 1e9); }).find("2147483647 pixels"), std::string::npos);
  EXPECT_NE(errorOf([&] {
              makeRasterGrid(mapOf({{0, 0}, {1e300, 1}}, {0, 0}, {1e300, 1}), 1e10);
            }).find("u extent"),
            std::string::npos);
  EXPECT_NE(errorOf([&] { makeRasterGrid(mapOf({}, {0, 0}, {1, 1})); }).find("no vertices"), std::string::npos);
  EXPECT_NE(errorOf([&] {
              makeRasterGrid(mapOf({{0, 0}, {0, 3}}, {0, 0}, {0, 3}));
            }).find("zero u extent"),
            std::string::npos);
  EXPECT_NE(errorOf([&] { makeRasterGrid(mapOf({{0, 0}}, {0, 0}, {NAN, 3})); }).find("not finite"), std::string::npos);

  RasterGrid grid = makeRasterGrid(map, 2.0, 8);
  EXPECT_NO_THROW(validateRasterGrid(grid));
  grid.width = 1000;
  EXPECT_NE(errorOf([&] { validateRasterGrid(grid); }).find("does not match"), std::string::npos);
  EXPECT_NE(errorOf([&] { makeRasterGrid(map, 2.0, 8).tile(3, 0); }).find("outside"), std::string::npos);
}

TEST(UvRasterizer, RejectsMismatchedUvsFarAwayUvsAndTilesOutsideTheGrid) {
  const Mesh mesh = test::makeGrid(2, 2);
  flatten::UvMap map = mapOf(xyOf(mesh), {0, 0}, {2, 2});
  const RasterGrid grid = makeRasterGrid(map, 4.0, 4);
  using test::errorOf;
  flatten::UvMap shortMap = map;
  shortMap.uv.pop_back();
  EXPECT_NE(
      errorOf([&] { static_cast<void>(UvRasterizer(mesh, shortMap, grid)); }).find("8 uvs for a mesh with 9 vertices"),
      std::string::npos);
  flatten::UvMap farMap = map;
  farMap.uv[4] = {1e30, 0.0};
  EXPECT_NE(errorOf([&] { static_cast<void>(UvRasterizer(mesh, farMap, grid)); }).find("vertex 4"), std::string::npos);
  farMap.uv[4] = {NAN, 0.0};
  EXPECT_NE(errorOf([&] { static_cast<void>(UvRasterizer(mesh, farMap, grid)); }).find("vertex 4"), std::string::npos);
  Mesh badMesh = mesh;
  badMesh.faces[0][1] = 99;
  EXPECT_NE(errorOf([&] { static_cast<void>(UvRasterizer(badMesh, map, grid)); }).find("references vertex 99"),
            std::string::npos);
  const UvRasterizer raster(mesh, map, grid);
  TileGeometry tile;
  EXPECT_NE(errorOf([&] { raster.rasterizeTile(2, 0, tile); }).find("outside"), std::string::npos);
  EXPECT_NE(errorOf([&] { raster.rasterizeTile(0, -1, tile); }).find("outside"), std::string::npos);
}

TEST(UvRasterizer, PlanarGridMapsEveryPixelToItsUvPointWithTheUpNormal) {
  const Mesh mesh = test::makeGrid(10, 4, 1.3);
  const flatten::UvMap map = mapOf(xyOf(mesh), {0, 0}, {13.0, 5.2});
  const RasterGrid grid = makeRasterGrid(map, 2.5, 16);  // 33 × 13 px, 3 × 1 tiles, the last 1 px wide
  const UvRasterizer raster(mesh, map, grid);
  TileGeometry tile;
  std::size_t covered = 0, inside = 0;
  for (int tx = 0; tx < grid.tilesX(); ++tx) {
    raster.rasterizeTile(tx, 0, tile);
    ASSERT_EQ(tile.face.size(), static_cast<std::size_t>(tile.rect.width) * tile.rect.height);
    ASSERT_EQ(tile.covered.size(), tile.face.size());
    covered += tile.coveredCount;
    for (int y = 0; y < tile.rect.height; ++y) {
      for (int x = 0; x < tile.rect.width; ++x) {
        const Vec2d c = grid.pixelCentre(tile.rect.x0 + x, tile.rect.y0 + y);
        const std::size_t i = tile.index(x, y);
        ASSERT_EQ(tile.covered[i], tile.face[i] >= 0 ? 1 : 0);  // the coverage flag is the face's
        const bool strictlyInside = c.x > 0.0 && c.x < 13.0 && c.y > 0.0 && c.y < 5.2;
        const bool outside = c.x > 13.0 || c.y < 0.0;
        if (strictlyInside) ++inside;
        if (outside) {
          EXPECT_EQ(tile.face[i], -1);
          continue;
        }
        if (!strictlyInside) continue;  // exactly on the boundary: either
        ASSERT_GE(tile.face[i], 0) << x << " " << y;
        EXPECT_NEAR(tile.point[i].x, c.x, 1e-9);
        EXPECT_NEAR(tile.point[i].y, c.y, 1e-9);
        EXPECT_NEAR(tile.point[i].z, 0.0, 1e-12);
        EXPECT_EQ(tile.normal[i], (Vec3d{0, 0, 1}));
        const auto& b = tile.barycentric[i];
        EXPECT_NEAR(b[0] + b[1] + b[2], 1.0, 1e-12);
        for (double w : b) {
          EXPECT_GE(w, -1e-9);
          EXPECT_LE(w, 1.0 + 1e-9);
        }
        const segment::Face& t = mesh.faces[static_cast<std::size_t>(tile.face[i])];
        const Vec3d p = mesh.positions[t[0]] * b[0] + mesh.positions[t[1]] * b[1] + mesh.positions[t[2]] * b[2];
        EXPECT_NEAR(p.x, c.x, 1e-9);
        EXPECT_NEAR(p.y, c.y, 1e-9);
      }
    }
  }
  EXPECT_EQ(tile.rect.width, 1);  // the last tile is clipped at the image edge
  EXPECT_GE(covered, inside);
  EXPECT_GT(inside, 350u);
}

TEST(UvRasterizer, JitteredSquareCoversEveryPixelExactlyOnce) {
  const int n = 10;
  const Mesh mesh = jitteredSquare(n, 7);
  const flatten::UvMap map = mapOf(xyOf(mesh), {0, 0}, {10, 10});
  for (std::size_t f = 0; f < mesh.faceCount(); ++f) ASSERT_GT(flatten::signedUvArea(mesh, map.uv, f), 0.0);
  // 3.2 px per unit: 32 × 32 px, every centre strictly inside the square.
  const RasterGrid grid = makeRasterGrid(map, 3.2, 8);
  const std::size_t covered = expectEveryPixelExactlyOnce(mesh, map, grid);
  EXPECT_EQ(covered, 32u * 32u);
}

TEST(UvRasterizer, CentresOnSharedEdgesAndVerticesAreHitOnce) {
  // Vertices at half-integers with scale 1: pixel centres (x + 0.5, v = 8 − y − 0.5) fall on the
  // vertices, on horizontal, vertical and diagonal edges (the diagonals of the 2-wide cells pass
  // through a centre at their midpoint).
  const std::vector<double> coords = {0.0, 1.5, 2.5, 4.5, 6.5, 7.5, 8.0};
  for (std::uint32_t seed = 1; seed <= 4; ++seed) {
    std::mt19937 rng(seed);
    const Mesh mesh = squareMesh(coords, coords, rng);
    const flatten::UvMap map = mapOf(xyOf(mesh), {0, 0}, {8, 8});
    const RasterGrid grid = makeRasterGrid(map, 1.0, 3);
    const std::size_t covered = expectEveryPixelExactlyOnce(mesh, map, grid);
    EXPECT_EQ(covered, 64u);
  }
  // A fan of 8 triangles around a vertex on a pixel centre, with edges in all 8 directions.
  Mesh fan;
  fan.positions = {{4.5, 4.5, 0}, {8, 4.5, 0}, {8, 8, 0},   {4.5, 8, 0}, {1, 8, 0},
                   {1, 4.5, 0},   {1, 1, 0},   {4.5, 1, 0}, {8, 1, 0}};
  for (std::uint32_t k = 0; k < 8; ++k) fan.faces.push_back({0, 1 + k, 1 + (k + 1) % 8});
  const flatten::UvMap map = mapOf(xyOf(fan), {1, 1}, {8, 8});
  const RasterGrid grid = makeRasterGrid(map, 1.0, 4);  // centres at 1.5 ... 7.5: all inside
  EXPECT_EQ(expectEveryPixelExactlyOnce(fan, map, grid), 49u);
}

TEST(UvRasterizer, DegenerateUvTrianglesCoverNothingAndFlippedOnesCoverTheirPixels) {
  Mesh mesh;
  mesh.positions = {{0, 0, 0}, {6, 0, 0}, {0, 6, 0}, {3, 3, 0}};
  mesh.faces = {{0, 1, 2}, {0, 3, 1}};
  flatten::UvMap map = mapOf(xyOf(mesh), {0, 0}, {6, 6});
  map.uv[3] = {3.0, 0.0};  // vertex 3 on the edge 0–1: face 1 has zero uv area
  const RasterGrid grid = makeRasterGrid(map, 1.0, 4);
  const UvRasterizer raster(mesh, map, grid);
  const std::vector<TileGeometry> tiles = rasterizeAll(raster);
  std::size_t covered = 0;
  for (int y = 0; y < grid.height; ++y) {
    for (int x = 0; x < grid.width; ++x) {
      EXPECT_FALSE(coversPixelCentre(grid, map.uv[0], map.uv[3], map.uv[1], x, y));
      EXPECT_NE(faceAt(grid, tiles, x, y), 1);
      covered += faceAt(grid, tiles, x, y) == 0;
    }
  }
  EXPECT_EQ(covered, 15u);  // centres (i + 0.5, j + 0.5) with i + j < 5; the 6 on the hypotenuse lie
  // on an edge that the tie rule gives to the other side (pixel-space direction (6, 6))

  // The same triangle with clockwise uv covers the same pixels, barycentrics in its own order.
  Mesh flipped = mesh;
  flipped.faces = {{0, 2, 1}};
  const UvRasterizer flippedRaster(flipped, map, grid);
  const std::vector<TileGeometry> flippedTiles = rasterizeAll(flippedRaster);
  for (std::size_t t = 0; t < tiles.size(); ++t) {
    for (std::size_t i = 0; i < tiles[t].face.size(); ++i) {
      const bool hit = tiles[t].face[i] == 0;
      ASSERT_EQ(flippedTiles[t].face[i] == 0, hit);
      if (!hit) continue;
      EXPECT_NEAR(flippedTiles[t].barycentric[i][0], tiles[t].barycentric[i][0], 1e-12);
      EXPECT_NEAR(flippedTiles[t].barycentric[i][1], tiles[t].barycentric[i][2], 1e-12);
      EXPECT_NEAR(flippedTiles[t].barycentric[i][2], tiles[t].barycentric[i][1], 1e-12);
      EXPECT_NEAR(norm(flippedTiles[t].point[i] - tiles[t].point[i]), 0.0, 1e-12);
      EXPECT_EQ(flippedTiles[t].normal[i], (Vec3d{0, 0, -1}));  // its 3D orientation, not its uv's
    }
  }
}

TEST(UvRasterizer, DevelopedCylinderGivesPointsOnTheCylinderAndRadialNormals) {
  const double r = 5.0, angle = 1.0, height = 4.0;
  const int nu = 2000, nv = 2;
  Mesh mesh = test::makeCylinderPatch(nu, nv, r, angle, height);
  std::vector<Vec2d> uv;
  for (int j = 0; j <= nv; ++j) {
    for (int i = 0; i <= nu; ++i) uv.push_back({r * angle * i / nu, height * j / nv});
  }
  const flatten::UvMap map = mapOf(uv, {0, 0}, {r * angle, height});
  const RasterGrid grid = makeRasterGrid(map, 8.0, 16);  // 40 × 32 px
  const auto inward = [&](Vec3d p) { return normalized(Vec3d{-p.x, 0.0, r - p.z}); };

  const auto check = [&](const Mesh& m, const RasterOptions& options, bool expectFlat) {
    const UvRasterizer raster(m, map, grid, options);
    std::size_t covered = 0;
    for (const TileGeometry& tile : rasterizeAll(raster)) {
      covered += tile.coveredCount;
      for (std::size_t i = 0; i < tile.face.size(); ++i) {
        if (tile.face[i] < 0) continue;
        const Vec3d p = tile.point[i], n = tile.normal[i];
        EXPECT_LT(std::abs(std::hypot(p.x, p.z - r) - r), 1e-6);
        const int x = tile.rect.x0 + static_cast<int>(i % tile.rect.width);
        const int y = tile.rect.y0 + static_cast<int>(i / tile.rect.width);
        const Vec2d c = grid.pixelCentre(x, y);
        const Vec3d analytic{r * std::sin(c.x / r), c.y, r * (1.0 - std::cos(c.x / r))};
        EXPECT_LT(norm(p - analytic), 1e-6);
        EXPECT_NEAR(norm(n), 1.0, 1e-12);
        EXPECT_NEAR(n.y, 0.0, 1e-12);
        EXPECT_GT(dot(n, inward(p)), 1.0 - 1e-6);
        if (expectFlat) {
          EXPECT_EQ(n, normalized(segment::faceNormalVector(m, static_cast<std::size_t>(tile.face[i]))));
        }
      }
    }
    EXPECT_EQ(covered, 40u * 32u);
  };
  check(mesh, {}, true);  // no vertex normals: the face normal
  for (const Vec3d& p : mesh.positions) mesh.normals.push_back(inward(p));
  check(mesh, {}, false);  // interpolated vertex normals
  RasterOptions flat;
  flat.flatNormals = true;
  check(mesh, flat, true);
}

TEST(UvRasterizer, OneAndTwoThreadsGiveIdenticalTilesInAnyOrder) {
  const Mesh mesh = jitteredSquare(24, 11);
  const flatten::UvMap map = mapOf(xyOf(mesh), {0, 0}, {24, 24});
  const RasterGrid grid = makeRasterGrid(map, 3.7, 16);  // 89 × 89 px, 6 × 6 tiles
  const UvRasterizer raster(mesh, map, grid);
  const std::vector<TileGeometry> sequential = rasterizeAll(raster);
  const int tileCount = grid.tilesX() * grid.tilesY();

  // Two threads, each with one reused TileGeometry, taking tiles backwards and interleaved.
  std::vector<TileGeometry> parallel(static_cast<std::size_t>(tileCount));
  const auto worker = [&](int first) {
    TileGeometry scratch;
    for (int t = tileCount - 1 - first; t >= 0; t -= 2) {
      raster.rasterizeTile(t % grid.tilesX(), t / grid.tilesX(), scratch);
      parallel[static_cast<std::size_t>(t)] = scratch;
    }
  };
  std::thread a(worker, 0), b(worker, 1);
  a.join();
  b.join();
  for (int t = 0; t < tileCount; ++t) {
    const TileGeometry &s = sequential[t], &p = parallel[t];
    EXPECT_EQ(s.rect.x0, p.rect.x0);
    EXPECT_EQ(s.rect.width, p.rect.width);
    EXPECT_EQ(s.coveredCount, p.coveredCount);
    EXPECT_EQ(s.face, p.face) << "tile " << t;
    EXPECT_EQ(s.barycentric, p.barycentric) << "tile " << t;
    EXPECT_EQ(s.point, p.point) << "tile " << t;
    EXPECT_EQ(s.normal, p.normal) << "tile " << t;
  }
  std::size_t covered = 0;
  for (const TileGeometry& t : sequential) covered += t.coveredCount;
  EXPECT_EQ(covered, 89u * 89u);
}

TEST(UvRasterizer, LargeFacesAndSmallFacesMixInTheBucketGrid) {
  // Two triangles spanning a 300 × 300 px image (tiles of 8 px: far more blocks than faces, so the
  // faces go to the list every tile checks) plus nothing else: every pixel still hit exactly once.
  Mesh mesh;
  mesh.positions = {{0, 0, 0}, {300, 0, 0}, {300, 300, 0}, {0, 300, 0}};
  mesh.faces = {{0, 1, 2}, {0, 2, 3}};
  const flatten::UvMap map = mapOf(xyOf(mesh), {0, 0}, {300, 300});
  const RasterGrid grid = makeRasterGrid(map, 1.0, 8);
  const UvRasterizer raster(mesh, map, grid);
  std::size_t covered = 0, diagonal = 0;
  for (const TileGeometry& tile : rasterizeAll(raster)) {
    covered += tile.coveredCount;
    for (int y = 0; y < tile.rect.height; ++y) {
      for (int x = 0; x < tile.rect.width; ++x) {
        const int gx = tile.rect.x0 + x, gy = tile.rect.y0 + y;
        const std::int32_t f = tile.face[tile.index(x, y)];
        // Pixel (gx, gy) has centre (gx + 0.5, 299.5 − gy): above the diagonal u = v is face 1.
        const double u = gx + 0.5, v = 299.5 - gy;
        if (u > v) {
          EXPECT_EQ(f, 0);
        } else if (u < v) {
          EXPECT_EQ(f, 1);
        }
        if (u == v) ++diagonal;
      }
    }
  }
  EXPECT_EQ(covered, 300u * 300u);
  EXPECT_EQ(diagonal, 300u);  // centres on the shared diagonal (gx + gy = 299), each hit once
}

}  // namespace
}  // namespace unfurl::texture
