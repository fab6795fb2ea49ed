// libFuzzer harness of the Volume Cartographer PPM reader: the input is one .ppm file, read whole
// (readPpm, up to 64 MB of pixel data) and streamed row by row in reverse (PpmReader: seeks).

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <string_view>
#include <vector>

#include "fuzz_support.hpp"
#include "unfurl/core/error.hpp"
#include "unfurl/texture/ppm.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace unfurl;
  static const std::filesystem::path file = fuzz::scratchDir() / "map.ppm";
  fuzz::writeFile(file, std::string_view(reinterpret_cast<const char*>(data), size));
  texture::PpmReadOptions options;
  options.maxBytes = std::uint64_t(64) << 20;
  try {
    const texture::PerPixelMap map = texture::readPpm(file, options);
    if (map.width <= 0 || map.height <= 0) fuzz::fail("a map of empty size was accepted");
    if (map.values.size() != std::size_t(map.width) * std::size_t(map.height) * 6) fuzz::fail("wrong value count");
    for (const double v : map.values)
      if (!std::isfinite(v)) fuzz::fail("a non-finite value was accepted");
  } catch (const Error&) {
  }
  try {
    texture::PpmReader reader(file, options);
    if (std::uint64_t(reader.rowValues()) * 8 > options.maxBytes) return 0;
    std::vector<double> row(reader.rowValues());
    for (int y = reader.height() - 1; y >= 0 && y >= reader.height() - 64; --y) reader.readRow(y, row.data());
  } catch (const Error&) {
  }
  return 0;
}
