#pragma once
// Internal: the phantom's built-in passage and the layout of text in the pixel font
// (unfurl/core/pixel_font.hpp) in lines and columns in sheet coordinates (s along the sheet, h up),
// with the ground-truth ink image. No third-party headers.

#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "unfurl/core/image.hpp"
#include "unfurl/core/pixel_font.hpp"
#include "unfurl/phantom/phantom_volume.hpp"

namespace unfurl::phantom::detail {

/// The built-in passage (our own text; upper case, every character has a glyph).
std::string_view builtInPassage() noexcept;

/// Text laid out on a sheet of length × height (voxels) following PhantomTextOptions.
/// Immutable once built; const members are thread-safe.
class TextLayout {
public:
  /// \throw InvalidInputError for non-finite or inconsistent options, or a character without a
  /// glyph (naming it and its position in the text).
  TextLayout(const PhantomTextOptions& options, double sheetLength, double sheetHeight, std::uint64_t seed);

  const PhantomTextOptions& options() const noexcept { return m_options; }
  double sheetLength() const noexcept { return m_length; }
  double sheetHeight() const noexcept { return m_height; }
  int columns() const noexcept { return m_columns; }
  int linesPerColumn() const noexcept { return m_linesPerColumn; }
  int charactersPerLine() const noexcept { return m_charsPerLine; }
  /// Every non-empty line, column by column, top to bottom.
  const std::vector<PhantomTextLine>& lines() const noexcept { return m_lines; }

  /// 1 where a glyph dot covers (s, h), else 0. A dot covers a half-open cell s ∈ [a, b),
  /// h ∈ [c, d) (the same convention as the image's pixels).
  int inkAt(double s, double h) const noexcept;

  /// The ground-truth ink image: ceil(length) × ceil(height) pixels, pixel (x, y) = 255 if
  /// inkAt(x + 0.5, height − y − 0.5), else 0. Pixel (x, y) covers s ∈ [x, x + 1),
  /// h ∈ [height − y − 1, height − y): top row = top of the sheet, text upright, left to right.
  Image8 renderInkImage() const;

private:
  PhantomTextOptions m_options;
  double m_length = 0.0, m_height = 0.0;
  int m_columns = 0, m_linesPerColumn = 0, m_charsPerLine = 0;
  double m_advance = 0.0, m_lineAdvance = 0.0, m_columnPitch = 0.0;
  double m_glyphWidth = 0.0, m_glyphHeight = 0.0;
  std::vector<std::string> m_grid;  // column-major: m_grid[column · linesPerColumn + line]
  std::vector<PhantomTextLine> m_lines;
};

}  // namespace unfurl::phantom::detail
