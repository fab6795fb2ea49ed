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

// The libpng calls live in functions without C++ objects, so that longjmp (libpng's error path)
// skips no destructors. They return false with state.message set on failure.
bool pngWriteRows(std::FILE* fp, int width, int height, int bitDepth, int colorType, const png_byte* const* rows,
                  png_text* text, int textCount, PngErrorState* state) {
  png_structp png = png_create_write_struct(PNG_LIBPNG_VER_STRING, state, pngError, pngWarning);
  if (!png) return false;
  png_infop info = png_create_info_struct(png);
  if (setjmp(png_jmpbuf(png))) {
    png_destroy_write_struct(&png, &info);
    return false;
  }
  png_init_io(png, fp);
  png_set_IHDR(png, info, png_uint_32(width), png_uint_32(height), bitDepth, colorType, PNG_INTERLACE_NONE,
               PNG_COMPRESSION_TYPE_DEFAULT, PNG_FILTER_TYPE_DEFAULT);
  if (textCount > 0) png_set_text(png, info, text, textCount);
  png_write_info(png, info);
  if (bitDepth == 16) png_set_swap(png);  // our samples are little-endian in memory
  for (int y = 0; y < height; ++y) png_write_row(png, const_cast<png_bytep>(rows[y]));
  png_write_end(png, info);
  png_destroy_write_struct(&png, &info);
  return true;
}

template <typename T>
void writePngImpl(const std::filesystem::path& path, const Image<T>& image, const std::vector<PngText>& text) {
  if (image.empty()) throw InvalidInputError(fileMessage(path, "cannot write an empty image"));
  static const int colorTypes[] = {0, PNG_COLOR_TYPE_GRAY, PNG_COLOR_TYPE_GRAY_ALPHA, PNG_COLOR_TYPE_RGB,
                                   PNG_COLOR_TYPE_RGB_ALPHA};
  if (image.channels() < 1 || image.channels() > 4) {
    throw InvalidInputError(
        fileMessage(path, "PNG needs 1 to 4 channels, image has " + std::to_string(image.channels())));
  }
  std::vector<const png_byte*> rows(std::size_t(image.height()));
  for (int y = 0; y < image.height(); ++y) rows[std::size_t(y)] = reinterpret_cast<const png_byte*>(image.row(y));
  std::vector<png_text> chunks(text.size());
  for (std::size_t i = 0; i < text.size(); ++i) {
    chunks[i].compression = PNG_TEXT_COMPRESSION_NONE;
    chunks[i].key = const_cast<char*>(text[i].key.c_str());
    chunks[i].text = const_cast<char*>(text[i].value.c_str());
    chunks[i].text_length = text[i].value.size();
  }
  AtomicFile file(path);
  PngErrorState state;
  if (!pngWriteRows(file.stream(), image.width(), image.height(), int(sizeof(T) * 8), colorTypes[image.channels()],
                    rows.data(), chunks.data(), int(chunks.size()), &state)) {
    throw IoError(fileMessage(path, "PNG write failed: " + state.message));
  }
  file.commit();
}

struct PngReader {
  png_structp png = nullptr;
  png_infop info = nullptr;
  ~PngReader() {
    if (png) png_destroy_read_struct(&png, &info, nullptr);
  }
};

// Reads the header and sets up the transformations; returns false on error.
bool pngReadHeader(PngReader* r, std::FILE* fp, bool sixteenBit, PngErrorState* state, int* width, int* height,
                   int* channels) {
  r->png = png_create_read_struct(PNG_LIBPNG_VER_STRING, state, pngError, pngWarning);
  if (!r->png) return false;
  r->info = png_create_info_struct(r->png);
  if (setjmp(png_jmpbuf(r->png))) return false;
  png_init_io(r->png, fp);
  png_set_sig_bytes(r->png, 8);
  png_read_info(r->png, r->info);
  png_set_expand(r->png);  // palette → RGB, grey < 8 bit → 8 bit, tRNS → alpha
  if (sixteenBit) {
    png_set_expand_16(r->png);
    png_set_swap(r->png);
  } else {
    png_set_strip_16(r->png);
  }
  png_read_update_info(r->png, r->info);
  *width = int(png_get_image_width(r->png, r->info));
  *height = int(png_get_image_height(r->png, r->info));
  *channels = int(png_get_channels(r->png, r->info));
  return true;
}

bool pngReadRows(PngReader* r, png_byte* const* rows, int height) {
  if (setjmp(png_jmpbuf(r->png))) return false;
  for (int y = 0; y < height; ++y) png_read_row(r->png, rows[y], nullptr);
  png_read_end(r->png, nullptr);
  return true;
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
  PngReader reader;
  int width = 0, height = 0, channels = 0;
  if (!pngReadHeader(&reader, fp, sizeof(T) == 2, &state, &width, &height, &channels)) {
    throw InvalidInputError(fileMessage(path, "invalid PNG: " + state.message));
  }
  Image<T> image(width, height, channels);
  std::vector<png_byte*> rows(static_cast<std::size_t>(height));
  for (int y = 0; y < height; ++y) rows[std::size_t(y)] = reinterpret_cast<png_byte*>(image.row(y));
  if (!pngReadRows(&reader, rows.data(), height)) {
    throw InvalidInputError(fileMessage(path, "invalid PNG: " + state.message));
  }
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
