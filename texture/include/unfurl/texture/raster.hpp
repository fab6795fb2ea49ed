#pragma once
// Per-tile rasterization of a UV map: for every pixel of an output tile, the face whose UV triangle
// covers the pixel centre, its barycentrics, the 3D point and the normal. Nothing the size of the
// whole output is ever held: a tile's geometry is computed on demand from a bucket grid of faces
// (O(faces) memory) built once per rasterizer.
//
// Image convention (issue 6): an output of scale k (pixels per uv unit = per voxel) covers the uv
// bounding box [umin, umax] × [vmin, vmax]; width = ceil((umax − umin)·k), height =
// ceil((vmax − vmin)·k); pixel (x, y) has its centre at u = umin + (x + 0.5)/k,
// v = vmax − (y + 0.5)/k (row 0 = top = largest v); tiles are square, tile (tx, ty) covers pixels
// [tx·T, min(W, (tx+1)·T)) × [ty·T, min(H, (ty+1)·T)).

#include <array>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <vector>

#include "unfurl/core/math.hpp"
#include "unfurl/flatten/uv_map.hpp"
#include "unfurl/segment/mesh.hpp"

namespace unfurl::texture {

/// Largest width or height of an output image, in pixels (2^31 − 1).
inline constexpr int kMaxRasterSide = 2147483647;
/// Largest tile side, in pixels.
inline constexpr int kMaxTileSize = 16384;
/// Pixel coordinates are snapped to 1/2^kSubpixelBits of a pixel for the exact coverage test.
inline constexpr int kSubpixelBits = 16;

/// A rectangle of pixels of the image: [x0, x0 + width) × [y0, y0 + height).
struct PixelRect {
  int x0 = 0, y0 = 0;
  int width = 0, height = 0;
};

/// The output image of a UV map at a scale, cut into tiles.
struct RasterGrid {
  Vec2d uvMin, uvMax;         ///< the uv bounding box the image covers (physical units)
  double scale = 1.0;         ///< pixels per uv unit (= per voxel at 1 uv unit = 1 voxel)
  int width = 0, height = 0;  ///< ceil((uvMax − uvMin) · scale)
  int tileSize = 256;         ///< side of the square tiles; the last column/row of tiles is clipped

  int tilesX() const noexcept { return static_cast<int>((static_cast<std::int64_t>(width) + tileSize - 1) / tileSize); }
  int tilesY() const noexcept {
    return static_cast<int>((static_cast<std::int64_t>(height) + tileSize - 1) / tileSize);
  }
  /// uv of the centre of pixel (x, y).
  Vec2d pixelCentre(int x, int y) const noexcept { return {uvMin.x + (x + 0.5) / scale, uvMax.y - (y + 0.5) / scale}; }
  /// The pixels of tile (tx, ty), clipped to the image.
  /// \throw InvalidInputError if the tile is outside the grid.
  PixelRect tile(int tx, int ty) const;
};

/// The grid of `map`'s bounding box (map.min, map.max) at `scale` pixels per uv unit.
/// \throw InvalidInputError if scale is not positive and finite, tileSize is not in [1, kMaxTileSize],
///        the map has no uv, its bounding box is not finite or has zero width or height, or a side
///        would exceed kMaxRasterSide pixels.
RasterGrid makeRasterGrid(const flatten::UvMap& map, double scale = 1.0, int tileSize = 256);

/// Checks a grid built by hand: the same conditions as makeRasterGrid plus width/height matching
/// the bounding box. \throw InvalidInputError naming the bad field.
void validateRasterGrid(const RasterGrid& grid);

/// The coverage rule of UvRasterizer for one triangle (uv a, b, c, either orientation) and the
/// centre of pixel (x, y): vertices are snapped to 1/2^kSubpixelBits px and tested with exact
/// integer edge functions; a centre exactly on an edge or a vertex belongs to the triangle on one
/// consistent side (a top-left rule, equivalent to moving the centre by an infinitesimal
/// (1, −η) in pixel space), so triangles sharing edges never both cover, nor both miss, a centre.
/// Zero-area (after snapping) triangles cover nothing. Slow: for tests and checks.
bool coversPixelCentre(const RasterGrid& grid, Vec2d a, Vec2d b, Vec2d c, int x, int y);

/// Geometry of the pixels of one tile, tile-local row-major (index = y · width + x), struct of
/// arrays. Reused across calls: rasterizeTile overwrites every element and allocates only when the
/// tile is larger than any the object held before.
struct TileGeometry {
  int tileX = 0, tileY = 0;      ///< which tile
  PixelRect rect;                ///< its pixels in the image (clipped at the image's right/bottom edge)
  std::size_t coveredCount = 0;  ///< pixels with covered = 1

