// libFuzzer harness of the mesh readers: the input is one file of the format chosen at compile
// time (UNFURL_FUZZ_FORMAT = Obj, Ply, Off or Stl). Accepted meshes must be sound (checkMesh);
// rejections must be unfurl::Error (anything else escapes and aborts).

#include <cstddef>
#include <cstdint>
#include <string_view>

#include "fuzz_support.hpp"
#include "unfurl/core/error.hpp"
#include "unfurl/segment/io.hpp"

#ifndef UNFURL_FUZZ_FORMAT
#error "define UNFURL_FUZZ_FORMAT (Obj, Ply, Off or Stl)"
#endif
#define UNFURL_FUZZ_STR2(x) #x
#define UNFURL_FUZZ_STR(x) UNFURL_FUZZ_STR2(x)

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace unfurl;
  static const std::filesystem::path file =
      fuzz::scratchDir() / (std::string("input.") + UNFURL_FUZZ_STR(UNFURL_FUZZ_FORMAT));
  fuzz::writeFile(file, std::string_view(reinterpret_cast<const char*>(data), size));
  segment::ReadOptions options;
  options.format = segment::MeshFormat::UNFURL_FUZZ_FORMAT;
  // STL welding with a tolerance takes another path (a spatial grid): odd sizes exercise it.
  options.stlWeldTolerance = size % 2 == 1 ? 0.01 : 0.0;
  try {
    const segment::ReadResult result = segment::readMesh(file, options);
    fuzz::checkMesh(result.mesh);
    if (result.sourceFaces == 0) fuzz::fail("a mesh read from no faces");
  } catch (const Error&) {
    // A rejection with a message: what malformed input must get.
  }
  return 0;
}
