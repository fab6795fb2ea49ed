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

/// Aborts unless an accepted mesh is sound: valid indices, finite positions/uvs/normals, at least
/// one face.
void checkMesh(const segment::Mesh& mesh);

/// Aborts with a message (what a harness does when an invariant does not hold).
[[noreturn]] void fail(const char* what);

}  // namespace unfurl::fuzz
