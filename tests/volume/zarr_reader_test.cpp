// The Zarr reader against stores written by zarr-python (v2, the reference client) and by an
// independent spec-built writer (v3, sharding; tests/volume/zarr_v3_writer.py): value for value,
// OME levels and voxel sizes, sampler equality with the .vdb back-end, bad input, and the chunk
// cache's bound and single-flight.

#include <gtest/gtest.h>
#include <zstd.h>

#include <atomic>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <map>
#include <mutex>
#include <nlohmann/json.hpp>
#include <random>
#include <sstream>
#include <thread>

#include "test_support.hpp"
#include "unfurl/core/error.hpp"
#include "unfurl/volume/volume.hpp"
#include "zarr_format.hpp"
#include "zarr_volume.hpp"

namespace unfurl::volume {
namespace {

namespace fs = std::filesystem;
using test::readFile;
using test::TempDir;
using test::writeFile;

// The stores, written once per test run by zarr_make_test_stores.py (skipped visibly when
// /usr/bin/python3 lacks zarr / numcodecs).
struct Stores {
  fs::path dir;
  std::string skipReason;
  std::map<std::string, std::vector<std::uint64_t>> cases;  // name -> shape (array axis order)
};

const Stores& stores() {
  static const Stores s = [] {
    Stores out;
    if (std::system("/usr/bin/python3 -c 'import zarr, numcodecs, numpy' >/dev/null 2>&1") != 0) {
      out.skipReason = "/usr/bin/python3 lacks zarr / numcodecs (install python3-zarr python3-numcodecs)";
      return out;
    }
    out.dir = fs::temp_directory_path() / ("unfurl_zarr_test_" + std::to_string(::getpid()));
    fs::create_directories(out.dir);
    const std::string cmd =
        "/usr/bin/python3 '" UNFURL_TEST_SOURCE_DIR "/zarr_make_test_stores.py' '" + out.dir.string() + "'";
    if (std::system(cmd.c_str()) != 0) {
      out.skipReason = "zarr_make_test_stores.py failed";
      return out;
    }
    std::ifstream in(out.dir / "cases.txt");
    std::string line;
    while (std::getline(in, line)) {
      std::istringstream ls(line);
      std::string name;
      ls >> name;
      std::uint64_t d;
      while (ls >> d) out.cases[name].push_back(d);
    }
    std::atexit([] { fs::remove_all(stores().dir); });
    return out;
  }();
  return s;
}

#define REQUIRE_STORES()                                                   \
  do {                                                                     \
    if (!stores().skipReason.empty()) GTEST_SKIP() << stores().skipReason; \
  } while (0)

std::vector<float> expectedValues(const std::string& name) {
  std::ifstream in(stores().dir / (name + ".f32"), std::ios::binary);
  std::vector<float> v;
  float f;
  while (in.read(reinterpret_cast<char*>(&f), 4)) v.push_back(f);
  return v;
}

// Every voxel of the volume's array, compared with the expected values (array axis order, C).
void expectValueForValue(const Volume& vol, const std::string& name) {
  SCOPED_TRACE(name);
  const auto* data = detail::zarrData(vol);
  ASSERT_NE(data, nullptr);
  const auto& shape = stores().cases.at(name);
  const std::vector<float> want = expectedValues(name);
  ASSERT_EQ(want.size(), shape[0] * shape[1] * shape[2]);
  const auto dims = data->array->dims();
  std::vector<float> got(std::size_t(dims[0] * dims[1] * dims[2]));
  zarr::ChunkRefs refs;
  data->array->gather(0, 0, 0, int(dims[0]), int(dims[1]), int(dims[2]), got.data(), 0.0f, refs);
  // Which array axis is x, y, z (zarr:axes_xyz).
  int ax[3];
  ASSERT_EQ(std::sscanf(vol.info().metadata.at("zarr:axes_xyz").c_str(), "%d,%d,%d", &ax[0], &ax[1], &ax[2]), 3);
  std::size_t mismatches = 0;
  for (std::int64_t x = 0; x < dims[0]; ++x) {
    for (std::int64_t y = 0; y < dims[1]; ++y) {
      for (std::int64_t z = 0; z < dims[2]; ++z) {
        std::uint64_t a[3];
        a[ax[0]] = std::uint64_t(x), a[ax[1]] = std::uint64_t(y), a[ax[2]] = std::uint64_t(z);
        const float w = want[(a[0] * shape[1] + a[1]) * shape[2] + a[2]];
        const float g = got[std::size_t((x * dims[1] + y) * dims[2] + z)];
        if (std::memcmp(&w, &g, 4) != 0 && mismatches++ < 5) {
          ADD_FAILURE() << "voxel (" << x << ", " << y << ", " << z << "): expected " << w << ", read " << g;
        }
      }
    }
  }
  EXPECT_EQ(mismatches, 0u);
}

TEST(ZarrCrc32c, KnownAnswers) {
  const std::string s = "123456789";
  EXPECT_EQ(zarr::crc32c(reinterpret_cast<const std::uint8_t*>(s.data()), s.size()), 0xE3069283u);
  EXPECT_EQ(zarr::crc32c(nullptr, 0), 0u);
  const std::vector<std::uint8_t> zeros(32, 0), ones(32, 0xFF);
  EXPECT_EQ(zarr::crc32c(zeros.data(), 32), 0x8A9136AAu);  // RFC 3720 B.4
  EXPECT_EQ(zarr::crc32c(ones.data(), 32), 0x62A8AB43u);
  // Incremental = one pass.
  const auto* p = reinterpret_cast<const std::uint8_t*>(s.data());
  EXPECT_EQ(zarr::crc32c(p + 4, 5, zarr::crc32c(p, 4)), 0xE3069283u);
}

// Opens every store whose name starts with `prefix` and expects it to read back value for value;
// returns how many there were.
int expectStoresValueForValue(const std::string& prefix) {
  int n = 0;
  for (const auto& [name, shape] : stores().cases) {
    if (name.rfind(prefix, 0) != 0) continue;
    expectValueForValue(openZarrVolume((stores().dir / (name + ".zarr")).string()), name);
    ++n;
  }
  return n;
}

TEST(ZarrV2, ZarrPythonStoresReadBackValueForValue) {
  REQUIRE_STORES();
  EXPECT_GE(expectStoresValueForValue("v2_"), 19);
}

TEST(ZarrV3, SpecWriterStoresIncludingShardsReadBackValueForValue) {
  REQUIRE_STORES();
  EXPECT_GE(expectStoresValueForValue("v3_"), 8);
}

TEST(ZarrV2, MissingAndAllFillChunksAreRememberedWithoutData) {
  REQUIRE_STORES();
  const Volume vol = openZarrVolume((stores().dir / "v2_missing_fill7.zarr").string());
  expectValueForValue(vol, "v2_missing_fill7");
  const VolumeCacheStats s = cacheStats(vol);
  EXPECT_EQ(s.fillChunks, 2u);                // the two removed chunks
  EXPECT_LT(s.bytesHeld, 18u * (512 + 256));  // 18 chunks of 8³ uint8, two without data
  EXPECT_EQ(vol.info().sourceDtype, "uint8");
  EXPECT_EQ(vol.info().dims, (std::array<int, 3>{19, 17, 13}));
}

TEST(OmeZarr, Version04LevelsScaleAndTranslation) {
  REQUIRE_STORES();
  const std::string path = (stores().dir / "ome04.zarr").string();
  const Volume l0 = openZarrVolume(path);
  EXPECT_EQ(l0.info().levelCount, 2);
  EXPECT_DOUBLE_EQ(l0.info().voxelSizeUm, 7.91);
  EXPECT_TRUE(l0.info().voxelSizeFromMetadata);
  EXPECT_EQ(l0.info().dims, (std::array<int, 3>{20, 12, 16}));
  ZarrOpenOptions o;
  o.level = 1;
  const Volume l1 = openZarrVolume(path, o);
  expectValueForValue(l1, "ome04_level1");
  EXPECT_EQ(l1.info().level, 1);
  EXPECT_DOUBLE_EQ(l1.info().voxelSizeUm, 7.91);  // index space stays level-0 voxels
  EXPECT_EQ(l1.info().dims, (std::array<int, 3>{20, 12, 16}));
  // Level-0 index p maps to level-1 index p·0.5 + (0 − 3.955)/15.82 = p/2 − 0.25: the level-1
  // voxel centres sit at level-0 2q + 0.5. Level-0 (4.6, 6.6, 8.6) → (2.05, 3.05, 4.05) → (2, 3, 4).
  const auto want = expectedValues("ome04_level1");  // shape (8, 6, 10): z, y, x
  EXPECT_EQ(l1.sampleIndex({4.6, 6.6, 8.6}, Interpolation::Nearest), want[(4 * 6 + 3) * 10 + 2]);
  EXPECT_EQ(l1.voxel(4, 6, 8), want[(4 * 6 + 3) * 10 + 2]);  // (1.75, 2.75, 3.75) → (2, 3, 4)
  o.level = 2;
  try {
    openZarrVolume(path, o);
    FAIL();
  } catch (const InvalidInputError& e) {
    EXPECT_NE(std::string(e.what()).find("2 levels"), std::string::npos) << e.what();
  }
  o.level = 0;
  o.voxelSizeUm = 3.0;
  EXPECT_DOUBLE_EQ(openZarrVolume(path, o).info().voxelSizeUm, 3.0);
}

TEST(OmeZarr, Version05AxisNamesDecideXyzAndUnitsConvert) {
  REQUIRE_STORES();
  const Volume vol = openZarrVolume((stores().dir / "ome05.zarr").string());
  EXPECT_EQ(vol.info().metadata.at("zarr:axes_xyz"), "0,1,2");  // array axes named x, y, z
  EXPECT_EQ(vol.info().dims, (std::array<int, 3>{10, 12, 14}));
  EXPECT_DOUBLE_EQ(vol.info().voxelSizeUm, 0.5);  // 500 nanometer
  EXPECT_EQ(vol.info().metadata.at("ome:version"), "0.5");
  expectValueForValue(vol, "ome05_s0_xyz");
}

TEST(ZarrVolume, OpenAnyVolumeDispatchesOnWhatThePathHolds) {
  REQUIRE_STORES();
  EXPECT_TRUE(isZarrFolder(stores().dir / "v2_zstd_u1.zarr"));
  EXPECT_FALSE(isZarrFolder(stores().dir / "v2_zstd_u1.f32"));
  EXPECT_EQ(openAnyVolume((stores().dir / "v2_zstd_u1.zarr").string()).info().format, "zarr");
#ifndef UNFURL_ZARR_HTTP
  EXPECT_THROW(openAnyVolume("https://127.0.0.1:1/x.zarr"), IoError);
#endif
}

// The same data through OpenVDB (VolumeBuilder) and through zarr: every interpolation, single
// points and lines (which build the sampler's bricks), in and out of bounds, bit for bit.
void expectSamplersIdentical(const std::string& name) {
  SCOPED_TRACE(name);
  const Volume zv = openZarrVolume((stores().dir / (name + ".zarr")).string());
  const auto& shape = stores().cases.at(name);  // z, y, x
  const int nx = int(shape[2]), ny = int(shape[1]), nz = int(shape[0]);
  const std::vector<float> values = expectedValues(name);
  BuildOptions b;
  VolumeBuilder builder(nx, ny, b);
  for (int z = 0; z < nz; ++z) builder.addSlice(z, values.data() + std::size_t(z) * nx * ny);
  const Volume vv = builder.finish();
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> ux(-3, nx + 2), uy(-3, ny + 2), uz(-3, nz + 2), ud(-0.7, 0.7);
  for (Interpolation interp : {Interpolation::Nearest, Interpolation::Trilinear, Interpolation::Tricubic}) {
    Sampler sz = zv.sampler(interp), sv = vv.sampler(interp);
    std::size_t differ = 0;
    for (int i = 0; i < 3000; ++i) {
      const Vec3d p{ux(rng), uy(rng), uz(rng)};
      const float a = sz.sampleIndex(p), c = sv.sampleIndex(p);
      differ += std::memcmp(&a, &c, 4) != 0;
    }
    std::vector<float> la(64), lb(64);
    for (int line = 0; line < 400; ++line) {
      const Vec3d start{ux(rng), uy(rng), uz(rng)}, step{ud(rng), ud(rng), ud(rng)};
      for (int rep = 0; rep < 4; ++rep) {  // neighbouring lines revisit bricks: they get built
        const Vec3d s = start + Vec3d{0.25 * rep, 0, 0};
        sz.sampleLine(s, step, 64, la.data());
        sv.sampleLine(s, step, 64, lb.data());
        differ += std::memcmp(la.data(), lb.data(), 64 * 4) != 0;
      }
    }
    EXPECT_EQ(differ, 0u) << interpolationName(interp);
    EXPECT_GT(sz.stats().brickBuilds, 0u) << interpolationName(interp);
  }
}

TEST(ZarrVolume, SamplersGiveTheSameBitsAsTheVdbBackEnd) {
  REQUIRE_STORES();
  expectSamplersIdentical("v2_blosc_zstd_s2");
  expectSamplersIdentical("v2_order_f_slash");  // float32, F order
  expectSamplersIdentical("v3_shard_end");
}

// ---- bad input ----

fs::path copyStore(const std::string& name, const TempDir& tmp) {
  const fs::path dst = tmp / (name + ".zarr");
  fs::copy(stores().dir / (name + ".zarr"), dst, fs::copy_options::recursive);
  return dst;
}

std::string readAllError(const fs::path& store, const ZarrOpenOptions& o = {}) {
  try {
    const Volume v = openZarrVolume(store.string(), o);
    const auto* d = detail::zarrData(v);
    const auto dims = d->array->dims();
    std::vector<float> out(std::size_t(dims[0] * dims[1] * dims[2]));
    zarr::ChunkRefs refs;
    d->array->gather(0, 0, 0, int(dims[0]), int(dims[1]), int(dims[2]), out.data(), 0.0f, refs);
  } catch (const InvalidInputError& e) {
    return e.what();
  }
  return "(no error)";
}

/// Writes `bytes` to `file` (in `store`) and returns readAllError(store).
std::string readAllErrorAfterWriting(const fs::path& store, const fs::path& file, const std::string& bytes) {
  writeFile(file, bytes);
  return readAllError(store);
}

void expectError(const std::string& message, std::initializer_list<const char*> parts) {
  for (const char* p : parts) EXPECT_NE(message.find(p), std::string::npos) << "'" << p << "' not in: " << message;
}

// A level-0 translation of whole voxels places the array there in index space (a store cropped from
// a scan keeps the scan's coordinates), at every level; one of a fraction of a voxel is ignored
// with a warning naming it; useTranslation off starts the index space at the array's first voxel.
TEST(OmeZarr, Level0TranslationPlacesTheArrayInIndexSpace) {
  REQUIRE_STORES();
  TempDir tmp;
  const fs::path s = copyStore("ome04", tmp);
  const auto translate = [&](double zv, double yv, double xv) {  // level-0 voxels, axes z, y, x
    nlohmann::json attrs = nlohmann::json::parse(readFile(stores().dir / "ome04.zarr" / ".zattrs"));
    for (auto& d : attrs["multiscales"][0]["datasets"]) {
      auto& t = d["coordinateTransformations"];
      const double half = t.size() > 1 ? 3.955 : 0.0;
      if (t.size() == 1) t.push_back({{"type", "translation"}, {"translation", {0.0, 0.0, 0.0}}});
      t[1]["translation"] = {zv * 7.91 + half, yv * 7.91 + half, xv * 7.91 + half};
    }
    writeFile(s / ".zattrs", attrs.dump());
  };
  const Volume original = openZarrVolume((stores().dir / "ome04.zarr").string());
  ZarrOpenOptions one;
  one.level = 1;
  const Volume original1 = openZarrVolume((stores().dir / "ome04.zarr").string(), one);
  translate(2, 3, 5);
  const Volume moved = openZarrVolume(s.string());
  EXPECT_EQ(moved.info().indexMin, (std::array<int, 3>{5, 3, 2}));
  EXPECT_EQ(moved.info().dims, original.info().dims);
  EXPECT_TRUE(moved.info().warnings.empty());
  Sampler a = moved.sampler(Interpolation::Trilinear), b = original.sampler(Interpolation::Trilinear);
  for (const Vec3d p : {Vec3d{0, 0, 0}, Vec3d{4.25, 6.5, 8.75}, Vec3d{19, 11, 15}}) {
    EXPECT_EQ(a.sampleIndex(p + Vec3d{5, 3, 2}), b.sampleIndex(p)) << p.x << " " << p.y << " " << p.z;
  }
  const Volume moved1 = openZarrVolume(s.string(), one);
  EXPECT_EQ(moved1.info().indexMin, (std::array<int, 3>{5, 3, 2}));
  EXPECT_EQ(moved1.sampleIndex({9.6, 9.6, 10.6}, Interpolation::Nearest),
            original1.sampleIndex({4.6, 6.6, 8.6}, Interpolation::Nearest));
  ZarrOpenOptions arrayOrigin;
  arrayOrigin.useTranslation = false;
  const Volume fromZero = openZarrVolume(s.string(), arrayOrigin);
  EXPECT_EQ(fromZero.info().indexMin, (std::array<int, 3>{0, 0, 0}));
  EXPECT_EQ(fromZero.voxel(4, 6, 8), original.voxel(4, 6, 8));
  translate(0, 0, 0.5);
  const Volume half = openZarrVolume(s.string());
  EXPECT_EQ(half.info().indexMin, (std::array<int, 3>{0, 0, 0}));
  ASSERT_EQ(half.info().warnings.size(), 1u);
  EXPECT_NE(half.info().warnings[0].find("(0.500000, 0.000000, 0.000000) voxels, not whole voxels (or beyond"),
            std::string::npos)
      << half.info().warnings[0];
  EXPECT_EQ(half.voxel(4, 6, 8), original.voxel(4, 6, 8));
}

/// A bad-input test, with a fresh folder `tmp` for the stores it spoils.
class ZarrBadInput : public testing::Test {
protected:
  /// A copy of the test store `name` in tmp.
  fs::path copy(const std::string& name) const { return copyStore(name, tmp); }

