#pragma once
// What the commands that flatten or render share: reading a segment with its uv map (own or
// flattened), and the render options and outputs of `unfurl render`, `unfurl ppm import` and
// `unfurl merge --volume`.
#include <filesystem>
#include <functional>
#include <string>
#include <utility>
#include <vector>

#include "cli.hpp"
#include "unfurl/flatten/flatten.hpp"
#include "unfurl/flatten/uv_map.hpp"
#include "unfurl/merge/composite.hpp"
#include "unfurl/segment/io.hpp"
#include "unfurl/texture/render.hpp"
#include "unfurl/volume/volume.hpp"

namespace unfurl::cli {

/// "A.obj,B.obj" → its non-empty items.
std::vector<std::string> commaList(const std::string& text);

/// The mesh and its uv map: the mesh's own texture coordinates (--uv-from-mesh) or a flattening
/// (--method NAME, default abfpp, oriented by --up and the other orientation options). A tifxyz
/// grid's own uvs step by --tifxyz-scale (default measured).
struct FlattenedMesh {
  segment::ReadResult read;
  flatten::UvMap map;
  Json flattenJson = nullptr;
  Json orientationJson = nullptr;  ///< what applyOrientation did (the sidecars' "orientation")
  /// tifxyz input: which grid scale the uvs use (--tifxyz-scale), for the sidecar; null otherwise.
  Json tifxyzScaleJson = nullptr;
  /// Every warning already printed (reading, a flattening that fell back or did not converge),
  /// each naming the file: the --json summaries list them.
  std::vector<std::string> warnings;
};
/// --method (default abfpp). \throw UsageError naming the accepted methods (and --sampling when the
/// value is a sampling, the option's former meaning in render, ppm import and merge).
flatten::Method flattenMethodArg(const Args& args);
FlattenedMesh loadFlattened(const Args& args, const std::filesystem::path& meshPath, const Output& out,
                            const Progress& progress);
/// The options loadFlattened reads.
extern const std::vector<OptionSpec> kUvOptions;

/// --up, --flip, --flip-normals, --orient-normals, --axis: the image's orientation, shared by
/// flatten, render, ppm export and merge (kUvOptions includes them).
extern const std::vector<OptionSpec> kOrientOptions;

/// Orients a flattened (or own, with --uv-from-mesh) uv map as the options say and returns what was
/// done, for the sidecar: {"up", "up_applied", "flip", "flip_normals", "look_along_normal",
/// "orient_normals", "axis", ...}. The defaults (README, "Orientation"): --up -z, the sheet seen
/// looking along its normals. With --uv-from-mesh the map keeps its own frame unless --up, --flip,
/// --flip-normals or --orient-normals is given.
Json applyOrientation(const Args& args, bool ownUvs, segment::Mesh& mesh, flatten::UvMap& map, const Output& out);

/// The options `unfurl render`, `unfurl ppm import` and `unfurl merge` share: sampling, tiles,
/// output type, preview, mask, layer stack.
extern const std::vector<OptionSpec> kRenderOptions;

/// What the kRenderOptions say: the render options, the output and where it goes.
struct RenderSettings {
  texture::RenderOptions options;
  texture::RenderOutput output;
  bool stack = false;             ///< --layers DIR|OUT.exr: a layer stack
  bool exr = false;               ///< the image (or the stack) is EXR
  std::filesystem::path target;   ///< -o, the multi-part EXR, or the stack's first layer
  std::filesystem::path layers;   ///< --layers
  std::filesystem::path sidecar;  ///< the JSON sidecar: OUT.json or DIR/layers.json
};
/// Outputs the render would refuse are refused here, before any flattening or reading.
RenderSettings parseRenderSettings(const Args& args);

/// One render into s.target or the stack, from whatever geometry `renderImage` / `renderStack` use.
texture::RenderResult runRenderSettings(
    const RenderSettings& s, const std::function<texture::RenderResult(const std::filesystem::path&)>& renderImage,
    const std::function<texture::RenderResult(const std::filesystem::path&)>& renderStack);

/// The end `render` and `ppm import` share: the JSON sidecar beside the texture (inputs, options,
/// sizes, version) and the summary (--json or a human line). `input` is the geometry's key and path
/// ("mesh" or "ppm"); the extras go after the sampling options in the sidecar and after "filter" in
/// the summary. Returns the summary (what --json prints).
Json reportRender(const Args& args, const Output& out, const RenderSettings& s, const volume::Volume& vol,
                  const texture::RenderResult& r, const std::pair<std::string, std::string>& input,
                  const Json& sidecarExtras, const Json& summaryExtras, double start);

/// What `unfurl render` hands its renderer once the volume is open and the segment flattened.
struct MeshRenderJob {
  const volume::Volume& volume;
  const segment::Mesh& mesh;
  const flatten::UvMap& map;
  const RenderSettings& settings;         ///< outputs: settings.stack ? settings.layers : settings.target
  const texture::RenderOptions& options;  ///< settings.options with the render command's own options
  const Args& args;                       ///< the command line (for options a backend adds)
  Json& summary;                          ///< keys the backend adds to the --json summary
};
/// Renders the job into its outputs (unfurl: renderToImage / renderLayers; unfurl-mpi: distributed).
using MeshRenderBackend = std::function<texture::RenderResult(const MeshRenderJob&)>;
/// `unfurl render ARGS` with the rendering done by `backend`. report = false: no progress bar, no
/// sidecar and no summary (an MPI worker rank, whose backend writes nothing itself).
/// `extraOptions`: options of the backend's own, accepted after render's.
/// `summary`: receives the --json summary (with report; e.g. unfurl-mpi batch's per-job record).
int runRenderWith(const std::vector<std::string>& arguments, const MeshRenderBackend& backend, bool report,
                  const std::vector<OptionSpec>& extraOptions = {}, Json* summary = nullptr);

/// What `unfurl ppm import` hands its renderer once the volume is open.
struct PpmRenderJob {
  const volume::Volume& volume;
  const std::filesystem::path& ppm;
  const RenderSettings& settings;  ///< outputs, and the render options (settings.options)
  const Args& args;                ///< the command line (for options a backend adds)
  Json& summary;                   ///< keys the backend adds to the --json summary
};
/// Renders the job into its outputs (unfurl: renderPpmToImage / renderPpmLayers; unfurl-mpi: distributed).
using PpmRenderBackend = std::function<texture::RenderResult(const PpmRenderJob&)>;
/// `unfurl ppm import ARGS` (ARGS without "import") with the rendering done by `backend`; report,
/// extraOptions and summary as for runRenderWith.
int runPpmImportWith(const std::vector<std::string>& arguments, const PpmRenderBackend& backend, bool report,
                     const std::vector<OptionSpec>& extraOptions = {}, Json* summary = nullptr);

/// What `unfurl merge --volume` hands its renderer once the segments are merged: the canvas to
/// render into settings.target.
struct MergeRenderJob {
  const volume::Volume& volume;
  const RenderSettings& settings;                      ///< the output (settings.target) and its metadata
  const std::vector<merge::CompositeSource>& sources;  ///< the placed segments
  Vec2d canvasMin, canvasMax;
  const texture::RenderOptions& options;  ///< the composite's render options (progress included)
  const merge::CompositeOptions& composite;
  const Args& args;
};
/// Renders the merged canvas (unfurl: merge::renderComposite; unfurl-mpi: distributed).
using MergeRenderBackend = std::function<void(const MergeRenderJob&)>;
/// `unfurl merge ARGS` with the canvas rendered by `backend`. lead = false: no progress bar, no
/// image agreement, report, heatmaps or summary (an MPI worker rank).
int runMergeWith(const std::vector<std::string>& arguments, const MergeRenderBackend& backend, bool lead,
                 const std::vector<OptionSpec>& extraOptions = {});

}  // namespace unfurl::cli
