#pragma once
// A small owning image buffer (interleaved channels, row-major, top row first) and PNG I/O.

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

namespace unfurl {

template <typename T>
class Image {
public:
  Image() = default;
  Image(int width, int height, int channels, T fill = T{});

  int width() const noexcept { return m_width; }
  int height() const noexcept { return m_height; }
  int channels() const noexcept { return m_channels; }
  bool empty() const noexcept { return m_data.empty(); }

  T& at(int x, int y, int c = 0) { return m_data[index(x, y, c)]; }
  const T& at(int x, int y, int c = 0) const { return m_data[index(x, y, c)]; }
  T* row(int y) { return m_data.data() + std::size_t(y) * std::size_t(m_width) * m_channels; }
  const T* row(int y) const { return m_data.data() + std::size_t(y) * std::size_t(m_width) * m_channels; }
  T* data() noexcept { return m_data.data(); }
  const T* data() const noexcept { return m_data.data(); }
  std::size_t size() const noexcept { return m_data.size(); }

private:
  std::size_t index(int x, int y, int c) const {
    return (std::size_t(y) * std::size_t(m_width) + std::size_t(x)) * std::size_t(m_channels) + std::size_t(c);
  }
  int m_width = 0, m_height = 0, m_channels = 0;
  std::vector<T> m_data;
};

using Image8 = Image<std::uint8_t>;
using Image16 = Image<std::uint16_t>;
using ImageF = Image<float>;

extern template class Image<std::uint8_t>;
extern template class Image<std::uint16_t>;
extern template class Image<float>;

/// PNG text chunks written with an image (key → value, e.g. "unfurl:range" → "0 1.5").
struct PngText {
  std::string key;
  std::string value;
};

/// Writes 1 (grey), 2 (grey+alpha), 3 (RGB) or 4 (RGBA) channel images, 8 or 16 bit. The file is
/// written under a temporary name and renamed when complete.
/// \throw InvalidInputError for an empty image or a bad channel count; IoError if unwritable.
void writePng(const std::filesystem::path& path, const Image8& image, const std::vector<PngText>& text = {});
void writePng(const std::filesystem::path& path, const Image16& image, const std::vector<PngText>& text = {});

/// Reads an 8-bit PNG (16-bit files are reduced to 8 bit; palettes expanded).
/// \throw IoError if missing, InvalidInputError if not a valid PNG.
Image8 readPng8(const std::filesystem::path& path);
/// Reads a PNG as 16 bit (8-bit samples are scaled by 257).
Image16 readPng16(const std::filesystem::path& path);

}  // namespace unfurl
