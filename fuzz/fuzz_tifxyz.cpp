// libFuzzer harness of the tifxyz reader: the input is a folder's files joined by
// fuzz::kSeparator: meta.json, x.tif, y.tif, z.tif and, when there is a fifth part, mask.tif.
// Fewer parts leave the later files out (a missing x/y/z must be an error, not a crash).

#include <cstddef>
#include <cstdint>
#include <string_view>

#include "fuzz_support.hpp"
#include "unfurl/core/error.hpp"
#include "unfurl/segment/io.hpp"
#include "unfurl/segment/tifxyz.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace unfurl;
  const std::filesystem::path folder =
      fuzz::writeTifxyzInput(std::string_view(reinterpret_cast<const char*>(data), size));
  segment::ReadOptions options;
  options.tifxyzCheckScale = size % 2 == 0;  // both: a contradicting scale refused, or accepted
  try {
    const segment::ReadResult result = segment::readTifxyz(folder, options);
    fuzz::checkMesh(result.mesh);
  } catch (const Error&) {
  }
  return 0;
}
