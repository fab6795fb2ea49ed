#pragma once
// Internal: the phantom volume as slices of 16-bit integer values (as floats): each slice is
// computed on demand, in parallel over its rows, from the analytic sheet — no stored volume.
// makePhantomVolume (phantom_volume.cpp) feeds it into a VolumeBuilder.
//
// The model, per voxel centre p, with (s, h, offset d, beyond) = SpiralSheet::locate(p), T the
// thickness and t the ink thickness (all ramps are linear over 1 voxel, centred on the surface):
//   sheet fill  = ramp(T/2 − |d|) · ramp(min(s, L − s) − beyond) · ramp(min(h, H − h))
//   ink fill    = ramp(min(d − T/2, T/2 + t − d)) · ink(s, h) · (the same two edge ramps)
//   value       = papyrus · (1 + c · fibre) · sheet fill + (papyrus + ink contrast) · ink fill
//                 + σ · gauss(i, j, k) · min(1, sheet fill + ink fill)
// rounded and clamped to [0, 65535]; 0 wherever both fills are 0 (air). ramp(x) = clamp(x + ½, 0, 1).
// ink(s, h) is the bilinear interpolation of the ground-truth image at its pixel centres: with the
// default integer layout, exactly the area of a 1-voxel square around (s, h) covered by glyph dots.
// fibre ∈ [−1, 1] is smooth value noise stretched along s on the recto half (d > 0) and along h on
// the verso half (d < 0) — papyrus is two crossed layers — blended over 1 voxel at d = 0.
// gauss and the fibre lattice are hashes of the seed and the integer coordinates: no shared state,
// so every voxel is the same whatever the thread count or the order slices are read in.
//
// Speed: the sheet is an extrusion along z, so locate's answer depends on z only through h and the
// bump; the constructor locates every (x, y) column once (in parallel) and readSlice reuses it.

#include <array>
#include <cstdint>
#include <vector>

#include "text_layout.hpp"
#include "unfurl/core/image.hpp"
#include "unfurl/core/math.hpp"
#include "unfurl/phantom/phantom_volume.hpp"
#include "unfurl/phantom/sheet.hpp"

namespace unfurl::phantom::detail {

class PhantomSlices {
public:
  /// Validates the parameters, lays out the text, renders the ground truth and locates every
  /// column of the extent. \throw InvalidInputError naming a bad parameter; OutOfMemoryError when
  /// the extent exceeds 2^25 columns or 65536 slices.
  explicit PhantomSlices(const PhantomVolumeParams& params);

  /// Slice z (0 ≤ z < depth, index z + indexMin()[2]) as width × height integer-valued floats.
  /// Any order (the source is random-access). \throw InvalidInputError for z out of range.
  void readSlice(int z, float* out);

  const PhantomVolumeParams& params() const noexcept { return m_params; }
  const SpiralSheet& sheet() const noexcept { return m_sheet; }
  const TextLayout& text() const noexcept { return m_text; }
  /// Index of voxel (0, 0) of slice 0, and the extent in voxels.
  const std::array<int, 3>& indexMin() const noexcept { return m_indexMin; }
  std::array<int, 3> dims() const noexcept { return {m_info.width, m_info.height, m_info.depth}; }
  /// The ground-truth ink image (255 = ink), see phantom_volume.hpp for the convention.
  const Image8& inkImage() const noexcept { return m_inkImage; }

  /// 1 where the text's glyphs ink sheet point (s, h), else 0.
  int inkAt(double s, double h) const noexcept { return m_text.inkAt(s, h); }
  /// The in-plane ink fill at (s, h) ∈ [0, 1] used by the volume (bilinear in the image).
  double inkCoverage(double s, double h) const noexcept;

  /// The value readSlice writes for voxel (i, j, k) (index space), computed from scratch with
  /// SpiralSheet::locate at the voxel centre. Voxels outside the extent are air too.
  float voxelValue(int i, int j, int k) const;
  /// The noise-free value at any index-space point (before rounding).
  double meanValue(const Vec3d& p) const;

private:
  struct Column {
    double s = 0.0, offset = 0.0, beyond = 0.0;  // SpiralSheet::locate at h = 0
    bool material = false;                       // some z of this column may hold material
  };
  // The value of the voxel at global index (i, j, k) lying at `at`; noise only when `noisy`.
  double value(const SheetLocation& at, int i, int j, int k, bool noisy) const;
  static float quantize(double v);

  PhantomVolumeParams m_params;
  SpiralSheet m_sheet;
  TextLayout m_text;
  Image8 m_inkImage;
  bool m_anyInk = false;
  struct Extent {
    int width = 0, height = 0, depth = 0;
  } m_info;
  std::array<int, 3> m_indexMin{0, 0, 0};
  std::vector<Column> m_columns;  // width × height, row-major
};

}  // namespace unfurl::phantom::detail
