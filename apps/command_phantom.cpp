// unfurl phantom -o DIR and unfurl demo [-o DIR]: the synthetic scroll phantom.

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <optional>

#include "cli.hpp"
#include "unfurl/core/atomic_file.hpp"
#include "unfurl/core/image.hpp"
#include "unfurl/core/version.hpp"
#include "unfurl/flatten/flatten.hpp"
#include "unfurl/flatten/metrics.hpp"
#include "unfurl/flatten/uv_map.hpp"
#include "unfurl/segment/diagnostics.hpp"
#include "unfurl/segment/io.hpp"
#include "unfurl/segment/phantom.hpp"
#include "unfurl/texture/composite.hpp"
#include "unfurl/texture/merge.hpp"
#include "unfurl/texture/render.hpp"
#include "unfurl/volume/phantom_volume.hpp"
#include "unfurl/volume/volume.hpp"

namespace unfurl::cli {
namespace {

std::vector<OptionSpec> phantomOptions() {
  return {
      {"turns", 0, "N", "turns of the spiral (default 3)"},
      {"inner-radius", 0, "R", "inner radius in voxels (default 40)"},
      {"outer-radius", 0, "R", "outer radius in voxels (default 180)"},
      {"height", 0, "H", "sheet height in voxels (default 200)"},
      {"waviness", 0, "A", "radial waviness amplitude in voxels (default 1.5)"},
      {"seed", 0, "S", "seed of the waviness (default 1)"},
      {"bump-amplitude", 0, "A", "bumps along the normal in voxels, not developable (default 0)"},
      {"bump-wavelength", 0, "L", "wavelength of the bumps in voxels (default 60)"},
      {"segment-width", 0, "W", "arc length of one segment in voxels (default 360)"},
      {"overlap", 0, "W", "arc length shared by neighbouring segments (default 60)"},
      {"edge-length", 0, "L", "mesh grid spacing in voxels (default 2)"},
      {"thickness", 0, "T", "sheet thickness in voxels (default 6)"},
      {"ink-thickness", 0, "T", "ink layer on the recto in voxels (default 1.5)"},
      {"noise", 0, "SIGMA", "CT noise, 16-bit units (default 1200)"},
      {"dot-size", 0, "D", "glyph dot size in voxels: glyphs are 5D x 7D (default 3)"},
      {"text", 0, "TEXT", "text written on the recto (default: the built-in passage)"},
      {"voxel-size", 0, "UM", "voxel size recorded in the volume (default 7.91)"},
      {"no-volume", 0, "", "geometry only: skip the CT volume and its ground truth"},
  };
}

struct PhantomSetup {
  segment::SpiralSheetParams sheet;
  segment::PhantomSegmentOptions segments;
  bool volume = true;
  volume::PhantomVolumeParams volumeParams;  // its sheet is `sheet`
};

PhantomSetup setupFromArgs(const Args& args) {
  PhantomSetup s;
  s.sheet.turns = args.number("turns", s.sheet.turns);
  s.sheet.innerRadius = args.number("inner-radius", s.sheet.innerRadius);
  s.sheet.outerRadius = args.number("outer-radius", s.sheet.outerRadius);
  s.sheet.height = args.number("height", s.sheet.height);
  s.sheet.waviness = args.number("waviness", s.sheet.waviness);
  s.sheet.bumpAmplitude = args.number("bump-amplitude", s.sheet.bumpAmplitude);
  s.sheet.bumpWavelength = args.number("bump-wavelength", s.sheet.bumpWavelength);
  const long long seed = args.integer("seed", 1);
  if (seed < 0) throw UsageError("--seed must be ≥ 0");
  s.sheet.seed = std::uint64_t(seed);
  s.segments.segmentWidth = args.number("segment-width", s.segments.segmentWidth);
  s.segments.overlap = args.number("overlap", s.segments.overlap);
  s.segments.edgeLength = args.number("edge-length", s.segments.edgeLength);
  // The sheet must fit in positive index space with a margin (the volume is built around it).
  const double extent = s.sheet.outerRadius + s.sheet.waviness + 20.0;
  s.sheet.center = {extent, extent, s.segments.marginBottom};
  s.volume = !args.has("no-volume");
  auto& v = s.volumeParams;
  v.sheet = s.sheet;
  v.seed = s.sheet.seed;
  v.thickness = args.number("thickness", v.thickness);
  v.inkThickness = args.number("ink-thickness", v.inkThickness);
  v.noiseSigma = args.number("noise", v.noiseSigma);
  v.text.dotSize = args.number("dot-size", v.text.dotSize);
  v.text.text = args.value("text", "");
  v.voxelSizeUm = args.number("voxel-size", v.voxelSizeUm);
  return s;
}

struct WrittenSegment {
  std::string name;
  std::filesystem::path path;
  segment::MeshDiagnostics diagnostics;
  segment::Mesh mesh;              // as read back from the OBJ
  std::vector<Vec2d> sheetCoords;  // ground truth (s, h) per vertex
};

struct FlattenedSegment {
  std::string name;
  std::filesystem::path path;
  flatten::FlattenResult result;
  flatten::DistortionMetrics metrics;
  double groundTruthRms = 0.0;  // voxels, after the best rigid fit to the sheet coordinates
  // The render of the recto (composite max) and its fidelity to the ground-truth ink.
  std::filesystem::path texture, preview;
  texture::RenderResult render;
  double ncc = 0.0;              // normalized cross-correlation of the ink-band render with the GT ink
  double nccMax = 0.0;           // the same for composite max over 6 voxels along +normal from the surface
  std::filesystem::path layers;  // the layer stack's folder
};

// How well the volume's recto shows the ground truth: the ink layer sampled above the centre of
// every ground-truth pixel whose 3×3 neighbourhood is all ink or all blank.
struct InkCheck {
  double inkMean = 0, blankMean = 0;
  std::size_t inkPixels = 0, blankPixels = 0;
  double agreement = 0;  // fraction of those pixels on the right side of the midpoint threshold
};

struct PhantomRun {
  std::vector<WrittenSegment> segments;
  double sheetLength = 0, wrapSpacing = 0;
  std::optional<volume::VolumeInfo> volume;
  double volumeSeconds = 0;
  std::size_t textLines = 0;
  InkCheck ink;
  Image8 inkImage;  // ground truth, kept for the demo's render check
  double sheetHeight = 0.0;
  double inkOffset = 0.0;  // the ink layer's centre along the normal from the mid-surface (voxels)
};

InkCheck checkInk(const volume::PhantomVolume& phantom, const segment::SpiralSheet& sheet,
                  const volume::PhantomVolumeParams& params) {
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
      const Vec2d sh = volume::inkPixelCentre(x, y, params.sheet.height);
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

// Generates the phantom geometry into dir: segments/<name>.obj and phantom.json. Each written
// OBJ is read back and diagnosed (so what is reported is what is on disk).
PhantomRun writePhantom(const std::filesystem::path& dir, const PhantomSetup& setup, const Progress& progress) {
  namespace fs = std::filesystem;
  progress.report(0.0, "phantom geometry");
  const segment::SpiralSheet sheet(setup.sheet);
  const auto segments = segment::makePhantomSegments(sheet, setup.segments);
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
    const volume::PhantomVolume phantom = volume::makePhantomVolume(v, progress.sub(0.3, 0.85));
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
                       {"h_range", {l.h0, l.h1}},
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
         "pixel (x, y) covers sheet s in [x, x+1), h in [H - y - 1, H - y) with H = sheet height (1 px = 1 voxel); "
         "255 = ink. The ink lies at SpiralSheet point(s, h) + d * normal(s) for d in [thickness/2, "
         "thickness/2 + ink_thickness]: the recto, seen from outside the roll, reads like the image"}};
  }
  writeTextFile(dir / "phantom.json", meta.dump(2) + "\n");
  progress.report(1.0, "done");
  return run;
}