  TempDir tmp;
};

TEST_F(ZarrBadInput, MetadataFieldsMissingOrMistyped) {
  const fs::path s = tmp / "bad.zarr";
  fs::create_directories(s);
  const std::string good =
      R"({"zarr_format":2,"shape":[4,4,4],"chunks":[2,2,2],"dtype":"<u2","fill_value":0,"order":"C","filters":null,"compressor":null})";
  auto with = [&](const std::string& from, const std::string& to) {
    std::string t = good;
    t.replace(t.find(from), from.size(), to);
    writeFile(s / ".zarray", t);
    return readAllError(s);
  };
  expectError(with(R"("dtype":"<u2",)", ""), {".zarray", "missing field 'dtype'"});
  expectError(with(R"("shape":[4,4,4])", R"("shape":"abc")"), {".zarray", "'shape'"});
  expectError(with(R"("dtype":"<u2")", R"("dtype":"<c8")"), {".zarray", "unsupported dtype '<c8'"});
  expectError(with(R"("order":"C")", R"("order":"X")"), {".zarray", "order"});
  expectError(with(R"("filters":null)", R"("filters":[{"id":"delta","dtype":"<u2"}])"), {".zarray", "delta"});
  expectError(with(R"("compressor":null)", R"("compressor":{"id":"lzma"})"), {".zarray", "lzma"});
  expectError(with(R"("chunks":[2,2,2])", R"("chunks":[2,0,2])"), {".zarray", "zero"});
  expectError(with("{", "["), {".zarray"});
  // A number JSON cannot hold (the parser's out_of_range, not a parse_error): still one message.
  expectError(with(R"("fill_value":0)", R"("fill_value":990000001999999e999)"), {".zarray", "number overflow"});
  // Products that overflow 64 bits, chunks beyond the chunk size limit.
  expectError(with(R"("shape":[4,4,4])", R"("shape":[4294967296,4294967296,4294967296])"), {".zarray", "overflow"});
  expectError(with(R"("chunks":[2,2,2])", R"("chunks":[4096,4096,4096])"), {".zarray", "2 GiB"});
  // v3: a missing codec chain, an unknown codec.
  fs::remove(s / ".zarray");
  const std::string v3 =
      R"({"zarr_format":3,"node_type":"array","shape":[4,4,4],"data_type":"uint8","chunk_grid":{"name":"regular","configuration":{"chunk_shape":[2,2,2]}},"chunk_key_encoding":{"name":"default"},"fill_value":0,"codecs":[{"name":"bytes"}]})";
  auto replaced = [](std::string t, const std::string& from, const std::string& to) {
    return t.replace(t.find(from), from.size(), to);
  };
  expectError(readAllErrorAfterWriting(s, s / "zarr.json", replaced(v3, R"(,"codecs":[{"name":"bytes"}])", "")),
              {"zarr.json", "missing field 'codecs'"});
  expectError(readAllErrorAfterWriting(s, s / "zarr.json", replaced(v3, R"("bytes")", R"("vlen-utf8")")),
              {"zarr.json", "vlen-utf8"});
}

TEST_F(ZarrBadInput, WrongSizeChunkNamesStoreAndKey) {
  REQUIRE_STORES();
  const fs::path s = copy("v2_none_u2");
  expectError(readAllErrorAfterWriting(s, s / "1.0.1", std::string(100, 'x')),
              {(s / "1.0.1").string().c_str(), "100 bytes, expected 1024"});
}

TEST_F(ZarrBadInput, CorruptBloscFrameNamesStoreAndKey) {
  REQUIRE_STORES();
  const fs::path s = copy("v2_blosc_zstd_s1");
  std::string chunk = readFile(s / "0.1.0");
  for (std::size_t i = 0; i < 16 && i < chunk.size(); ++i) chunk[i] = char(0xA5 ^ i);
  expectError(readAllErrorAfterWriting(s, s / "0.1.0", chunk), {(s / "0.1.0").string().c_str(), "blosc"});
}

TEST_F(ZarrBadInput, Crc32cMismatchNamesStoreAndKey) {
  REQUIRE_STORES();
  const fs::path s = copy("v3_bytes_be_crc");
  const fs::path chunk = s / "c" / "1" / "0" / "2";
  std::string bytes = readFile(chunk);
  bytes[10] = char(bytes[10] ^ 1);
  expectError(readAllErrorAfterWriting(s, chunk, bytes), {chunk.string().c_str(), "crc32c mismatch"});
}

TEST_F(ZarrBadInput, ShardIndexPastTheFileAndCorruptIndex) {
  REQUIRE_STORES();
  const fs::path s = copy("v3_shard_end");
  const fs::path shard = s / "c" / "0" / "1" / "0";
  std::string bytes = readFile(shard);
  const std::size_t n = 4 * 2 * 2, indexBytes = 16 * n + 4;
  ASSERT_GT(bytes.size(), indexBytes);
  std::uint8_t* index = reinterpret_cast<std::uint8_t*>(bytes.data()) + bytes.size() - indexBytes;
  const std::uint64_t far = 1u << 30;
  std::memcpy(index, &far, 8);  // entry 0's offset (little-endian host)
  const std::uint32_t crc = zarr::crc32c(index, 16 * n);
  std::memcpy(index + 16 * n, &crc, 4);
  expectError(readAllErrorAfterWriting(s, shard, bytes), {shard.string().c_str(), "past the end"});
  index[3] ^= 1;  // now the crc no longer matches
  expectError(readAllErrorAfterWriting(s, shard, bytes), {shard.string().c_str(), "crc32c mismatch"});
}

TEST_F(ZarrBadInput, ArrayPathsLeavingTheStoreAreRefused) {
  REQUIRE_STORES();
  const fs::path s = copy("ome04");
  std::string attrs = readFile(s / ".zattrs");
  attrs.replace(attrs.find("\"path\": \"0\""), 11, "\"path\": \"../outside\"");
  expectError(readAllErrorAfterWriting(s, s / ".zattrs", attrs), {"..", "refused"});
  for (const char* key : {"/etc/passwd", "a/../b", "a\\b", "a//b", "..", ""}) {
    EXPECT_THROW(zarr::checkKey(key), InvalidInputError) << key;
  }
  EXPECT_NO_THROW(zarr::checkKey("0/c/1/2/3"));
  ZarrOpenOptions o;
  o.arrayPath = "../x";
  expectError(readAllError(s, o), {"refused"});
}

TEST(ZarrCodecs, FramesDecodingToMoreThanTheChunkAreRefusedBeforeAllocating) {
  std::vector<std::uint8_t> raw(4096, 7);
  zarr::Bytes frame(ZSTD_compressBound(raw.size()));
  frame.resize(ZSTD_compress(frame.data(), frame.size(), raw.data(), raw.size(), 1));
  EXPECT_EQ(zarr::zstdDecode(frame, 4096, "s/k").size(), 4096u);
  try {
    zarr::zstdDecode(frame, 1024, "s/k");
    FAIL();
  } catch (const InvalidInputError& e) {
    expectError(e.what(), {"s/k", "4096", "1024"});
  }
  EXPECT_THROW(zarr::inflateDecode(zarr::Bytes(10, 3), 100, true, "s/k"), InvalidInputError);
  EXPECT_THROW(zarr::bloscDecode(zarr::Bytes(40, 0xFF), 100, "s/k"), InvalidInputError);
}

// ---- the chunk cache ----

// Counts reads per key; each read takes a little while (a window for concurrent requests).
class CountingStore final : public zarr::Store {
public:
  explicit CountingStore(std::unique_ptr<zarr::Store> inner) : m_inner(std::move(inner)) {}
  std::vector<std::optional<zarr::Bytes>> read(std::span<const zarr::Request> requests) override {
    {
      std::lock_guard lock(m_mutex);
      ++batches;
      for (const auto& r : requests) ++perKey[r.key];
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
    return m_inner->read(requests);
  }
  std::string describe(const std::string& key) const override { return m_inner->describe(key); }
  zarr::StoreStats stats() const override { return m_inner->stats(); }

  std::mutex m_mutex;
  std::map<std::string, int> perKey;
  int batches = 0;

private:
  std::unique_ptr<zarr::Store> m_inner;
};

std::shared_ptr<zarr::ZarrArray> countingArray(const std::string& name, std::shared_ptr<CountingStore>& counter,
                                               std::size_t cacheBytes) {
  const fs::path root = stores().dir / (name + ".zarr");
  counter = std::make_shared<CountingStore>(zarr::openLocalStore(root));
  const zarr::ArrayMeta meta = zarr::parseZarrayV2(readFile(root / ".zarray"), ".zarray");
  zarr::ChunkCacheOptions o;
  o.cacheBytes = cacheBytes;
  return std::make_shared<zarr::ZarrArray>(counter, "", meta, std::array<int, 3>{2, 1, 0}, o);
}

TEST(ZarrChunkCache, SingleFlightFetchesEachChunkOnceAcrossThreads) {
  REQUIRE_STORES();
  std::shared_ptr<CountingStore> counter;
  auto array = countingArray("v2_blosc_zstd_s2", counter, std::size_t(64) << 20);
  std::vector<std::thread> threads;
  std::atomic<int> errors{0};
  for (int t = 0; t < 8; ++t) {
    threads.emplace_back([&, t] {
      try {
        // Every thread reads the whole array, starting at different chunks.
        zarr::ChunkRefs refs;
        std::vector<float> out(19 * 17 * 13);
        for (int rep = 0; rep < 3; ++rep) array->gather(0, 0, 0, 19, 17, 13, out.data(), 0.0f, refs);
        (void)t;
      } catch (...) {
        ++errors;
      }
    });
  }
  for (auto& th : threads) th.join();
  EXPECT_EQ(errors.load(), 0);
  EXPECT_EQ(counter->perKey.size(), 3u * 3u * 2u);  // x: 19/8 → 3, y: 17/8 → 3, z: 13/8 → 2
  for (const auto& [key, n] : counter->perKey) EXPECT_EQ(n, 1) << key;
  EXPECT_EQ(array->cacheStats().misses, 18u);
}

TEST(ZarrChunkCache, ByteBoundIsRespectedAndPrefetchIsOneBatch) {
  REQUIRE_STORES();
  std::shared_ptr<CountingStore> counter;
  const std::size_t chunkBytes = 8 * 8 * 8 * 2;
  auto array = countingArray("v2_blosc_zstd_s2", counter, 3 * (chunkBytes + 256));  // three chunks
  zarr::ChunkRefs refs;
  std::vector<float> out(19 * 17 * 13);
  array->gather(0, 0, 0, 19, 17, 13, out.data(), 0.0f, refs);
  const auto s = array->cacheStats();
  EXPECT_LE(s.peakBytesHeld, 3 * (chunkBytes + 256));
  EXPECT_EQ(s.evictions, 18u - 3u);
  // Values are still right after evictions.
  const std::vector<float> want = expectedValues("v2_blosc_zstd_s2");
  EXPECT_EQ(out[std::size_t((5 * 17 + 9) * 13 + 12)], want[std::size_t((12 * 17 + 9) * 19 + 5)]);

  std::shared_ptr<CountingStore> c2;
  auto a2 = countingArray("v2_blosc_zstd_s2", c2, std::size_t(64) << 20);
  std::vector<std::array<std::int64_t, 3>> coords;
  for (std::int64_t x = 0; x < 3; ++x) {
    for (std::int64_t y = 0; y < 3; ++y) coords.push_back({x, y, 1});
  }
  coords.push_back({99, 0, 0});  // out of range: ignored
  a2->prefetch(coords);
  EXPECT_EQ(c2->batches, 1);
  EXPECT_EQ(c2->perKey.size(), 9u);
  zarr::ChunkRefs r2;
  a2->gather(0, 0, 8, 19, 17, 5, out.data(), 0.0f, r2);  // all from the cache
  EXPECT_EQ(c2->batches, 1);
  EXPECT_EQ(a2->cacheStats().hits, 9u);
}

TEST(ZarrChunkCache, CacheSmallerThanOneChunkIsRefused) {
  REQUIRE_STORES();
  ZarrOpenOptions o;
  o.cacheBytes = 100;
  try {
    openZarrVolume((stores().dir / "v2_none_u2.zarr").string(), o);
    FAIL();
  } catch (const InvalidInputError& e) {
    expectError(e.what(), {"cache", "1024"});
  }
}

}  // namespace
}  // namespace unfurl::volume
