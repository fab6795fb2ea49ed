// Error images: per-face values painted over the UV triangles, colour-mapped, with a legend.
//
// Conventions (also written into error_images.json):
// - The uv map is first scaled like the metrics (Σ|A2| = Σ A3), so one UV unit is one 3D unit (one
//   voxel); its bounding box is placed at the origin. Image x grows with u, image rows grow with
//   decreasing v (row 0 is the largest v, as in an OBJ texture).
// - Pixels per unit: options.pixelsPerUnit, or 1 when it is 0; then reduced, if needed, so the longer
//   side of the map is at most options.maxSize pixels.
// - Rasterization samples pixel centres against triangles snapped to 1/256 pixel, with exact integer
//   edge functions and the top-left fill rule: a pixel centre on an edge shared by two triangles is
//   painted by exactly one of them (no gaps, no double painting). Triangles are painted in face
//   order (a later face overwrites where flipped faces overlap); zero-area triangles cover nothing.
// - Colour map: viridis, linear interpolation between 9 control points (sRGB). Values below/above
//   the range clamp to the end colours; +inf paints diagonal stripes of the top colour and magenta
//   (255, 0, 255); −inf paints as the bottom colour. Background: neutral grey (128, 128, 128), RGB.
//   The range taken from the data is robust: [p1, p99] of the face values (the L2 stretch at least
//   from 1); the L2 stretch is coloured by log(L2) (heavy-tailed: on a linear scale a few extreme
//   triangles flatten the rest into one colour). The legend says which ("P1-P99 LOG").
// - Legend (options.legend): a white strip below the map with the colour bar, the range's min (left)
//   and max (right) in a built-in 5×7 pixel font, and, if some value is +inf, an "inf" swatch.

#include "unfurl/flatten/error_images.hpp"

#include <algorithm>
#include <array>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <limits>
#include <nlohmann/json.hpp>
#include <string>
#include <system_error>
#include <tuple>
#include <utility>

#include "unfurl/core/atomic_file.hpp"
#include "unfurl/core/error.hpp"
#include "unfurl/core/pixel_font.hpp"

