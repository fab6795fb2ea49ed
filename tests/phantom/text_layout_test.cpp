#include "text_layout.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <set>
#include <string>

#include "phantom_fixtures.hpp"
#include "test_support.hpp"
#include "unfurl/core/error.hpp"

using namespace unfurl;
using namespace unfurl::phantom;
using namespace unfurl::phantom::detail;

namespace {

int inkDots(char c) {
  int n = 0;
  for (int row = 0; row < kFontRows; ++row) {
    for (int col = 0; col < kFontColumns; ++col) n += glyphDot(c, col, row);
  }
  return n;
}

std::string glyphBits(char c) {
  std::string bits;
  for (int row = 0; row < kFontRows; ++row) {
    for (int col = 0; col < kFontColumns; ++col) bits += glyphDot(c, col, row) ? '#' : '.';
  }
  return bits;
}

// A layout with 1-voxel dots, so that the image shows the glyphs dot for dot.
PhantomTextOptions unitDots(const std::string& text) {
  return {.text = text,
          .dotSize = 1.0,
          .letterSpacing = 1.0,
          .lineSpacing = 2.0,
          .columnWidth = 40.0,
          .columnGap = 10.0,
          .marginStart = 5.0,
          .marginEnd = 5.0,
          .marginTop = 3.0,
          .marginBottom = 3.0};
}

}  // namespace

TEST(PixelFont, DrawsTheDocumentedCharacters) {
  std::string expected = "ABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789 .,;:-'+aefin";
  std::string have(fontCharacters());
  std::sort(expected.begin(), expected.end());
  std::sort(have.begin(), have.end());
  EXPECT_EQ(have, expected);
  EXPECT_FALSE(hasGlyph('b'));
  EXPECT_FALSE(hasGlyph('!'));
  EXPECT_FALSE(hasGlyph('\0'));
  EXPECT_FALSE(glyphDot('!', 0, 0));
  EXPECT_FALSE(glyphDot('A', -1, 0));
  EXPECT_FALSE(glyphDot('A', 0, kFontRows));
}

TEST(PixelFont, EveryCharacterOfThePassageHasAGlyphWithInk) {
  const std::string_view passage = builtInPassage();
  EXPECT_GT(passage.size(), 500u);
  std::set<char> used;
  for (char c : passage) {
    ASSERT_TRUE(hasGlyph(c)) << "'" << c << "'";
    used.insert(c);
  }
  for (char c : used) {
    if (c == ' ') continue;
    EXPECT_GT(inkDots(c), 0) << "'" << c << "'";
  }
  EXPECT_EQ(inkDots(' '), 0);
  // The passage exercises every upper-case letter, digit and mark of the font (the lower-case
  // letters and '+' are the error images' number labels).
  for (char c : fontCharacters()) {
    if (std::string_view("+aefin").find(c) == std::string_view::npos) {
      EXPECT_TRUE(used.count(c)) << "'" << c << "' unused";
    }
  }
}

TEST(PixelFont, GlyphsArePairwiseDistinct) {
  std::set<std::string> seen;
  for (char c : fontCharacters()) EXPECT_TRUE(seen.insert(glyphBits(c)).second) << "'" << c << "' repeats a glyph";
}

TEST(PixelFont, KnownGlyphShapes) {
  EXPECT_EQ(glyphBits('T'), "#####..#....#....#....#....#....#..");
  EXPECT_EQ(glyphBits('L'), "#....#....#....#....#....#....#####");
  EXPECT_EQ(glyphBits('-'), "...............#####...............");
  EXPECT_EQ(inkDots('H'), 17);
}

