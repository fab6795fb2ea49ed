// Rendering the phantom from OME-Zarr beside the same render from .vdb, side by side in one run:
//  - local store (Blosc zstd bitshuffle, 64³ chunks, written by ingestToZarr from the .vdb):
//    cold (a new volume, empty chunk cache) and warm (the same volume rendered again) beside .vdb
//    (its first and second render), at growing output sizes, each in its own child process with
//    its peak RSS beside the bound the chunk cache promises (--cache-mb + 64 MB);
//  - the same store over loopback HTTP (the test tree's Python server) with 1 and 16 transfers in
//    flight: time and chunk bytes fetched per output pixel.
// Every render is checked against the .vdb one (checksum of the covered pixels).
//
//   build/bench/bench_zarr_render [cache MB = 64] [scales... = 2 4 8]
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "bench_support.hpp"
#include "unfurl/phantom/phantom_volume.hpp"
#include "unfurl/phantom/sheet.hpp"
#include "unfurl/texture/render.hpp"
#include "unfurl/volume/zarr_write.hpp"

namespace fs = std::filesystem;
using namespace unfurl;
using unfurl::bench::now;
using unfurl::bench::peakRssMb;

namespace {

phantom::PhantomVolumeParams phantomParams() {
  phantom::PhantomVolumeParams params;
  const double extent = params.sheet.outerRadius + params.sheet.waviness + 20.0;
  params.sheet.center = {extent, extent, 8.0};
  return params;
}

// The rendered segment: the phantom's third, its ground-truth sheet coordinates as its flattening
// (cheap to rebuild in every child: geometry only).
struct Segment {
  phantom::PhantomSegment seg;
  flatten::UvMap map;
};
Segment makeSegment() {
  const phantom::SpiralSheet sheet(phantomParams().sheet);
  Segment s{phantom::makePhantomSegments(sheet)[2], {}};
  s.map.uv = s.seg.sheetCoords;
  s.map.min = {s.seg.s0, s.seg.h0};
  s.map.max = {s.seg.s1, s.seg.h1};
  return s;
}

// One child's job: open `where` (a .vdb path, a zarr folder or URL), render twice on the same volume
// object and print "<Mpx> <first s> <second s> <peak RSS MB> <store bytes> <checksum>".
int child(const std::string& where, double scale, double cacheMb, int transfers) {
  const Segment s = makeSegment();
  volume::VolumeOpenOptions open;
  open.zarr.cacheBytes = std::size_t(cacheMb * 1024.0 * 1024.0);
  open.zarr.transfersInFlight = transfers;
  const volume::Volume volume = volume::openAnyVolume(where, open);
  texture::RenderOptions options;
  options.scale = scale;
  double seconds[2] = {0, 0}, checksum = 0.0, mpx = 0.0;
  for (int pass = 0; pass < 2; ++pass) {
    double sum = 0.0;
    const double t0 = now();
    const texture::RenderResult r =
        texture::renderTiles(volume, s.seg.mesh, s.map, options, [&](const texture::RenderedTile& t) {
          const std::size_t n = std::size_t(t.rect.width) * std::size_t(t.rect.height);
          for (std::size_t i = 0; i < n; ++i) sum += t.mask[i] ? double(t.values[i]) : 0.0;
        });
    seconds[pass] = now() - t0;
    checksum = sum;
    mpx = double(r.grid.width) * double(r.grid.height) / 1e6;
  }
  std::printf("%.3f %.4f %.4f %.1f %llu %.17g\n", mpx, seconds[0], seconds[1], peakRssMb(),
              (unsigned long long)volume::cacheStats(volume).storeBytes, checksum);
  return 0;
}

struct Run {
  double mpx = 0, first = 0, second = 0, rssMb = 0, checksum = 0;
  unsigned long long storeBytes = 0;
  bool ok = false;
};
Run runChild(const char* self, const std::string& where, double scale, double cacheMb, int transfers) {
  const std::string command = std::string(self) + " child '" + where + "' " + std::to_string(scale) + " " +
                              std::to_string(cacheMb) + " " + std::to_string(transfers);
  Run r;
  FILE* pipe = popen(command.c_str(), "r");
  if (pipe == nullptr) return r;
  r.ok = std::fscanf(pipe, "%lf %lf %lf %lf %llu %lf", &r.mpx, &r.first, &r.second, &r.rssMb, &r.storeBytes,
                     &r.checksum) == 6;
  r.ok = pclose(pipe) == 0 && r.ok;
  return r;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc == 6 && std::string(argv[1]) == "child") {
    try {
      return child(argv[2], std::atof(argv[3]), std::atof(argv[4]), std::atoi(argv[5]));
    } catch (const std::exception& e) {
      std::fprintf(stderr, "child: %s\n", e.what());
      return 1;
    }
  }
  const double cacheMb = argc > 1 ? std::atof(argv[1]) : 64.0;
  std::vector<double> scales;
  for (int i = 2; i < argc; ++i) scales.push_back(std::atof(argv[i]));
  if (scales.empty()) scales = {2.0, 4.0, 8.0};

