// Per-tile UV rasterizer: exact integer edge functions on snapped pixel coordinates with a
// consistent tie rule, a bucket grid of faces per block of tiles, double barycentrics.

#include "unfurl/texture/raster.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <string>
#include <utility>

#include "unfurl/core/error.hpp"

namespace unfurl::texture {
namespace {

using Int128 = __int128;

constexpr std::int64_t kOne = std::int64_t{1} << kSubpixelBits;  // one pixel in fixed point
constexpr std::int64_t kHalf = kOne / 2;                         // a pixel centre's offset
/// Largest |pixel coordinate| of a vertex: keeps fixed-point products well inside 128 bits.
constexpr double kMaxVertexPixels = 68719476736.0;  // 2^36
/// A face listed in more bucket cells than this goes to the list every tile checks.
constexpr std::int64_t kMaxCellsPerFace = 16;

std::string numberText(double value) {
  char buffer[64];
  std::snprintf(buffer, sizeof(buffer), "%.17g", value);
  return buffer;
}

/// Pixel-space coordinates (x right, y down, pixel (i, j) spans [i, i+1) × [j, j+1)) of a uv.
Vec2d pixelSpace(const RasterGrid& grid, Vec2d uv) {
  return {(uv.x - grid.uvMin.x) * grid.scale, (grid.uvMax.y - uv.y) * grid.scale};
}

std::int64_t snap(double pixels) { return std::llround(pixels * static_cast<double>(kOne)); }

std::int64_t floorDiv(std::int64_t a, std::int64_t b) {
  const std::int64_t q = a / b;
  return (a % b != 0 && ((a < 0) != (b < 0))) ? q - 1 : q;
}
std::int64_t ceilDiv(std::int64_t a, std::int64_t b) { return -floorDiv(-a, b); }

struct Fixed2 {
  std::int64_t x, y;
};

/// One edge P→Q of a positively oriented snapped triangle: value(X) = cross(Q − P, X − P), minus 1
/// when a zero value does not count as inside, so that "inside" is value >= 0 for every edge.
struct EdgeFunction {
  Int128 value = 0;  // at the first pixel centre of the row being evaluated
  Int128 stepX = 0;  // change per pixel to the right
  Int128 stepY = 0;  // change per pixel down

