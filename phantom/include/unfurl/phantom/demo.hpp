#pragma once
// The phantom on disk and the demo's pipeline over it, as library calls the CLI (`unfurl phantom`,
// `unfurl demo`) and the C API share: the set-up (the sheet placed in positive index space, the
// volume around the same sheet), writing the segments, phantom.json, volume.vdb and ink_gt.png
// (write_phantom.cpp), and the demo's stages — ABF++ flattening measured against the ground truth,
// rendering of the recto checked against the ground-truth ink, and merging with the seam measured
// (demo.cpp). The CLI formats what these return (tables, --json).
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "unfurl/core/image.hpp"
#include "unfurl/core/math.hpp"
#include "unfurl/core/progress.hpp"
#include "unfurl/flatten/flatten.hpp"
#include "unfurl/flatten/metrics.hpp"
#include "unfurl/merge/composite.hpp"
#include "unfurl/merge/merge.hpp"
#include "unfurl/phantom/phantom_volume.hpp"
#include "unfurl/phantom/sheet.hpp"
#include "unfurl/segment/diagnostics.hpp"
#include "unfurl/segment/mesh.hpp"
#include "unfurl/texture/render.hpp"
#include "unfurl/volume/volume.hpp"

namespace unfurl::phantom {

/// Everything that decides a phantom.
struct PhantomSetup {
  SpiralSheetParams sheet;
  PhantomSegmentOptions segments;
  bool volume = true;                ///< also the CT volume and its ground truth
  PhantomVolumeParams volumeParams;  ///< its sheet and seed are set by placeInIndexSpace
};

/// Places the sheet in positive index space with a margin (the volume is built around it: the
/// axis at x = y = outerRadius + waviness + 20, the bottom edge at the segments' bottom margin) and
/// gives the volume the same sheet and seed. `unfurl phantom`, `unfurl demo` and
/// unfurl_phantom_create all place it so.
void placeInIndexSpace(PhantomSetup& setup);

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
  // The vertex normals the render samples along once the map is oriented (orientUvMap reverses
  // the faces for the viewing side and keeps the normals where they were); empty: the mesh's own.
  std::vector<Vec3d> normals;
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

// The demo's merge stages.
struct DemoMerge {
  // The demo's own segments, merged and rendered as one canvas (merged.tif / merged.png).
  merge::MergeResult merged;
  std::filesystem::path texture, preview, report;
  merge::CompositeResult composite;
  // A bumped (non-developable) sheet, geometry only: independent vs seam-aware flattening.
  double bumpAmplitude = 4.0;
  merge::MergeResult independent, aware;
  double seconds = 0.0;
};

/// Generates the phantom into dir: segments/<name>.obj and phantom.json (every parameter, the text
/// layout, the ground-truth mapping), and with setup.volume volume.vdb and ink_gt.png. Each written
/// OBJ is read back and diagnosed (what is reported is what is on disk); the volume's recto is
/// checked against the ground truth (PhantomRun::ink). \throw IoError when dir is unwritable.
PhantomRun writePhantom(const std::filesystem::path& dir, const PhantomSetup& setup, const Progress& progress = {});

/// The demo's flattening stage: every segment with ABF++ (+z up: the text upright), measured
/// against its ground truth; writes segments/<name>_abfpp.obj.
std::vector<FlattenedSegment> flattenDemoSegments(const PhantomRun& run, const Progress& progress = {});

/// The demo's rendering stage, per flattened segment from dir/volume.vdb:
/// - the ink band: composite mean over ±1 voxel around the ink layer's centre (offset along the
///   normal from the mid-surface the segment follows), segments/<name>.tif with a PNG preview,
///   correlated with the ground-truth ink (FlattenedSegment::ncc);
/// - the common default, composite max over 6 voxels along +normal from the surface, correlated
///   only (the papyrus under the ink dominates it);
/// - a layer stack of 13 layers at step 1 (±6 voxels) in layers/<name>/.
void renderDemoSegments(const std::filesystem::path& dir, const PhantomRun& run, std::vector<FlattenedSegment>& flat,
                        const Progress& progress = {});

/// The demo's zarr stage: the phantom volume written as OME-Zarr (dir/volume.zarr: the .vdb's
/// voxels as float32, one level, Blosc zstd bitshuffle) and the first segment's ink band rendered
/// from the store and from the .vdb, compared sample for sample.
struct DemoZarr {
  std::filesystem::path store;
  std::uint64_t chunksWritten = 0, bytesWritten = 0, bytesRaw = 0;
  std::string segment;                      ///< the segment rendered both ways
  std::uint64_t pixels = 0, differing = 0;  ///< covered pixels compared; those whose values differ
  double maxDifference = 0.0;               ///< largest |zarr − vdb| over them
  double vdbSeconds = 0.0, zarrSeconds = 0.0, writeSeconds = 0.0;
};
DemoZarr zarrDemoCheck(const std::filesystem::path& dir, const PhantomRun& run,
                       const std::vector<FlattenedSegment>& flat, const Progress& progress = {});

/// The demo's merge stages: its own segments merged and rendered as one canvas (merged.tif,
/// merged.png, merged_sources.tif, merge/seams.json with a heatmap per pair), and 4 segments of the
/// same spiral with bumps merged with independent and with seam-aware flattenings.
DemoMerge mergeDemoSegments(const std::filesystem::path& dir, const PhantomRun& run,
                            const std::vector<FlattenedSegment>& flat, const PhantomSetup& setup,
                            const Progress& progress = {});

/// Per segment of a merge: the largest relative change of its L2 stretch against its own flattening.
double largestL2Change(const merge::MergeResult& result);

/// What `unfurl demo` runs: writePhantom, then (with the volume) every stage above.
struct DemoResult {
  PhantomRun phantom;
  std::vector<FlattenedSegment> flattened;
  std::optional<DemoZarr> zarr;    ///< with the volume
  std::optional<DemoMerge> merge;  ///< with the volume and at least two segments
};
DemoResult runDemo(const std::filesystem::path& dir, const PhantomSetup& setup, const Progress& progress = {});

}  // namespace unfurl::phantom