// RMS distance between uv and the ground truth after the best rigid motion (2D Procrustes).
double rigidFitRms(const std::vector<Vec2d>& uv, const std::vector<Vec2d>& truth) {
  Vec2d cu, ct;
  for (std::size_t i = 0; i < uv.size(); ++i) {
    cu += uv[i];
    ct += truth[i];
  }
  cu = cu / double(uv.size());
  ct = ct / double(uv.size());
  double sDot = 0.0, sCross = 0.0;
  for (std::size_t i = 0; i < uv.size(); ++i) {
    const Vec2d a = uv[i] - cu, b = truth[i] - ct;
    sDot += dot(a, b);
    sCross += cross(a, b);
  }
  const double angle = std::atan2(sCross, sDot), c = std::cos(angle), s = std::sin(angle);
  double sum = 0.0;
  for (std::size_t i = 0; i < uv.size(); ++i) {
    const Vec2d a = uv[i] - cu;
    const Vec2d d = Vec2d{c * a.x - s * a.y, s * a.x + c * a.y} - (truth[i] - ct);
    sum += dot(d, d);
  }
  return std::sqrt(sum / double(uv.size()));
}

// The demo's flattening stage: every segment with ABF++, measured against its ground truth.
std::vector<FlattenedSegment> flattenSegments(const PhantomRun& run, const Progress& progress) {
  std::vector<FlattenedSegment> out;
  for (std::size_t i = 0; i < run.segments.size(); ++i) {
    const auto& seg = run.segments[i];
    flatten::FlattenOptions options;
    options.method = flatten::Method::AbfPlusPlus;
    options.normalize.up = {0.0, 0.0, 1.0};  // +z up: the text comes out upright
    options.progress =
        progress.sub(double(i) / double(run.segments.size()), double(i + 1) / double(run.segments.size()));
    FlattenedSegment f;
    f.name = seg.name;
    f.result = flatten::flatten(seg.mesh, options);
    f.metrics = flatten::computeMetrics(seg.mesh, f.result.map.uv, {false});
    f.groundTruthRms = rigidFitRms(f.result.map.uv, seg.sheetCoords);
    f.path = seg.path.parent_path() / (seg.name + "_abfpp.obj");
    flatten::writeUvObj(f.path, seg.mesh, f.result.map, {}, "{\"method\": \"abfpp\"}");
    out.push_back(std::move(f));
  }
  return out;
}