  EdgeFunction() = default;
  EdgeFunction(Fixed2 p, Fixed2 q, std::int64_t cx, std::int64_t cy) {
    const std::int64_t dx = q.x - p.x, dy = q.y - p.y;
    // A centre on the edge belongs to this triangle iff moving it by an infinitesimal (1, −η) moves
    // it inside: cross(d, (1, −η)) = −dy − η·dx > 0. The opposite triangle sees −d and the opposite
    // answer, and the perturbed centre is never on any edge, so every centre is inside exactly one
    // triangle of a partition.
    const bool includeZero = dy < 0 || (dy == 0 && dx < 0);
    value = Int128(dx) * Int128(cy - p.y) - Int128(dy) * Int128(cx - p.x) - (includeZero ? 0 : 1);
    stepX = -Int128(dy) * kOne;
    stepY = Int128(dx) * kOne;
  }
};

/// Twice the signed area of the snapped triangle in pixel space (y down).
Int128 doubleArea(Fixed2 a, Fixed2 b, Fixed2 c) {
  return Int128(b.x - a.x) * Int128(c.y - a.y) - Int128(b.y - a.y) * Int128(c.x - a.x);
}

/// Edge functions of (a, b, c) put in positive orientation; false if the triangle has zero area.
bool setUpEdges(Fixed2 a, Fixed2 b, Fixed2 c, std::int64_t cx, std::int64_t cy, EdgeFunction* edges) {
  const Int128 area = doubleArea(a, b, c);
  if (area == 0) return false;
  if (area < 0) std::swap(b, c);
  edges[0] = EdgeFunction(a, b, cx, cy);
  edges[1] = EdgeFunction(b, c, cx, cy);
  edges[2] = EdgeFunction(c, a, cx, cy);
  return true;
}

void requireGrid(bool ok, const std::string& what) {
  if (!ok) throw InvalidInputError("raster grid: " + what);
}

/// ceil(extent · scale) as a pixel count, or -1 when it exceeds kMaxRasterSide.
std::int64_t sideOf(double extent, double scale) {
  const double pixels = std::ceil(extent * scale);
  if (!(pixels <= static_cast<double>(kMaxRasterSide))) return -1;
  return static_cast<std::int64_t>(pixels);
}

void checkSide(double extent, double scale, const char* axis) {
  requireGrid(std::isfinite(extent) && extent >= 0.0,
              std::string("the uv bounding box's ") + axis + " extent is not finite or negative");
  requireGrid(extent > 0.0, std::string("the uv bounding box has zero ") + axis + " extent");
  const std::int64_t side = sideOf(extent, scale);
  requireGrid(side >= 0, std::string("the ") + axis + " extent " + numberText(extent) + " at scale " +
                             numberText(scale) + " needs more than " + std::to_string(kMaxRasterSide) + " pixels");
}

void checkScaleAndTile(double scale, int tileSize) {
  requireGrid(std::isfinite(scale) && scale > 0.0,
              "scale must be a positive finite number of pixels per uv unit (got " + numberText(scale) + ")");
  requireGrid(tileSize >= 1 && tileSize <= kMaxTileSize, "tile size must be in [1, " + std::to_string(kMaxTileSize) +
                                                             "] pixels (got " + std::to_string(tileSize) + ")");
}

}  // namespace

PixelRect RasterGrid::tile(int tx, int ty) const {
  if (tx < 0 || ty < 0 || tx >= tilesX() || ty >= tilesY()) {
    throw InvalidInputError("raster grid: tile (" + std::to_string(tx) + ", " + std::to_string(ty) +
                            ") is outside the " + std::to_string(tilesX()) + " x " + std::to_string(tilesY()) +
                            " tiles");
  }
  PixelRect r;
  r.x0 = static_cast<int>(static_cast<std::int64_t>(tx) * tileSize);
  r.y0 = static_cast<int>(static_cast<std::int64_t>(ty) * tileSize);
  r.width = static_cast<int>(std::min<std::int64_t>(width - static_cast<std::int64_t>(r.x0), tileSize));
  r.height = static_cast<int>(std::min<std::int64_t>(height - static_cast<std::int64_t>(r.y0), tileSize));
  return r;
}

RasterGrid makeRasterGrid(const flatten::UvMap& map, double scale, int tileSize) {
  checkScaleAndTile(scale, tileSize);
  requireGrid(!map.uv.empty(), "the uv map has no vertices");
  requireGrid(isFinite(map.min) && isFinite(map.max), "the uv bounding box is not finite");
  checkSide(map.max.x - map.min.x, scale, "u");
  checkSide(map.max.y - map.min.y, scale, "v");
  RasterGrid grid;
  grid.uvMin = map.min;
  grid.uvMax = map.max;
  grid.scale = scale;
  grid.width = static_cast<int>(sideOf(map.max.x - map.min.x, scale));
  grid.height = static_cast<int>(sideOf(map.max.y - map.min.y, scale));
  grid.tileSize = tileSize;
  return grid;
}

void validateRasterGrid(const RasterGrid& grid) {
  checkScaleAndTile(grid.scale, grid.tileSize);
  requireGrid(isFinite(grid.uvMin) && isFinite(grid.uvMax), "the uv bounding box is not finite");
  checkSide(grid.uvMax.x - grid.uvMin.x, grid.scale, "u");
  checkSide(grid.uvMax.y - grid.uvMin.y, grid.scale, "v");
  requireGrid(grid.width == sideOf(grid.uvMax.x - grid.uvMin.x, grid.scale) &&
                  grid.height == sideOf(grid.uvMax.y - grid.uvMin.y, grid.scale),
              "size " + std::to_string(grid.width) + " x " + std::to_string(grid.height) +
                  " does not match the uv bounding box at scale " + numberText(grid.scale));
}

bool coversPixelCentre(const RasterGrid& grid, Vec2d a, Vec2d b, Vec2d c, int x, int y) {
  Fixed2 v[3];
  const Vec2d uv[3] = {a, b, c};
  for (int i = 0; i < 3; ++i) {
    const Vec2d p = pixelSpace(grid, uv[i]);
    if (!(std::abs(p.x) <= kMaxVertexPixels && std::abs(p.y) <= kMaxVertexPixels)) {
      throw InvalidInputError("coversPixelCentre: a vertex is not finite or too far outside the image");
    }
    v[i] = {snap(p.x), snap(p.y)};
  }
  EdgeFunction edges[3];
  const std::int64_t cx = std::int64_t{x} * kOne + kHalf, cy = std::int64_t{y} * kOne + kHalf;
  if (!setUpEdges(v[0], v[1], v[2], cx, cy, edges)) return false;
  return (edges[0].value | edges[1].value | edges[2].value) >= 0;
}

UvRasterizer::UvRasterizer(const segment::Mesh& mesh, const flatten::UvMap& map, const RasterGrid& grid,
                           const RasterOptions& options)
    : m_mesh(&mesh), m_uv(&map.uv), m_grid(grid), m_options(options) {
  validateRasterGrid(grid);
  mesh.validate("UvRasterizer: mesh");
  if (map.uv.size() != mesh.vertexCount()) {
    throw InvalidInputError("UvRasterizer: " + std::to_string(map.uv.size()) + " uvs for a mesh with " +
                            std::to_string(mesh.vertexCount()) + " vertices");
  }
  if (mesh.faceCount() > static_cast<std::size_t>(std::numeric_limits<std::int32_t>::max())) {
    throw InvalidInputError("UvRasterizer: " + std::to_string(mesh.faceCount()) +
                            " faces, more than a tile's int32 face index can hold");
  }
  m_fixed.resize(map.uv.size());
  for (std::size_t v = 0; v < map.uv.size(); ++v) {
    const Vec2d p = pixelSpace(grid, map.uv[v]);
    if (!(std::abs(p.x) <= kMaxVertexPixels && std::abs(p.y) <= kMaxVertexPixels)) {
      throw InvalidInputError("UvRasterizer: uv of vertex " + std::to_string(v) + " (" + numberText(map.uv[v].x) +
                              ", " + numberText(map.uv[v].y) + ") is not finite or lies far outside the image");
    }
    m_fixed[v] = {snap(p.x), snap(p.y)};
  }

  // Pixel-centre range of each face (centre of pixel i is at i·kOne + kHalf).
  const std::size_t faceCount = mesh.faceCount();
  m_faceBox.resize(faceCount);
  for (std::size_t f = 0; f < faceCount; ++f) {
    const segment::Face& t = mesh.faces[f];
    const Fixed2 a{m_fixed[t[0]].x, m_fixed[t[0]].y}, b{m_fixed[t[1]].x, m_fixed[t[1]].y},
        c{m_fixed[t[2]].x, m_fixed[t[2]].y};
    FaceBox& box = m_faceBox[f];
    box = {1, 1, 0, 0};
    if (doubleArea(a, b, c) == 0) continue;  // zero area covers nothing
    const std::int64_t x0 = ceilDiv(std::min({a.x, b.x, c.x}) - kHalf, kOne);
    const std::int64_t x1 = floorDiv(std::max({a.x, b.x, c.x}) - kHalf, kOne);
    const std::int64_t y0 = ceilDiv(std::min({a.y, b.y, c.y}) - kHalf, kOne);
    const std::int64_t y1 = floorDiv(std::max({a.y, b.y, c.y}) - kHalf, kOne);
    const std::int64_t cx0 = std::max<std::int64_t>(x0, 0), cx1 = std::min<std::int64_t>(x1, grid.width - 1);
    const std::int64_t cy0 = std::max<std::int64_t>(y0, 0), cy1 = std::min<std::int64_t>(y1, grid.height - 1);
    if (cx0 > cx1 || cy0 > cy1) continue;
    box = {static_cast<int>(cx0), static_cast<int>(cy0), static_cast<int>(cx1), static_cast<int>(cy1)};
  }

  // Bucket cells: blocks of m_blockTiles × m_blockTiles tiles, at most about two cells per face.
  const std::int64_t tilesX = grid.tilesX(), tilesY = grid.tilesY();
  const std::int64_t maxCells = std::max<std::int64_t>(64, 2 * static_cast<std::int64_t>(faceCount));
  std::int64_t block = 1;
  while (((tilesX + block - 1) / block) * ((tilesY + block - 1) / block) > maxCells) block *= 2;
  m_blockTiles = static_cast<int>(block);
  m_cellsX = static_cast<int>((tilesX + block - 1) / block);
  m_cellsY = static_cast<int>((tilesY + block - 1) / block);
  const std::int64_t cellPixels = block * grid.tileSize;
  const auto cellRange = [&](const FaceBox& box, std::int64_t& cx0, std::int64_t& cx1, std::int64_t& cy0,
                             std::int64_t& cy1) {
    cx0 = box.x0 / cellPixels;
    cx1 = box.x1 / cellPixels;
    cy0 = box.y0 / cellPixels;
    cy1 = box.y1 / cellPixels;
    return (cx1 - cx0 + 1) * (cy1 - cy0 + 1);
  };
  m_cellStart.assign(static_cast<std::size_t>(m_cellsX) * static_cast<std::size_t>(m_cellsY) + 1, 0);
  for (int pass = 0; pass < 2; ++pass) {
    std::vector<std::size_t> fill;
    if (pass == 1) {
      for (std::size_t c = 1; c < m_cellStart.size(); ++c) m_cellStart[c] += m_cellStart[c - 1];
      m_cellFaces.resize(m_cellStart.back());
      fill.assign(m_cellStart.begin(), m_cellStart.end() - 1);
    }
    for (std::size_t f = 0; f < faceCount; ++f) {
      const FaceBox& box = m_faceBox[f];
      if (box.x0 > box.x1) continue;
      std::int64_t cx0, cx1, cy0, cy1;
      if (cellRange(box, cx0, cx1, cy0, cy1) > kMaxCellsPerFace) {
        if (pass == 0) m_largeFaces.push_back(static_cast<std::uint32_t>(f));
        continue;
      }
      for (std::int64_t cy = cy0; cy <= cy1; ++cy) {
        for (std::int64_t cx = cx0; cx <= cx1; ++cx) {
          const std::size_t cell = static_cast<std::size_t>(cy * m_cellsX + cx);
          if (pass == 0) {
            ++m_cellStart[cell + 1];
          } else {
            m_cellFaces[fill[cell]++] = static_cast<std::uint32_t>(f);
          }
        }
      }
    }
  }
}

std::shared_ptr<const void> TileGeometrySource::loadTile(int /*tx*/, int /*ty*/) { return nullptr; }

void UvRasterizer::rasterizeTile(int tx, int ty, TileGeometry& out) const {
  const PixelRect rect = m_grid.tile(tx, ty);
  out.tileX = tx;
  out.tileY = ty;
  out.rect = rect;
  out.coveredCount = 0;
  const std::size_t n = static_cast<std::size_t>(rect.width) * static_cast<std::size_t>(rect.height);
  out.covered.assign(n, 0);
  out.face.assign(n, -1);
  out.barycentric.assign(n, {0.0, 0.0, 0.0});
  out.point.assign(n, Vec3d{});
  out.normal.assign(n, Vec3d{});

  const std::size_t cell = static_cast<std::size_t>(ty / m_blockTiles) * static_cast<std::size_t>(m_cellsX) +
                           static_cast<std::size_t>(tx / m_blockTiles);
  for (std::size_t i = m_cellStart[cell]; i < m_cellStart[cell + 1]; ++i) rasterizeFace(m_cellFaces[i], rect, out);
  for (const std::uint32_t f : m_largeFaces) rasterizeFace(f, rect, out);
}

void UvRasterizer::rasterizeFace(std::uint32_t f, const PixelRect& rect, TileGeometry& out) const {
  const FaceBox& box = m_faceBox[f];
  const int x0 = std::max(box.x0, rect.x0), x1 = std::min(box.x1, rect.x0 + rect.width - 1);
  const int y0 = std::max(box.y0, rect.y0), y1 = std::min(box.y1, rect.y0 + rect.height - 1);
  if (x0 > x1 || y0 > y1) return;

  const segment::Mesh& mesh = *m_mesh;
  const segment::Face& t = mesh.faces[f];
  EdgeFunction edges[3];
  const Fixed2 fa{m_fixed[t[0]].x, m_fixed[t[0]].y}, fb{m_fixed[t[1]].x, m_fixed[t[1]].y},
      fc{m_fixed[t[2]].x, m_fixed[t[2]].y};
  if (!setUpEdges(fa, fb, fc, std::int64_t{x0} * kOne + kHalf, std::int64_t{y0} * kOne + kHalf, edges)) return;

  // Barycentrics from the unsnapped pixel-space vertices (the snapped ones if those are degenerate
  // in double while the snapped triangle is not).
  Vec2d a = pixelSpace(m_grid, (*m_uv)[t[0]]), b = pixelSpace(m_grid, (*m_uv)[t[1]]),
        c = pixelSpace(m_grid, (*m_uv)[t[2]]);
  double area = cross(b - a, c - a);
  if (!(area != 0.0) || !std::isfinite(1.0 / area)) {
    const double unit = 1.0 / static_cast<double>(kOne);
    a = Vec2d{static_cast<double>(fa.x), static_cast<double>(fa.y)} * unit;
    b = Vec2d{static_cast<double>(fb.x), static_cast<double>(fb.y)} * unit;
    c = Vec2d{static_cast<double>(fc.x), static_cast<double>(fc.y)} * unit;
    area = cross(b - a, c - a);
  }
  const double invArea = 1.0 / area;
  const Vec2d ab = b - a, ac = c - a;
  const Vec3d p0 = mesh.positions[t[0]], e1 = mesh.positions[t[1]] - p0, e2 = mesh.positions[t[2]] - p0;
  const Vec3d faceNormal = normalized(cross(e1, e2));
  const bool interpolate = mesh.hasNormals() && !m_options.flatNormals;
  const auto faceIndex = static_cast<std::int32_t>(f);

  for (int y = y0; y <= y1; ++y) {
    Int128 e0 = edges[0].value, e1v = edges[1].value, e2v = edges[2].value;
    const std::size_t row = static_cast<std::size_t>(y - rect.y0) * static_cast<std::size_t>(rect.width);
    const double dy = (y + 0.5) - a.y;
    for (int x = x0; x <= x1; ++x) {
      if ((e0 | e1v | e2v) >= 0) {
        const std::size_t i = row + static_cast<std::size_t>(x - rect.x0);
        const std::int32_t held = out.face[i];
        if (held < 0 || faceIndex < held) {
          if (held < 0) {
            ++out.coveredCount;
            out.covered[i] = 1;
          }
          const double dx = (x + 0.5) - a.x;
          const double l1 = (dx * ac.y - dy * ac.x) * invArea;
          const double l2 = (ab.x * dy - ab.y * dx) * invArea;
          const double l0 = 1.0 - l1 - l2;
          out.face[i] = faceIndex;
          out.barycentric[i] = {l0, l1, l2};
          out.point[i] = p0 + e1 * l1 + e2 * l2;
          Vec3d n = faceNormal;
          if (interpolate) {
            const Vec3d blended =
                normalized(mesh.normals[t[0]] * l0 + mesh.normals[t[1]] * l1 + mesh.normals[t[2]] * l2);
            if (blended.x != 0.0 || blended.y != 0.0 || blended.z != 0.0) n = blended;
          }
          out.normal[i] = n;
        }
      }
      e0 += edges[0].stepX;
      e1v += edges[1].stepX;
      e2v += edges[2].stepX;
    }
    edges[0].value += edges[0].stepY;
    edges[1].value += edges[1].stepY;
    edges[2].value += edges[2].stepY;
  }
}

}  // namespace unfurl::texture
