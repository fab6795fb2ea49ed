// Zarr benchmarks, side by side in one run:
//  1. ingest of an N³ uint16 volume (a NRRD written here): to OME-Zarr (Blosc zstd bitshuffle,
//     64³ chunks, with a pyramid, uncompressed, 128³ chunks) beside ingest to .vdb — wall time and peak RSS, each run
//     in its own child process so the peaks are separate (getrusage of the child).
//  2. HTTP loopback: every level-0 chunk of the zstd and the uncompressed store fetched from the Python test server
//     (tests/volume/zarr_http_server.py) with 1 and with 16 transfers in flight.
// Usage: bench_zarr [N (default 512)] [server script]

#include <signal.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <string>
#include <vector>

#include "bench_support.hpp"
#include "unfurl/volume/ingest.hpp"
#include "unfurl/volume/zarr_write.hpp"
#include "zarr_store.hpp"

namespace fs = std::filesystem;
using namespace unfurl;
using namespace unfurl::volume;
using unfurl::bench::now;

namespace {

struct Run {
  double seconds = 0;
  double peakRssMb = 0;
  bool ok = false;
};

// Runs f in a child process: its wall time and peak RSS.
Run inChild(const std::function<void()>& f) {
  const double t0 = now();
  const pid_t pid = fork();
  if (pid == 0) {
    try {
      f();
      _exit(0);
    } catch (const std::exception& e) {
      std::fprintf(stderr, "  error: %s\n", e.what());
      _exit(1);
    }
  }
  int status = 0;
  rusage usage{};
  wait4(pid, &status, 0, &usage);
  Run r;
  r.seconds = now() - t0;
  r.peakRssMb = double(usage.ru_maxrss) / 1024.0;
  r.ok = WIFEXITED(status) && WEXITSTATUS(status) == 0;
  return r;
}

void writeNrrd(const fs::path& path, int n) {
  std::ofstream f(path, std::ios::binary);
  f << "NRRD0004\ntype: uint16\ndimension: 3\nsizes: " << n << " " << n << " " << n
    << "\nendian: little\nencoding: raw\nspacings: 7.91 7.91 7.91\n\n";
  std::vector<std::uint16_t> slice(std::size_t(n) * n);
  for (int z = 0; z < n; ++z) {
    // A smooth field with texture, like a scan: compresses, but not to nothing.
    for (int y = 0; y < n; ++y)
      for (int x = 0; x < n; ++x) {
        const int r2 = (x - n / 2) * (x - n / 2) + (y - n / 2) * (y - n / 2);
        slice[std::size_t(y) * n + x] =
            std::uint16_t(r2 < n * n / 5 ? 20000 + ((x * 7 + y * 13 + z * 31) % 97) * 40 : (x ^ y ^ z) & 63);
      }
    f.write(reinterpret_cast<const char*>(slice.data()), std::streamsize(slice.size() * 2));
  }
}

std::uint64_t folderBytes(const fs::path& p) {
  if (fs::is_regular_file(p)) return fs::file_size(p);
  std::uint64_t n = 0;
  for (const auto& e : fs::recursive_directory_iterator(p))
    if (e.is_regular_file()) n += e.file_size();
  return n;
}

}  // namespace

int main(int argc, char** argv) {
  const int n = argc > 1 ? std::atoi(argv[1]) : 512;
  const std::string script = argc > 2 ? argv[2] : UNFURL_ZARR_HTTP_SERVER;
  const fs::path dir = fs::temp_directory_path() / ("unfurl_bench_zarr_" + std::to_string(getpid()));
  fs::create_directories(dir);
  const fs::path nrrd = dir / "scan.nrrd";
  std::printf("bench_zarr: %d^3 uint16 (%.0f MB raw), writing the source...\n", n, double(n) * n * n * 2 / 1e6);
  writeNrrd(nrrd, n);

  std::printf("\ningest                         seconds  peak RSS MB  output MB\n");
  auto report = [&](const char* name, const Run& r, const fs::path& out) {
    std::printf("%-30s %7.2f  %11.0f  %9.1f%s\n", name, r.seconds, r.peakRssMb,
                r.ok && fs::exists(out) ? double(folderBytes(out)) / 1e6 : 0.0, r.ok ? "" : "  FAILED");
  };
  const Run vdb = inChild([&] { ingest(nrrd, dir / "scan.vdb"); });
  report(".vdb (OpenVDB, blosc)", vdb, dir / "scan.vdb");
  ZarrVolumeOptions o;
  o.chunks = {64, 64, 64};
  const Run z1 = inChild([&] { ingestToZarr(nrrd, dir / "l1.zarr", {}, o); });
  report(".zarr zstd:3:bit 64^3, 1 level", z1, dir / "l1.zarr");
  o.levels = 4;
  const Run z4 = inChild([&] { ingestToZarr(nrrd, dir / "scan.zarr", {}, o); });
  report(".zarr zstd:3:bit 64^3, 4 levels", z4, dir / "scan.zarr");
  o.levels = 1;
  o.compression.codec = "none";
  const Run zraw = inChild([&] { ingestToZarr(nrrd, dir / "raw.zarr", {}, o); });
  report(".zarr uncompressed 64^3, 1 level", zraw, dir / "raw.zarr");
  o.compression = {};
  o.chunks = {128, 128, 128};
  const Run z128 = inChild([&] { ingestToZarr(nrrd, dir / "c128.zarr", {}, o); });
  report(".zarr zstd:3:bit 128^3, 1 level", z128, dir / "c128.zarr");

  // HTTP loopback: all level-0 chunks of the zstd and the raw store; then the same with 10 ms of
  // server latency per request (a distant object store), where transfers in flight matter.
  std::vector<zarr::Request> requests;
  const int c = (n + 63) / 64;
  for (int k = 0; k < c; ++k)
    for (int j = 0; j < c; ++j)
      for (int i = 0; i < c; ++i)
        requests.push_back({"0/" + std::to_string(k) + "/" + std::to_string(j) + "/" + std::to_string(i)});
  std::printf("\nHTTP loopback (Python server), %zu chunks of level 0      seconds   MB/s  chunks/s\n",
              requests.size());
  for (const char* latency : {"", "--latency=0.01"}) {
    bench::LoopbackServer server(script, dir, latency);
    if (server.port == 0) {
      std::printf("  the test server (%s) did not start; skipped\n", script.c_str());
      break;
    }
    for (const char* storeName : {"scan.zarr", "raw.zarr"}) {
      for (int inFlight : {1, 16}) {
        zarr::HttpOptions ho;
        ho.transfersInFlight = inFlight;
        auto store = zarr::openHttpStore("http://127.0.0.1:" + std::to_string(server.port) + "/" + storeName, ho);
        const double t0 = now();
        std::uint64_t bytes = 0;
        for (std::size_t b = 0; b < requests.size(); b += 256) {  // batches, as a reader would ask
          const std::size_t e = std::min(requests.size(), b + 256);
          auto r = store->read(std::span<const zarr::Request>(requests.data() + b, e - b));
          for (const auto& v : r) bytes += v ? v->size() : 0;
        }
        const double s = now() - t0;
        std::printf("  %-9s %-5s %2d transfer%s in flight %14.2f %6.1f %9.0f\n", storeName, *latency ? "10 ms" : "0 ms",
                    inFlight, inFlight == 1 ? " " : "s", s, double(bytes) / 1e6 / s, double(requests.size()) / s);
      }
    }
  }
  fs::remove_all(dir);
  return vdb.ok && z1.ok && z4.ok && zraw.ok && z128.ok ? 0 : 1;
}