// The ink band of the demo's renders: composite mean over ±1 voxel around the ink layer's centre.
texture::RenderOptions inkBand(const PhantomRun& run) {
  texture::RenderOptions band;
  band.filter = texture::Filter::Mean;
  band.offset = run.inkOffset;
  band.radius = 1.0;
  band.interval = 0.5;
  return band;
}

// Correlation of rendered tiles with the ground-truth ink, each pixel looked up through its face and
// barycentrics (→ its sheet coordinates) in the GT image.
struct GroundTruthCheck {
  const PhantomRun& run;
  const WrittenSegment& seg;
  const segment::Mesh& mesh;
  Correlation ncc;

  void add(const texture::RenderedTile& t) {
    const texture::TileGeometry& g = *t.geometry;
    for (std::size_t p = 0; p < g.face.size(); ++p) {
      if (g.face[p] < 0) continue;
      const segment::Face& face = mesh.faces[std::size_t(g.face[p])];
      Vec2d sh{};
      for (int k = 0; k < 3; ++k) sh += seg.sheetCoords[face[std::size_t(k)]] * g.barycentric[p][std::size_t(k)];
      const int gx = int(std::floor(sh.x)), gy = int(run.sheetHeight - std::floor(sh.y)) - 1;
      if (gx < 0 || gy < 0 || gx >= run.inkImage.width() || gy >= run.inkImage.height()) continue;
      ncc.add(t.values[p], run.inkImage.at(gx, gy) > 0 ? 1.0 : 0.0);
    }
  }
};

// The demo's rendering stage, per flattened segment from the volume on disk:
// - the ink band: composite mean over ±1 voxel around the ink layer's centre (offset along the normal
//   from the mid-surface the segment follows), a tiled TIFF with a PNG preview, checked against the GT;
// - the common default, composite max over 6 voxels along +normal from the surface, checked only
//   (the papyrus under the ink dominates it);
// - a layer stack of 13 layers at step 1 (±6 voxels) in layers/<name>/.
void renderSegments(const std::filesystem::path& dir, const PhantomRun& run, std::vector<FlattenedSegment>& flat,
                    const Progress& progress) {
  const volume::Volume vol = volume::openVolume(dir / "volume.vdb");
  for (std::size_t i = 0; i < flat.size(); ++i) {
    FlattenedSegment& f = flat[i];
    const WrittenSegment& seg = run.segments[i];
    segment::Mesh mesh = seg.mesh;
    if (!f.result.orientedFaces.empty()) mesh.faces = f.result.orientedFaces;
    const Progress part = progress.sub(double(i) / double(flat.size()), double(i + 1) / double(flat.size()));
    texture::RenderOptions band = inkBand(run);
    band.progress = part.sub(0.0, 0.4);
    texture::RenderOutput output;
    f.texture = dir / "segments" / (seg.name + ".tif");
    f.preview = dir / "segments" / (seg.name + ".png");
    output.previewPath = f.preview;
    GroundTruthCheck bandCheck{run, seg, mesh, {}};
    output.observer = [&](const texture::RenderedTile& t) { bandCheck.add(t); };
    f.render = texture::renderToImage(vol, mesh, f.result.map, band, f.texture, output);
    f.ncc = bandCheck.ncc.value();

    texture::RenderOptions max;
    max.radius = 6.0;
    max.direction = 1;
    max.progress = part.sub(0.4, 0.6);
    GroundTruthCheck maxCheck{run, seg, mesh, {}};
    texture::renderTiles(vol, mesh, f.result.map, max, [&](const texture::RenderedTile& t) { maxCheck.add(t); });
    f.nccMax = maxCheck.ncc.value();

    texture::RenderOptions layers;
    layers.method = texture::RenderMethod::Layers;
    layers.layers = 13;
    layers.progress = part.sub(0.6, 1.0);
    f.layers = dir / "layers" / seg.name;
    texture::renderLayers(vol, mesh, f.result.map, layers, f.layers);
  }
}