  /// 1 where a surface covers the pixel (point and normal are set), else 0 (then the rest are 0).
  /// From a mesh: face >= 0. From a per-pixel map (no faces): the map's non-empty pixels, face −1.
  std::vector<std::uint8_t> covered;
  std::vector<std::int32_t> face;                  ///< covering face, or −1 (uncovered, or no mesh)
  std::vector<std::array<double, 3>> barycentric;  ///< weights of face's vertices 0, 1, 2 (sum 1); 0 without a face
  std::vector<Vec3d> point;                        ///< 3D point (mesh coordinates, voxels)
  std::vector<Vec3d> normal;                       ///< unit normal; the zero vector for a face degenerate in 3D

  std::size_t index(int x, int y) const noexcept {
    return static_cast<std::size_t>(y) * static_cast<std::size_t>(rect.width) + static_cast<std::size_t>(x);
  }
};

/// Where the render pipeline (render.hpp) gets the geometry of each tile of grid().
///
/// The pipeline calls loadTile() for every tile, in row-major tile order, from one thread at a time
/// (its serial stage): the place for work that cannot run concurrently, such as reading rows of a
/// file. It then calls fillTile() for that tile with what loadTile() returned, from any thread,
/// concurrently with the fillTile() of other tiles and with later loadTile() calls. What loadTile()
/// returns is held until the tile has been rendered, so the memory in flight is bounded by the
/// pipeline's tiles in flight.
class TileGeometrySource {
public:
  virtual ~TileGeometrySource() = default;

  virtual const RasterGrid& grid() const noexcept = 0;
  /// Serial stage. Default: nothing (null).
  virtual std::shared_ptr<const void> loadTile(int tx, int ty);
  /// Parallel stage: overwrites every element of `out` (see TileGeometry) for tile (tx, ty);
  /// `loaded` is what loadTile(tx, ty) returned. Must be safe to call from several threads at once.
  virtual void fillTile(int tx, int ty, const void* loaded, TileGeometry& out) const = 0;
};

struct RasterOptions {
  /// Use the face normal even when the mesh has vertex normals (otherwise those are interpolated
  /// with the barycentrics and renormalized; the face normal is the fallback if they cancel out).
  bool flatNormals = false;
};

/// Rasterizes the UV triangles of a mesh tile by tile.
///
/// Coverage: see coversPixelCentre(). Faces with clockwise uv (flipped) rasterize like the others:
/// the pixel centres inside their uv triangle belong to them, barycentrics refer to the face's own
/// vertex order. Where faces overlap in uv (flips, folds) the face with the smallest index wins, so
/// the result does not depend on any order of work. Barycentrics are computed in double from the
/// unsnapped uv, so at a face's edge they may leave [0, 1] by the snapping (≤ 2^-17 px).
///
/// Thread-safety: after construction the object is immutable; rasterizeTile may be called from
/// several threads at once, each with its own TileGeometry. The result of a tile depends only on
/// the mesh, the uv, the grid and the options. The mesh and the map are referenced, not copied:
/// they must outlive the rasterizer.
///
/// As a TileGeometrySource: fillTile() is rasterizeTile(); nothing is loaded in the serial stage.
class UvRasterizer : public TileGeometrySource {
public:
  /// Builds the bucket grid (faces listed per block of tiles; faces spanning many blocks are kept in
  /// one list checked by every tile). O(faces + vertices) time and memory.
  /// \throw InvalidInputError if the map's uv count differs from the vertex count, the mesh is
  ///        invalid, a uv is not finite or lies absurdly far (> 2^36 px) outside the image, the mesh
  ///        has ≥ 2^31 faces, or the grid is invalid.
  UvRasterizer(const segment::Mesh& mesh, const flatten::UvMap& map, const RasterGrid& grid,
               const RasterOptions& options = {});

  const RasterGrid& grid() const noexcept override { return m_grid; }

  /// Fills `out` with the geometry of tile (tx, ty). \throw InvalidInputError if the tile is outside
  /// the grid.
  void rasterizeTile(int tx, int ty, TileGeometry& out) const;
  void fillTile(int tx, int ty, const void* /*loaded*/, TileGeometry& out) const override {
    rasterizeTile(tx, ty, out);
  }

private:
  struct FixedPoint {
    std::int64_t x, y;
  };
  struct FaceBox {  // inclusive pixel range of the centres the snapped triangle may cover
    int x0, y0, x1, y1;
  };

  void rasterizeFace(std::uint32_t f, const PixelRect& rect, TileGeometry& out) const;

  const segment::Mesh* m_mesh;
  const std::vector<Vec2d>* m_uv;
  RasterGrid m_grid;
  RasterOptions m_options;
  std::vector<FixedPoint> m_fixed;  // per vertex, snapped pixel coordinates
  std::vector<FaceBox> m_faceBox;   // per face; x0 > x1 for faces that cover nothing
  int m_blockTiles = 1;             // bucket cells are blocks of m_blockTiles² tiles
  int m_cellsX = 0, m_cellsY = 0;
  std::vector<std::size_t> m_cellStart;     // CSR: faces of cell c are m_cellFaces[start[c], start[c+1])
  std::vector<std::uint32_t> m_cellFaces;   // ascending within a cell
  std::vector<std::uint32_t> m_largeFaces;  // faces spanning too many cells, ascending
};

}  // namespace unfurl::texture
