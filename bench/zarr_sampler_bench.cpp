// Sampler throughput on the same 256³ uint16 data held as a .vdb (OpenVDB back-end) and as a
// local Zarr v2 store (Blosc zstd, bitshuffle, 64³ chunks), cold (freshly opened: empty chunk
// cache / leaves not loaded) and warm (second pass), printed side by side.
//
// Pattern: the rendering one — an oblique 256×256-pixel plane through the volume, 65 samples per
// pixel along the normal at a 1-voxel step, pixel after pixel (Sampler::sampleLine).
//
//   build/bench/bench_zarr [interpolation=trilinear] [threads=1] [cache-mb=512]
//
// The zarr passes run first, before the .vdb is built, so the peak RSS printed after them is the
// zarr path's (data generation + chunk cache + samplers).

#include <blosc.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>
#include <thread>
#include <vector>

#include "unfurl/volume/volume.hpp"

using namespace unfurl;
using namespace unfurl::volume;
namespace fs = std::filesystem;

namespace {

constexpr int kN = 256, kChunk = 64;

double now() { return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count(); }

std::uint16_t fieldValue(int x, int y, int z) {
  // Smooth structure plus noise (compresses like a CT scan, not like a constant).
  std::uint32_t h = std::uint32_t(x) * 73856093u ^ std::uint32_t(y) * 19349663u ^ std::uint32_t(z) * 83492791u;
  h ^= h >> 13;
  h *= 0x5bd1e995u;
  h ^= h >> 15;
  const double r = std::sqrt(double((x - 128) * (x - 128) + (y - 128) * (y - 128)));
  return std::uint16_t(20000 + 8000 * std::sin(r / 6.0) + (h % 2000));
}

void writeZarr(const fs::path& root) {
  fs::create_directories(root);
  std::ofstream(root / ".zarray")
      << R"({"zarr_format":2,"shape":[256,256,256],"chunks":[64,64,64],"dtype":"<u2",)"
      << R"("fill_value":0,"order":"C","filters":null,"dimension_separator":".",)"
      << R"("compressor":{"id":"blosc","cname":"zstd","clevel":5,"shuffle":2,"blocksize":0}})";
  std::vector<std::uint16_t> chunk(std::size_t(kChunk) * kChunk * kChunk);
  std::vector<char> out(chunk.size() * 2 + BLOSC_MAX_OVERHEAD);
  for (int cz = 0; cz < kN / kChunk; ++cz) {
    for (int cy = 0; cy < kN / kChunk; ++cy) {
      for (int cx = 0; cx < kN / kChunk; ++cx) {
        std::size_t i = 0;
        for (int z = 0; z < kChunk; ++z) {  // array axes z, y, x (x fastest)
          for (int y = 0; y < kChunk; ++y) {
            for (int x = 0; x < kChunk; ++x) chunk[i++] = fieldValue(cx * kChunk + x, cy * kChunk + y, cz * kChunk + z);
          }
        }
        const int n = blosc_compress_ctx(5, BLOSC_BITSHUFFLE, 2, chunk.size() * 2, chunk.data(), out.data(), out.size(),
                                         "zstd", 0, 1);
        std::ofstream(root / (std::to_string(cz) + "." + std::to_string(cy) + "." + std::to_string(cx)),
                      std::ios::binary)
            .write(out.data(), n);
      }
    }
  }
}

struct Pass {
  double seconds = 0;
  double checksum = 0;
  std::uint64_t samples = 0;
};

double peakRssMb() {
  std::ifstream in("/proc/self/status");
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind("VmHWM:", 0) == 0) return std::atof(line.c_str() + 6) / 1024.0;
  }
  return 0.0;
}

Pass renderPass(const Volume& v, Interpolation interp, int threads) {
  const Vec3d n = normalized({0.3, 0.5, 0.81});
  const Vec3d t1 = normalized(cross(n, {0, 0, 1})), t2 = cross(n, t1);
  const Vec3d centre{128, 128, 128};
  std::vector<double> sums(std::size_t(threads), 0.0);
  const double start = now();
  std::vector<std::thread> pool;
  for (int t = 0; t < threads; ++t) {
    pool.emplace_back([&, t] {
      Sampler s = v.sampler(interp);
      std::vector<float> line(65);
      double sum = 0;
      // 64×64-pixel tiles, interleaved over threads.
      for (int tile = t; tile < 16; tile += threads) {
        const int tx = tile % 4, ty = tile / 4;
        for (int y = 0; y < 64; ++y) {
          for (int x = 0; x < 64; ++x) {
            const double u = tx * 64 + x - 128.0, w = ty * 64 + y - 128.0;
            s.sampleLine(centre + t1 * u + t2 * w - n * 32.0, n, 65, line.data());
            for (float f : line) sum += f;
          }
        }
      }
      sums[std::size_t(t)] = sum;
    });
  }
  for (auto& th : pool) th.join();
  Pass p;
  p.seconds = now() - start;
  for (double s : sums) p.checksum += s;
  p.samples = 256ull * 256 * 65;
  return p;
}

}  // namespace