// The demo's merge stages.
struct DemoMerge {
  // The demo's own segments, merged and rendered as one canvas (merged.tif / merged.png).
  texture::MergeResult merged;
  std::filesystem::path texture, preview, report;
  texture::CompositeResult composite;
  // A bumped (non-developable) sheet, geometry only: independent vs seam-aware flattening.
  double bumpAmplitude = 4.0;
  texture::MergeResult independent, aware;
  double seconds = 0.0;
};

DemoMerge mergeStage(const std::filesystem::path& dir, const PhantomRun& run, const std::vector<FlattenedSegment>& flat,
                     const PhantomSetup& setup, const Progress& progress) {
  const double start = nowSeconds();
  DemoMerge m;
  std::vector<segment::Mesh> meshes;
  meshes.reserve(flat.size());
  for (std::size_t i = 0; i < flat.size(); ++i) {
    meshes.push_back(run.segments[i].mesh);
    if (!flat[i].result.orientedFaces.empty()) meshes.back().faces = flat[i].result.orientedFaces;
  }
  std::vector<texture::MergeInput> inputs;
  for (std::size_t i = 0; i < flat.size(); ++i) inputs.push_back({flat[i].name, &meshes[i], flat[i].result.map.uv});
  texture::MergeOptions options;
  options.progress = progress.sub(0.0, 0.3);
  m.merged = texture::mergeSegments(inputs, options);
  const volume::Volume vol = volume::openVolume(dir / "volume.vdb");
  const texture::RenderOptions band = inkBand(run);
  texture::measureImageAgreement(vol, inputs, m.merged, band);
  std::vector<texture::CompositeSource> sources;
  for (std::size_t i = 0; i < flat.size(); ++i) sources.push_back({&meshes[i], m.merged.segments[i].canvasUv});
  texture::RenderOptions co = band;
  co.progress = progress.sub(0.3, 0.5);
  texture::RenderOutput output;
  m.texture = dir / "merged.tif";
  m.preview = dir / "merged.png";
  output.previewPath = m.preview;
  texture::CompositeOptions composite;
  composite.sourceImagePath = dir / "merged_sources.tif";
  m.composite =
      texture::renderComposite(vol, sources, m.merged.canvasMin, m.merged.canvasMax, co, composite, m.texture, output);

  // The bumped sheet: the same spiral with bumps along the normal, each segment flattened with
  // ABF++, merged with independent flattenings and seam-aware.
  segment::SpiralSheetParams bumped = setup.sheet;
  bumped.bumpAmplitude = m.bumpAmplitude;
  auto segments = segment::makePhantomSegments(segment::SpiralSheet(bumped), setup.segments);
  if (segments.size() > 4) segments.resize(4);  // three seams are enough to show it, and quicker
  std::vector<texture::MergeInput> bumpy;
  std::vector<segment::Mesh> bumpyMeshes(segments.size());
  for (std::size_t i = 0; i < segments.size(); ++i) {
    flatten::FlattenOptions fo;
    fo.normalize.up = {0.0, 0.0, 1.0};
    flatten::FlattenResult r = flatten::flatten(segments[i].mesh, fo);
    bumpyMeshes[i] = segments[i].mesh;
    if (!r.orientedFaces.empty()) bumpyMeshes[i].faces = r.orientedFaces;
    bumpy.push_back({segments[i].name, &bumpyMeshes[i], r.map.uv});
  }
  texture::MergeOptions bumpyOptions;
  bumpyOptions.progress = progress.sub(0.5, 0.7);
  m.independent = texture::mergeSegments(bumpy, bumpyOptions);
  bumpyOptions.seamAware = true;
  bumpyOptions.isometric.maxIterations = 100;
  bumpyOptions.progress = progress.sub(0.7, 1.0);
  m.aware = texture::mergeSegments(bumpy, bumpyOptions);

  // The report of the demo's own merge, with a heatmap per overlapping pair.
  std::error_code ec;
  std::filesystem::create_directories(dir / "merge", ec);
  Json pairs = Json::array();
  for (std::size_t p = 0; p < m.merged.pairs.size(); ++p) {
    const auto& s = m.merged.pairs[p];
    if (!s.overlaps) continue;
    const std::filesystem::path heat = dir / "merge" / (inputs[s.a].name + "_" + inputs[s.b].name + ".png");
    writePng(heat, texture::seamHeatmap(inputs, m.merged, p));
    pairs.push_back({{"a", inputs[s.a].name},
                     {"b", inputs[s.b].name},
                     {"overlap_area", s.areaA},
                     {"seam_rms", s.after.rms},
                     {"seam_line_rms", s.seamLine.rms},
                     {"baseline_shift", s.after.baselineShift},
                     {"ncc_before", s.nccBefore},
                     {"ncc_after", s.nccAfter},
                     {"heatmap", heat.string()}});
  }
  m.report = dir / "merge" / "seams.json";
  writeTextFile(m.report, Json{{"pairs", pairs}, {"seam_rms", m.merged.seamRms}}.dump(2) + "\n");
  m.seconds = nowSeconds() - start;
  return m;
}

