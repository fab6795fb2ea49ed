// writePhantom and placeInIndexSpace (unfurl/phantom/demo.hpp): the phantom's files.
#include <cstdio>
#include <nlohmann/json.hpp>
#include <string>
#include <system_error>

#include "unfurl/core/atomic_file.hpp"
#include "unfurl/core/error.hpp"
#include "unfurl/core/image.hpp"
#include "unfurl/core/version.hpp"
#include "unfurl/phantom/demo.hpp"
#include "unfurl/segment/io.hpp"

namespace unfurl::phantom {

using Json = nlohmann::ordered_json;

void placeInIndexSpace(PhantomSetup& setup) {
  const double extent = setup.sheet.outerRadius + setup.sheet.waviness + 20.0;
  setup.sheet.center = {extent, extent, setup.segments.marginBottom};
  setup.volumeParams.sheet = setup.sheet;
  setup.volumeParams.seed = setup.sheet.seed;
}

namespace {

InkCheck checkInk(const PhantomVolume& phantom, const SpiralSheet& sheet, const PhantomVolumeParams& params) {
  volume::Sampler sampler = phantom.volume.sampler(volume::Interpolation::Trilinear);
  const double offset = params.thickness / 2.0 + params.inkThickness / 2.0;
  const Image8& gt = phantom.inkImage;
  std::vector<std::pair<float, bool>> samples;
  for (int y = 1; y + 1 < gt.height(); ++y) {
    for (int x = 1; x + 1 < gt.width(); ++x) {
      int inked = 0;
      for (int dy = -1; dy <= 1; ++dy) {
        for (int dx = -1; dx <= 1; ++dx) inked += gt.at(x + dx, y + dy) > 0 ? 1 : 0;
      }
      if (inked != 0 && inked != 9) continue;
      const Vec2d sh = inkSheetPoint(x, y);
      samples.push_back({sampler.sampleIndex(sheet.point(sh.x, sh.y) + sheet.normal(sh.x) * offset), inked == 9});
    }
  }
  InkCheck c;
  for (const auto& [v, ink] : samples) {
    (ink ? c.inkMean : c.blankMean) += v;
    ++(ink ? c.inkPixels : c.blankPixels);
  }
  if (c.inkPixels == 0 || c.blankPixels == 0) return c;
  c.inkMean /= double(c.inkPixels);
  c.blankMean /= double(c.blankPixels);
  const double threshold = 0.5 * (c.inkMean + c.blankMean);
  std::size_t right = 0;
  for (const auto& [v, ink] : samples) right += (v > threshold) == ink ? 1 : 0;
  c.agreement = double(right) / double(samples.size());
  return c;
}

}  // namespace

// Generates the phantom geometry into dir: segments/<name>.obj and phantom.json. Each written
// OBJ is read back and diagnosed (so what is reported is what is on disk).
PhantomRun writePhantom(const std::filesystem::path& dir, const PhantomSetup& setup, const Progress& progress) {
  namespace fs = std::filesystem;
  progress.report(0.0, "phantom geometry");
  const SpiralSheet sheet(setup.sheet);
  const auto segments = makePhantomSegments(sheet, setup.segments);
  std::error_code ec;
  fs::create_directories(dir / "segments", ec);
  if (ec) throw IoError(fileMessage(dir / "segments", "cannot create the output folder: " + ec.message()));

  PhantomRun run;
  run.sheetLength = sheet.length();
  run.wrapSpacing = sheet.wrapSpacing();
  Json segmentsJson = Json::array();
  for (std::size_t i = 0; i < segments.size(); ++i) {
    const auto& seg = segments[i];
    progress.report(0.3 * double(i) / double(segments.size()), "writing " + seg.name);
    const fs::path path = dir / "segments" / (seg.name + ".obj");
    segment::ObjWriteOptions obj;
    char range[160];
    std::snprintf(range, sizeof range, "sheet coordinates s in [%.17g, %.17g], h in [%.17g, %.17g] (voxels)", seg.s0,
                  seg.s1, seg.h0, seg.h1);
    obj.headerComments = {"unfurl phantom segment " + seg.name, range,
                          "grid " + std::to_string(seg.columns) + " x " + std::to_string(seg.rows) +
                              ": vertex k at column k % columns, row k / columns"};
    segment::writeObj(path, seg.mesh, obj);
    segment::Mesh back = segment::readObj(path).mesh;
    const segment::MeshDiagnostics diagnostics = segment::diagnose(back);
    run.segments.push_back({seg.name, path, diagnostics, std::move(back), seg.sheetCoords});
    segmentsJson.push_back({{"name", seg.name},
                            {"file", "segments/" + seg.name + ".obj"},
                            {"s_range", {seg.s0, seg.s1}},
                            {"h_range", {seg.h0, seg.h1}},
                            {"columns", seg.columns},
                            {"rows", seg.rows},
                            {"vertices", seg.mesh.vertexCount()},
                            {"faces", seg.mesh.faceCount()}});
  }
  const auto& p = setup.sheet;
  Json meta;
  meta["generator"] = std::string("unfurl ") + versionString();
  meta["sheet"] = {{"turns", p.turns},
                   {"inner_radius", p.innerRadius},
                   {"outer_radius", p.outerRadius},
                   {"height", p.height},
                   {"center", {p.center.x, p.center.y, p.center.z}},
                   {"waviness", p.waviness},
                   {"bump_amplitude", p.bumpAmplitude},
                   {"bump_wavelength", p.bumpWavelength},
                   {"waviness_harmonics", p.wavinessHarmonics},
                   {"seed", p.seed},
                   {"length", sheet.length()},
                   {"wrap_spacing", sheet.wrapSpacing()}};
  meta["segment_options"] = {{"segment_width", setup.segments.segmentWidth},
                             {"overlap", setup.segments.overlap},
                             {"margin_top", setup.segments.marginTop},
                             {"margin_bottom", setup.segments.marginBottom},
                             {"edge_length", setup.segments.edgeLength}};
  meta["gt_mapping"] =
      "vertex k of a segment: column i = k % columns, row j = k / columns; sheet coordinates "
      "s = s0 + (s1 - s0) * i / (columns - 1), h = h0 + (h1 - h0) * j / (rows - 1) (voxels); 3D point = "
      "spiral(s) + (0, 0, center.z + h), spiral r(theta) = inner_radius + (outer_radius - inner_radius) * theta / "
      "(2 pi turns) + waviness terms";
  meta["segments"] = segmentsJson;

  if (setup.volume) {
    // The CT volume around the same sheet, its ground-truth ink image and the text drawn.
    const auto& v = setup.volumeParams;
    const PhantomVolume phantom = makePhantomVolume(v, progress.sub(0.3, 0.85));
    progress.report(0.85, "writing the volume");
    volume::writeVolume(dir / "volume.vdb", phantom.volume);
    writePng(dir / "ink_gt.png", phantom.inkImage,
             {{"unfurl:convention", "pixel (x, y) = sheet s in [x, x+1), h in [H-y-1, H-y)"}});
    run.volume = phantom.volume.info();
    run.volume->path = dir / "volume.vdb";
    run.volumeSeconds = phantom.seconds;
    run.textLines = phantom.text.size();
    run.ink = checkInk(phantom, sheet, v);
    run.inkImage = phantom.inkImage;
    run.sheetHeight = v.sheet.height;
    run.inkOffset = v.thickness / 2.0 + v.inkThickness / 2.0;
    Json lines = Json::array();
    for (const auto& l : phantom.text) {
      lines.push_back({{"column", l.column},
                       {"line", l.line},
                       {"s_range", {l.s0, l.s1}},
                       // The layout counts h from the top line down; the volume puts row 0 at h = 0.
                       {"h_range", {v.sheet.height - l.h1, v.sheet.height - l.h0}},
                       {"text", l.text}});
    }
    meta["volume"] = {{"file", "volume.vdb"},
                      {"index_min", phantom.indexMin},
                      {"dims", phantom.dims},
                      {"voxel_size_um", v.voxelSizeUm},
                      {"source_dtype", "uint16"},
                      {"thickness", v.thickness},
                      {"ink_thickness", v.inkThickness},
                      {"margin", v.margin},
                      {"papyrus_level", v.papyrusLevel},
                      {"fibre_contrast", v.fibreContrast},
                      {"fibre_length", v.fibreLength},
                      {"fibre_width", v.fibreWidth},
                      {"ink_contrast", v.inkContrast},
                      {"noise_sigma", v.noiseSigma},
                      {"seed", v.seed},
                      {"active_voxels", run.volume->activeVoxels}};
    meta["text"] = {{"text", v.text.text.empty() ? Json(nullptr) : Json(v.text.text)},
                    {"dot_size", v.text.dotSize},
                    {"letter_spacing", v.text.letterSpacing},
                    {"line_spacing", v.text.lineSpacing},
                    {"column_width", v.text.columnWidth},
                    {"column_gap", v.text.columnGap},
                    {"margin_start", v.text.marginStart},
                    {"margin_end", v.text.marginEnd},
                    {"margin_top", v.text.marginTop},
                    {"margin_bottom", v.text.marginBottom},
                    {"lines", lines}};
    meta["ink_gt"] = {
        {"file", "ink_gt.png"},
        {"width", phantom.inkImage.width()},
        {"height", phantom.inkImage.height()},
        {"mapping",
         "pixel (x, y) covers sheet s in [x, x+1), h in [y, y+1) (1 px = 1 voxel; row 0, the first line, at the "
         "lowest slices); 255 = ink. The ink lies at SpiralSheet point(s, h) + d * normal(s) for d in "
         "[thickness/2, thickness/2 + ink_thickness]: seen looking along the normals (from inside the roll) "
         "with -z up, unfurl's default orientation, it reads like the image"}};
  }
  writeTextFile(dir / "phantom.json", meta.dump(2) + "\n");
  progress.report(1.0, "done");
  return run;
}

}  // namespace unfurl::phantom
