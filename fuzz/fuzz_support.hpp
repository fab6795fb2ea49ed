#pragma once
// Shared by the fuzz harnesses: a scratch folder per process (the readers take paths, so each
// input is written to a file first), splitting one input into several files, and invariant
// checks on what a reader accepted (a violated invariant aborts: the fuzzer reports it).

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <string_view>
#include <vector>

namespace unfurl::segment {
struct Mesh;
}

namespace unfurl::fuzz {

/// A fresh folder for this process (in /dev/shm when writable, else the temp folder), removed at exit.
const std::filesystem::path& scratchDir();
/// Removes everything in scratchDir() (keeps the folder).
void clearScratch();

/// Writes bytes to a file (overwrites); aborts when it cannot (not the reader's fault).
void writeFile(const std::filesystem::path& path, std::string_view bytes);

/// Splits an input at every kSeparator into at most maxParts parts (the last part keeps any
/// further separators). Seeds for multi-file harnesses are made with the same separator.
inline constexpr std::string_view kSeparator = "\n--unfurl-fuzz-part--\n";
std::vector<std::string_view> splitParts(std::string_view input, std::size_t maxParts);

/// Writes a tifxyz input (meta.json, x.tif, y.tif, z.tif [, mask.tif] joined by kSeparator;
/// fewer parts leave the later files out) as a fresh folder in scratchDir(); returns the folder.
std::filesystem::path writeTifxyzInput(std::string_view input);

/// Writes a volume input of one format into a cleared scratchDir(); returns the path to open.
///   Nrrd:      one part → volume.nrrd (attached data); two parts → volume.nhdr + its data file,
///              written as both "data.raw" and "data.raw.gz" (what the seeds' headers name).
///   MetaImage: one part → volume.mha; two parts → volume.mhd + "data.raw" / "data.zraw".
///   Tiff:      one part → volume.tif (single- or multi-page); several parts → a folder of slices
///              slice_0000.tif, ...; a first part starting with '{' is the folder's meta.json.
enum class VolumeFormat { Nrrd, MetaImage, Tiff };
std::filesystem::path writeVolumeInput(std::string_view input, VolumeFormat format);

/// Aborts unless an accepted mesh is sound: valid indices, finite positions/uvs/normals, at least
/// one face.
void checkMesh(const segment::Mesh& mesh);

/// Aborts with a message (what a harness does when an invariant does not hold).
[[noreturn]] void fail(const char* what);

}  // namespace unfurl::fuzz
