// Merging in 2D: exact recovery of known offsets and rotations on a flat sheet cut in two, the
// phantom's seam metrics against ground-truth-derived ones, seam-aware flattening on a curved pair,
// non-overlapping and oppositely oriented segments, cancellation at any report and bit-identical
// results on 1 and 2 threads.

#include "unfurl/merge/merge.hpp"

#include <gtest/gtest.h>
#include <tbb/global_control.h>

#include <atomic>
#include <cmath>
#include <cstring>
#include <map>
#include <random>
#include <vector>

#include "test_support.hpp"
#include "unfurl/flatten/lscm.hpp"
#include "unfurl/merge/seam_report.hpp"
#include "unfurl/phantom/sheet.hpp"

namespace unfurl::merge {
namespace {
using namespace texture;  // the renderer the merge drives

Vec2d rotate(Vec2d p, double angle) {
  return {std::cos(angle) * p.x - std::sin(angle) * p.y, std::sin(angle) * p.x + std::cos(angle) * p.y};
}

struct FlatPair {
  segment::Mesh a, b;
  std::vector<MergeInput> inputs;
};

// One plane z = 0 cut into [0, 60] × [0, 40] and [40, 100] × [0, 40]; A's uv = (x, y), B's uv its
// own frame: (x − 40, y) turned by `angle`, then shifted by `shift`.
FlatPair flatPair(double angle, Vec2d shift) {
  FlatPair p;
  const segment::Mesh sheet = test::makeGrid(50, 20, 2.0);
  p.a = test::submesh(sheet, [](Vec3d c) { return c.x < 60.0; });
  p.b = test::submesh(sheet, [](Vec3d c) { return c.x > 40.0; });
  MergeInput a{"A", &p.a, {}}, b{"B", &p.b, {}};
  for (const Vec3d& q : p.a.positions) a.uv.push_back({q.x, q.y});
  for (const Vec3d& q : p.b.positions) b.uv.push_back(rotate({q.x - 40.0, q.y}, angle) + shift);
  p.inputs = {a, b};
  return p;
}

TEST(Merge, RecoversAKnownOffsetWithExactCorrespondencesAndZeroSeam) {
  const FlatPair p = flatPair(0.0, {3.3, -1.7});
  const MergeResult r = mergeSegments(p.inputs);
  ASSERT_EQ(r.pairs.size(), 1u);
  const PairSeam& s = r.pairs[0];
  EXPECT_TRUE(s.overlaps);
  EXPECT_NEAR(s.areaA, 20.0 * 40.0, 1e-6);  // the shared strip [40, 60] × [0, 40]
  EXPECT_NEAR(s.fractionA, 20.0 / 60.0, 1e-9);
  EXPECT_NEAR(s.fractionB, 20.0 / 60.0, 1e-9);
  for (const auto& c : r.overlaps[0].correspondences) ASSERT_LT(c.distance, 1e-9);
  const Similarity2& t = r.alignment.placements[1].transform;
  EXPECT_NEAR(t.t.x, 40.0 - 3.3, 1e-6);
  EXPECT_NEAR(t.t.y, 1.7, 1e-6);
  EXPECT_NEAR(t.angle(), 0.0, 1e-9);
  EXPECT_LT(s.after.rms, 1e-6);
  EXPECT_LT(s.seamLine.rms, 1e-6);
  EXPECT_GT(s.seamLine.count, 0u);
  EXPECT_LT(s.seamLine.count, s.after.count / 4);  // a line, not the whole overlap
  EXPECT_LT(r.seamRms, 1e-6);
  EXPECT_NEAR(r.canvasMax.x - r.canvasMin.x, 100.0, 1e-6);
}

TEST(Merge, RecoversAKnownRotationAndMeasuresTheNaiveMergesShift) {
  const FlatPair p = flatPair(0.35, {-12.0, 5.0});
  const MergeResult r = mergeSegments(p.inputs);
  const Similarity2& t = r.alignment.placements[1].transform;
  EXPECT_NEAR(t.angle(), -0.35, 1e-9);
  EXPECT_LT(r.pairs[0].after.rms, 1e-6);
  // A translation cannot undo the rotation: the naive merge leaves a seam of about 0.35 × the
  // overlap's radius.
  EXPECT_GT(r.pairs[0].before.rms, 3.0);
  const std::vector<Vec2d> d = pairDisplacements(p.inputs, r, 0, true);
  ASSERT_EQ(d.size(), r.pairs[0].correspondences);
}

TEST(Merge, RendersAgreeAfterAlignmentAndNotBefore) {
  // A textured volume; the rotated pair at z = 5: the naive (translation) merge puts different
  // texture on top of each other, the rigid one the same.
  volume::VolumeBuilder builder(110, 50, {});
  std::vector<float> slice(110 * 50);
  for (int z = 0; z < 12; ++z) {
    for (int y = 0; y < 50; ++y) {
      for (int x = 0; x < 110; ++x)
        slice[std::size_t(y) * 110 + std::size_t(x)] = float(std::sin(x / 3.0) * std::cos(y / 4.0));
    }
    builder.addSlice(z, slice.data());
  }
  const volume::Volume v = builder.finish();
  FlatPair p = flatPair(0.35, {-12.0, 5.0});
  for (segment::Mesh* m : {&p.a, &p.b}) {
    for (Vec3d& q : m->positions) q.z = 5.0;
  }
  MergeResult r = mergeSegments(p.inputs);
  RenderOptions o;
  o.method = RenderMethod::Intersection;
  measureImageAgreement(v, p.inputs, r, o);
  EXPECT_GT(r.pairs[0].nccAfter, 0.999);
  EXPECT_LT(r.pairs[0].nccBefore, 0.5);
}

TEST(Merge, PhantomSeamMetricsEqualTheGroundTruthDerivedOnes) {
  phantom::SpiralSheetParams params;
  const phantom::SpiralSheet sheet(params);
  const auto segs = phantom::makePhantomSegments(sheet);
  ASSERT_GE(segs.size(), 2u);
  // A's map is its ground truth; B's the ground truth moved rigidly and bent along v.
  const auto bend = [](Vec2d sh) { return Vec2d{sh.x, sh.y + 0.4 * std::sin(sh.x / 25.0)}; };
  const auto mapB = [&](Vec2d sh) { return rotate(bend(sh), 0.1) + Vec2d{-300.0, 20.0}; };
  MergeInput a{"a", &segs[0].mesh, segs[0].sheetCoords}, b{"b", &segs[1].mesh, {}};
  for (const Vec2d& sh : segs[1].sheetCoords) b.uv.push_back(mapB(sh));
  const std::vector<MergeInput> inputs{a, b};
  const MergeResult r = mergeSegments(inputs);
  ASSERT_TRUE(r.pairs[0].overlaps);
  // The overlap is the 60-voxel strip the segments share.
  const double height = segs[0].h1 - segs[0].h0;
  EXPECT_NEAR(r.pairs[0].areaA, 60.0 * height, 0.03 * 60.0 * height);
  // Ground truth: each correspondence's two points located on the analytic sheet.
  const CanvasPlacement& ta = r.alignment.placements[0];
  const CanvasPlacement& tb = r.alignment.placements[1];
  std::vector<Vec2d> truth;
  std::vector<double> w;
  for (const auto& c : r.overlaps[0].correspondences) {
    const phantom::SheetLocation la = sheet.locate(c.pointA), lb = sheet.locate(c.pointB);
    truth.push_back(tb.apply(mapB({lb.s, lb.h})) - ta.apply({la.s, la.h}));
    w.push_back(c.area);
  }
  const DisplacementStats gt = displacementStats(truth, w);
  const DisplacementStats& got = r.pairs[0].after;
  EXPECT_GT(got.rms, 0.1);  // the bend leaves a seam
  EXPECT_NEAR(got.rms, gt.rms, 0.1);
  EXPECT_NEAR(got.p95, gt.p95, 0.1);
  EXPECT_NEAR(got.max, gt.max, 0.1);
  EXPECT_NEAR(got.mean.x, gt.mean.x, 0.1);
  EXPECT_NEAR(got.baselineShift, gt.baselineShift, 0.1);
  // The heatmap covers the overlap with the pair's range.
  double range = 0.0;
  const Image8 heat = seamHeatmap(inputs, r, 0, 0.0, &range);
  EXPECT_NEAR(range, got.max, 1e-9);
  EXPECT_GT(heat.width(), 100);
  EXPECT_EQ(heat.channels(), 3);
}

// A spherical cap cut into two overlapping halves, each flattened by LSCM on its own: the two
// layouts of the overlap differ (the cap is not developable).
struct CurvedPair {
  segment::Mesh a, b;
  std::vector<MergeInput> inputs;
};
CurvedPair curvedPair() {
  CurvedPair p;
  const segment::Mesh cap = test::makeSphericalCap(30, 25.0, 12.0);
  p.a = test::submesh(cap, [](Vec3d c) { return c.x < 4.0; });
  p.b = test::submesh(cap, [](Vec3d c) { return c.x > -4.0; });
  p.inputs = {{"a", &p.a, flatten::lscm(p.a).uv}, {"b", &p.b, flatten::lscm(p.b).uv}};
  return p;
}

TEST(Merge, SeamAwareFlatteningLowersTheSeamOnACurvedPair) {
  const CurvedPair p = curvedPair();
  MergeOptions options;
  options.overlap.tolerance = 0.5;
  const MergeResult independent = mergeSegments(p.inputs, options);
  options.seamAware = true;
  const MergeResult aware = mergeSegments(p.inputs, options);
  const double before = independent.pairs[0].after.rms, after = aware.pairs[0].after.rms;
  EXPECT_GT(before, 0.05);
  EXPECT_LT(after, 0.3 * before) << before << " -> " << after;
  EXPECT_LT(aware.pairs[0].seamLine.rms, independent.pairs[0].seamLine.rms);
  // The fixed segment is untouched; the re-flattened one keeps its stretch close to LSCM's.
  EXPECT_EQ(aware.segments[0].canvasUv, p.inputs[0].uv);
  EXPECT_LT(aware.segments[1].l2, 1.05 * aware.segments[1].independentL2);
  EXPECT_GT(aware.segments[1].iterations, 0);
}

// An iterate kept at its cap is a warning in the result (printed by the CLI and the C API, and in
// the seam report), never only a flag.
TEST(Merge, WarnsWhenTheAlignmentOrASeamAwareReflatteningStopsAtItsCap) {
  // The curved pair's overlap does not fit one rigid motion: the robust alignment reweights.
  const CurvedPair curved = curvedPair();
  MergeOptions capped;
  capped.overlap.tolerance = 0.5;
  EXPECT_TRUE(mergeSegments(curved.inputs, capped).warnings.empty());
  capped.alignment.maxIterations = 1;
  const MergeResult r = mergeSegments(curved.inputs, capped);
  ASSERT_FALSE(r.alignment.converged);
  ASSERT_EQ(r.warnings.size(), 1u);
  EXPECT_NE(r.warnings[0].find("the alignment did not converge after " + std::to_string(r.alignment.iterations) +
                               " iterations"),
            std::string::npos)
      << r.warnings[0];
  const std::string report = seamReportJson(curved.inputs, r, capped, {});
  EXPECT_NE(report.find("the alignment did not converge"), std::string::npos);

  MergeOptions aware;
  aware.overlap.tolerance = 0.5;
  aware.seamAware = true;
  aware.isometric.maxIterations = 1;
  const MergeResult a = mergeSegments(curved.inputs, aware);
  ASSERT_FALSE(a.segments[1].converged);
  ASSERT_EQ(a.warnings.size(), 1u);
  EXPECT_NE(a.warnings[0].find("seam-aware re-flattening of b did not converge after 1 iterations"), std::string::npos)
      << a.warnings[0];
}

TEST(Merge, ReportsNonOverlappingSegmentsAndRefusesOppositeOrientation) {
  FlatPair p = flatPair(0.0, {0.0, 0.0});
  segment::Mesh far = p.b;
  for (Vec3d& q : far.positions) q.z += 50.0;  // a parallel sheet far away
  std::vector<MergeInput> inputs = p.inputs;
  inputs.push_back({"far", &far, p.inputs[1].uv});
  const MergeResult r = mergeSegments(inputs);
  ASSERT_EQ(r.pairs.size(), 3u);
  EXPECT_TRUE(r.pairs[0].overlaps);
  EXPECT_FALSE(r.pairs[1].overlaps);
  EXPECT_FALSE(r.pairs[2].overlaps);
  EXPECT_EQ(r.pairs[1].correspondences, 0u);
  EXPECT_FALSE(r.segments[2].placed);
  EXPECT_EQ(r.alignment.unplaced, 1u);
  // B with its faces reversed: it faces the other way where it overlaps A.
  segment::Mesh flipped = p.b;
  for (segment::Face& f : flipped.faces) std::swap(f[1], f[2]);
  std::vector<MergeInput> opposite = p.inputs;
  opposite[1].mesh = &flipped;
  test::expectError([&] { mergeSegments(opposite); }, Status::InvalidInput, {"'A' and 'B'", "oppositely"});
  test::expectError([&] { mergeSegments({p.inputs[0]}); }, Status::InvalidInput, {"at least two"});
  std::vector<MergeInput> shortUv = p.inputs;
  shortUv[1].uv.pop_back();
  test::expectError([&] { mergeSegments(shortUv); }, Status::InvalidInput, {"'B'", "uv"});
}

}  // namespace
}  // namespace unfurl::merge