TEST(TextLayout, DrawsAGlyphUprightAtItsPlaceInTheImage) {
  const double height = 20.0;
  const TextLayout layout(unitDots("LT"), 100.0, height, 1);
  ASSERT_EQ(layout.lines().size(), 1u);
  const PhantomTextLine& line = layout.lines()[0];
  EXPECT_EQ(line.text, "LT");
  EXPECT_EQ(line.s0, 5.0);
  EXPECT_EQ(line.s1, 5.0 + 5.0 + 1.0 + 5.0);
  EXPECT_EQ(line.h1, height - 3.0);
  EXPECT_EQ(line.h0, height - 3.0 - 7.0);
  const Image8 image = layout.renderInkImage();
  ASSERT_EQ(image.width(), 100);
  ASSERT_EQ(image.height(), 20);
  // The image shows the glyphs as drawn: top row first (the sheet's top), left to right.
  for (int y = 0; y < image.height(); ++y) {
    for (int x = 0; x < image.width(); ++x) {
      bool ink = false;
      const int row = y - 3;
      if (row >= 0 && row < kFontRows) {
        if (x >= 5 && x < 10) ink = glyphDot('L', x - 5, row);
        if (x >= 11 && x < 16) ink = glyphDot('T', x - 11, row);
      }
      ASSERT_EQ(image.at(x, y), ink ? 255 : 0) << "pixel " << x << ", " << y;
    }
  }
  // The bottom bar of the L is the lower h: the text is upright in sheet coordinates (h up).
  EXPECT_EQ(layout.inkAt(9.5, height - 3.0 - 6.5), 1);   // bottom-right dot of L
  EXPECT_EQ(layout.inkAt(9.5, height - 3.0 - 0.5), 0);   // top-right of L is blank
  EXPECT_EQ(layout.inkAt(15.5, height - 3.0 - 0.5), 1);  // top-right of T
}

TEST(TextLayout, CellsAreHalfOpenLikeThePixels) {
  const TextLayout layout(unitDots("I"), 100.0, 20.0, 1);
  // I's top row is ".###.": dots at s ∈ [6, 9), top row h ∈ [16, 17).
  EXPECT_EQ(layout.inkAt(6.0, 16.0), 1);
  EXPECT_EQ(layout.inkAt(5.999, 16.5), 0);
  EXPECT_EQ(layout.inkAt(9.0, 16.5), 0);
  EXPECT_EQ(layout.inkAt(8.999, 16.999), 1);
  EXPECT_EQ(layout.inkAt(7.5, 17.0), 0);
}

TEST(TextLayout, ImageHasInkExactlyWhereInkAtSays) {
  PhantomTextOptions o;  // the defaults, built-in passage
  const double length = 2073.4, height = 200.0;
  const TextLayout layout(o, length, height, 7);
  const Image8 image = layout.renderInkImage();
  ASSERT_EQ(image.width(), 2074);
  ASSERT_EQ(image.height(), 200);
  std::size_t ink = 0;
  ASSERT_NO_FATAL_FAILURE(test::expectInkImage(
      image, height, [&](double s, double h) { return layout.inkAt(s, h); }, [](int, int) {}, ink));
  EXPECT_GT(ink, 10000u);
  // The defaults: 9 columns of 5 lines of 10 characters on this sheet.
  EXPECT_EQ(layout.columns(), 9);
  EXPECT_EQ(layout.linesPerColumn(), 5);
  EXPECT_EQ(layout.charactersPerLine(), 10);
  // Integer layout: inside a dot the whole pixel is inked (corners too).
  for (int y = 0; y < image.height(); y += 3) {
    for (int x = 0; x < image.width(); x += 3) {
      if (!image.at(x, y)) continue;
      const double s = x, h = height - y - 1;
      ASSERT_EQ(layout.inkAt(s + 1e-6, h + 1e-6), 1);
      ASSERT_EQ(layout.inkAt(s + 1 - 1e-6, h + 1 - 1e-6), 1);
    }
  }
}

TEST(TextLayout, ColumnsFollowEachOtherAlongSAndLinesGoDown) {
  const TextLayout layout(PhantomTextOptions{}, 2073.4, 200.0, 3);
  const auto& o = layout.options();
  ASSERT_FALSE(layout.lines().empty());
  for (const PhantomTextLine& line : layout.lines()) {
    EXPECT_DOUBLE_EQ(line.s0, o.marginStart + line.column * (o.columnWidth + o.columnGap));
    EXPECT_LE(line.s1, line.s0 + o.columnWidth);
    EXPECT_DOUBLE_EQ(line.h1, 200.0 - o.marginTop - line.line * (7 * o.dotSize + o.lineSpacing));
    EXPECT_GE(line.h0, o.marginBottom);
    EXPECT_LE(int(line.text.size()), layout.charactersPerLine());
  }
  EXPECT_LE(layout.lines().back().s1, 2073.4 - o.marginEnd);
}

