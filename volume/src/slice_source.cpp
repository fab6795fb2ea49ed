// openSliceSource: picks the reader from the path (a URL, a zarr folder or a .vdb → a volume read
// as slices; another folder or .tif/.tiff → TIFF, .nrrd/.nhdr → NRRD, .mhd/.mha → MetaImage).

#include "slice_source.hpp"

#include <system_error>

#include "raw_reader.hpp"
#include "unfurl/core/error.hpp"
#include "unfurl/volume/volume.hpp"

namespace unfurl::volume::detail {

std::unique_ptr<SliceSource> openSliceSource(const std::filesystem::path& path) {
  namespace fs = std::filesystem;
  const std::string text = path.string();
  for (const char* scheme : {"http://", "https://", "s3://"}) {
    if (text.rfind(scheme, 0) == 0) return openVolumeSlices(text);
  }
  std::error_code ec;
  const fs::file_status status = fs::status(path, ec);
  if (!fs::exists(status)) throw IoError(fileMessage(path, "no such file or folder"));
  if (fs::is_directory(status)) return isZarrFolder(path) ? openVolumeSlices(text) : openTiffSource(path);
  const std::string ext = lowerAscii(path.extension().string());
  if (ext == ".vdb") return openVolumeSlices(text);
  if (ext == ".tif" || ext == ".tiff") return openTiffSource(path);
  if (ext == ".nrrd" || ext == ".nhdr") return openNrrdSource(path);
  if (ext == ".mhd" || ext == ".mha") return openMetaImageSource(path);
  throw InvalidInputError(fileMessage(
      path,
      "unknown volume source" + (ext.empty() ? std::string(" (no extension)") : " '" + ext + "'") +
          ": expected a folder of TIFF slices, a .tif/.tiff, a .nrrd/.nhdr, a .mhd/.mha, a .vdb or a zarr store"));
}

}  // namespace unfurl::volume::detail