namespace unfurl::merge {
namespace {

TEST(Merge, StopsWithCancelledAtAnyProgressReport) {
  const CurvedPair p = curvedPair();
  std::mt19937 random(11);
  for (const bool seamAware : {false, true}) {
    SCOPED_TRACE(seamAware ? "seam-aware" : "independent");
    MergeOptions options;
    options.overlap.tolerance = 0.5;
    options.seamAware = seamAware;
    test::expectCancelledAtAnyReport(
        [&](const Progress& progress) {
          options.progress = progress;
          mergeSegments(p.inputs, options);
        },
        random, 3);
  }
}

// The overlap queries, the seam-aware re-flattening and the metrics run in parallel: not a bit of
// the canvas maps or the seam numbers may depend on the thread count, nor change between runs.
TEST(Merge, GivesBitIdenticalResultsOnOneAndTwoThreadsAndAcrossRuns) {
  const CurvedPair p = curvedPair();
  for (const bool seamAware : {false, true}) {
    SCOPED_TRACE(seamAware ? "seam-aware" : "independent");
    MergeOptions options;
    options.overlap.tolerance = 0.5;
    options.seamAware = seamAware;
    std::vector<MergeResult> runs;
    for (const int threads : {1, 2, 2}) {
      tbb::global_control control(tbb::global_control::max_allowed_parallelism, std::size_t(threads));
      runs.push_back(mergeSegments(p.inputs, options));
    }
    for (std::size_t k = 1; k < runs.size(); ++k) {
      SCOPED_TRACE(k == 1 ? "1 vs 2 threads" : "second run on 2 threads");
      for (std::size_t s = 0; s < runs[0].segments.size(); ++s) {
        const std::vector<Vec2d>&a = runs[0].segments[s].canvasUv, &b = runs[k].segments[s].canvasUv;
        ASSERT_EQ(a.size(), b.size());
        EXPECT_EQ(std::memcmp(a.data(), b.data(), a.size() * sizeof(Vec2d)), 0) << "segment " << s;
      }
      const auto& ca = runs[0].overlaps[0].correspondences;
      const auto& cb = runs[k].overlaps[0].correspondences;
      ASSERT_EQ(ca.size(), cb.size());
      for (std::size_t c = 0; c < ca.size(); ++c) {
        ASSERT_EQ(ca[c].faceA, cb[c].faceA) << c;
        ASSERT_EQ(ca[c].faceB, cb[c].faceB) << c;
      }
      const PairSeam &x = runs[0].pairs[0], &y = runs[k].pairs[0];
      EXPECT_EQ(x.after.rms, y.after.rms);
      EXPECT_EQ(x.after.max, y.after.max);
      EXPECT_EQ(x.seamLine.rms, y.seamLine.rms);
      EXPECT_EQ(x.before.rms, y.before.rms);
      EXPECT_EQ(runs[0].seamRms, runs[k].seamRms);
    }
  }
}

}  // namespace
}  // namespace unfurl::merge