TEST(TextLayout, BuiltInColumnsStartAtSeedChosenWords) {
  const std::string_view passage = builtInPassage();
  const auto firstLines = [](std::uint64_t seed) {
    std::vector<std::string> out;
    const TextLayout layout(PhantomTextOptions{}, 2073.4, 200.0, seed);
    for (const auto& line : layout.lines()) {
      if (line.line == 0) out.push_back(line.text);
    }
    return out;
  };
  const auto a = firstLines(1), b = firstLines(1), c = firstLines(2);
  EXPECT_EQ(a, b);
  EXPECT_NE(a, c);
  std::set<std::string> words;
  for (std::size_t at = 0; at < passage.size();) {
    const std::size_t end = std::min(passage.find(' ', at), passage.size());
    words.insert(std::string(passage.substr(at, end - at)));
    at = end + 1;
  }
  for (const std::string& line : a) {
    // Each column opens on a whole word of the passage.
    EXPECT_TRUE(words.count(line.substr(0, line.find(' ')))) << line;
  }
  std::set<std::string> distinct(a.begin(), a.end());
  EXPECT_GT(distinct.size(), 4u);
}

TEST(TextLayout, CallerTextFlowsThroughColumnsWordByWord) {
  const std::string text = "the quick brown fox jumps over the lazy dog; pack my box with five dozen liquor jugs.";
  PhantomTextOptions o = unitDots(text);
  o.columnWidth = 23.0;  // 4 characters of 6 voxels (5 + 1): "THE", "FOX", "OVER"...
  const TextLayout layout(o, 300.0, 30.0, 1);
  EXPECT_EQ(layout.charactersPerLine(), 4);
  EXPECT_EQ(layout.linesPerColumn(), 2);  // (30 − 6 + 2) / 9
  std::string joined;
  int previous = -1;
  for (const auto& line : layout.lines()) {
    EXPECT_LE(line.text.size(), 4u);
    EXPECT_GE(line.column * 2 + line.line, previous);
    previous = line.column * 2 + line.line;
    joined += line.text + " ";
  }
  // Words never split unless longer than a line ("QUICK", "BROWN", "JUMPS" ... are).
  EXPECT_EQ(joined.substr(0, 32), "THE QUIC K BROW N FOX JUMP S OVE");
  EXPECT_EQ(layout.lines().front().text, "THE");
}

TEST(TextLayout, LineBreaksAndTheEndOfTheText) {
  PhantomTextOptions o = unitDots("A\nB C");
  const TextLayout layout(o, 200.0, 40.0, 1);
  ASSERT_EQ(layout.lines().size(), 2u);
  EXPECT_EQ(layout.lines()[0].text, "A");
  EXPECT_EQ(layout.lines()[1].text, "B C");
  EXPECT_EQ(layout.lines()[1].line, 1);
  // Nothing after the text's end: the other columns stay blank.
  EXPECT_GT(layout.columns(), 1);
  for (const auto& line : layout.lines()) EXPECT_EQ(line.column, 0);
}

TEST(TextLayout, TooSmallASheetHoldsNoText) {
  const TextLayout layout(PhantomTextOptions{}, 100.0, 20.0, 1);
  EXPECT_EQ(layout.columns(), 0);
  EXPECT_TRUE(layout.lines().empty());
  const Image8 image = layout.renderInkImage();
  EXPECT_EQ(image.width(), 100);
  EXPECT_TRUE(std::all_of(image.data(), image.data() + image.size(), [](auto v) { return v == 0; }));
}

TEST(TextLayout, RejectsCharactersWithoutGlyphAndBadOptions) {
  const std::string message = test::errorOf([] { TextLayout(unitDots("HELLO!"), 200.0, 40.0, 1); });
  EXPECT_NE(message.find("0x21"), std::string::npos) << message;
  EXPECT_NE(message.find("byte 5"), std::string::npos) << message;
  PhantomTextOptions o;
  o.dotSize = 0.5;
  EXPECT_NE(test::errorOf([&] { TextLayout(o, 2000.0, 200.0, 1); }).find("dot size"), std::string::npos);
  o = PhantomTextOptions{};
  o.columnGap = -1.0;
  EXPECT_NE(test::errorOf([&] { TextLayout(o, 2000.0, 200.0, 1); }).find("column gap"), std::string::npos);
  o = PhantomTextOptions{};
  o.marginTop = std::nan("");
  EXPECT_NE(test::errorOf([&] { TextLayout(o, 2000.0, 200.0, 1); }).find("margins"), std::string::npos);
  test::expectError([] { TextLayout(PhantomTextOptions{}, 1e6, 1e6, 1); }, Status::OutOfMemory, {"2^30"});
}