// Per segment of a merge: the largest relative change of its L2 stretch against its own flattening.
double largestL2Change(const texture::MergeResult& r) {
  double worst = 0.0;
  for (const auto& s : r.segments) worst = std::max(worst, std::abs(s.l2 / s.independentL2 - 1.0));
  return worst;
}

Json runJson(const std::filesystem::path& dir, const PhantomRun& run, const std::vector<FlattenedSegment>& flat,
             double seconds) {
  Json j;
  j["output"] = dir.string();
  j["sheet_length"] = run.sheetLength;
  j["wrap_spacing"] = run.wrapSpacing;
  Json segs = Json::array();
  for (std::size_t i = 0; i < run.segments.size(); ++i) {
    const auto& s = run.segments[i];
    Json e;
    e["name"] = s.name;
    e["path"] = s.path.string();
    const Json diagnostics = diagnosticsJson(s.diagnostics);
    for (const auto& [key, value] : diagnostics.items()) e[key] = value;
    if (i < flat.size()) {
      const auto& f = flat[i];
      e["flatten"] = {{"method", flatten::methodName(f.result.usedMethod)},
                      {"converged", f.result.converged},
                      {"iterations", f.result.iterations},
                      {"seconds", f.result.seconds},
                      {"L2", f.metrics.l2},
                      {"Linf", f.metrics.linf},
                      {"F_deg", f.metrics.fDeg},
                      {"E", f.metrics.e},
                      {"flips", f.metrics.flips},
                      {"ground_truth_rms", f.groundTruthRms},
                      {"output", f.path.string()}};
      if (!f.texture.empty()) {
        e["render"] = {
            {"texture", f.texture.string()},
            {"preview", f.preview.string()},
            {"width", f.render.grid.width},
            {"height", f.render.grid.height},
            {"seconds", f.render.seconds},
            {"ncc", f.ncc},
            {"method", "composite mean, offset " + std::to_string(run.inkOffset) + ", radius 1, interval 0.5"},
            {"ncc_composite_max", f.nccMax},
            {"layers", f.layers.string()}};
      }
    }
    segs.push_back(e);
  }
  j["segments"] = segs;
  if (run.volume) {
    Json v = volumeInfoJson(*run.volume);
    v["seconds"] = run.volumeSeconds;
    v["text_lines"] = run.textLines;
    v["ink_gt"] = (dir / "ink_gt.png").string();
    v["ink_check"] = {{"ink_mean", run.ink.inkMean},
                      {"blank_mean", run.ink.blankMean},
                      {"ink_pixels", run.ink.inkPixels},
                      {"blank_pixels", run.ink.blankPixels},
                      {"agreement", run.ink.agreement}};
    j["volume"] = v;
  }
  j["seconds"] = seconds;
  j["peak_rss_mb"] = peakRssMb();
  return j;
}

