// The demo's stages over a written phantom (unfurl/phantom/demo.hpp): flattening, rendering with
// the ground-truth checks, the volume as OME-Zarr rendered like the .vdb, merging.
#include "unfurl/phantom/demo.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <system_error>

#include "unfurl/core/atomic_file.hpp"
#include "unfurl/core/image.hpp"
#include "unfurl/flatten/uv_map.hpp"
#include "unfurl/merge/seam_report.hpp"
#include "unfurl/volume/zarr_write.hpp"

namespace unfurl::phantom {

namespace {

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

}  // namespace

// The demo's flattening stage: every segment with ABF++, measured against its ground truth.
std::vector<FlattenedSegment> flattenDemoSegments(const PhantomRun& run, const Progress& progress) {
  std::vector<FlattenedSegment> out;
  for (std::size_t i = 0; i < run.segments.size(); ++i) {
    const auto& seg = run.segments[i];
    flatten::FlattenOptions options;
    options.method = flatten::Method::AbfPlusPlus;
    options.progress =
        progress.sub(double(i) / double(run.segments.size()), double(i + 1) / double(run.segments.size()));
    FlattenedSegment f;
    f.name = seg.name;
    f.result = flatten::flatten(seg.mesh, options);
    f.metrics = flatten::computeMetrics(seg.mesh, f.result.map.uv, {false});
    f.groundTruthRms = rigidFitRms(f.result.map.uv, seg.sheetCoords);
    // unfurl's default orientation (−z up, seen looking along the normals): the text reads upright.
    segment::Mesh oriented = seg.mesh;
    if (!f.result.orientedFaces.empty()) oriented.faces = f.result.orientedFaces;
    flatten::orientUvMap(oriented, f.result.map);
    f.result.orientedFaces = oriented.faces;
    f.normals = oriented.normals;
    f.path = seg.path.parent_path() / (seg.name + "_abfpp.obj");
    flatten::writeUvObj(f.path, oriented, f.result.map, {}, "{\"method\": \"abfpp\"}");
    out.push_back(std::move(f));
  }
  return out;
}

namespace {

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
      const int gx = int(std::floor(sh.x)), gy = int(std::floor(sh.y));  // inkSheetPoint's inverse
      if (gx < 0 || gy < 0 || gx >= run.inkImage.width() || gy >= run.inkImage.height()) continue;
      ncc.add(t.values[p], run.inkImage.at(gx, gy) > 0 ? 1.0 : 0.0);
    }
  }
};

}  // namespace

