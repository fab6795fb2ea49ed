#include "unfurl/core/stream_reader.hpp"

#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "test_support.hpp"
#include "unfurl/core/error.hpp"

using namespace unfurl;

TEST(StreamReader, SplitsLinesAcrossBufferBoundaries) {
  test::TempDir dir;
  std::string text;
  std::vector<std::string> expected;
  for (int i = 0; i < 3000; ++i) {
    expected.push_back("line " + std::to_string(i) + std::string(std::size_t(i % 37), 'x'));
    text += expected.back() + (i % 3 == 0 ? "\r\n" : "\n");
  }
  text += "last without newline";
  expected.emplace_back("last without newline");
  test::writeFile(dir / "a.txt", text);
  StreamReader reader(dir / "a.txt", 4096);  // small buffer: many refills
  std::string_view line;
  std::size_t n = 0;
  while (reader.nextLine(line)) {
    ASSERT_LT(n, expected.size());
    EXPECT_EQ(line, expected[n]);
    ++n;
    EXPECT_EQ(reader.lineNumber(), n);
  }
  EXPECT_EQ(n, expected.size());
  EXPECT_TRUE(reader.atEnd());
}

TEST(StreamReader, GrowsTheBufferForLongLines) {
  test::TempDir dir;
  const std::string longLine(100000, 'a');
  test::writeFile(dir / "b.txt", "short\n" + longLine + "\nend\n");
  StreamReader reader(dir / "b.txt", 4096);
  std::string_view line;
  ASSERT_TRUE(reader.nextLine(line));
  ASSERT_TRUE(reader.nextLine(line));
  EXPECT_EQ(line.size(), longLine.size());
  ASSERT_TRUE(reader.nextLine(line));
  EXPECT_EQ(line, "end");
  EXPECT_FALSE(reader.nextLine(line));
}

TEST(StreamReader, ReadsBinaryAfterATextHeader) {
  test::TempDir dir;
  std::string bytes = "header\nend_header\n";
  const std::uint32_t values[3] = {1, 0xdeadbeef, 42};
  bytes.append(reinterpret_cast<const char*>(values), sizeof values);
  test::writeFile(dir / "c.bin", bytes);
  StreamReader reader(dir / "c.bin", 4096);
  std::string_view line;
  ASSERT_TRUE(reader.nextLine(line));
  ASSERT_TRUE(reader.nextLine(line));
  EXPECT_EQ(line, "end_header");
  EXPECT_EQ(reader.offset(), 18u);
  std::uint32_t got[3] = {};
  reader.read(got, sizeof got);
  EXPECT_EQ(got[1], 0xdeadbeefu);
  EXPECT_TRUE(reader.atEnd());
  EXPECT_EQ(reader.remaining(), 0u);
}

TEST(StreamReader, HeaderLinesRefuseANulByte) {
  test::TempDir dir;
  std::string text = "key: value\ndata file: a.raw?.txt\n";
  text[text.find('?')] = '\0';
  test::writeFile(dir / "h.txt", text);
  StreamReader reader(dir / "h.txt");
  std::string_view line;
  ASSERT_TRUE(reader.nextHeaderLine(line));
  EXPECT_EQ(line, "key: value");
  test::expectError([&] { reader.nextHeaderLine(line); }, Status::InvalidInput,
                    {"h.txt", "line 2", "a NUL byte in a header line"});
}

TEST(StreamReader, TruncatedReadNamesTheFileAndOffset) {
  test::TempDir dir;
  test::writeFile(dir / "t.bin", "abcd");
  StreamReader reader(dir / "t.bin");
  char buf[8];
  try {
    reader.read(buf, 8, "vertex 3");
    FAIL() << "expected an error";
  } catch (const InvalidInputError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("t.bin: byte 0: file is truncated"), std::string::npos) << what;
    EXPECT_NE(what.find("vertex 3"), std::string::npos) << what;
  }
}

TEST(StreamReader, MissingFileAndFolderAreIoErrors) {
  test::TempDir dir;
  EXPECT_THROW(StreamReader(dir / "missing.obj"), IoError);
  EXPECT_THROW(StreamReader(dir.path()), IoError);
}

TEST(Tokens, SplitOnSpacesAndTabs) {
  std::string_view text = "  v\t1.5  -2 +3e2\r";
  EXPECT_EQ(nextToken(text), "v");
  EXPECT_EQ(nextToken(text), "1.5");
  EXPECT_EQ(nextToken(text), "-2");
  EXPECT_EQ(nextToken(text), "+3e2");
  EXPECT_EQ(nextToken(text), "");
}

TEST(Tokens, ParseWholeNumbersOnly) {
  double d = 0;
  EXPECT_TRUE(parseNumber("+3e2", d));
  EXPECT_EQ(d, 300.0);
  EXPECT_TRUE(parseNumber("-0.125", d));
  EXPECT_EQ(d, -0.125);
  EXPECT_FALSE(parseNumber("1.5x", d));
  EXPECT_FALSE(parseNumber("", d));
  EXPECT_FALSE(parseNumber("+", d));
  std::int64_t i = 0;
  EXPECT_TRUE(parseNumber("-7", i));
  EXPECT_EQ(i, -7);
  EXPECT_FALSE(parseNumber("7.0", i));
  std::uint64_t u = 0;
  EXPECT_FALSE(parseNumber("-1", u));
  EXPECT_FALSE(parseNumber("99999999999999999999999", u));
}

TEST(Tokens, QuoteEscapesControlBytesAndCuts) {
  EXPECT_EQ(quoteToken("ab"), "'ab'");
  EXPECT_EQ(quoteToken(std::string_view("a\0b", 3)), "'a\\x00b'");
  EXPECT_EQ(quoteToken(std::string(50, 'z')), "'" + std::string(40, 'z') + "...'");
}