void printTable(const Output& out, const PhantomRun& run) {
  char line[256];
  std::snprintf(line, sizeof line, "%-12s %9s %9s %12s %7s %9s  %s", "segment", "vertices", "faces", "area (vx²)",
                "loops", "longest", "verdict");
  out.say(line);
  for (const auto& s : run.segments) {
    const auto& d = s.diagnostics;
    std::snprintf(line, sizeof line, "%-12s %9zu %9zu %12.1f %7zu %9zu  %s", s.name.c_str(), d.vertices, d.faces,
                  d.area, d.boundaryLoops, d.boundaryLoopLengths.empty() ? std::size_t(0) : d.boundaryLoopLengths[0],
                  segment::verdictName(d.verdict));
    out.say(line);
  }
}

void printFlattenTable(const Output& out, const std::vector<FlattenedSegment>& flat) {
  char line[256];
  std::snprintf(line, sizeof line, "%-12s %6s %5s %8s %10s %10s %11s %10s %5s %12s", "segment", "method", "iter",
                "seconds", "L2", "Linf", "F(M) deg²", "E(M)", "flips", "vs GT (vx)");
  out.say(line);
  for (const auto& f : flat) {
    std::snprintf(line, sizeof line, "%-12s %6s %5d %8.2f %10.7f %10.7f %11.3g %10.3g %5zu %12.2e", f.name.c_str(),
                  flatten::methodName(f.result.usedMethod), f.result.iterations, f.result.seconds, f.metrics.l2,
                  f.metrics.linf, f.metrics.fDeg, f.metrics.e, f.metrics.flips, f.groundTruthRms);
    out.say(line);
  }
}

