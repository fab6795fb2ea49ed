// Render outputs as OME-Zarr (-o OUT.zarr, --layers OUT.zarr): the same pixels as the TIFF outputs
// of the same render, read back by zarr-python (/usr/bin/python3; skips when zarr is missing).

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <nlohmann/json.hpp>

#include "render_fixtures.hpp"
#include "test_support.hpp"
#include "unfurl/core/error.hpp"
#include "unfurl/core/tiled_image.hpp"
#include "unfurl/texture/render.hpp"

namespace unfurl::texture {
namespace {

namespace fs = std::filesystem;
using Json = nlohmann::json;

// 0: the check passed; 77: zarr-python missing; else the script's output is in `out`.
int runCheck(const fs::path& spec, std::string& out) {
  const std::string cmd =
      "/usr/bin/python3 '" + std::string(UNFURL_ZARR_CHECK_STORE) + "' '" + spec.string() + "' 2>&1";
  FILE* p = popen(cmd.c_str(), "r");
  char buf[512];
  while (p && fgets(buf, sizeof buf, p)) out += buf;
  const int status = p ? pclose(p) : -1;
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

template <class T>
void appendRaw(const fs::path& path, const ImageF& image) {
  std::ofstream f(path, std::ios::binary | std::ios::app);
  for (int y = 0; y < image.height(); ++y)
    for (int x = 0; x < image.width(); ++x) {
      const T v = T(image.at(x, y));
      f.write(reinterpret_cast<const char*>(&v), sizeof v);
    }
}

/// The linear test volume and plane, rendered in 16-pixel tiles into a fresh folder.
class RenderZarr : public testing::Test {
protected:
  RenderZarr() { o.tileSize = 16; }

  const volume::Volume v = test::linearVolume();
  const test::FlatSegment p = test::linearPlane();
  test::TempDir dir;
  RenderOptions o;
};

TEST_F(RenderZarr, ImageAndLayerStackEqualTheTiffRender) {
  o.method = RenderMethod::Intersection;
  std::vector<fs::path> specs;
  for (const TileSampleType type : {TileSampleType::Float32, TileSampleType::UInt16}) {
    RenderOutput out;
    out.sampleType = type;
    out.lo = 0.0, out.hi = 200.0;
    const std::string name = type == TileSampleType::Float32 ? "f32" : "u16";
    renderToImage(v, p.mesh, p.map, o, dir / (name + ".tif"), out);
    const RenderResult r = renderToImage(v, p.mesh, p.map, o, dir / (name + ".zarr"), out);
    ASSERT_EQ(r.grid.width, 28);
    const ImageF tiff = readTiffAsFloat(dir / (name + ".tif"));
    if (type == TileSampleType::Float32)
      appendRaw<float>(dir / (name + ".raw"), tiff);
    else
      appendRaw<std::uint16_t>(dir / (name + ".raw"), tiff);
    Json spec = {
        {"store", (dir / (name + ".zarr")).string()},
        {"axes", {"y", "x"}},
        {"dtype", type == TileSampleType::Float32 ? "float32" : "uint16"},
        {"chunks", {128, 128}},
        {"compressor", {{"id", "blosc"}, {"cname", "zstd"}}},
        {"attributes", {{"unfurl", {{"unfurl:method", "intersection"}}}}},
        {"levels",
         {{{"path", "0"}, {"shape", {28, 28}}, {"scale", {1, 1}}, {"raw", (dir / (name + ".raw")).string()}}}}};
    if (type == TileSampleType::UInt16) spec["attributes"]["unfurl"]["unfurl:value_range"] = "0.000000 200.000000";
    specs.push_back(dir / (name + ".json"));
    std::ofstream(specs.back()) << spec.dump();
  }
  {  // layers: 5 offsets, float32
    RenderOptions lo = o;
    lo.layers = 5;
    lo.interval = 2.0;
    RenderOutput out;
    out.sampleType = TileSampleType::Float32;
    renderLayers(v, p.mesh, p.map, lo, dir / "layers", out);
    renderLayers(v, p.mesh, p.map, lo, dir / "layers.zarr", out);
    for (int k = 0; k < 5; ++k) {
      char name[16];
      std::snprintf(name, sizeof name, "%02d.tif", k);
      appendRaw<float>(dir / "layers.raw", readTiffAsFloat(dir / "layers" / name));
    }
    const Json spec = {
        {"store", (dir / "layers.zarr").string()},
        {"dtype", "float32"},
        {"chunks", {5, 128, 128}},
        {"compressor", {{"id", "blosc"}, {"cname", "zstd"}, {"shuffle", 2}}},
        {"attributes", {{"unfurl", {{"unfurl:method", "layers"}}}}},
        {"levels",
         {{{"path", "0"}, {"shape", {5, 28, 28}}, {"scale", {2, 1, 1}}, {"raw", (dir / "layers.raw").string()}}}}};
    specs.push_back(dir / "layers.json");
    std::ofstream(specs.back()) << spec.dump();
  }
  for (const auto& e : fs::directory_iterator(dir.path()))
    EXPECT_EQ(e.path().filename().string().find(".partial-"), std::string::npos) << e.path();
  for (const auto& spec : specs) {
    std::string out;
    const int code = runCheck(spec, out);
    if (code == 77) GTEST_SKIP() << "zarr-python not available: " << out;
    EXPECT_EQ(code, 0) << spec << ": " << out;
  }
}

// The 2 × 2 mean of an image (a partial block at the far edge averages what it has), rounded to
// nearest for integers: what a pyramid level holds, computed here independently of the writer.
ImageF halve(const ImageF& in, bool integer) {
  ImageF out((in.width() + 1) / 2, (in.height() + 1) / 2, 1);
  for (int y = 0; y < out.height(); ++y)
    for (int x = 0; x < out.width(); ++x) {
      double sum = 0.0;
      int n = 0;
      for (int dy = 0; dy < 2 && 2 * y + dy < in.height(); ++dy)
        for (int dx = 0; dx < 2 && 2 * x + dx < in.width(); ++dx, ++n) sum += in.at(2 * x + dx, 2 * y + dy);
      const float mean = float(sum / n);
      out.at(x, y) = integer ? std::floor(mean + 0.5f) : mean;
    }
  return out;
}

// --levels: level k + 1 is the 2 × 2 mean of level k, for an image (uint16) and a layer stack
// (float32, every layer halved on its own), read by zarr-python level by level.
TEST_F(RenderZarr, PyramidLevelsAreTwoByTwoMeansOfTheLevelAbove) {
  o.method = RenderMethod::Intersection;
  o.scale = 10.0;  // 280 x 280 px: levels 280, 140, 70 (3 x 3, 2 x 2 and 1 chunk)
  o.tileSize = 64;
  RenderOutput out;
  out.sampleType = TileSampleType::UInt16;
  out.lo = 0.0, out.hi = 200.0;
  renderToImage(v, p.mesh, p.map, o, dir / "u16.tif", out);
  out.zarrLevels = 3;
  renderToImage(v, p.mesh, p.map, o, dir / "u16.zarr", out);
  RenderOptions lo = o;
  lo.layers = 3;
  RenderOutput fout;
  fout.sampleType = TileSampleType::Float32;
  renderLayers(v, p.mesh, p.map, lo, dir / "layers", fout);
  fout.zarrLevels = 3;
  renderLayers(v, p.mesh, p.map, lo, dir / "layers.zarr", fout);
  const double pixel = v.info().voxelSizeUm / o.scale;
  const auto level = [&](int k, const std::string& raw, bool layers) {
    const double f = double(1 << k), t = pixel * (f - 1.0) / 2.0;
    const int side = (280 + (1 << k) - 1) >> k;
    Json l = {{"path", std::to_string(k)}, {"raw", raw}};
    l["shape"] = layers ? Json{3, side, side} : Json{side, side};
    l["scale"] = layers ? Json{1.0, pixel * f, pixel * f} : Json{pixel * f, pixel * f};
    if (k > 0) l["translation"] = layers ? Json{0.0, t, t} : Json{t, t};
    return l;
  };
  Json image = {
      {"store", (dir / "u16.zarr").string()}, {"axes", {"y", "x"}},     {"dtype", "uint16"}, {"chunks", {128, 128}},
      {"compressor", {{"id", "blosc"}}},      {"levels", Json::array()}};
  Json stack = {{"store", (dir / "layers.zarr").string()},
                {"dtype", "float32"},
                {"chunks", {3, 128, 128}},
                {"compressor", {{"id", "blosc"}}},
                {"levels", Json::array()}};
  ImageF u16 = readTiffAsFloat(dir / "u16.tif");
  std::vector<ImageF> planes;
  for (const char* name : {"00.tif", "01.tif", "02.tif"}) planes.push_back(readTiffAsFloat(dir / "layers" / name));
  for (int k = 0; k < 3; ++k) {
    const std::string raw = (dir / ("u16_" + std::to_string(k) + ".raw")).string();
    appendRaw<std::uint16_t>(raw, u16);
    image["levels"].push_back(level(k, raw, false));
    const std::string fraw = (dir / ("layers_" + std::to_string(k) + ".raw")).string();
    for (const ImageF& plane : planes) appendRaw<float>(fraw, plane);
    stack["levels"].push_back(level(k, fraw, true));
    u16 = halve(u16, true);
    for (ImageF& plane : planes) plane = halve(plane, false);
  }
  for (const auto& [name, spec] : {std::pair{"image", image}, std::pair{"stack", stack}}) {
    std::ofstream(dir / (std::string(name) + ".json")) << spec.dump();
    std::string output;
    const int code = runCheck(dir / (std::string(name) + ".json"), output);
    if (code == 77) GTEST_SKIP() << "zarr-python not available: " << output;
    EXPECT_EQ(code, 0) << name << ": " << output;
  }
  // Levels are for zarr stores only.
  EXPECT_THROW(renderToImage(v, p.mesh, p.map, o, dir / "x.tif", out), InvalidInputError);
}

TEST_F(RenderZarr, HalfIsRefusedAndACancelledRenderLeavesNoStore) {
  RenderOutput out;
  out.sampleType = TileSampleType::Float16;
  test::expectError([&] { renderToImage(v, p.mesh, p.map, o, dir / "h.zarr", out); }, Status::InvalidInput,
                    {"h.zarr", "half"});
  out.sampleType = TileSampleType::Float32;
  o.progress = Progress([](double f, std::string_view) { return f < 0.3; });
  test::expectError([&] { renderToImage(v, p.mesh, p.map, o, dir / "c.zarr", out); }, Status::Cancelled, {});
  EXPECT_TRUE(fs::is_empty(dir.path()));
}

}  // namespace
}  // namespace unfurl::texture
