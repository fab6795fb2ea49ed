#pragma once
// Volume Cartographer's per-pixel map (.ppm), for exchanging renders with VC tools; unfurl never
// needs one internally. The file is an ASCII header of "key: value" lines (width, height, dim: 6,
// ordered: true, type: double, version: 1), a line "<>", then width × height × 6 little-endian
// doubles (x, y, z, nx, ny, nz) row-major, row 0 first. A pixel whose normal is (0, 0, 0) is empty.
//
// A 20k × 10k map is 9.6 GB: PpmWriter and PpmReader stream it row by row; readPpm() / writePpm()
// are for maps that fit in memory.

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <vector>

#include "unfurl/core/progress.hpp"
#include "unfurl/flatten/uv_map.hpp"
#include "unfurl/segment/mesh.hpp"

namespace unfurl {
class AtomicFile;
}

namespace unfurl::texture {

/// Doubles per pixel: x, y, z, nx, ny, nz.
inline constexpr int kPpmValuesPerPixel = 6;
/// The largest width or height read or written (keeps width × height × 48 far from overflowing).
inline constexpr std::int64_t kPpmMaxSide = std::int64_t(1) << 24;

/// True when the pixel's normal (values 3..5) is (0, 0, 0): no surface there.
inline bool isEmptyPpmPixel(const double* pixel) noexcept {
  return pixel[3] == 0.0 && pixel[4] == 0.0 && pixel[5] == 0.0;
}

struct PpmReadOptions {
  /// readPpm() only: the most pixel data (bytes) it loads into memory; a larger map throws
  /// OutOfMemoryError (stream it with PpmReader instead).
  std::uint64_t maxBytes = std::uint64_t(2) << 30;
  /// The normal of a non-empty pixel counts as not unit length when | |n| − 1 | exceeds this.
  double normalTolerance = 1e-3;
};

/// A whole per-pixel map in memory.
struct PerPixelMap {
  int width = 0;
  int height = 0;
  /// width × height × 6 doubles, row-major (pixel (x, y) starts at (y·width + x)·6).
  std::vector<double> values;
  /// From reading: non-empty pixels whose normal is not unit length (a warning, not an error).
  std::size_t nonUnitNormals = 0;

  double* pixel(int x, int y) noexcept { return values.data() + (std::size_t(y) * std::size_t(width) + x) * 6; }
  const double* pixel(int x, int y) const noexcept {
    return values.data() + (std::size_t(y) * std::size_t(width) + x) * 6;
  }
  bool isEmpty(int x, int y) const noexcept { return isEmptyPpmPixel(pixel(x, y)); }
};

/// Streams a PPM's rows, in any order (reading rows in order never seeks). Every value read is
/// checked: a non-finite value throws InvalidInputError naming the file and the pixel (x, y).
/// Not thread-safe: one reader per thread.
class PpmReader {
public:
  /// Reads and checks the header: dim 6, type double, ordered true, version 1 (keys in any order,
  /// in any case, extra white space, CRLF line ends, unknown keys and # comments ignored), and that
  /// the file holds exactly the data the header declares.
  /// \throw IoError if the file cannot be opened or is shorter than the header says ("truncated").
  /// \throw InvalidInputError for a bad or missing key, a missing "<>" line or trailing bytes.
  explicit PpmReader(std::filesystem::path path, const PpmReadOptions& options = {});
  ~PpmReader();
  PpmReader(const PpmReader&) = delete;
  PpmReader& operator=(const PpmReader&) = delete;

  int width() const noexcept { return m_width; }
  int height() const noexcept { return m_height; }
  /// Doubles in one row: width × 6.
  std::size_t rowValues() const noexcept { return std::size_t(m_width) * kPpmValuesPerPixel; }
  /// Byte offset of the first pixel (the byte after the "<>" line).
  std::uint64_t dataOffset() const noexcept { return m_dataOffset; }

  /// Reads row y (0 ≤ y < height) into out (rowValues() doubles). Returns how many of its
  /// non-empty pixels have a normal that is not unit length.
  /// \throw InvalidInputError for y out of range or a non-finite value; IoError on a read error.
  std::size_t readRow(int y, double* out);
  /// Reads rows [y0, y0 + count) into out (count × rowValues() doubles); returns the non-unit
  /// normal count as readRow() does.
  std::size_t readRows(int y0, int count, double* out);

  /// Non-unit normals over everything read so far.
  std::size_t nonUnitNormals() const noexcept { return m_nonUnitNormals; }
  const std::filesystem::path& path() const noexcept { return m_path; }

private:
  std::filesystem::path m_path;
  PpmReadOptions m_options;
  std::FILE* m_file = nullptr;
  int m_width = 0;
  int m_height = 0;
  std::uint64_t m_dataOffset = 0;
  int m_nextRow = 0;  // the row the file position is at
  std::size_t m_nonUnitNormals = 0;
};

/// Writes a PPM row by row under a temporary name (unfurl::AtomicFile); commit() renames it into
/// place once every row has been written. Destruction without commit() leaves nothing behind.
/// Not thread-safe: one writer per instance.
class PpmWriter {
public:
  /// \throw InvalidInputError unless 1 ≤ width, height ≤ kPpmMaxSide; IoError if the output
  /// cannot be created.
  PpmWriter(std::filesystem::path path, int width, int height);
  ~PpmWriter();
  PpmWriter(const PpmWriter&) = delete;
  PpmWriter& operator=(const PpmWriter&) = delete;

  int width() const noexcept { return m_width; }
  int height() const noexcept { return m_height; }
  /// The row writeRow() expects next.
  int nextRow() const noexcept { return m_nextRow; }

  /// Writes row y (which must be nextRow()) from xyzn (width × 6 doubles).
  /// \throw InvalidInputError for a row out of order or a non-finite value (naming the pixel);
  /// IoError on a write error.
  void writeRow(int y, const double* xyzn);
  /// \throw InvalidInputError if rows are missing; IoError if flushing or renaming fails.
  void commit();

private:
  std::filesystem::path m_path;
  std::unique_ptr<AtomicFile> m_file;
  int m_width = 0;
  int m_height = 0;
  int m_nextRow = 0;
};

/// Reads a whole map. \throw OutOfMemoryError if its data exceeds options.maxBytes; otherwise as
/// PpmReader.
PerPixelMap readPpm(const std::filesystem::path& path, const PpmReadOptions& options = {});
/// Writes a whole map atomically. \throw InvalidInputError if values.size() ≠ width × height × 6
/// or a value is not finite.
void writePpm(const std::filesystem::path& path, const PerPixelMap& map);

}  // namespace unfurl::texture

namespace unfurl::texture {

/// Writes the per-pixel map of a flattened segment (the image convention of raster.hpp at
/// `scale`) as a Volume Cartographer PPM: per pixel the 3D point and unit normal, zero for pixels
/// no face covers. Streamed by bands of tile rows: memory is one band (width × tileSize pixels).
/// \throw InvalidInputError (bad map or grid), IoError.
void exportPpm(const std::filesystem::path& path, const segment::Mesh& mesh, const flatten::UvMap& map,
               double scale = 1.0, const Progress& progress = {});

}  // namespace unfurl::texture
