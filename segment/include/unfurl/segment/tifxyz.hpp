#pragma once
// VC3D's tifxyz surface format: a folder with x.tif, y.tif, z.tif (float32, one value per grid
// cell), meta.json and an optional mask.tif. See docs/FORMATS.md.

#include <array>
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "unfurl/core/math.hpp"
#include "unfurl/segment/io.hpp"

namespace unfurl::segment {

/// A grid of surface points, row-major (index = row * width + col). Invalid cells are (-1,-1,-1).
struct TifxyzGrid {
  int width = 0;   ///< columns
  int height = 0;  ///< rows
  std::vector<Vec3d> points;
  std::vector<std::uint8_t> valid;    ///< 1 where the cell holds a surface point
  std::array<double, 2> scale{1, 1};  ///< grid cells per voxel along columns, rows (meta.json)
  std::string uuid;
  /// Measured median 3D distance between neighbouring valid cells along columns and rows (voxels).
  std::array<double, 2> measuredStep{0, 0};
};

/// Reads and checks the folder (equal sizes, float32, finite values, a positive finite `scale`; a
/// scale the measured grid step contradicts is a warning, or an error with tifxyzCheckScale). Warnings go to `warnings`
/// when given.
TifxyzGrid readTifxyzGrid(const std::filesystem::path& folder, const ReadOptions& options = {},
                          std::vector<std::string>* warnings = nullptr);

/// Each grid quad whose four corners are valid becomes two triangles; vertices are the valid
/// cells that such a quad uses; uvs are the cells' (col / s[0], row / s[1]) in voxels, where s is
/// the declared `scale` or (Measured) 1 / measuredStep per axis (the declared one on an axis
/// without a measured step).
Mesh tifxyzGridToMesh(const TifxyzGrid& grid, TifxyzScale uvScale = TifxyzScale::Declared);
/// The scale tifxyzGridToMesh applies for `uvScale` (cells per voxel, columns then rows).
std::array<double, 2> tifxyzAppliedScale(const TifxyzGrid& grid, TifxyzScale uvScale);

/// Writes a folder (created if missing) with x.tif, y.tif, z.tif, mask.tif and meta.json.
void writeTifxyz(const std::filesystem::path& folder, const TifxyzGrid& grid);

}  // namespace unfurl::segment
