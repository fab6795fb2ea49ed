#pragma once
// Internal: shared by the OME-Zarr writers (zarr_writer.cpp, zarr_image_writer.cpp).

#include <cstdint>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "unfurl/volume/zarr_write.hpp"

namespace unfurl::volume::detail {

int elementSize(ZarrDtype d);
/// NumPy dtype string of Zarr v2 ("|u1", "<u2", "<f4").
const char* numpyDtype(ZarrDtype d);
/// The value as stored (rounded to nearest and clamped for integers, NaN → 0), as a float.
float quantize(float v, ZarrDtype d);
/// Writes a quantized value in the dtype, little endian.
void storeValue(std::uint8_t* out, float q, ZarrDtype d);
/// Writes `size` bytes to path via a temporary name in the same folder and a rename.
void writeAtomically(const std::filesystem::path& path, const void* data, std::size_t size);
void writeJson(const std::filesystem::path& path, const nlohmann::json& j);
std::string randomSuffix();  ///< 8 hex digits
/// The .zarray "compressor" (null for "none").
nlohmann::json compressorJson(const ZarrCompression& c);
/// A Zarr v2 array's .zarray as unfurl writes it: C order, fill 0, no filters, "/" separators.
nlohmann::json zarrayJson(const nlohmann::json& shape, const nlohmann::json& chunks, ZarrDtype dtype,
                          const ZarrCompression& compression);
/// Encodes one whole chunk (Blosc or raw) and writes it atomically; returns the bytes written.
std::size_t writeChunk(const std::filesystem::path& path, const ZarrCompression& c, std::size_t typeSize,
                       const std::vector<std::uint8_t>& chunk);
/// Renames the finished partial folder to output (replacing an existing output only when
/// overwrite, and only now that the new one is complete).
void publishFolder(const std::filesystem::path& partial, const std::filesystem::path& output, bool overwrite);

}  // namespace unfurl::volume::detail
