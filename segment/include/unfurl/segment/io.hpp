#pragma once
// Reading and writing segment meshes: OBJ, PLY (ascii, binary little/big endian), OFF, STL (ascii,
// binary) and tifxyz folders. Readers stream the file (no whole-file copy), reject malformed input
// with an InvalidInputError naming the file and the line or byte offset, and never return a
// partial mesh. Writers write under a temporary name and rename when complete.

#include <array>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "unfurl/core/progress.hpp"
#include "unfurl/segment/mesh.hpp"

namespace unfurl::segment {

enum class MeshFormat { Auto, Obj, Ply, Off, Stl, Tifxyz };

/// "obj", "ply", "off", "stl", "tifxyz" ("auto" for Auto).
const char* formatName(MeshFormat format) noexcept;
/// By extension (case-insensitive), a folder → Tifxyz. \throw InvalidInputError if unknown.
MeshFormat formatFromPath(const std::filesystem::path& path);

/// tifxyz: which grid step becomes the segment's own uv raster (the uvs of the mesh read from it).
/// Declared: meta.json's `scale` (cells per voxel); Measured: 1 / the median measured step between
/// neighbouring valid cells, per axis. The geometry (xyz) is the same either way.
enum class TifxyzScale { Declared, Measured };
/// "declared" or "measured".
const char* tifxyzScaleName(TifxyzScale scale) noexcept;
/// "declared" or "measured". \throw InvalidInputError otherwise.
TifxyzScale parseTifxyzScale(const std::string& name);

struct ReadOptions {
  /// Format to read; Auto picks it from the extension (a folder is tifxyz).
  MeshFormat format = MeshFormat::Auto;
  /// STL stores each triangle's corners separately; corners closer than this (voxels) are welded
  /// into one vertex. 0 welds bit-identical corners only (what STL writers produce).
  double stlWeldTolerance = 0.0;
  /// tifxyz: the measured median grid step should lie within [1/f, f] × the step that meta.json's
  /// `scale` declares; outside it the scale "contradicts the grid" (a warning naming both values).
  double tifxyzScaleTolerance = 2.0;
  /// tifxyz: true refuses a `scale` that contradicts the grid (InvalidInputError). The default
  /// accepts it with a warning: real VC3D segments declare a nominal scale their grids do not
  /// follow, and the geometry is the xyz values; the scale only matters for `tifxyzScale`.
  /// An absent, zero, negative or non-finite scale is always an error.
  bool tifxyzCheckScale = false;
  /// tifxyz: the grid step of the mesh's uvs (see TifxyzScale).
  TifxyzScale tifxyzScale = TifxyzScale::Declared;
  /// Reports the fraction of the file read; cancel → CancelledError.
  Progress progress;
};

struct ReadResult {
  Mesh mesh;
  MeshFormat format = MeshFormat::Auto;
  /// Faces as the file stores them (polygons before fan triangulation; STL and tifxyz: triangles).
  std::size_t sourceFaces = 0;
  /// Things that were accepted but worth knowing (e.g. "dropped inconsistent per-corner UVs").
  std::vector<std::string> warnings;
  /// tifxyz only: the grid scale (cells per voxel, columns then rows) meta.json declares, the one
  /// measured from the grid (0 where no neighbouring cells exist), and which the uvs use.
  struct TifxyzScaleUse {
    TifxyzScale used = TifxyzScale::Declared;
    std::array<double, 2> declared{0, 0}, measured{0, 0}, applied{0, 0};
  };
  std::optional<TifxyzScaleUse> tifxyzScale;
};

/// Reads any supported format. \throw IoError (missing/unreadable), InvalidInputError (malformed).
ReadResult readMesh(const std::filesystem::path& path, const ReadOptions& options = {});

ReadResult readObj(const std::filesystem::path& path, const ReadOptions& options = {});
ReadResult readPly(const std::filesystem::path& path, const ReadOptions& options = {});
ReadResult readOff(const std::filesystem::path& path, const ReadOptions& options = {});
ReadResult readStl(const std::filesystem::path& path, const ReadOptions& options = {});
/// `path` is the tifxyz folder (see tifxyz.hpp for the grid-level API).
ReadResult readTifxyz(const std::filesystem::path& path, const ReadOptions& options = {});

struct ObjWriteOptions {
  bool writeNormals = true;  ///< `vn` lines when the mesh has normals
  bool writeUvs = true;      ///< `vt` lines when the mesh has UVs
  /// If not empty, writes "<stem>.mtl" beside the OBJ with a material whose map_Kd is this file
  /// (relative paths are written as given) and references it with mtllib/usemtl.
  std::string textureFile;
  /// Lines written as "# ..." comments at the top (e.g. physical size of a UV map).
  std::vector<std::string> headerComments;
};
void writeObj(const std::filesystem::path& path, const Mesh& mesh, const ObjWriteOptions& options = {});

enum class PlyEncoding { BinaryLittleEndian, BinaryBigEndian, Ascii };
struct PlyWriteOptions {
  PlyEncoding encoding = PlyEncoding::BinaryLittleEndian;
  bool doublePrecision = true;  ///< positions/normals/uvs as double (exact) instead of float
};
void writePly(const std::filesystem::path& path, const Mesh& mesh, const PlyWriteOptions& options = {});

void writeOff(const std::filesystem::path& path, const Mesh& mesh);
/// STL stores float32 corners per triangle; `binary` false writes ascii STL.
void writeStl(const std::filesystem::path& path, const Mesh& mesh, bool binary = true);

/// Writes by extension (.obj, .ply, .off, .stl) with default options.
void writeMesh(const std::filesystem::path& path, const Mesh& mesh);

}  // namespace unfurl::segment