namespace unfurl::flatten {
namespace {

using Rgb = std::array<std::uint8_t, 3>;

constexpr Rgb kBackground{128, 128, 128};
constexpr Rgb kInfMarker{255, 0, 255};
constexpr Rgb kLegendBackground{255, 255, 255};
constexpr Rgb kTextColour{0, 0, 0};
constexpr char kColourMapName[] = "viridis";
/// viridis (matplotlib) at t = 0, 1/8, ..., 1.
constexpr std::array<Rgb, 9> kViridis{{{68, 1, 84},
                                       {72, 40, 120},
                                       {62, 73, 137},
                                       {49, 104, 142},
                                       {38, 130, 142},
                                       {31, 158, 137},
                                       {53, 183, 121},
                                       {109, 205, 89},
                                       {253, 231, 37}}};

/// A range narrower than this is widened (an ideal map has all errors 0).
constexpr double kMinRangeWidth = 1e-6;
/// Largest image side accepted for options.maxSize.
constexpr int kMaxImageSide = 65536;
/// Subpixel precision of the snapped vertex coordinates.
constexpr int kSubpixelBits = 8;
constexpr std::int64_t kSubpixel = std::int64_t(1) << kSubpixelBits;
/// +inf stripes: period (pixels) along x + y and the part of it painted magenta.
constexpr int kStripePeriod = 4, kStripeWidth = 2;
/// Legend metrics in units of the text scale (one font pixel).
constexpr int kGlyphWidth = kFontColumns, kGlyphHeight = kFontRows, kGlyphAdvance = 6;
constexpr int kLegendPad = 4, kBarHeight = 12, kMinBarWidth = 48, kLabelGap = 6;
/// Text scale = map width / this, clamped to [1, kMaxTextScale].
constexpr int kTextScaleWidth = 320, kMaxTextScale = 8;
/// Label precision: the smallest number of significant digits ≥ the first that tells min from max.
constexpr int kMinLabelDigits = 4, kMaxLabelDigits = 17;

Rgb colourAt(double t) {
  t = std::clamp(t, 0.0, 1.0);
  const double position = t * double(kViridis.size() - 1);
  const std::size_t k = std::min<std::size_t>(kViridis.size() - 2, std::size_t(position));
  const double frac = position - double(k);
  Rgb rgb;
  for (int c = 0; c < 3; ++c) {
    const double value = double(kViridis[k][c]) + frac * (double(kViridis[k + 1][c]) - double(kViridis[k][c]));
    rgb[c] = std::uint8_t(std::lround(value));
  }
  return rgb;
}

/// Colour of pixel (x, y) of a face with this value.
Rgb valueColour(double value, double rangeMin, double rangeMax, int x, int y, bool logScale = false) {
  if (value == std::numeric_limits<double>::infinity()) {
    return (x + y) % kStripePeriod < kStripeWidth ? kInfMarker : kViridis.back();
  }
  if (logScale) {
    if (!(value > 0.0)) return colourAt(0.0);
    return colourAt((std::log(value) - std::log(rangeMin)) / (std::log(rangeMax) - std::log(rangeMin)));
  }
  return colourAt((value - rangeMin) / (rangeMax - rangeMin));
}

void setPixel(Image8& image, int x, int y, Rgb rgb) {
  std::uint8_t* p = &image.at(x, y, 0);
  p[0] = rgb[0];
  p[1] = rgb[1];
  p[2] = rgb[2];
}

void fillRect(Image8& image, int x0, int y0, int x1, int y1, Rgb rgb) {
  for (int y = std::max(0, y0); y < std::min(image.height(), y1); ++y) {
    for (int x = std::max(0, x0); x < std::min(image.width(), x1); ++x) setPixel(image, x, y, rgb);
  }
}

int textWidth(const std::string& text, int scale) {
  return text.empty() ? 0 : (int(text.size()) * kGlyphAdvance - (kGlyphAdvance - kGlyphWidth)) * scale;
}

void drawText(Image8& image, const std::string& text, int x, int y, int scale, Rgb rgb) {
  for (const char ch : text) {
    for (int row = 0; row < kGlyphHeight; ++row) {
      for (int col = 0; col < kGlyphWidth; ++col) {
        if (glyphDot(ch, col, row)) {
          fillRect(image, x + col * scale, y + row * scale, x + (col + 1) * scale, y + (row + 1) * scale, rgb);
        }
      }
    }
    x += kGlyphAdvance * scale;
  }
}

std::string formatNumber(double value, int digits) {
  char buffer[64];
  const auto result = std::to_chars(buffer, buffer + sizeof buffer, value, std::chars_format::general, digits);
  return std::string(buffer, result.ptr);
}

std::string shortest(double value) {
  char buffer[64];
  const auto result = std::to_chars(buffer, buffer + sizeof buffer, value);
  return std::string(buffer, result.ptr);
}

/// Nearest-rank percentile (the ⌈p·n/100⌉-th smallest) of the finite values; `fallback` if none.
double finitePercentile(const std::vector<double>& values, std::size_t percent, double fallback) {
  std::vector<double> finite;
  finite.reserve(values.size());
  for (const double v : values) {
    if (std::isfinite(v)) finite.push_back(v);
  }
  if (finite.empty()) return fallback;
  const std::size_t n = finite.size();
  const std::size_t rank = std::clamp<std::size_t>((percent * n + 99) / 100, 1, n);
  const auto nth = finite.begin() + std::ptrdiff_t(rank - 1);
  std::nth_element(finite.begin(), nth, finite.end());
  return *nth;
}

bool validRange(double lo, double hi) { return std::isfinite(lo) && std::isfinite(hi) && lo < hi; }

/// [lo, max(p99, lo + kMinRangeWidth)].
std::pair<double, double> rangeFrom(double lo, const std::vector<double>& values) {
  const double p99 = finitePercentile(values, 99, lo);
  return {lo, std::max(p99, lo + std::max(kMinRangeWidth, std::abs(lo) * kMinRangeWidth))};
}

struct Layout {
  double scale = 1.0;          ///< area normalization of uv
  double pixelsPerUnit = 1.0;  ///< after the maxSize reduction
  double uMin = 0.0, vMax = 0.0;
  int width = 1, height = 1;  ///< of the painted map
};

Layout computeLayout(const segment::Mesh& mesh, const std::vector<Vec2d>& uv, const ErrorImageOptions& options) {
  const std::size_t nv = mesh.vertexCount();
  if (uv.size() != nv) {
    throw InvalidInputError("error image: uv has " + std::to_string(uv.size()) + " points, but the mesh has " +
                            std::to_string(nv) + " vertices");
  }
  if (!(options.pixelsPerUnit >= 0.0) || !std::isfinite(options.pixelsPerUnit)) {
    throw InvalidInputError("error image: pixelsPerUnit is " + shortest(options.pixelsPerUnit) +
                            ", expected a finite number ≥ 0 (0 = one pixel per voxel)");
  }
  if (options.maxSize < 1 || options.maxSize > kMaxImageSide) {
    throw InvalidInputError("error image: maxSize is " + std::to_string(options.maxSize) + ", expected 1.." +
                            std::to_string(kMaxImageSide) + " pixels");
  }
  for (std::size_t v = 0; v < nv; ++v) {
    if (!isFinite(uv[v])) {
      throw InvalidInputError("error image: uv of vertex " + std::to_string(v) + " is not finite (" +
                              shortest(uv[v].x) + ", " + shortest(uv[v].y) + ")");
    }
  }
  double area3 = 0.0, area2 = 0.0;
  double uMin = INFINITY, uMax = -INFINITY, vMin = INFINITY, vMax = -INFINITY;
  for (std::size_t f = 0; f < mesh.faceCount(); ++f) {
    const segment::Face& face = mesh.faces[f];
    for (int c = 0; c < 3; ++c) {
      if (face[c] >= nv) {
        throw InvalidInputError("error image: face " + std::to_string(f) + " references vertex " +
                                std::to_string(face[c]) + ", but the mesh has " + std::to_string(nv) + " vertices");
      }
      const Vec2d p = uv[face[c]];
      uMin = std::min(uMin, p.x);
      uMax = std::max(uMax, p.x);
      vMin = std::min(vMin, p.y);
      vMax = std::max(vMax, p.y);
    }
    const Vec3d q0 = mesh.positions[face[0]], q1 = mesh.positions[face[1]], q2 = mesh.positions[face[2]];
    area3 += 0.5 * norm(cross(q1 - q0, q2 - q0));
    area2 += 0.5 * std::abs(cross(uv[face[1]] - uv[face[0]], uv[face[2]] - uv[face[0]]));
  }
  if (!(area3 > 0.0) || !std::isfinite(area3) || !(area2 > 0.0) || !std::isfinite(area2)) {
    throw InvalidInputError("error image: the total 3D area (" + shortest(area3) + ") and uv area (" + shortest(area2) +
                            ") must be positive and finite");
  }
  Layout layout;
  layout.scale = std::sqrt(area3 / area2);
  layout.uMin = uMin * layout.scale;
  layout.vMax = vMax * layout.scale;
  const double extentU = (uMax - uMin) * layout.scale, extentV = (vMax - vMin) * layout.scale;
  const double longer = std::max(extentU, extentV);
  layout.pixelsPerUnit = options.pixelsPerUnit > 0.0 ? options.pixelsPerUnit : 1.0;
  if (options.pixelsPerUnit == 0.0 && longer * layout.pixelsPerUnit < double(options.minSize)) {
    layout.pixelsPerUnit = double(std::min(options.minSize, options.maxSize)) / longer;
  }
  if (longer * layout.pixelsPerUnit > double(options.maxSize)) layout.pixelsPerUnit = double(options.maxSize) / longer;
  const auto side = [&](double extent) {
    return std::clamp(int(std::ceil(extent * layout.pixelsPerUnit)), 1, options.maxSize);
  };
  layout.width = side(extentU);
  layout.height = side(extentV);
  return layout;
}

struct FixedPoint {
  std::int64_t x = 0, y = 0;
};

std::int64_t edgeFunction(FixedPoint a, FixedPoint b, FixedPoint p) {
  return (b.x - a.x) * (p.y - a.y) - (b.y - a.y) * (p.x - a.x);
}

/// Top-left rule (image y down, triangle oriented so that the interior has edge functions > 0):
/// points exactly on a left or top edge belong to the triangle.
bool ownsEdge(FixedPoint a, FixedPoint b) {
  const std::int64_t dx = b.x - a.x, dy = b.y - a.y;
  return dy < 0 || (dy == 0 && dx > 0);
}

std::int64_t floorDiv(std::int64_t a, std::int64_t b) { return a / b - ((a % b != 0) && ((a < 0) != (b < 0))); }

void paintMap(Image8& image, const segment::Mesh& mesh, const std::vector<Vec2d>& uv, const Layout& layout,
              const std::vector<double>& values, double rangeMin, double rangeMax, bool logScale) {
  const auto toFixed = [&](Vec2d p) {
    const double x = (p.x * layout.scale - layout.uMin) * layout.pixelsPerUnit;
    const double y = (layout.vMax - p.y * layout.scale) * layout.pixelsPerUnit;
    return FixedPoint{std::llround(x * double(kSubpixel)), std::llround(y * double(kSubpixel))};
  };
  const std::int64_t half = kSubpixel / 2;
  for (std::size_t f = 0; f < mesh.faceCount(); ++f) {
    const segment::Face& face = mesh.faces[f];
    std::array<FixedPoint, 3> t{toFixed(uv[face[0]]), toFixed(uv[face[1]]), toFixed(uv[face[2]])};
    const std::int64_t area = edgeFunction(t[0], t[1], t[2]);
    if (area == 0) continue;
    if (area < 0) std::swap(t[1], t[2]);
    // Bias 1 on owned edges: inside ⇔ e > 0, or e == 0 on an owned edge ⇔ e + bias > 0.
    const std::array<std::int64_t, 3> bias{ownsEdge(t[0], t[1]) ? 1 : 0, ownsEdge(t[1], t[2]) ? 1 : 0,
                                           ownsEdge(t[2], t[0]) ? 1 : 0};
    const std::int64_t minX = std::min({t[0].x, t[1].x, t[2].x}), maxX = std::max({t[0].x, t[1].x, t[2].x});
    const std::int64_t minY = std::min({t[0].y, t[1].y, t[2].y}), maxY = std::max({t[0].y, t[1].y, t[2].y});
    // Pixel i has its centre at i·kSubpixel + half.
    const int x0 = int(std::max<std::int64_t>(0, floorDiv(minX - half, kSubpixel)));
    const int x1 = int(std::min<std::int64_t>(layout.width - 1, floorDiv(maxX - half, kSubpixel) + 1));
    const int y0 = int(std::max<std::int64_t>(0, floorDiv(minY - half, kSubpixel)));
    const int y1 = int(std::min<std::int64_t>(layout.height - 1, floorDiv(maxY - half, kSubpixel) + 1));
    const double value = values[f];
    for (int y = y0; y <= y1; ++y) {
      for (int x = x0; x <= x1; ++x) {
        const FixedPoint p{std::int64_t(x) * kSubpixel + half, std::int64_t(y) * kSubpixel + half};
        if (edgeFunction(t[0], t[1], p) + bias[0] > 0 && edgeFunction(t[1], t[2], p) + bias[1] > 0 &&
            edgeFunction(t[2], t[0], p) + bias[2] > 0) {
          setPixel(image, x, y, valueColour(value, rangeMin, rangeMax, x, y, logScale));
        }
      }
    }
  }
}

/// Min and max labels with the fewest significant digits (≥ kMinLabelDigits) that tell them apart.
std::pair<std::string, std::string> rangeLabels(double rangeMin, double rangeMax) {
  std::pair<std::string, std::string> labels;
  for (int digits = kMinLabelDigits; digits <= kMaxLabelDigits; ++digits) {
    labels = {formatNumber(rangeMin, digits), formatNumber(rangeMax, digits)};
    if (labels.first != labels.second) break;
  }
  return labels;
}

struct LegendLayout {
  int textScale = 1, height = 0, minWidth = 0;
  bool infSwatch = false;
  std::string minLabel, maxLabel, note;
};

LegendLayout legendLayout(int mapWidth, double rangeMin, double rangeMax, bool infSwatch, const std::string& note) {
  LegendLayout legend;
  legend.note = note;
  legend.textScale = std::clamp(mapWidth / kTextScaleWidth, 1, kMaxTextScale);
  const int s = legend.textScale;
  legend.infSwatch = infSwatch;
  std::tie(legend.minLabel, legend.maxLabel) = rangeLabels(rangeMin, rangeMax);
  legend.height = (kLegendPad * 3 + kBarHeight + kGlyphHeight + kLegendPad) * s;
  const int labels = textWidth(legend.minLabel, s) + kLabelGap * s + textWidth(legend.maxLabel, s) +
                     (note.empty() ? 0 : textWidth(note, s) + kLabelGap * s);
  const int swatch = infSwatch ? kLegendPad * s + std::max(kBarHeight * s, textWidth("inf", s)) : 0;
  legend.minWidth = 2 * kLegendPad * s + std::max(labels, kMinBarWidth * s) + swatch;
  return legend;
}

void drawLegend(Image8& image, int top, const LegendLayout& legend) {
  const int s = legend.textScale;
  fillRect(image, 0, top, image.width(), image.height(), kLegendBackground);
  const int pad = kLegendPad * s;
  const int swatchWidth = std::max(kBarHeight * s, textWidth("inf", s));
  const int barLeft = pad;
  const int barRight = image.width() - pad - (legend.infSwatch ? swatchWidth + pad : 0);  // exclusive
  const int barTop = top + 2 * pad, barBottom = barTop + kBarHeight * s;
  const int barWidth = std::max(1, barRight - barLeft);
  for (int x = barLeft; x < barRight; ++x) {
    const double t = barWidth > 1 ? double(x - barLeft) / double(barWidth - 1) : 0.0;
    fillRect(image, x, barTop, x + 1, barBottom, colourAt(t));
  }
  const int textTop = barBottom + pad;
  drawText(image, legend.minLabel, barLeft, textTop, s, kTextColour);
  drawText(image, legend.maxLabel, barRight - textWidth(legend.maxLabel, s), textTop, s, kTextColour);
  if (!legend.note.empty()) {
    drawText(image, legend.note, barLeft + (barWidth - textWidth(legend.note, s)) / 2, textTop, s, kTextColour);
  }
  if (legend.infSwatch) {
    const int swatchLeft = barRight + pad;
    for (int y = barTop; y < barBottom; ++y) {
      for (int x = swatchLeft; x < swatchLeft + swatchWidth; ++x) {
        setPixel(image, x, y, valueColour(std::numeric_limits<double>::infinity(), 0.0, 1.0, x, y));
      }
    }
    drawText(image, "inf", swatchLeft + (swatchWidth - textWidth("inf", s)) / 2, textTop, s, kTextColour);
  }
}

Image8 paintWithLayout(const segment::Mesh& mesh, const std::vector<Vec2d>& uv, const Layout& layout,
                       const std::vector<double>& faceValues, double rangeMin, double rangeMax,
                       const ErrorImageOptions& options) {
  if (faceValues.size() != mesh.faceCount()) {
    throw InvalidInputError("error image: " + std::to_string(faceValues.size()) + " face values, but the mesh has " +
                            std::to_string(mesh.faceCount()) + " faces");
  }
  bool hasInf = false;
  for (std::size_t f = 0; f < faceValues.size(); ++f) {
    if (std::isnan(faceValues[f])) {
      throw InvalidInputError("error image: the value of face " + std::to_string(f) + " is NaN");
    }
    hasInf = hasInf || faceValues[f] == std::numeric_limits<double>::infinity();
  }
  if (!validRange(rangeMin, rangeMax)) {
    std::tie(rangeMin, rangeMax) = rangeFrom(finitePercentile(faceValues, 1, 0.0), faceValues);
  }
  int width = layout.width, height = layout.height;
  LegendLayout legend;
  if (options.legend) {
    legend = legendLayout(layout.width, rangeMin, rangeMax, hasInf, options.legendNote);
    width = std::max(width, legend.minWidth);
    height += legend.height;
  }
  Image8 image(width, height, 3, 0);
  fillRect(image, 0, 0, width, layout.height, kBackground);
  const bool logScale = options.scale == ErrorImageOptions::Scale::Log;
  if (logScale && !(rangeMin > 0.0)) {
    throw InvalidInputError("error image: a log colour scale needs a positive range, got [" + shortest(rangeMin) +
                            ", " + shortest(rangeMax) + "]");
  }
  paintMap(image, mesh, uv, layout, faceValues, rangeMin, rangeMax, logScale);
  if (options.legend) drawLegend(image, layout.height, legend);
  return image;
}

}  // namespace

Image8 paintFaceValues(const segment::Mesh& mesh, const std::vector<Vec2d>& uv, const std::vector<double>& faceValues,
                       double rangeMin, double rangeMax, const ErrorImageOptions& options) {
  return paintWithLayout(mesh, uv, computeLayout(mesh, uv, options), faceValues, rangeMin, rangeMax, options);
}

std::vector<ErrorImageInfo> writeErrorImages(const std::filesystem::path& folder, const segment::Mesh& mesh,
                                             const std::vector<Vec2d>& uv, const DistortionMetrics& metrics,
                                             const ErrorImageOptions& options) {
  const std::size_t nf = mesh.faceCount();
  struct Quantity {
    const char* file;
    const char* name;
    const std::vector<double>* values;
    double lowerEnd;  ///< of the range taken from the data: [max(lowerEnd, p1), max(p99, lower + ε)]
    bool logScale;    ///< colours follow log(value)
  };
  const std::array<Quantity, 3> quantities{
      {{"l2_stretch.png", "l2_stretch", &metrics.faceL2, 1.0, true},
       {"area_error.png", "area_error", &metrics.faceAreaError, 0.0, false},
       {"angle_error.png", "angle_error_deg", &metrics.faceAngleErrorDeg, 0.0, false}}};
  for (const Quantity& q : quantities) {
    if (q.values->size() != nf) {
      throw InvalidInputError(fileMessage(folder, std::string("metrics hold ") + std::to_string(q.values->size()) +
                                                      " per-face " + q.name + " values, but the mesh has " +
                                                      std::to_string(nf) +
                                                      " faces (compute them with MetricsOptions::perFace)"));
    }
  }
  const Layout layout = computeLayout(mesh, uv, options);
  std::error_code ec;
  std::filesystem::create_directories(folder, ec);
  if (ec || !std::filesystem::is_directory(folder)) {
    throw IoError(fileMessage(folder, "cannot create the output folder" + (ec ? ": " + ec.message() : std::string())));
  }

  std::vector<ErrorImageInfo> infos;
  nlohmann::json images = nlohmann::json::array();
  for (const Quantity& q : quantities) {
    const bool given = validRange(options.rangeMin, options.rangeMax);
    const auto [lo, hi] = given
                              ? std::pair<double, double>{options.rangeMin, options.rangeMax}
                              : rangeFrom(std::max(q.lowerEnd, finitePercentile(*q.values, 1, q.lowerEnd)), *q.values);
    ErrorImageOptions o = options;
    // The stretch is heavy-tailed: its colours follow log L2 so the bulk of the map is not one colour.
    o.scale = q.logScale && lo > 0.0 ? ErrorImageOptions::Scale::Log : ErrorImageOptions::Scale::Linear;
    if (o.legendNote.empty()) {
      o.legendNote = std::string(given ? "" : "P1-P99") +
                     (o.scale == ErrorImageOptions::Scale::Log ? (given ? "LOG" : " LOG") : "");
    }
    const Image8 image = paintWithLayout(mesh, uv, layout, *q.values, lo, hi, o);
    ErrorImageInfo info;
    info.path = folder / q.file;
    info.quantity = q.name;
    info.rangeMin = lo;
    info.rangeMax = hi;
    info.scale = o.scale;
    info.width = image.width();
    info.height = image.height();
    writePng(info.path, image,
             {{"unfurl:quantity", q.name},
              {"unfurl:range", shortest(lo) + " " + shortest(hi)},
              {"unfurl:colormap", kColourMapName}});
    images.push_back({{"file", q.file},
                      {"quantity", q.name},
                      {"range", {lo, hi}},
                      {"range_rule", given ? "given" : "p1-p99 of the face values (L2 at least 1)"},
                      {"scale", o.scale == ErrorImageOptions::Scale::Log ? "log" : "linear"},
                      {"size", {info.width, info.height}},
                      {"mapSize", {layout.width, layout.height}},
                      {"legend", options.legend}});
    infos.push_back(std::move(info));
  }

  nlohmann::json json;
  json["colormap"] = kColourMapName;
  json["pixelsPerUnit"] = layout.pixelsPerUnit;
  json["uvScale"] = layout.scale;
  json["vAxis"] = "up (image row 0 is the largest v)";
  json["background"] = {kBackground[0], kBackground[1], kBackground[2]};
  json["infinityMarker"] = {{"colour", {kInfMarker[0], kInfMarker[1], kInfMarker[2]}},
                            {"pattern", "diagonal stripes of the marker and the top colour"}};
  json["clamping"] = "values outside the range take the end colours";
  json["images"] = images;
  writeTextFile(folder / "error_images.json", json.dump(2) + "\n");
  return infos;
}

}  // namespace unfurl::flatten
