#pragma once
// What the commands that flatten or render share: reading a segment with its uv map (own or
// flattened), and the render options and outputs of `unfurl render`, `unfurl ppm import` and
// `unfurl merge --volume`.
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include "cli.hpp"
#include "unfurl/flatten/uv_map.hpp"
#include "unfurl/segment/io.hpp"
#include "unfurl/texture/render.hpp"
#include "unfurl/volume/volume.hpp"

namespace unfurl::cli {

/// "A.obj,B.obj" → its non-empty items.
std::vector<std::string> commaList(const std::string& text);

/// The mesh and its uv map: the mesh's own texture coordinates (--uv-from-mesh) or a flattening
/// (--method NAME, default abfpp, +z turned up unless --no-upright).
struct FlattenedMesh {
  segment::ReadResult read;
  flatten::UvMap map;
  Json flattenJson = nullptr;
};
FlattenedMesh loadFlattened(const Args& args, const std::filesystem::path& meshPath, const Output& out,
                            const Progress& progress);
/// The options loadFlattened reads.
extern const std::vector<OptionSpec> kUvOptions;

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

/// What `unfurl render` hands its renderer once the volume is open and the segment flattened.
struct MeshRenderJob {
  const volume::Volume& volume;
  const segment::Mesh& mesh;
  const flatten::UvMap& map;
  const RenderSettings& settings;        ///< outputs: settings.stack ? settings.layers : settings.target
  const texture::RenderOptions& options;  ///< settings.options with the render command's own options
  const Args& args;                       ///< the command line (for options a backend adds)
  Json& summary;                          ///< keys the backend adds to the --json summary
};
/// Renders the job into its outputs (unfurl: renderToImage / renderLayers; unfurl-mpi: distributed).
using MeshRenderBackend = std::function<texture::RenderResult(const MeshRenderJob&)>;
/// `unfurl render ARGS` with the rendering done by `backend`. report = false: no progress bar, no
/// sidecar and no summary (an MPI worker rank, whose backend writes nothing itself).
/// `extraOptions`: options of the backend's own, accepted after render's.
int runRenderWith(const std::vector<std::string>& arguments, const MeshRenderBackend& backend, bool report,
                  const std::vector<OptionSpec>& extraOptions = {});

}  // namespace unfurl::cli