// The demo's rendering stage, per flattened segment from the volume on disk:
// - the ink band: composite mean over ±1 voxel around the ink layer's centre (offset along the normal
//   from the mid-surface the segment follows), a tiled TIFF with a PNG preview, checked against the GT;
// - the common default, composite max over 6 voxels along +normal from the surface, checked only
//   (the papyrus under the ink dominates it);
// - a layer stack of 13 layers at step 1 (±6 voxels) in layers/<name>/.
void renderDemoSegments(const std::filesystem::path& dir, const PhantomRun& run, std::vector<FlattenedSegment>& flat,
                        const Progress& progress) {
  const volume::Volume vol = volume::openVolume(dir / "volume.vdb");
  for (std::size_t i = 0; i < flat.size(); ++i) {
    FlattenedSegment& f = flat[i];
    const WrittenSegment& seg = run.segments[i];
    segment::Mesh mesh = seg.mesh;
    if (!f.result.orientedFaces.empty()) mesh.faces = f.result.orientedFaces;
    if (!f.normals.empty()) mesh.normals = f.normals;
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

DemoMerge mergeDemoSegments(const std::filesystem::path& dir, const PhantomRun& run,
                            const std::vector<FlattenedSegment>& flat, const PhantomSetup& setup,
                            const Progress& progress) {
  const auto start = std::chrono::steady_clock::now();
  DemoMerge m;
  std::vector<segment::Mesh> meshes;
  meshes.reserve(flat.size());
  for (std::size_t i = 0; i < flat.size(); ++i) {
    meshes.push_back(run.segments[i].mesh);
    if (!flat[i].result.orientedFaces.empty()) meshes.back().faces = flat[i].result.orientedFaces;
    if (!flat[i].normals.empty()) meshes.back().normals = flat[i].normals;
  }
  std::vector<merge::MergeInput> inputs;
  for (std::size_t i = 0; i < flat.size(); ++i) inputs.push_back({flat[i].name, &meshes[i], flat[i].result.map.uv});
  merge::MergeOptions options;
  options.progress = progress.sub(0.0, 0.3);
  m.merged = merge::mergeSegments(inputs, options);
  const volume::Volume vol = volume::openVolume(dir / "volume.vdb");
  const texture::RenderOptions band = inkBand(run);
  merge::measureImageAgreement(vol, inputs, m.merged, band);
  std::vector<merge::CompositeSource> sources;
  for (std::size_t i = 0; i < flat.size(); ++i) sources.push_back({&meshes[i], m.merged.segments[i].canvasUv});
  texture::RenderOptions co = band;
  co.progress = progress.sub(0.3, 0.5);
  texture::RenderOutput output;
  m.texture = dir / "merged.tif";
  m.preview = dir / "merged.png";
  output.previewPath = m.preview;
  merge::CompositeOptions composite;
  composite.sourceImagePath = dir / "merged_sources.tif";
  m.composite =
      merge::renderComposite(vol, sources, m.merged.canvasMin, m.merged.canvasMax, co, composite, m.texture, output);

  // The bumped sheet: the same spiral with bumps along the normal, each segment flattened with
  // ABF++, merged with independent flattenings and seam-aware.
  SpiralSheetParams bumped = setup.sheet;
  bumped.bumpAmplitude = m.bumpAmplitude;
  auto segments = makePhantomSegments(SpiralSheet(bumped), setup.segments);
  if (segments.size() > 4) segments.resize(4);  // three seams are enough to show it, and quicker
  std::vector<merge::MergeInput> bumpy;
  std::vector<segment::Mesh> bumpyMeshes(segments.size());
  for (std::size_t i = 0; i < segments.size(); ++i) {
    flatten::FlattenOptions fo;
    flatten::FlattenResult r = flatten::flatten(segments[i].mesh, fo);
    bumpyMeshes[i] = segments[i].mesh;
    if (!r.orientedFaces.empty()) bumpyMeshes[i].faces = r.orientedFaces;
    flatten::orientUvMap(bumpyMeshes[i], r.map);
    bumpy.push_back({segments[i].name, &bumpyMeshes[i], r.map.uv});
  }
  merge::MergeOptions bumpyOptions;
  bumpyOptions.progress = progress.sub(0.5, 0.7);
  m.independent = merge::mergeSegments(bumpy, bumpyOptions);
  bumpyOptions.seamAware = true;
  bumpyOptions.isometric.maxIterations = 100;
  bumpyOptions.progress = progress.sub(0.7, 1.0);
  m.aware = merge::mergeSegments(bumpy, bumpyOptions);

  // The report of the demo's own merge, with a heatmap per overlapping pair.
  std::error_code ec;
  std::filesystem::create_directories(dir / "merge", ec);
  merge::SeamReportContext context;
  for (const merge::MergeInput& input : inputs)
    context.segments.push_back((dir / "segments" / (input.name + ".obj")).string());
  context.voxelSizeUm = vol.info().voxelSizeUm;
  context.heatmaps.resize(m.merged.pairs.size());
  context.output = m.texture.string();
  for (std::size_t p = 0; p < m.merged.pairs.size(); ++p) {
    const auto& s = m.merged.pairs[p];
    if (!s.overlaps) continue;
    const std::filesystem::path heat = dir / "merge" / (inputs[s.a].name + "_" + inputs[s.b].name + ".png");
    writePng(heat, merge::seamHeatmap(inputs, m.merged, p));
    context.heatmaps[p] = heat.string();
  }
  m.report = dir / "merge" / "seams.json";
  writeTextFile(m.report, merge::seamReportJson(inputs, m.merged, options, context) + "\n");
  m.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return m;
}

// Per segment of a merge: the largest relative change of its L2 stretch against its own flattening.
DemoZarr zarrDemoCheck(const std::filesystem::path& dir, const PhantomRun& run,
                       const std::vector<FlattenedSegment>& flat, const Progress& progress) {
  DemoZarr z;
  if (flat.empty()) return z;
  const auto seconds = [](std::chrono::steady_clock::time_point t0) {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  };
  auto t0 = std::chrono::steady_clock::now();
  volume::ZarrVolumeOptions options;
  options.dtype = volume::ZarrDtype::Float32;
  options.voxelSizeUm = run.volume ? run.volume->voxelSizeUm : 1.0;
  options.overwrite = true;  // a second demo into the same folder
  const volume::ZarrIngestResult written =
      volume::ingestToZarr(dir / "volume.vdb", dir / "volume.zarr", {}, options, progress.sub(0.0, 0.5));
  z.writeSeconds = seconds(t0);
  z.store = written.zarr.path;
  z.chunksWritten = written.zarr.chunksWritten;
  z.bytesWritten = written.zarr.bytesWritten;
  z.bytesRaw = written.zarr.bytesRaw;

  const FlattenedSegment& f = flat.front();
  z.segment = f.name;
  segment::Mesh mesh = run.segments.front().mesh;
  if (!f.result.orientedFaces.empty()) mesh.faces = f.result.orientedFaces;
  if (!f.normals.empty()) mesh.normals = f.normals;
  // Covered pixels in tile order (the sink sees tiles in row-major order on either volume).
  const auto render = [&](const std::filesystem::path& path, const Progress& part, double& took) {
    std::vector<float> values;
    texture::RenderOptions band = inkBand(run);
    band.progress = part;
    t0 = std::chrono::steady_clock::now();
    texture::renderTiles(volume::openAnyVolume(path.string()), mesh, f.result.map, band,
                         [&](const texture::RenderedTile& t) {
                           const std::size_t n = std::size_t(t.rect.width) * std::size_t(t.rect.height);
                           for (std::size_t i = 0; i < n; ++i) {
                             if (t.mask[i]) values.push_back(t.values[i]);
                           }
                         });
    took = seconds(t0);
    return values;
  };
  const std::vector<float> fromVdb = render(dir / "volume.vdb", progress.sub(0.5, 0.75), z.vdbSeconds);
  const std::vector<float> fromZarr = render(z.store, progress.sub(0.75, 1.0), z.zarrSeconds);
  z.pixels = fromVdb.size();
  if (fromZarr.size() != fromVdb.size()) {
    z.differing = std::max(fromVdb.size(), fromZarr.size());  // not even the same coverage
    return z;
  }
  for (std::size_t i = 0; i < fromVdb.size(); ++i) {
    const double d = std::abs(double(fromZarr[i]) - double(fromVdb[i]));
    if (fromZarr[i] != fromVdb[i]) ++z.differing;
    z.maxDifference = std::max(z.maxDifference, d);
  }
  return z;
}

double largestL2Change(const merge::MergeResult& r) {
  double worst = 0.0;
  for (const auto& s : r.segments) worst = std::max(worst, std::abs(s.l2 / s.independentL2 - 1.0));
  return worst;
}
DemoResult runDemo(const std::filesystem::path& dir, const PhantomSetup& setup, const Progress& progress) {
  DemoResult r;
  r.phantom = writePhantom(dir, setup, progress.sub(0.0, 0.2));
  r.flattened = flattenDemoSegments(r.phantom, progress.sub(0.2, r.phantom.volume ? 0.5 : 1.0));
  if (r.phantom.volume) {
    renderDemoSegments(dir, r.phantom, r.flattened, progress.sub(0.5, 0.7));
    r.zarr = zarrDemoCheck(dir, r.phantom, r.flattened, progress.sub(0.7, 0.75));
    if (r.flattened.size() >= 2)
      r.merge = mergeDemoSegments(dir, r.phantom, r.flattened, setup, progress.sub(0.75, 1.0));
  }
  return r;
}

}  // namespace unfurl::phantom
