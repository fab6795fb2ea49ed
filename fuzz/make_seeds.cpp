// Writes the seed corpora fuzz/corpus/<reader>/ (run once; the output is committed): small files
// of every variant the readers' tests cover (encodings, endianness, compression, strips and
// tiles, attached and detached data, masks), made with unfurl's own writers, libtiff and zlib.
// Usage: fuzz_make_seeds OUT_DIR

#include <tiffio.h>
#include <zlib.h>

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include "fuzz_support.hpp"
#include "unfurl/segment/io.hpp"
#include "unfurl/segment/tifxyz.hpp"
#include "unfurl/texture/ppm.hpp"

namespace {

namespace fs = std::filesystem;
using namespace unfurl;

fs::path g_out;

std::string readBytes(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

void seed(const std::string& reader, const std::string& name, const std::string& bytes) {
  fs::create_directories(g_out / reader);
  fuzz::writeFile(g_out / reader / name, bytes);
}

std::string join(const std::vector<std::string>& parts) {
  std::string out;
  for (std::size_t i = 0; i < parts.size(); ++i) {
    if (i > 0) out += fuzz::kSeparator;
    out += parts[i];
  }
  return out;
}

/// A 3 × 2 vertex grid (2 quads, 4 triangles) with uvs and normals.
segment::Mesh smallMesh() {
  segment::Mesh m;
  for (int j = 0; j < 2; ++j)
    for (int i = 0; i < 3; ++i) {
      m.positions.push_back({double(i), double(j), 0.25 * i * j});
      m.uvs.push_back({i / 2.0, double(j)});
      m.normals.push_back({0, 0, 1});
    }
  m.faces = {{0, 1, 4}, {0, 4, 3}, {1, 2, 5}, {1, 5, 4}};
  return m;
}

void meshSeeds(const fs::path& tmp) {
  segment::Mesh mesh = smallMesh();
  segment::Mesh bare = mesh;
  bare.uvs.clear();
  bare.normals.clear();
  const fs::path obj = tmp / "m.obj", ply = tmp / "m.ply", off = tmp / "m.off", stl = tmp / "m.stl";
  segment::writeObj(obj, mesh);
  seed("obj", "uv_normals.obj", readBytes(obj));
  segment::writeObj(obj, bare);
  seed("obj", "plain.obj", readBytes(obj));
  seed("obj", "quad_negative.obj", "# quad with relative indices\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf -4 -3 -2 -1\n");
  seed("obj", "forward_continued.obj",
       "o sheet\ng a\nf 1/1 2/2 \\\n 3/3\nv 0 0 0 1\nv 1 0 0 1\nv 0 1 0 1\nvt 0 0\nvt 1 0\nvt 0 1\nusemtl x\ns off\n");
  seed("obj", "vn_only.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nvn 0 0 1\nf 1//1 2//1 3//1\nl 1 2\n");
  for (const auto& [encoding, name] : {std::pair{segment::PlyEncoding::Ascii, "ascii.ply"},
                                       std::pair{segment::PlyEncoding::BinaryLittleEndian, "binary_le.ply"},
                                       std::pair{segment::PlyEncoding::BinaryBigEndian, "binary_be.ply"}}) {
    segment::PlyWriteOptions options;
    options.encoding = encoding;
    options.doublePrecision = encoding != segment::PlyEncoding::BinaryLittleEndian;
    segment::writePly(ply, mesh, options);
    seed("ply", name, readBytes(ply));
  }
  seed("ply", "extra_elements.ply",
       "ply\nformat ascii 1.0\ncomment made by hand\nelement vertex 4\nproperty float x\nproperty float y\n"
       "property float z\nproperty uchar red\nproperty float s\nproperty float t\nelement face 2\n"
       "property list uchar int vertex_indices\nproperty int flags\nelement edge 1\nproperty int vertex1\n"
       "property int vertex2\nend_header\n0 0 0 255 0 0\n1 0 0 255 1 0\n1 1 0 255 1 1\n0 1 0 255 0 1\n"
       "4 0 1 2 3 7\n3 0 2 3 0\n0 1\n");
  segment::writeOff(off, bare);
  seed("off", "plain.off", readBytes(off));
  seed("off", "comments_polygons.off",
       "OFF\n# a quad and a triangle\n5 2 0\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n2 2 0 # vertex 4\n4 0 1 2 3\n3 1 4 2 255 0 "
       "0\n");
  seed("off", "coff.off", "COFF\n3 1 3\n0 0 0 255 0 0 255\n1 0 0 0 255 0 255\n0 1 0 0 0 255 255\n3 0 1 2\n");
  segment::writeStl(stl, bare, true);
  seed("stl", "binary.stl", readBytes(stl));
  segment::writeStl(stl, bare, false);
  seed("stl", "ascii.stl", readBytes(stl));
}

void tifxyzSeeds(const fs::path& tmp) {
  segment::TifxyzGrid grid;
  grid.width = 4;
  grid.height = 3;
  grid.scale = {0.5, 0.5};
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 4; ++c) {
      grid.points.push_back({2.0 * c, 2.0 * r, 10.0 + 0.1 * c});
      grid.valid.push_back(!(r == 2 && c == 3));
    }
  const fs::path folder = tmp / "surface";
  segment::writeTifxyz(folder, grid);
  const auto part = [&](const char* name) { return readBytes(folder / name); };
  seed("tifxyz", "with_mask", join({part("meta.json"), part("x.tif"), part("y.tif"), part("z.tif"), part("mask.tif")}));
  seed("tifxyz", "no_mask", join({part("meta.json"), part("x.tif"), part("y.tif"), part("z.tif")}));
  seed("tifxyz", "minimal_meta",
       join({"{\"format\":\"tifxyz\",\"scale\":[0.5,0.5]}", part("x.tif"), part("y.tif"), part("z.tif")}));
}

// --- volumes -----------------------------------------------------------------------------------------

constexpr int kW = 4, kH = 3, kD = 2;

/// kW × kH × kD samples of 1-, 2-, 4- or 8-byte integers, or floats (`floating`: 4 or 8 bytes).
std::string volumeBytes(int bytesPerSample, bool bigEndian, bool floating = false) {
  std::string out;
  for (int i = 0; i < kW * kH * kD; ++i) {
    std::uint64_t v = std::uint64_t(1000 + 37 * i);
    if (floating && bytesPerSample == 4) {
      const float f = 0.5f * float(v);
      std::uint32_t bits;
      std::memcpy(&bits, &f, 4);
      v = bits;
    } else if (floating) {
      const double d = 0.5 * double(v);
      std::memcpy(&v, &d, 8);
    }
    for (int b = 0; b < bytesPerSample; ++b) {
      const int shift = 8 * (bigEndian ? bytesPerSample - 1 - b : b);
      out.push_back(char((v >> shift) & 0xff));
    }
  }
  return out;
}

std::string deflateBytes(const std::string& data, bool gzip) {
  z_stream s{};
  deflateInit2(&s, 6, Z_DEFLATED, gzip ? 15 + 16 : 15, 8, Z_DEFAULT_STRATEGY);
  std::string out(deflateBound(&s, uLong(data.size())) + 64, '\0');
  s.next_in = reinterpret_cast<Bytef*>(const_cast<char*>(data.data()));
  s.avail_in = uInt(data.size());
  s.next_out = reinterpret_cast<Bytef*>(out.data());
  s.avail_out = uInt(out.size());
  deflate(&s, Z_FINISH);
  out.resize(s.total_out);
  deflateEnd(&s);
  return out;
}

void nrrdSeeds() {
  const std::string head = "NRRD0004\n# Complete NRRD file format specification at:\ntype: ";
  const std::string sizes = "dimension: 3\nsizes: 4 3 2\n";
  seed("nrrd", "raw_le.nrrd",
       head + "unsigned short\n" + sizes + "endian: little\nencoding: raw\nspacings: 7.9 7.9 7.9\n\n" +
           volumeBytes(2, false));
  seed("nrrd", "raw_be_int32.nrrd",
       head + "int32\n" + sizes +
           "endian: big\nencoding: raw\nspace dimension: 3\n"
           "space directions: (0.01,0,0) (0,0.01,0) (0,0,0.01)\nspace units: \"mm\" \"mm\" \"mm\"\n\n" +
           volumeBytes(4, true));
  seed("nrrd", "gzip.nrrd",
       head + "uint8\n" + sizes + "encoding: gzip\n\n" + deflateBytes(volumeBytes(1, false), true));
  seed("nrrd", "ascii.nrrd",
       head + "float\n" + sizes +
           "encoding: ascii\n\n0 1 2 3 4 5\n6 7 8 9 10 11\n12 13 14 15 16 17 "
           "18 19 20 21 22 23\n");
  seed("nrrd", "detached_raw",
       head + "int16\n" + sizes +
           "endian: little\nencoding: raw\nbyte skip: 4\nline skip: 0\n"
           "data file: data.raw\n" +
           std::string(fuzz::kSeparator) + "skip" + volumeBytes(2, false));
  seed("nrrd", "detached_gzip",
       head + "double\n" + sizes + "endian: little\nencoding: gz\ndata file: ./data.raw.gz\n" +
           std::string(fuzz::kSeparator) + deflateBytes(volumeBytes(8, false, true), true));
  seed("nrrd", "4d_leading_axis.nrrd",
       "NRRD0005\ntype: uint8\ndimension: 4\nsizes: 1 4 3 2\nencoding: raw\nkinds: scalar domain domain domain\n\n" +
           volumeBytes(1, false));
}

void metaImageSeeds() {
  const auto mhd = [](const std::string& type, const std::string& more, const std::string& file) {
    return "ObjectType = Image\nNDims = 3\nBinaryData = True\nDimSize = 4 3 2\nElementType = " + type + "\n" + more +
           "ElementDataFile = " + file + "\n";
  };
  seed("metaimage", "local.mha", mhd("MET_USHORT", "ElementSpacing = 2 2 2\n", "LOCAL") + volumeBytes(2, false));
  seed("metaimage", "local_msb.mha",
       mhd("MET_SHORT", "BinaryDataByteOrderMSB = True\nOffset = 0 0 0\n", "LOCAL") + volumeBytes(2, true));
  seed("metaimage", "local_compressed.mha",
       mhd("MET_UCHAR", "CompressedData = True\n", "LOCAL") + deflateBytes(volumeBytes(1, false), false));
  seed("metaimage", "detached_raw",
       mhd("MET_FLOAT", "ElementByteOrderMSB = False\nHeaderSize = 8\nElementSpacing = 7.91 7.91 7.91\n", "data.raw") +
           std::string(fuzz::kSeparator) + "8 bytes!" + volumeBytes(4, false, true));
  const std::string z = deflateBytes(volumeBytes(4, false), false);
  seed("metaimage", "detached_compressed",
       mhd("MET_UINT", "CompressedData = True\nCompressedDataSize = " + std::to_string(z.size()) + "\n", "data.zraw") +
           std::string(fuzz::kSeparator) + z);
}

template <typename T>
void writeTiffPages(const fs::path& path, int pages, std::uint16_t compression, std::uint16_t format, bool tiled) {
  TIFF* tiff = TIFFOpen(path.c_str(), "w");
  for (int p = 0; p < pages; ++p) {
    TIFFSetField(tiff, TIFFTAG_IMAGEWIDTH, std::uint32_t(kW));
    TIFFSetField(tiff, TIFFTAG_IMAGELENGTH, std::uint32_t(kH));
    TIFFSetField(tiff, TIFFTAG_BITSPERSAMPLE, std::uint16_t(8 * sizeof(T)));
    TIFFSetField(tiff, TIFFTAG_SAMPLESPERPIXEL, std::uint16_t(1));
    TIFFSetField(tiff, TIFFTAG_SAMPLEFORMAT, format);
    TIFFSetField(tiff, TIFFTAG_PHOTOMETRIC, PHOTOMETRIC_MINISBLACK);
    TIFFSetField(tiff, TIFFTAG_PLANARCONFIG, PLANARCONFIG_CONTIG);
    TIFFSetField(tiff, TIFFTAG_COMPRESSION, compression);
    std::vector<T> values(kW * kH);
    for (std::size_t i = 0; i < values.size(); ++i) values[i] = T(3 * i + p);
    if (tiled) {
      TIFFSetField(tiff, TIFFTAG_TILEWIDTH, std::uint32_t(16));
      TIFFSetField(tiff, TIFFTAG_TILELENGTH, std::uint32_t(16));
      std::vector<T> tile(16 * 16);
      for (int y = 0; y < kH; ++y)
        for (int x = 0; x < kW; ++x) tile[y * 16 + x] = values[y * kW + x];
      TIFFWriteEncodedTile(tiff, 0, tile.data(), tmsize_t(tile.size() * sizeof(T)));
    } else {
      TIFFSetField(tiff, TIFFTAG_ROWSPERSTRIP, std::uint32_t(2));
      TIFFWriteEncodedStrip(tiff, 0, values.data(), tmsize_t(2 * kW * sizeof(T)));
      TIFFWriteEncodedStrip(tiff, 1, values.data() + 2 * kW, tmsize_t(kW * sizeof(T)));
    }
    TIFFWriteDirectory(tiff);
  }
  TIFFClose(tiff);
}

void tiffSeeds(const fs::path& tmp) {
  const fs::path t = tmp / "t.tif";
  writeTiffPages<std::uint8_t>(t, 1, COMPRESSION_NONE, SAMPLEFORMAT_UINT, false);
  const std::string u8 = readBytes(t);
  seed("tiff", "uint8_strips.tif", u8);
  writeTiffPages<std::uint16_t>(t, 3, COMPRESSION_LZW, SAMPLEFORMAT_UINT, false);
  seed("tiff", "uint16_lzw_3pages.tif", readBytes(t));
  writeTiffPages<float>(t, 2, COMPRESSION_ADOBE_DEFLATE, SAMPLEFORMAT_IEEEFP, true);
  seed("tiff", "float32_deflate_tiled.tif", readBytes(t));
  writeTiffPages<std::int16_t>(t, 1, COMPRESSION_PACKBITS, SAMPLEFORMAT_INT, false);
  const std::string s16 = readBytes(t);
  seed("tiff", "folder_2_slices", join({s16, s16}));
  seed("tiff", "vc_folder_meta",
       join({"{\"width\": 4, \"height\": 3, \"slices\": 2, \"voxelsize\": 7.91, "
             "\"type\": \"vol\", \"uuid\": \"seed\"}",
             u8, u8}));
  writeTiffPages<double>(t, 1, COMPRESSION_NONE, SAMPLEFORMAT_IEEEFP, true);
  seed("tiff", "float64_tiled.tif", readBytes(t));
}

void ppmSeeds(const fs::path& tmp) {
  texture::PerPixelMap map;
  map.width = 3;
  map.height = 2;
  for (int y = 0; y < 2; ++y)
    for (int x = 0; x < 3; ++x) {
      const bool empty = x == 2 && y == 1;
      for (double v : {double(x), double(y), 5.0, 0.0, 0.0, empty ? 0.0 : 1.0}) map.values.push_back(empty ? 0.0 : v);
    }
  const fs::path p = tmp / "m.ppm";
  texture::writePpm(p, map);
  const std::string bytes = readBytes(p);
  seed("ppm", "small.ppm", bytes);
  // The same data under a header written by hand: other key order, CRLF, a comment, an unknown key.
  const std::size_t data = bytes.find("<>\n") + 3;
  seed("ppm", "crlf_reordered.ppm",
       "# by hand\r\nversion: 1\r\ntype: double\r\nwidth: 3\r\nheight: 2\r\ndim: 6\r\nordered: true\r\nunknown: "
       "1\r\n<>\r\n" +
           bytes.substr(data));
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: %s OUT_DIR\n", argv[0]);
    return 2;
  }
  g_out = argv[1];
  const fs::path tmp = fuzz::scratchDir();
  meshSeeds(tmp);
  tifxyzSeeds(tmp);
  nrrdSeeds();
  metaImageSeeds();
  tiffSeeds(tmp);
  ppmSeeds(tmp);
  std::printf("seeds written to %s\n", g_out.c_str());
  return 0;
}
