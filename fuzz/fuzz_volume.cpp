// libFuzzer harness of the volume slice sources (UNFURL_FUZZ_VOLUME = Nrrd, MetaImage or Tiff):
// opens the source as `unfurl ingest` / `unfurl info` would and reads every slice. The input is
// written as fuzz::writeVolumeInput lays it out (one file, a header + data file, or TIFF slices).
// Accepted sources must read or fail with an unfurl::Error; a slice buffer is allocated only for
// declared sizes below a cap (the readers check declared sizes against the data before that).

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "fuzz_support.hpp"
#include "slice_source.hpp"
#include "unfurl/core/error.hpp"

namespace {

constexpr unfurl::fuzz::VolumeFormat kFormat = unfurl::fuzz::VolumeFormat::UNFURL_FUZZ_VOLUME;

/// Slices up to this many voxels are read (64 MB of floats).
constexpr std::uint64_t kMaxReadVoxels = std::uint64_t(1) << 24;

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace unfurl;
  const std::filesystem::path path =
      fuzz::writeVolumeInput(std::string_view(reinterpret_cast<const char*>(data), size), kFormat);
  try {
    const auto source = volume::detail::openSliceSource(path);
    const volume::detail::SliceSourceInfo& info = source->info();
    if (info.width <= 0 || info.height <= 0 || info.depth <= 0) fuzz::fail("a source of empty size was accepted");
    if (info.dtype.empty()) fuzz::fail("a source without a sample type was accepted");
    const std::uint64_t sliceVoxels = std::uint64_t(info.width) * std::uint64_t(info.height);
    if (sliceVoxels > kMaxReadVoxels) return 0;
    std::vector<float> slice(sliceVoxels);
    const int depth = std::min(info.depth, 64);
    for (int z = 0; z < depth; ++z) source->readSlice(z, slice.data());
  } catch (const Error&) {
  }
  return 0;
}
