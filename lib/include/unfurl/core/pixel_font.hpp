#pragma once
// The one built-in 5 × 7 pixel font (drawn for this project): A–Z, 0–9, space, . , ; : - ' + and
// the lower-case a e f i n that number labels need ("inf", "nan", "1e-05"). Used by the phantom's
// text (phantom/) and the error images' legends (flatten/). No third-party headers.
#include <string_view>

namespace unfurl {

inline constexpr int kFontColumns = 5;  ///< dots per glyph row
inline constexpr int kFontRows = 7;     ///< rows per glyph

/// True if the font draws c.
bool hasGlyph(char c) noexcept;
/// Whether dot (column, row) of glyph c is inked; row 0 is the top row, column 0 the left one.
/// False for characters without a glyph and for dots outside the 5 × 7 cell.
bool glyphDot(char c, int column, int row) noexcept;
/// The characters the font draws, in a fixed order (for tests and messages).
std::string_view fontCharacters() noexcept;

}  // namespace unfurl
