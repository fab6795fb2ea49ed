#pragma once
// The seed paper's figures: per-face distortion values painted in UV space as colour-mapped PNGs
// with a legend (colour bar and its range drawn into the image, and a JSON sidecar).

#include <filesystem>
#include <string>
#include <vector>

#include "unfurl/core/image.hpp"
#include "unfurl/core/math.hpp"
#include "unfurl/flatten/metrics.hpp"
#include "unfurl/segment/mesh.hpp"

namespace unfurl::flatten {

struct ErrorImageOptions {
  /// Pixels per UV unit; 0 picks one pixel per voxel, enlarged so the longer side ≥ minSize (meshes
  /// in small units) and reduced so it is ≤ maxSize.
  double pixelsPerUnit = 0.0;
  int minSize = 512;   ///< longer side of the painted area at least (pixels), when pixelsPerUnit is 0
  int maxSize = 4096;  ///< longer side of the painted area at most (pixels)
  bool legend = true;  ///< draw a colour bar with min/max labels below the map
  /// Colour range; when min ≥ max it is taken from the data (robust: p1..p99 of the face values,
  /// for L2 at least [1, ...]).
  double rangeMin = 0.0, rangeMax = 0.0;
  /// How values map to colours in [rangeMin, rangeMax]: linearly, or by their logarithm (range > 0).
  /// writeErrorImages uses Log for the L2 stretch (heavy-tailed: a few extreme triangles would
  /// otherwise flatten the rest into one colour) and Linear for the area and angle errors.
  enum class Scale { Linear, Log } scale = Scale::Linear;
  /// Drawn in the legend between the min and max labels (upper case, the pixel font's characters),
  /// e.g. "P1-P99 LOG": how the range was chosen and the scale. Empty: nothing drawn.
  std::string legendNote;
};

struct ErrorImageInfo {
  std::filesystem::path path;
  std::string quantity;  ///< "l2_stretch", "area_error", "angle_error_deg"
  double rangeMin = 0.0, rangeMax = 0.0;
  ErrorImageOptions::Scale scale = ErrorImageOptions::Scale::Linear;
  int width = 0, height = 0;
};

/// Paints `faceValues` (one per face) over the UV triangles into an RGB image; background neutral
/// grey (128, 128, 128); +inf faces striped magenta.
Image8 paintFaceValues(const segment::Mesh& mesh, const std::vector<Vec2d>& uv, const std::vector<double>& faceValues,
                       double rangeMin, double rangeMax, const ErrorImageOptions& options = {});

/// Writes l2_stretch.png, area_error.png, angle_error.png and error_images.json into `folder`
/// (created if missing). `metrics` must have per-face values.
std::vector<ErrorImageInfo> writeErrorImages(const std::filesystem::path& folder, const segment::Mesh& mesh,
                                             const std::vector<Vec2d>& uv, const DistortionMetrics& metrics,
                                             const ErrorImageOptions& options = {});

}  // namespace unfurl::flatten