  const fs::path dir = fs::temp_directory_path() / ("unfurl-bench-zarr-render-" + std::to_string(getpid()));
  fs::create_directories(dir);
  {
    std::printf("building the phantom volume ...\n");
    const phantom::PhantomVolume p = phantom::makePhantomVolume(phantomParams());
    volume::writeVolume(dir / "phantom.vdb", p.volume);
  }
  volume::ZarrVolumeOptions zo;  // Blosc zstd:3 bitshuffle, 64³ chunks, one level
  const volume::ZarrIngestResult z = volume::ingestToZarr(dir / "phantom.vdb", dir / "phantom.zarr", {}, zo);
  std::printf("phantom.zarr: %d x %d x %d %s, %llu chunks of 64^3, %.1f MB (%.1f MB raw)\n", z.zarr.levelDims[0][0],
              z.zarr.levelDims[0][1], z.zarr.levelDims[0][2],
              z.source.dtype == "uint8" || z.source.dtype == "uint16" ? z.source.dtype.c_str() : "float32",
              (unsigned long long)z.zarr.chunksWritten, double(z.zarr.bytesWritten) / 1e6,
              double(z.zarr.bytesRaw) / 1e6);
  std::printf(
      "render: phantom segment 2, composite max (the render defaults), trilinear; every child process\n"
      "renders twice on one opened volume: .vdb first/second, zarr cold (empty chunk cache) / warm;\n"
      "chunk cache %.0f MB, so the zarr RSS bound is %.0f MB (cache + 64 MB)\n\n",
      cacheMb, cacheMb + 64.0);
  std::printf("%6s %7s | %8s %8s %8s | %8s %8s %7s %7s | %9s %9s %7s %s\n", "scale", "Mpx", "vdb s", "vdb 2nd",
              "RSS MB", "zarr cold", "warm", "warm %", "cold %", "zarr RSS", "bound", "within", "pixels");
  bool ok = true;
  for (const double scale : scales) {
    const Run v = runChild(argv[0], (dir / "phantom.vdb").string(), scale, cacheMb, 1);
    const Run w = runChild(argv[0], (dir / "phantom.zarr").string(), scale, cacheMb, 1);
    if (!v.ok || !w.ok) {
      std::printf("%6.1f  a child failed\n", scale);
      ok = false;
      continue;
    }
    // Throughput ratios: zarr's rate as a share of the .vdb's (same pixels): vdb seconds / zarr seconds.
    std::printf("%6.1f %7.2f | %8.3f %8.3f %8.0f | %9.3f %8.3f %6.0f%% %6.0f%% | %9.0f %9.0f %7s %s\n", scale, v.mpx,
                v.first, v.second, v.rssMb, w.first, w.second, 100.0 * v.second / w.second, 100.0 * v.second / w.first,
                w.rssMb, cacheMb + 64.0, w.rssMb <= cacheMb + 64.0 ? "yes" : "NO",
                w.checksum == v.checksum ? "same" : "DIFFERENT");
    ok = ok && w.checksum == v.checksum;
  }

  const std::string script = UNFURL_ZARR_HTTP_SERVER;
  bench::LoopbackServer server(script, dir);
  if (server.port == 0) {
    std::printf("\nthe loopback server (%s) did not start: HTTP rows skipped\n", script.c_str());
  } else {
    const double scale = scales.front();
    const Run v = runChild(argv[0], (dir / "phantom.vdb").string(), scale, cacheMb, 1);
    std::printf("\nover loopback HTTP (scale %.1f, %.2f Mpx; .vdb from disk %.3f s):\n", scale, v.mpx, v.first);
    std::printf("%20s %10s %10s %12s %18s %s\n", "transfers in flight", "cold s", "warm s", "MB fetched",
                "bytes / out pixel", "pixels");
    for (const int transfers : {1, 16}) {
      const std::string url = "http://127.0.0.1:" + std::to_string(server.port) + "/phantom.zarr";
      const Run h = runChild(argv[0], url, scale, cacheMb, transfers);
      if (!h.ok) {
        std::printf("%20d  the child failed\n", transfers);
        ok = false;
        continue;
      }
      std::printf("%20d %10.3f %10.3f %12.1f %18.1f %s\n", transfers, h.first, h.second, double(h.storeBytes) / 1e6,
                  double(h.storeBytes) / (h.mpx * 1e6), h.checksum == v.checksum ? "same" : "DIFFERENT");
      ok = ok && h.checksum == v.checksum;
    }
  }
  fs::remove_all(dir);
  return ok ? 0 : 1;
}