int runPhantomLike(const std::vector<std::string>& arguments, bool demo) {
  Args args(demo ? "demo" : "phantom", demo ? "[-o DIR] [phantom options]" : "-o DIR [phantom options]",
            phantomOptions());
  if (!args.parse(arguments, 0, 0)) return kExitOk;
  if (!demo && !args.has("output")) throw UsageError("missing -o DIR");
  const Output out{args.json(), args.quiet()};
  const std::filesystem::path dir = args.value("output", "unfurl-demo");
  const PhantomSetup setup = setupFromArgs(args);
  const double start = nowSeconds();
  ProgressBar bar(!args.quiet());
  const Progress progress = bar.progress();
  const PhantomRun run = writePhantom(dir, setup, demo ? progress.sub(0.0, 0.2) : progress);
  std::vector<FlattenedSegment> flat;
  std::optional<DemoMerge> merge;
  if (demo) {
    flat = flattenSegments(run, progress.sub(0.2, run.volume ? 0.5 : 1.0));
    if (run.volume) {
      renderSegments(dir, run, flat, progress.sub(0.5, 0.7));
      if (flat.size() >= 2) merge = mergeStage(dir, run, flat, setup, progress.sub(0.7, 1.0));
    }
  }
  bar.finish();
  const double seconds = nowSeconds() - start;
  if (args.json()) {
    Json j = runJson(dir, run, flat, seconds);
    if (merge) {
      const auto rmsOf = [](const texture::MergeResult& r) { return r.seamRms; };
      Json pairs = Json::array();
      for (const auto& p : merge->merged.pairs) {
        if (p.overlaps) {
          pairs.push_back({{"a", p.a},
                           {"b", p.b},
                           {"seam_rms", p.after.rms},
                           {"ncc_before", p.nccBefore},
                           {"ncc_after", p.nccAfter}});
        }
      }
      j["merge"] = {{"texture", merge->texture.string()},
                    {"preview", merge->preview.string()},
                    {"report", merge->report.string()},
                    {"width", merge->composite.render.grid.width},
                    {"height", merge->composite.render.grid.height},
                    {"seam_rms", rmsOf(merge->merged)},
                    {"pairs", pairs},
                    {"bumped",
                     {{"bump_amplitude", merge->bumpAmplitude},
                      {"seam_rms_independent", rmsOf(merge->independent)},
                      {"seam_rms_seam_aware", rmsOf(merge->aware)},
                      {"l2_change_seam_aware", largestL2Change(merge->aware)}}},
                    {"seconds", merge->seconds}};
    }
    printJson(j);
    return kExitOk;
  }
  char line[400];
  std::snprintf(line, sizeof line, "phantom sheet: %.1f voxels long, wraps %.1f voxels apart; %zu segments in %s",
                run.sheetLength, run.wrapSpacing, run.segments.size(), (dir / "segments").c_str());
  out.say(line);
  printTable(out, run);
  if (run.volume) {
    const auto& v = *run.volume;
    out.say("");
    std::snprintf(line, sizeof line, "volume %s: %d x %d x %d voxels from (%d, %d, %d), %.2f um, %llu active, %.1f s",
                  v.path.c_str(), v.dims[0], v.dims[1], v.dims[2], v.indexMin[0], v.indexMin[1], v.indexMin[2],
                  v.voxelSizeUm, (unsigned long long)v.activeVoxels, run.volumeSeconds);
    out.say(line);
    std::snprintf(line, sizeof line,
                  "ink ground truth %s (%zu lines of text); on the recto: ink reads %.0f, blank %.0f, %.2f%% of %zu "
                  "pixels agree with the ground truth",
                  (dir / "ink_gt.png").c_str(), run.textLines, run.ink.inkMean, run.ink.blankMean,
                  100.0 * run.ink.agreement, run.ink.inkPixels + run.ink.blankPixels);
    out.say(line);
  }
  if (demo) {
    out.say("");
    out.say("flattened with ABF++ (vs GT: RMS distance to the ground-truth sheet coordinates after a rigid fit):");
    printFlattenTable(out, flat);
    if (run.volume) {
      out.say("");
      std::snprintf(line, sizeof line,
                    "rendered the recto of each segment: the ink band (composite mean over +-1 voxel at %.2f voxels",
                    run.inkOffset);
      out.say(line);
      out.say("along the normal from the mid-surface), and composite max over 6 voxels from the surface; ncc =");
      out.say("correlation with the ground-truth ink through each pixel's sheet coordinates; 13 layers in layers/:");
      for (const auto& f : flat) {
        std::snprintf(line, sizeof line, "%-12s %5d x %-5d %6.2f s  ncc %.3f (max: %.3f)  %s", f.name.c_str(),
                      f.render.grid.width, f.render.grid.height, f.render.seconds, f.ncc, f.nccMax, f.preview.c_str());
        out.say(line);
      }
    }
    out.say("");
    if (merge) {
      const DemoMerge& m = *merge;
      out.say("");
      std::snprintf(line, sizeof line,
                    "merged all segments in one canvas (rigid placement from their overlaps): %d x %d px, %s",
                    m.composite.render.grid.width, m.composite.render.grid.height, m.preview.c_str());
      out.say(line);
      for (const auto& p : m.merged.pairs) {
        if (!p.overlaps) continue;
        std::snprintf(line, sizeof line,
                      "  %s + %s: overlap %.0f vx², seam RMS %.4f vx, ncc of the renders %.3f -> %.3f",
                      flat[p.a].name.c_str(), flat[p.b].name.c_str(), p.areaA, p.after.rms, p.nccBefore, p.nccAfter);
        out.say(line);
      }
      std::snprintf(
          line, sizeof line,
          "4 segments of the spiral with %.0f-voxel bumps (not developable) merged: seam RMS %.3f vx with independent",
          m.bumpAmplitude, m.independent.seamRms);
      out.say(line);
      std::snprintf(line, sizeof line,
                    "ABF++ flattenings, %.4f vx seam-aware (L2 stretch within %.2f %% of each segment's own); %s",
                    m.aware.seamRms, 100.0 * largestL2Change(m.aware), m.report.c_str());
      out.say(line);
    }
    out.say("");
    out.say("The demo ran the whole pipeline: phantom geometry (written as OBJ, read back and diagnosed), CT");
    out.say("volume with ground-truth ink, ABF++ flattening, rendering, and merging with the seam measured.");
  }
  std::snprintf(line, sizeof line, "done in %.2f s, wrote %s", seconds, (dir / "phantom.json").c_str());
  out.say(line);
  return kExitOk;
}

}  // namespace

int runPhantom(const std::vector<std::string>& arguments) { return runPhantomLike(arguments, false); }
int runDemo(const std::vector<std::string>& arguments) { return runPhantomLike(arguments, true); }

}  // namespace unfurl::cli
