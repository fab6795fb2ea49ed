#include "text_layout.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <string>

#include "unfurl/core/error.hpp"
#include "unfurl/core/pixel_font.hpp"

namespace unfurl::phantom::detail {
namespace {

// Our own passage: an evening in a Herculaneum villa. Every character has a glyph (tested).
constexpr std::string_view kPassage =
    "THE SEA WIND CAME UP THE HILL AT DUSK, AND THE SCRIBE SET DOWN HIS REED. NINE COLUMNS WERE DONE SINCE "
    "MORNING; THE TENTH COULD WAIT. ON THE TABLE STOOD A JAR OF OLIVES, A WAX TABLET AND A BRONZE INKPOT. "
    "BELOW THE TERRACE THE FIG TREES HUNG HEAVY, AND A BOY WAS SINGING AN OLD SONG ABOUT SHIPS THAT SAILED "
    "WEST AND NEVER CAME HOME. HE ROLLED THE SHEET WITH CARE, TIED IT WITH A LINEN THREAD AND LAID IT ON THE "
    "SHELF BESIDE THE OTHERS: 14 ROLLS OF VERSE, 3 OF LETTERS, 27 OF ACCOUNTS. THE LAMP WAS LOW. SOMEWHERE A "
    "DOG BARKED TWICE - THEN ONLY THE SOUND OF THE WAVES. IT WAS THE LAST QUIET EVENING OF THE YEAR; IN THE "
    "MORNING THE MOUNTAIN WOULD SPEAK, AND THE SHELVES WOULD SLEEP UNDER ASH FOR EIGHTEEN CENTURIES, WAITING "
    "FOR SOMEONE TO READ THEM WITHOUT OPENING A SINGLE PAGE. THE SCRIBE'S NAME IS LOST, BUT HIS QUICK, EVEN "
    "HAND IS NOT: 0 ERRORS IN 5869 LINES.";

std::uint64_t mix(std::uint64_t z) {  // splitmix64's finalizer
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
  return z ^ (z >> 31);
}

void require(bool ok, const std::string& what) {
  if (!ok) throw InvalidInputError("phantom text: " + what);
}

const std::string kLineBreak = "\n";

// Splits text into words; "\n" tokens are forced line breaks. Lower case becomes upper case.
std::vector<std::string> tokenize(std::string_view text) {
  std::vector<std::string> words;
  std::string word;
  const auto flush = [&] {
    if (!word.empty()) words.push_back(std::move(word));
    word.clear();
  };
  for (std::size_t i = 0; i < text.size(); ++i) {
    char c = text[i];
    if (c >= 'a' && c <= 'z') c = char(c - 'a' + 'A');
    if (c == '\n') {
      flush();
      words.push_back(kLineBreak);
    } else if (c == ' ' || c == '\t' || c == '\r') {
      flush();
    } else if (hasGlyph(c)) {
      word.push_back(c);
    } else {
      char what[160];
      std::snprintf(what, sizeof what,
                    "character 0x%02X at byte %zu has no glyph (the font draws A-Z, 0-9, space and . , ; : - ' +)",
                    unsigned(std::uint8_t(c)), i);
      throw InvalidInputError(std::string("phantom text: ") + what);
    }
  }
  flush();
  return words;
}

// A position in the word stream: word index and characters of it already drawn (split words).
struct Flow {
  std::size_t word = 0, offset = 0;
};

// Fills one line of at most `width` characters from the flow. `cyclic` wraps around at the end.
std::string fillLine(const std::vector<std::string>& words, Flow& flow, int width, bool cyclic) {
  std::string line;
  const std::size_t limit = std::size_t(width);
  while (true) {
    if (flow.word >= words.size()) {
      if (!cyclic || words.empty()) break;
      flow = {};
    }
    const std::string& word = words[flow.word];
    if (word == kLineBreak) {
      ++flow.word;
      break;
    }
    const std::string_view rest = std::string_view(word).substr(flow.offset);
    if (line.empty()) {
      if (rest.size() <= limit) {
        line = rest;
        flow = {flow.word + 1, 0};
        continue;
      }
      line = rest.substr(0, limit);  // a word longer than the line: split it
      flow.offset += limit;
      break;
    }
    if (line.size() + 1 + rest.size() > limit) break;
    line += ' ';
    line += rest;
    flow = {flow.word + 1, 0};
  }
  return line;
}

}  // namespace

std::string_view builtInPassage() noexcept { return kPassage; }

TextLayout::TextLayout(const PhantomTextOptions& options, double sheetLength, double sheetHeight, std::uint64_t seed)
    : m_options(options), m_length(sheetLength), m_height(sheetHeight) {
  const auto& o = options;
  require(std::isfinite(sheetLength) && sheetLength > 0 && std::isfinite(sheetHeight) && sheetHeight > 0,
          "the sheet must have a positive length and height");
  require(std::isfinite(o.dotSize) && o.dotSize >= 1.0 && o.dotSize <= 1000.0,
          "dot size must be in [1, 1000] voxels (the ground truth has 1 px = 1 voxel)");
  require(std::isfinite(o.letterSpacing) && o.letterSpacing >= 0, "letter spacing must be ≥ 0");
  require(std::isfinite(o.lineSpacing) && o.lineSpacing >= 0, "line spacing must be ≥ 0");
  require(std::isfinite(o.columnWidth) && o.columnWidth > 0, "column width must be positive");
  require(std::isfinite(o.columnGap) && o.columnGap >= 0, "column gap must be ≥ 0");
  require(std::isfinite(o.marginStart) && o.marginStart >= 0 && std::isfinite(o.marginEnd) && o.marginEnd >= 0 &&
              std::isfinite(o.marginTop) && o.marginTop >= 0 && std::isfinite(o.marginBottom) && o.marginBottom >= 0,
          "margins must be ≥ 0");
  const double pixels = std::ceil(sheetLength) * std::ceil(sheetHeight);
  if (!(pixels <= double(1 << 30))) {
    throw OutOfMemoryError("phantom text: the sheet's ground-truth image would have " + std::to_string(pixels) +
                           " pixels (limit 2^30)");
  }

  m_glyphWidth = kFontColumns * o.dotSize;
  m_glyphHeight = kFontRows * o.dotSize;
  m_advance = m_glyphWidth + o.letterSpacing;
  m_lineAdvance = m_glyphHeight + o.lineSpacing;
  m_columnPitch = o.columnWidth + o.columnGap;
  const auto count = [](double room, double step) { return room >= 0 ? int(std::floor(room / step)) : 0; };
  m_charsPerLine = count(o.columnWidth + o.letterSpacing, m_advance);
  m_linesPerColumn = count(sheetHeight - o.marginTop - o.marginBottom + o.lineSpacing, m_lineAdvance);
  m_columns = count(sheetLength - o.marginStart - o.marginEnd + o.columnGap, m_columnPitch);
  if (m_charsPerLine <= 0 || m_linesPerColumn <= 0 || m_columns <= 0) {
    m_charsPerLine = m_linesPerColumn = m_columns = 0;  // no room for a single column: no text
    return;
  }

  const bool builtIn = o.text.empty();
  const std::vector<std::string> words = tokenize(builtIn ? kPassage : std::string_view(o.text));
  m_grid.resize(std::size_t(m_columns) * std::size_t(m_linesPerColumn));
  Flow flow;
  for (int c = 0; c < m_columns; ++c) {
    if (builtIn) flow = {std::size_t(mix(seed * 0x9e3779b97f4a7c15ULL + std::uint64_t(c) + 1) % words.size()), 0};
    for (int j = 0; j < m_linesPerColumn; ++j) {
      std::string line = fillLine(words, flow, m_charsPerLine, builtIn);
      if (line.empty()) continue;
      PhantomTextLine out;
      out.column = c;
      out.line = j;
      out.s0 = o.marginStart + c * m_columnPitch;
      out.s1 = out.s0 + double(line.size()) * m_advance - o.letterSpacing;
      out.h1 = sheetHeight - o.marginTop - j * m_lineAdvance;
      out.h0 = out.h1 - m_glyphHeight;
      out.text = line;
      m_lines.push_back(std::move(out));
      m_grid[std::size_t(c) * std::size_t(m_linesPerColumn) + std::size_t(j)] = std::move(line);
    }
  }
}

int TextLayout::inkAt(double s, double h) const noexcept {
  if (m_columns == 0 || !(std::isfinite(s) && std::isfinite(h))) return 0;
  const double u = s - m_options.marginStart;
  if (u < 0.0) return 0;
  const double column = std::floor(u / m_columnPitch);
  if (column >= m_columns) return 0;
  const double x = u - column * m_columnPitch;  // along the column, from its start
  const double slot = std::floor(x / m_advance);
  if (slot >= m_charsPerLine) return 0;
  const double gx = x - slot * m_advance;
  if (gx >= m_glyphWidth) return 0;
  // Down from the top of the first line; a cell covers h ∈ [bottom, top), i.e. t ∈ (t0, t1].
  const double t = (m_height - m_options.marginTop) - h;
  if (t <= 0.0) return 0;
  const double line = std::ceil(t / m_lineAdvance) - 1.0;
  if (line >= m_linesPerColumn) return 0;
  const double gy = t - line * m_lineAdvance;
  if (gy > m_glyphHeight) return 0;
  const std::string& text = m_grid[std::size_t(column) * std::size_t(m_linesPerColumn) + std::size_t(line)];
  if (slot >= double(text.size())) return 0;
  const int dotColumn = std::min(int(gx / m_options.dotSize), kFontColumns - 1);
  const int dotRow = std::clamp(int(std::ceil(gy / m_options.dotSize)) - 1, 0, kFontRows - 1);
  return glyphDot(text[std::size_t(slot)], dotColumn, dotRow) ? 1 : 0;
}

Image8 TextLayout::renderInkImage() const {
  const int width = int(std::ceil(m_length)), height = int(std::ceil(m_height));
  Image8 image(width, height, 1, 0);
  if (m_lines.empty()) return image;
  for (int y = 0; y < height; ++y) {
    std::uint8_t* row = image.row(y);
    const double h = m_height - double(y) - 0.5;
    for (int x = 0; x < width; ++x) row[x] = inkAt(double(x) + 0.5, h) ? 255 : 0;
  }
  return image;
}

}  // namespace unfurl::phantom::detail
