#pragma once
// The scroll phantom as a CT-like volume: the rolled sheet of unfurl::SpiralSheet given a
// thickness, a papyrus-like fibre texture and noise, with ink — text drawn with a small built-in
// bitmap font — as a thin dense layer on the recto, and air (exactly 0) everywhere else. Together
// with the segment meshes cut from the same sheet (makePhantomSegments, sheet.hpp) and the
// ground-truth ink image, it is a scan whose answer is known.
//
// Coordinates: voxel (i, j, k) is centred at index (i, j, k), the space the segment meshes live in;
// the volume covers the sheet's bounding box plus a margin, in non-negative index space.
//
// Ground truth: the ink image has 1 px = 1 voxel of sheet coordinates. Pixel (x, y) covers
// s ∈ [x, x + 1), h ∈ [H − y − 1, H − y) with H = sheet height: the top image row is the top of the
// sheet (z up), s grows to the right, so the text in the image reads upright, left to right. That is
// also how the recto reads seen from outside the roll: a viewer looking at the sheet against its
// normal (normal = tangent × z) with z up has the tangent, i.e. growing s, to the right. A pixel is
// 255 (ink) when the glyph layout inks its centre (s, h) = (x + 0.5, H − y − 0.5), else 0; the
// sheet point is SpiralSheet::point(s, h), the ink lies on it at offsets
// [thickness / 2, thickness / 2 + inkThickness] along SpiralSheet::normal(s).
//
// Determinism: everything is a function of the parameters (the sheet's own seed for its waviness,
// `seed` for texture, noise and the text's starting points): the same parameters give the same
// voxels whatever the thread count.

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "unfurl/core/image.hpp"
#include "unfurl/core/math.hpp"
#include "unfurl/core/progress.hpp"
#include "unfurl/phantom/sheet.hpp"
#include "unfurl/volume/volume.hpp"

namespace unfurl::phantom {

/// Layout of the text on the recto, in sheet coordinates (voxels). Glyphs are 5 × 7 dots of the
/// built-in font (A–Z, 0–9, space and . , ; : - '; lower case is drawn as upper case). Lines are
/// filled word by word (a word longer than a line is split), left-aligned, from the top margin
/// down; columns follow each other along s from marginStart, as the columns of a scroll do.
/// With integer dot size, spacings and margins (the defaults) every dot covers whole pixels of
/// the ground-truth image.
struct PhantomTextOptions {
  /// The text. Empty: the built-in passage, every column starting at a word the seed chooses and
  /// running on through it (wrapping around at its end). Otherwise the text flows from its start
  /// through the columns in order ('\n' breaks a line) and the columns after its end stay blank.
  std::string text;
  double dotSize = 3.0;        ///< side of a glyph dot (voxels, ≥ 1): glyphs are 5·dot × 7·dot
  double letterSpacing = 3.0;  ///< blank between neighbouring glyphs (voxels)
  double lineSpacing = 9.0;    ///< blank between lines (voxels)
  double columnWidth = 180.0;  ///< extent of a column along s (voxels)
  double columnGap = 42.0;     ///< blank between columns along s (voxels)
  double marginStart = 40.0;   ///< blank before the first column, from s = 0 (voxels)
  double marginEnd = 40.0;     ///< blank after the last column, up to s = length (voxels)
  double marginTop = 16.0;     ///< blank above the first line, from h = height (voxels)
  double marginBottom = 16.0;  ///< blank below the last line, from h = 0 (voxels)
};

/// One laid-out line of text: its glyph cells span s ∈ [s0, s1), h ∈ [h0, h1).
struct PhantomTextLine {
  int column = 0;  ///< column index along s, from 0
  int line = 0;    ///< line index in the column, 0 = top
  double s0 = 0.0, s1 = 0.0, h0 = 0.0, h1 = 0.0;
  std::string text;  ///< the characters drawn (upper case)
};

struct PhantomVolumeParams {
  SpiralSheetParams sheet;    ///< the geometry, shared with the segment meshes
  double thickness = 6.0;     ///< sheet thickness (voxels), centred on the mid-surface
  double inkThickness = 1.5;  ///< ink layer on the recto surface (voxels)
  double margin = 4.0;        ///< air around the sheet's bounding box (voxels; cut at index 0)
  /// Intensities, in 16-bit CT-like units (values are rounded and clamped to [0, 65535]).
  double papyrusLevel = 24000.0;
  double fibreContrast = 0.15;   ///< peak relative fibre texture: papyrus ∈ level · [1 − c, 1 + c]
  double fibreLength = 30.0;     ///< correlation length of the texture along the fibres (voxels)
  double fibreWidth = 1.5;       ///< correlation length across the fibres (voxels)
  double inkContrast = 16000.0;  ///< ink reads papyrusLevel + inkContrast
  double noiseSigma = 1200.0;    ///< Gaussian noise on material voxels (scaled by their fill)
  PhantomTextOptions text;
  double voxelSizeUm = 7.91;  ///< recorded in the volume's metadata (the Herculaneum scans' size)
  std::uint64_t seed = 1;     ///< texture, noise and text starting points
};

struct PhantomVolume {
  volume::Volume volume;                 ///< threshold 1: air is inactive (background 0)
  Image8 inkImage;                       ///< ground truth (255 = ink), see the convention above
  std::array<int, 3> indexMin{0, 0, 0};  ///< first voxel of the extent
  std::array<int, 3> dims{0, 0, 0};      ///< extent in voxels
  std::vector<PhantomTextLine> text;     ///< every non-empty line drawn
  double seconds = 0.0;                  ///< time to generate and build
};

/// Sheet coordinates (s, h) of the centre of ground-truth pixel (x, y) of a sheet of height H.
inline Vec2d inkPixelCentre(int x, int y, double sheetHeight) {
  return {double(x) + 0.5, sheetHeight - double(y) - 0.5};
}

/// Where the centre of pixel (x, y) of the ground-truth ink image lies on the sheet in the volume:
/// (s, h) = (x + ½, y + ½). The text is placed for unfurl's default orientation (README,
/// "Orientation"): its first line (row 0) at the lowest slices, so that the default render (−z up,
/// seen looking along the segments' normals) reads upright, as real scans of that kind do.
inline Vec2d inkSheetPoint(int x, int y) { return {double(x) + 0.5, double(y) + 0.5}; }

/// Generates the phantom volume slice by slice into a VolumeBuilder (memory: the grid plus one
/// slice). Progress stage "phantom volume" per slice.
/// \throw InvalidInputError for bad parameters (naming the parameter), OutOfMemoryError for an
/// extent beyond the generator's limits, CancelledError.
PhantomVolume makePhantomVolume(const PhantomVolumeParams& params, const Progress& progress = {});

}  // namespace unfurl::phantom
