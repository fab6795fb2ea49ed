// Render throughput on the phantom: composite (max) over 65 trilinear samples per pixel (±32
// voxels, step 1), on 1 and 2 threads, beside the raw sampler limit (the sampler's samples/s on
// the same lines ÷ 65). The segment's ground-truth sheet coordinates serve as its flattening, at
// `scale` output pixels per voxel.
//
//   build/bench/bench_render [scale=4] [repeats=3]

#include <tbb/global_control.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <vector>

#include "unfurl/segment/phantom.hpp"
#include "unfurl/texture/render.hpp"
#include "unfurl/volume/phantom_volume.hpp"

using namespace unfurl;

namespace {
double now() { return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count(); }
}  // namespace

int main(int argc, char** argv) {
  const double scale = argc > 1 ? std::atof(argv[1]) : 4.0;
  const int repeats = argc > 2 ? std::max(1, std::atoi(argv[2])) : 3;
  volume::PhantomVolumeParams params;
  const double extent = params.sheet.outerRadius + params.sheet.waviness + 20.0;
  params.sheet.center = {extent, extent, 8.0};
  const volume::PhantomVolume phantom = volume::makePhantomVolume(params);
  const segment::SpiralSheet sheet(params.sheet);
  const auto segments = segment::makePhantomSegments(sheet);
  const auto& seg = segments[2];
  flatten::UvMap map;
  map.uv = seg.sheetCoords;
  map.min = {seg.s0, seg.h0};
  map.max = {seg.s1, seg.h1};
  texture::RenderOptions options;
  options.radius = 32.0;  // 65 samples
  options.scale = scale;
  std::printf("phantom segment %s, %.0f x %.0f voxels at scale %.1f, composite max, 65 trilinear samples/px\n",
              seg.name.c_str(), seg.s1 - seg.s0, seg.h1 - seg.h0, scale);

  // The sampler limit: the same samples through one Sampler, without rasterizing or filtering.
  double limit = 0.0;
  {
    volume::Sampler sampler = phantom.volume.sampler();
    std::vector<float> line(65);
    std::vector<Vec3d> points, normals;
    const texture::RasterGrid grid = texture::makeRasterGrid(map, scale, 256);
    const texture::UvRasterizer raster(seg.mesh, map, grid);
    texture::TileGeometry g;
    for (int ty = 0; ty < grid.tilesY(); ++ty) {
      for (int tx = 0; tx < grid.tilesX(); ++tx) {
        raster.rasterizeTile(tx, ty, g);
        for (std::size_t i = 0; i < g.face.size(); ++i) {
          if (g.face[i] >= 0) {
            points.push_back(g.point[i]);
            normals.push_back(g.normal[i]);
          }
        }
      }
    }
    double best = 0.0, sink = 0.0;
    for (int r = 0; r < repeats; ++r) {
      const double t0 = now();
      for (std::size_t i = 0; i < points.size(); ++i) {
        sampler.sampleLine(points[i] - normals[i] * 32.0, normals[i], 65, line.data());
        sink += line[32];
      }
      best = std::max(best, double(points.size()) * 65.0 / (now() - t0));
    }
    limit = best / 65.0 / 1e6;
    std::printf("sampler limit: %.1f M samples/s = %.3f Mpx/s per thread (checksum %.0f)\n", best / 1e6, limit, sink);
  }
  std::printf("%8s %10s %12s %10s %14s\n", "threads", "Mpx", "seconds", "Mpx/s", "of limit x T");
  for (int threads : {1, 2}) {
    tbb::global_control control(tbb::global_control::max_allowed_parallelism, std::size_t(threads));
    double best = 1e30;
    texture::RenderResult r;
    for (int k = 0; k < repeats; ++k) {
      r = texture::renderTiles(phantom.volume, seg.mesh, map, options, [](const texture::RenderedTile&) {});
      best = std::min(best, r.seconds);
    }
    const double mpx = double(r.grid.width) * double(r.grid.height) / 1e6;
    std::printf("%8d %10.2f %12.3f %10.3f %13.0f%%\n", threads, mpx, best, mpx / best,
                100.0 * (mpx / best) / (limit * threads));
  }
  return 0;
}
