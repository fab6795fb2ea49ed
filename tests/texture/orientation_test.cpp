// Orientation of the rendered image (README, "Orientation"): an 'F' drawn as ink into a small
// volume, on a plane and on a cylinder patch, flattened, oriented with every --up / --flip /
// --flip-normals combination and rendered through the library. Each image must read as predicted:
// the side of the sheet it shows, which way is up, and the mirror, checked from the pixels alone
// (where the glyph's stem and top bar land) and from the pixels' 3D points.
#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <string>
#include <vector>

#include "test_support.hpp"
#include "unfurl/flatten/flatten.hpp"
#include "unfurl/flatten/uv_map.hpp"
#include "unfurl/segment/normals.hpp"
#include "unfurl/texture/render.hpp"
#include "unfurl/volume/volume.hpp"

namespace unfurl::texture {
namespace {

using flatten::ImageFlip;
using flatten::UpAxis;

// The glyph in text coordinates: c to the right (along +x), r down the page (along +z, i.e. the
// first line at the lowest slice, as in the scanner data of issue 16). 10 × 14 cells: a stem on
// the left, a full bar on top and a shorter bar in the middle — its ink centroid lies left of and
// above the centre of its bounding box, and no rotation or mirror keeps both.
constexpr double kGlyphW = 10.0, kGlyphH = 14.0;
bool glyphF(double c, double r) {
  if (c < 0.0 || r < 0.0 || c >= kGlyphW || r >= kGlyphH) return false;
  return c < 2.5 || r < 2.5 || (r >= 6.0 && r < 8.5 && c < 7.0);
}

// A grid mesh (u, v) ∈ [0, U] × [0, V] at step 1 mapped through `place`; counter-clockwise in (u, v).
segment::Mesh gridMesh(int nu, int nv, const std::function<Vec3d(double, double)>& place) {
  segment::Mesh mesh = test::makeGrid(nu, nv, 1.0);
  for (Vec3d& p : mesh.positions) p = place(p.x, p.y);
  return mesh;
}

// A volume of nx × ny × nz voxels, 1 where ink(x, y, z), else 0.
volume::Volume inkVolume(int nx, int ny, int nz, const std::function<bool(double, double, double)>& ink) {
  volume::VolumeBuilder builder(nx, ny, {});
  std::vector<float> slice(std::size_t(nx) * std::size_t(ny));
  for (int z = 0; z < nz; ++z) {
    for (int y = 0; y < ny; ++y) {
      for (int x = 0; x < nx; ++x)
        slice[std::size_t(y) * std::size_t(nx) + std::size_t(x)] = ink(x, y, z) ? 1.0f : 0.0f;
    }
    builder.addSlice(z, slice.data());
  }
  return builder.finish();
}

// The scene: a sheet whose text reads along +x with its first line at the lowest z, seen right
// from `readable` (the unit vector towards a viewer who reads it unmirrored).
struct Scene {
  segment::Mesh mesh;
  volume::Volume volume;
  Vec3d readable;
};

// The plane y = 20, the glyph at x ∈ [11, 21), z ∈ [9, 23); the grid's u runs along +x and v along
// +z (as a Volume Cartographer trace of such a page does), so the winding normal is −y.
Scene planeScene() {
  Scene s;
  s.mesh = gridMesh(24, 26, [](double u, double v) { return Vec3d{4.0 + u, 20.0, 3.0 + v}; });
  s.volume = inkVolume(
      32, 40, 32, [](double x, double y, double z) { return std::abs(y - 20.0) <= 1.0 && glyphF(x - 11.0, z - 9.0); });
  // Text right = +x, text up = −z: the viewer is on right × up = x × (−z) = +y.
  s.readable = {0.0, 1.0, 0.0};
  return s;
}

// A cylinder patch about the axis x = 24, y = 4 (along z), radius 28, facing +y: arc length s
// along +x at the front, the glyph on the ink shell |r − R| ≤ 1.
constexpr double kR = 28.0, kCx = 24.0, kCy = 4.0;
Scene cylinderScene(const std::function<bool(double r)>& shell) {
  Scene s;
  s.mesh = gridMesh(26, 26, [](double u, double v) {
    const double theta = (u - 13.0) / kR;
    return Vec3d{kCx + kR * std::sin(theta), kCy + kR * std::cos(theta), 3.0 + v};
  });
  s.volume = inkVolume(48, 40, 32, [shell](double x, double y, double z) {
    const double r = std::hypot(x - kCx, y - kCy), arc = kR * std::atan2(x - kCx, y - kCy);
    return shell(r) && glyphF(arc + 5.0, z - 9.0);
  });
  s.readable = {0.0, 1.0, 0.0};  // at the patch's centre, as for the plane
  return s;
}

// The rendered image with, per pixel, its 3D point.
struct Image {
  int width = 0, height = 0;
  std::vector<float> value;
  std::vector<Vec3d> point;
  std::vector<std::uint8_t> covered;
};

Image render(const Scene& scene, segment::Mesh& mesh, const flatten::UvMap& map, int direction = 0) {
  RenderOptions o;
  o.radius = 2.0;
  o.direction = direction;
  o.tileSize = 64;
  Image img;
  const RasterGrid grid = makeRasterGrid(map, 1.0, o.tileSize);
  img.width = grid.width;
  img.height = grid.height;
  img.value.assign(std::size_t(img.width) * std::size_t(img.height), 0.0f);
  img.point.assign(img.value.size(), Vec3d{});
  img.covered.assign(img.value.size(), 0);
  renderTiles(scene.volume, mesh, map, o, [&](const RenderedTile& t) {
    for (int y = 0; y < t.rect.height; ++y) {
      for (int x = 0; x < t.rect.width; ++x) {
        const std::size_t i = std::size_t(t.rect.y0 + y) * std::size_t(img.width) + std::size_t(t.rect.x0 + x);
        const std::size_t k = t.geometry->index(x, y);
        img.value[i] = t.values[k];
        img.point[i] = t.geometry->point[k];
        img.covered[i] = t.geometry->covered[k];
      }
    }
  });
  return img;
}

// Mean 3D step of one pixel to the right and one pixel up, over covered neighbours.
void measuredFrame(const Image& img, Vec3d& right, Vec3d& up) {
  right = up = Vec3d{};
  for (int y = 1; y < img.height; ++y) {
    for (int x = 0; x + 1 < img.width; ++x) {
      const std::size_t i = std::size_t(y) * std::size_t(img.width) + std::size_t(x);
      const std::size_t r = i + 1, u = i - std::size_t(img.width);
      if (img.covered[i] && img.covered[r]) right += img.point[r] - img.point[i];
      if (img.covered[i] && img.covered[u]) up += img.point[u] - img.point[i];
    }
  }
  right = normalized(right);
  up = normalized(up);
}

// The ink centroid relative to the centre of the ink's bounding box, in image axes (x right, y up).
Vec2d glyphOffset(const Image& img) {
  double minX = 1e9, maxX = -1e9, minY = 1e9, maxY = -1e9, sx = 0.0, sy = 0.0, n = 0.0;
  for (int y = 0; y < img.height; ++y) {
    for (int x = 0; x < img.width; ++x) {
      if (!(img.value[std::size_t(y) * std::size_t(img.width) + std::size_t(x)] > 0.5f)) continue;
      minX = std::min(minX, double(x));
      maxX = std::max(maxX, double(x));
      minY = std::min(minY, double(y));
      maxY = std::max(maxY, double(y));
      sx += x;
      sy += y;
      n += 1.0;
    }
  }
  if (n == 0.0) return {0.0, 0.0};
  return {sx / n - 0.5 * (minX + maxX), 0.5 * (minY + maxY) - sy / n};
}

int signOf(double v) { return v > 0.0 ? 1 : v < 0.0 ? -1 : 0; }

const UpAxis kUps[] = {UpAxis::None, UpAxis::PosX, UpAxis::NegX, UpAxis::PosY,
                       UpAxis::NegY, UpAxis::PosZ, UpAxis::NegZ};
const ImageFlip kFlips[] = {ImageFlip::None, ImageFlip::Horizontal, ImageFlip::Vertical};

// Every combination on one scene: the predicted frame (toward the viewer: −normal, or +normal with
// --flip-normals; up: the axis; right = up × toward; then the flip) against the pixels.
void checkEveryCombination(const Scene& scene, const Vec3d& windingNormal) {
  flatten::FlattenOptions fo;
  fo.method = flatten::Method::Lscm;
  const flatten::FlattenResult flat = flatten::flatten(scene.mesh, fo);
  for (const UpAxis up : kUps) {
    for (const ImageFlip flip : kFlips) {
      for (const bool flipNormals : {false, true}) {
        const std::string name = std::string("--up ") + flatten::upAxisName(up) + " --flip " +
                                 flatten::imageFlipName(flip) + (flipNormals ? " --flip-normals" : "");
        SCOPED_TRACE(name);
        segment::Mesh mesh = scene.mesh;
        if (!flat.orientedFaces.empty()) mesh.faces = flat.orientedFaces;
        flatten::UvMap map = flat.map;
        flatten::OrientOptions o;
        o.up = up;
        o.flip = flip;
        o.flipNormals = flipNormals;
        const flatten::OrientResult r = flatten::orientUvMap(mesh, map, o);
        // The uv map stays counter-clockwise over the (possibly reversed) faces.
        for (std::size_t f = 0; f < mesh.faceCount(); ++f) ASSERT_GT(flatten::signedUvArea(mesh, map.uv, f), 0.0);
        const Image img = render(scene, mesh, map);
        Vec3d right, upDir;
        measuredFrame(img, right, upDir);
        const Vec3d toward = flipNormals ? windingNormal : -windingNormal;
        const double mirror = (flip == ImageFlip::None) ? 1.0 : -1.0;
        // Handedness: right × up points to the viewer, unless the image was flipped.
        EXPECT_GT(mirror * dot(cross(right, upDir), toward), 0.9);
        const bool alongSheet = up != UpAxis::None && std::abs(dot(flatten::upVector(up), toward)) < 0.5;
        EXPECT_EQ(r.upApplied, alongSheet);
        if (!alongSheet) continue;
        Vec3d wantUp = flatten::upVector(up);
        Vec3d wantRight = cross(wantUp, toward);
        if (flip == ImageFlip::Horizontal) wantRight = -wantRight;
        if (flip == ImageFlip::Vertical) wantUp = -wantUp;
        EXPECT_GT(dot(upDir, wantUp), 0.95);
        EXPECT_GT(dot(right, wantRight), 0.95);
        // The glyph from the pixels alone: its centroid lies towards text-left (−x) and text-up (−z).
        const Vec3d centroidWay{-1.0, 0.0, -1.0};
        const Vec2d offset = glyphOffset(img);
        EXPECT_EQ(signOf(offset.x), signOf(dot(centroidWay, wantRight)));
        EXPECT_EQ(signOf(offset.y), signOf(dot(centroidWay, wantUp)));
      }
    }
  }
}

// The winding normal of the face nearest the middle of the sheet.
Vec3d windingNormalAtCentre(const segment::Mesh& mesh) {
  Vec3d mean{};
  for (const Vec3d& p : mesh.positions) mean += p;
  mean = mean / double(mesh.vertexCount());
  std::size_t best = 0;
  double bestDistance = 1e300;
  for (std::size_t i = 0; i < mesh.faceCount(); ++i) {
    const segment::Face& g = mesh.faces[i];
    const Vec3d c = (mesh.positions[g[0]] + mesh.positions[g[1]] + mesh.positions[g[2]]) / 3.0 - mean;
    const double d = c.x * c.x + c.z * c.z;  // across the patch, ignoring its depth
    if (d < bestDistance) bestDistance = d, best = i;
  }
  const segment::Face& f = mesh.faces[best];
  return normalized(cross(mesh.positions[f[1]] - mesh.positions[f[0]], mesh.positions[f[2]] - mesh.positions[f[0]]));
}

TEST(Orientation, DefaultReadsUprightWhenTheFirstLineIsAtTheLowestSlice) {
  // Issue 16's scanner data: text along +x, first line at the lowest slice, traced with u along +x
  // and v along +z. The old rule (+z up, seen from the side the normals point to) gave a vertical
  // mirror; the default (−z up, seen looking along the normals) reads upright and unmirrored.
  const Scene scene = planeScene();
  segment::Mesh mesh = scene.mesh;
  EXPECT_GT(dot(windingNormalAtCentre(mesh), Vec3d{0.0, -1.0, 0.0}), 0.99);
  flatten::FlattenOptions fo;
  fo.method = flatten::Method::Lscm;
  flatten::FlattenResult flat = flatten::flatten(mesh, fo);
  if (!flat.orientedFaces.empty()) mesh.faces = flat.orientedFaces;
  const flatten::OrientResult r = flatten::orientUvMap(mesh, flat.map);
  EXPECT_TRUE(r.upApplied);
  EXPECT_TRUE(r.mirrored);
  const Image img = render(scene, mesh, flat.map);
  const Vec2d offset = glyphOffset(img);
  EXPECT_LT(offset.x, 0.0);  // the stem on the left: not mirrored left-right
  EXPECT_GT(offset.y, 0.0);  // the top bar on top: not upside down
  Vec3d right, up;
  measuredFrame(img, right, up);
  EXPECT_GT(dot(cross(right, up), scene.readable), 0.99);  // seen from the readable side

  // The old rule, for the record: +z up and seen from the normals' side is the vertical mirror.
  segment::Mesh oldMesh = scene.mesh;
  flatten::FlattenResult old = flatten::flatten(oldMesh, fo);
  flatten::OrientOptions legacy;
  legacy.up = UpAxis::PosZ;
  legacy.lookAlongNormal = false;
  flatten::orientUvMap(oldMesh, old.map, legacy);
  const Vec2d mirrored = glyphOffset(render(scene, oldMesh, old.map));
  EXPECT_LT(mirrored.x, 0.0);
  EXPECT_LT(mirrored.y, 0.0);
}

TEST(Orientation, PlaneReadsAsPredictedUnderEveryUpFlipAndFlipNormals) {
  const Scene scene = planeScene();
  checkEveryCombination(scene, windingNormalAtCentre(scene.mesh));
}

TEST(Orientation, CylinderPatchReadsAsPredictedUnderEveryUpFlipAndFlipNormals) {
  const Scene scene = cylinderScene([](double r) { return std::abs(r - kR) <= 1.0; });
  checkEveryCombination(scene, windingNormalAtCentre(scene.mesh));
}

TEST(Orientation, OutwardAndInwardNormalsShowTheOuterAndInnerFaces) {
  // Ink only outside the sheet (1 to 3 voxels beyond its radius); sampling along +normal only.
  const Scene scene = cylinderScene([](double r) { return r >= kR + 1.0 && r <= kR + 3.0; });
  const segment::AxisEstimate axis = segment::estimateScrollAxis([&] {
    segment::Mesh m = scene.mesh;
    segment::computeVertexNormals(m);
    return m;
  }());
  EXPECT_TRUE(axis.reliable);
  EXPECT_GT(std::abs(axis.axis.direction.z), 0.99);
  EXPECT_NEAR(axis.axis.point.x, kCx, 0.5);
  EXPECT_NEAR(axis.axis.point.y, kCy, 0.5);
  flatten::FlattenOptions fo;
  fo.method = flatten::Method::Lscm;
  const flatten::FlattenResult flat = flatten::flatten(scene.mesh, fo);
  double inkSeen[2] = {0.0, 0.0};
  for (const bool outward : {true, false}) {
    segment::Mesh mesh = scene.mesh;
    if (!flat.orientedFaces.empty()) mesh.faces = flat.orientedFaces;
    segment::computeVertexNormals(mesh);
    const double fraction = segment::outwardFraction(mesh, axis.axis);
    flatten::UvMap map = flat.map;
    flatten::OrientOptions o;
    o.flipNormals = (fraction >= 0.5) != outward;  // what --orient-normals does
    flatten::orientUvMap(mesh, map, o);
    EXPECT_EQ(segment::outwardFraction(mesh, axis.axis) >= 0.5, outward);
    const Image img = render(scene, mesh, map, +1);
    for (const float v : img.value) inkSeen[outward ? 0 : 1] += v > 0.5f ? 1.0 : 0.0;
    if (outward) {
      // Seen from inside the roll looking out (along the outward normals) with −z up: upright, and
      // mirrored left-right, since this glyph is written to be read from outside (+y).
      const Vec2d offset = glyphOffset(img);
      EXPECT_GT(offset.x, 0.0);
      EXPECT_GT(offset.y, 0.0);
    }
  }
  EXPECT_GT(inkSeen[0], 40.0);  // the outward normals reach the outer ink
  EXPECT_EQ(inkSeen[1], 0.0);   // the inward ones never do
}

}  // namespace
}  // namespace unfurl::texture
