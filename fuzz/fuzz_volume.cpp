// libFuzzer harness of the volume slice sources (UNFURL_FUZZ_VOLUME = Nrrd, MetaImage or Tiff):
// opens the source as `unfurl ingest` / `unfurl info` would and reads every slice.
//   Nrrd:      one part → volume.nrrd (attached data); two parts → volume.nhdr + its data file,
//              written as both "data.raw" and "data.raw.gz" (what the seeds' headers name).
//   MetaImage: one part → volume.mha; two parts → volume.mhd + "data.raw" / "data.zraw".
//   Tiff:      one part → volume.tif (single- or multi-page); several parts → a folder of slices
//              slice_0000.tif, ...; a first part starting with '{' is the folder's meta.json.
// Accepted sources must read or fail with an unfurl::Error; a slice buffer is allocated only for
// declared sizes below a cap (the readers check declared sizes against the data before that).

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <string>
#include <string_view>
#include <vector>

#include "fuzz_support.hpp"
#include "slice_source.hpp"
#include "unfurl/core/error.hpp"

namespace {

enum class Kind { Nrrd, MetaImage, Tiff };
constexpr Kind kKind = Kind::UNFURL_FUZZ_VOLUME;

/// Slices up to this many voxels are read (64 MB of floats).
constexpr std::uint64_t kMaxReadVoxels = std::uint64_t(1) << 24;

std::filesystem::path writeInput(std::string_view input) {
  namespace fs = std::filesystem;
  using unfurl::fuzz::writeFile;
  const fs::path dir = unfurl::fuzz::scratchDir();
  unfurl::fuzz::clearScratch();
  if (kKind == Kind::Nrrd || kKind == Kind::MetaImage) {
    const auto parts = unfurl::fuzz::splitParts(input, 2);
    const bool nrrd = kKind == Kind::Nrrd;
    if (parts.size() == 1) {
      const fs::path path = dir / (nrrd ? "volume.nrrd" : "volume.mha");
      writeFile(path, parts[0]);
      return path;
    }
    const fs::path path = dir / (nrrd ? "volume.nhdr" : "volume.mhd");
    writeFile(path, parts[0]);
    writeFile(dir / "data.raw", parts[1]);
    writeFile(dir / (nrrd ? "data.raw.gz" : "data.zraw"), parts[1]);
    return path;
  }
  auto parts = unfurl::fuzz::splitParts(input, 8);
  if (parts.size() == 1) {
    const fs::path path = dir / "volume.tif";
    writeFile(path, parts[0]);
    return path;
  }
  const fs::path folder = dir / "slices";
  fs::create_directories(folder);
  std::size_t first = 0;
  if (!parts[0].empty() && parts[0][0] == '{') {
    writeFile(folder / "meta.json", parts[0]);
    first = 1;
  }
  for (std::size_t i = first; i < parts.size(); ++i) {
    char name[32];
    std::snprintf(name, sizeof(name), "slice_%04zu.tif", i - first);
    writeFile(folder / name, parts[i]);
  }
  return folder;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace unfurl;
  const std::filesystem::path path = writeInput(std::string_view(reinterpret_cast<const char*>(data), size));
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
