// Render outputs as OME-Zarr (-o OUT.zarr, --layers OUT.zarr): the same pixels as the TIFF outputs
// of the same render, read back by zarr-python (/usr/bin/python3; skips when zarr is missing).

#include <gtest/gtest.h>

#include <cstdio>
#include <fstream>
#include <nlohmann/json.hpp>

#include "render_fixtures.hpp"
#include "test_support.hpp"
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
