#pragma once
// What the mesh reader tests (OBJ, OFF, ...) share: files written from text and the table of files a
// reader must refuse.
#include <gtest/gtest.h>

#include <cstddef>
#include <ostream>
#include <string>
#include <string_view>
#include <vector>

#include "test_support.hpp"
#include "unfurl/core/progress.hpp"
#include "unfurl/segment/io.hpp"

namespace unfurl::test {

/// A file a mesh reader must refuse with InvalidInput: its text, the line its message names (0: no
/// line) and what the message says. `name` names the case (letters and digits).
struct InvalidMeshText {
  std::string name, text;
  std::size_t line;
  std::string what;
};

// gtest prints parameters in test listings: the case's name instead of the struct's bytes.
inline void PrintTo(const InvalidMeshText& c, std::ostream* os) { *os << c.name; }

/// The name of a case of INSTANTIATE_TEST_SUITE_P over InvalidMeshText.
inline std::string caseName(const testing::TestParamInfo<InvalidMeshText>& info) { return info.param.name; }

/// Writes `text` to `fileName` in a fresh folder and expects read(path) to fail with InvalidInput
/// naming the file, "line <line>:" (when line > 0) and `what`.
template <typename Read>
void expectInvalidMeshText(Read read, const std::string& fileName, const std::string& text, std::size_t line,
                           const std::string& what) {
  TempDir dir;
  const auto path = dir / fileName;
  writeFile(path, text);
  expectError([&] { read(path); }, Status::InvalidInput,
              {fileName, line ? "line " + std::to_string(line) + ":" : std::string(), what});
}

/// Calls read(options) with a progress callback that records every fraction it reports, then with
/// one that says stop, which must end it with Cancelled; returns the recorded fractions.
template <typename Read>
std::vector<double> fractionsThenCancel(Read read) {
  std::vector<double> fractions;
  segment::ReadOptions options;
  options.progress = Progress([&](double f, std::string_view) {
    fractions.push_back(f);
    return true;
  });
  read(options);
  options.progress = Progress([](double, std::string_view) { return false; });
  expectError([&] { read(options); }, Status::Cancelled, {});
  return fractions;
}

/// At least two fractions reported, from 0 to 1.
inline void expectFromZeroToOne(const std::vector<double>& fractions) {
  ASSERT_GE(fractions.size(), 2u);
  EXPECT_EQ(fractions.front(), 0.0);
  EXPECT_EQ(fractions.back(), 1.0);
}

}  // namespace unfurl::test
