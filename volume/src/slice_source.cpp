// openSliceSource: picks the reader from the path (a folder or .tif/.tiff → TIFF, .nrrd/.nhdr →
// NRRD, .mhd/.mha → MetaImage).

#include "slice_source.hpp"

#include <system_error>

#include "raw_reader.hpp"
#include "unfurl/core/error.hpp"

namespace unfurl::volume::detail {

std::unique_ptr<SliceSource> openSliceSource(const std::filesystem::path& path) {
  namespace fs = std::filesystem;
  std::error_code ec;
  const fs::file_status status = fs::status(path, ec);
  if (!fs::exists(status)) throw IoError(fileMessage(path, "no such file or folder"));
  if (fs::is_directory(status)) return openTiffSource(path);
  const std::string ext = lowerAscii(path.extension().string());
  if (ext == ".tif" || ext == ".tiff") return openTiffSource(path);
  if (ext == ".nrrd" || ext == ".nhdr") return openNrrdSource(path);
  if (ext == ".mhd" || ext == ".mha") return openMetaImageSource(path);
  throw InvalidInputError(
      fileMessage(path, "unknown volume source" + (ext.empty() ? std::string(" (no extension)") : " '" + ext + "'") +
                            ": expected a folder of TIFF slices, a .tif/.tiff, a .nrrd/.nhdr or a .mhd/.mha file"));
}

}  // namespace unfurl::volume::detail
