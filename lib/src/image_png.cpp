#include <png.h>

#include <cerrno>
#include <csetjmp>
#include <cstdio>
#include <cstring>
#include <memory>
#include <string>

#include "unfurl/core/atomic_file.hpp"
#include "unfurl/core/error.hpp"
#include "unfurl/core/image.hpp"

namespace unfurl {

template <typename T>
Image<T>::Image(int width, int height, int channels, T fill) : m_width(width), m_height(height), m_channels(channels) {
  if (width < 0 || height < 0 || channels < 0) throw InvalidInputError("image size must not be negative");
  m_data.assign(std::size_t(width) * std::size_t(height) * std::size_t(channels), fill);
}

template class Image<std::uint8_t>;
template class Image<std::uint16_t>;
template class Image<float>;

namespace {

struct PngErrorState {
  std::string message;
};

void pngError(png_structp png, png_const_charp message) {
  auto* state = static_cast<PngErrorState*>(png_get_error_ptr(png));
  state->message = message ? message : "libpng error";
  png_longjmp(png, 1);
}
void pngWarning(png_structp, png_const_charp) {}

template <typename T>
void writePngImpl(const std::filesystem::path& path, const Image<T>& image, const std::vector<PngText>& text) {
  constexpr int bitDepth = sizeof(T) * 8;
  if (image.empty()) throw InvalidInputError(fileMessage(path, "cannot write an empty image"));
  static const int colorTypes[] = {0, PNG_COLOR_TYPE_GRAY, PNG_COLOR_TYPE_GRAY_ALPHA, PNG_COLOR_TYPE_RGB,
                                   PNG_COLOR_TYPE_RGB_ALPHA};
  if (image.channels() < 1 || image.channels() > 4) {
    throw InvalidInputError(
        fileMessage(path, "PNG needs 1 to 4 channels, image has " + std::to_string(image.channels())));
  }
  AtomicFile file(path);
  PngErrorState state;
  png_structp png = png_create_write_struct(PNG_LIBPNG_VER_STRING, &state, pngError, pngWarning);
  if (!png) throw OutOfMemoryError(fileMessage(path, "cannot create PNG writer"));
  png_infop info = png_create_info_struct(png);
  std::vector<T> rowBuffer(std::size_t(image.width()) * image.channels());
  std::vector<png_text> chunks(text.size());
  for (std::size_t i = 0; i < text.size(); ++i) {
    chunks[i].compression = PNG_TEXT_COMPRESSION_NONE;
    chunks[i].key = const_cast<char*>(text[i].key.c_str());
    chunks[i].text = const_cast<char*>(text[i].value.c_str());
    chunks[i].text_length = text[i].value.size();
  }
  // No C++ objects with destructors may be created between setjmp and the end of the writes.
  if (setjmp(png_jmpbuf(png))) {
    png_destroy_write_struct(&png, &info);
    throw IoError(fileMessage(path, "PNG write failed: " + state.message));
  }
  png_init_io(png, file.stream());
  png_set_IHDR(png, info, png_uint_32(image.width()), png_uint_32(image.height()), bitDepth,
               colorTypes[image.channels()], PNG_INTERLACE_NONE, PNG_COMPRESSION_TYPE_DEFAULT, PNG_FILTER_TYPE_DEFAULT);
  if (!chunks.empty()) png_set_text(png, info, chunks.data(), int(chunks.size()));
  png_write_info(png, info);
  if (bitDepth == 16) png_set_swap(png);  // our samples are little-endian in memory
  for (int y = 0; y < image.height(); ++y) {
    std::memcpy(rowBuffer.data(), image.row(y), rowBuffer.size() * sizeof(T));
    png_write_row(png, reinterpret_cast<png_bytep>(rowBuffer.data()));
  }
  png_write_end(png, info);
  png_destroy_write_struct(&png, &info);
  file.commit();
}

template <typename T>
Image<T> readPngImpl(const std::filesystem::path& path) {
  std::FILE* fp = std::fopen(path.c_str(), "rb");
  if (!fp) throw IoError(fileMessage(path, std::string("cannot open: ") + std::strerror(errno)));
  std::unique_ptr<std::FILE, int (*)(std::FILE*)> closer(fp, std::fclose);
  png_byte signature[8] = {};
  if (std::fread(signature, 1, 8, fp) != 8 || png_sig_cmp(signature, 0, 8) != 0) {
    throw InvalidInputError(fileMessage(path, "not a PNG file"));
  }
  PngErrorState state;
  png_structp png = png_create_read_struct(PNG_LIBPNG_VER_STRING, &state, pngError, pngWarning);
  if (!png) throw OutOfMemoryError(fileMessage(path, "cannot create PNG reader"));
  png_infop info = png_create_info_struct(png);
  Image<T> image;
  if (setjmp(png_jmpbuf(png))) {
    png_destroy_read_struct(&png, &info, nullptr);
    throw InvalidInputError(fileMessage(path, "invalid PNG: " + state.message));
  }
  png_init_io(png, fp);
  png_set_sig_bytes(png, 8);
  png_read_info(png, info);
  png_set_expand(png);  // palette → RGB, grey < 8 bit → 8 bit, tRNS → alpha
  if constexpr (sizeof(T) == 1) {
    png_set_strip_16(png);
  } else {
    png_set_expand_16(png);
    png_set_swap(png);
  }
  png_read_update_info(png, info);
  const int width = int(png_get_image_width(png, info));
  const int height = int(png_get_image_height(png, info));
  const int channels = int(png_get_channels(png, info));
  image = Image<T>(width, height, channels);
  for (int y = 0; y < height; ++y) png_read_row(png, reinterpret_cast<png_bytep>(image.row(y)), nullptr);
  png_read_end(png, nullptr);
  png_destroy_read_struct(&png, &info, nullptr);
  return image;
}

}  // namespace

void writePng(const std::filesystem::path& path, const Image8& image, const std::vector<PngText>& text) {
  writePngImpl(path, image, text);
}
void writePng(const std::filesystem::path& path, const Image16& image, const std::vector<PngText>& text) {
  writePngImpl(path, image, text);
}
Image8 readPng8(const std::filesystem::path& path) { return readPngImpl<std::uint8_t>(path); }
Image16 readPng16(const std::filesystem::path& path) { return readPngImpl<std::uint16_t>(path); }

}  // namespace unfurl