int main(int argc, char** argv) {
  const Interpolation interp = parseInterpolation(argc > 1 ? argv[1] : "trilinear");
  const int threads = argc > 2 ? std::max(1, std::atoi(argv[2])) : 1;
  const double cacheMb = argc > 3 ? std::max(1.0, std::atof(argv[3])) : 512.0;
  const fs::path dir = fs::temp_directory_path() / ("unfurl_bench_zarr_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  const double t0 = now();
  writeZarr(dir / "v.zarr");
  VolumeOpenOptions zo;
  zo.zarr.cacheBytes = std::size_t(cacheMb * 1024 * 1024);
  const Volume zarr = openAnyVolume((dir / "v.zarr").string(), zo);
  const Pass zc = renderPass(zarr, interp, threads), zw = renderPass(zarr, interp, threads);
  const double zarrPeakRssMb = peakRssMb();
  {
    BuildOptions b;
    b.sourceDtype = "uint16";
    VolumeBuilder builder(kN, kN, b);
    std::vector<float> slice(std::size_t(kN) * kN);
    for (int z = 0; z < kN; ++z) {
      for (int y = 0; y < kN; ++y) {
        for (int x = 0; x < kN; ++x) slice[std::size_t(y) * kN + x] = float(fieldValue(x, y, z));
      }
      builder.addSlice(z, slice.data());
    }
    writeVolume(dir / "v.vdb", builder.finish());
  }
  std::uintmax_t zarrBytes = 0;
  for (const auto& e : fs::directory_iterator(dir / "v.zarr")) zarrBytes += e.file_size();
  std::printf("data: 256^3 uint16; .vdb %.1f MB, zarr (blosc zstd bitshuffle, 64^3 chunks) %.1f MB; setup %.1f s\n",
              double(fs::file_size(dir / "v.vdb")) / 1e6, double(zarrBytes) / 1e6, now() - t0);
  std::printf("render pattern: 256x256 pixels x 65 samples (%s, %d thread%s)\n", interpolationName(interp), threads,
              threads > 1 ? "s" : "");
  std::printf("%-22s %12s %12s %14s\n", "back-end", "cold Ms/s", "warm Ms/s", "checksum");

  const Volume vdb = openVolume(dir / "v.vdb");
  const Pass vc = renderPass(vdb, interp, threads), vw = renderPass(vdb, interp, threads);
  std::printf("%-22s %12.2f %12.2f %14.6g\n", ".vdb (OpenVDB)", vc.samples / vc.seconds / 1e6,
              vw.samples / vw.seconds / 1e6, vw.checksum);
  std::printf("%-22s %12.2f %12.2f %14.6g\n", "zarr (chunk cache)", zc.samples / zc.seconds / 1e6,
              zw.samples / zw.seconds / 1e6, zw.checksum);
  const VolumeCacheStats cs = cacheStats(zarr);
  std::printf("zarr/vdb warm: %.0f %%   cold: %.0f %%   identical samples: %s\n", 100.0 * vw.seconds / zw.seconds,
              100.0 * vc.seconds / zc.seconds, vw.checksum == zw.checksum ? "yes" : "NO");
  std::printf(
      "zarr cache: %llu chunk fetches, %llu hits, %llu evictions, peak %.1f MB held of %.1f MB, store read %.1f MB\n",
      (unsigned long long)cs.misses, (unsigned long long)cs.hits, (unsigned long long)cs.evictions,
      double(cs.peakBytesHeld) / 1e6, double(cs.cacheBytes) / 1e6, double(cs.storeBytes) / 1e6);
  std::printf("peak RSS after the zarr passes (before the .vdb exists): %.1f MB\n", zarrPeakRssMb);
  fs::remove_all(dir);
  return vw.checksum == zw.checksum ? 0 : 1;
}
