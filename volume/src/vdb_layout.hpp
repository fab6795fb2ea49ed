#pragma once
// The byte layout of an OpenVDB file, checked before OpenVDB reads it.
//
// OpenVDB 10's io::File trusts every length, count and offset a file declares: a string length of
// 10⁹ is allocated, a root node claiming 10⁹ children allocates 10⁹ nodes from a stream that has
// already ended, and a compressed chunk's declared size is allocated before it is read. These
// functions walk the same bytes OpenVDB will read, in the same order, without allocating anything
// the file does not hold, and refuse (InvalidInputError naming the file, the grid, the byte offset
// and the problem) what OpenVDB would mis-read. Files of format 222 to 224 (OpenVDB 2.0 and later)
// with grid offsets (written by io::File) are accepted; older formats and streams are refused.

#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

namespace unfurl::volume::detail {

/// One grid descriptor of a .vdb file, in file order.
struct VdbGridLayout {
  std::string uniqueName;                          ///< as stored (may carry OpenVDB's "\x1e[N]" suffix)
  std::string name;                                ///< the grid's name (the unique name without that suffix)
  std::string treeType;                            ///< e.g. "Tree_float_5_4_3" (without the "_HalfFloat" suffix)
  bool half = false;                               ///< values stored as 16-bit floats
  std::string instanceParent;                      ///< unique name of the grid whose tree this one shares (empty: none)
  std::uint32_t compression = 0;                   ///< io::COMPRESS_* flags of the grid's data
  std::optional<std::uint32_t> delayedLoadLeaves;  ///< leaf count of its delayed-load metadata
  std::int64_t gridPos = 0, topologyPos = 0, blockPos = 0, endPos = 0;
};

/// Checks the header, the file's metadata, every grid descriptor, and every grid's compression
/// flags, metadata and transform: what io::File::open and readAllGridMetadata read.
std::vector<VdbGridLayout> checkVdbHeaders(const std::filesystem::path& path);

/// True for the tree types checkVdbTree walks: scalar float or double grids of OpenVDB's standard
/// 5-4-3 configuration.
bool isScalarTree(const VdbGridLayout& grid);

/// Checks the tree of one scalar grid (isScalarTree; not an instance): its topology (what
/// readGrid reads with delayed loading) and, when leafData, every leaf's value buffer (what a
/// full read decompresses). With delayed loading a leaf's buffer is read when it is first sampled
/// and is checked then by OpenVDB only (its chunk sizes against the expected sizes).
void checkVdbTree(const std::filesystem::path& path, const VdbGridLayout& grid, bool leafData);

}  // namespace unfurl::volume::detail
