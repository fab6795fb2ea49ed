#pragma once
// The C API's handle types: what each opaque unfurl_*_t holds. Every handle is immutable after
// creation and keeps its context (and whatever it was computed from) alive.

#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include "capi_internal.hpp"
#include "unfurl/core/image.hpp"
#include "unfurl/flatten/flatten.hpp"
#include "unfurl/flatten/metrics.hpp"
#include "unfurl/merge/merge.hpp"
#include "unfurl/segment/mesh.hpp"
#include "unfurl/volume/volume.hpp"

using MeshPtr = std::shared_ptr<const unfurl::segment::Mesh>;

struct unfurl_volume : unfurl::capi::Object {
  static constexpr unfurl::capi::Kind kKind = unfurl::capi::Kind::Volume;
  explicit unfurl_volume(unfurl::capi::ContextRef c) : Object(kKind), ctx(std::move(c)) {}
  unfurl::capi::ContextRef ctx;
  unfurl::volume::Volume volume;
  std::string path;  ///< the file it was opened from, "" in memory
};

struct unfurl_mesh : unfurl::capi::Object {
  static constexpr unfurl::capi::Kind kKind = unfurl::capi::Kind::Mesh;
  unfurl_mesh(unfurl::capi::ContextRef c, MeshPtr m) : Object(kKind), ctx(std::move(c)), mesh(std::move(m)) {}
  unfurl::capi::ContextRef ctx;
  MeshPtr mesh;  ///< shared with uv maps, phantoms and merges that use it
};

/// What a uv map knows about how it was made (from unfurl_flatten; unfurl_uvmap_create leaves the
/// methods at -1).
struct FlattenRecord {
  int method = -1, usedMethod = -1;
  bool fellBack = false, converged = true;
  int iterations = 0;
  std::size_t components = 0, reorientedFaces = 0;
  double gradientNorm = 0.0, energy = 0.0, seconds = 0.0;
  std::string fallbackReason;
  unfurl::flatten::OrientOptions orient;  ///< what was asked (recorded in the sidecar)
  unfurl::flatten::OrientResult orientation;
  bool oriented = false;  ///< unfurl_flatten ran orientUvMap (false for unfurl_uvmap_create)
};

struct unfurl_uvmap : unfurl::capi::Object {
  static constexpr unfurl::capi::Kind kKind = unfurl::capi::Kind::UvMap;
  unfurl_uvmap(unfurl::capi::ContextRef c, MeshPtr m) : Object(kKind), ctx(std::move(c)), mesh(std::move(m)) {}
  unfurl::capi::ContextRef ctx;
  MeshPtr mesh;  ///< the mesh as flattened (faces reoriented when the flattening did)
  unfurl::flatten::UvMap map;
  FlattenRecord record;

  /// The metrics with per-face arrays, computed once on first use (thread-safe).
  const unfurl::flatten::DistortionMetrics& metrics() const;

private:
  mutable std::mutex m_metricsMutex;
  mutable std::optional<unfurl::flatten::DistortionMetrics> m_metrics;
};

struct PhantomSegmentRecord {
  std::string name;
  MeshPtr mesh;
  std::vector<unfurl::Vec2d> sheetCoords;
};

struct unfurl_phantom : unfurl::capi::Object {
  static constexpr unfurl::capi::Kind kKind = unfurl::capi::Kind::Phantom;
  explicit unfurl_phantom(unfurl::capi::ContextRef c) : Object(kKind), ctx(std::move(c)) {}
  unfurl::capi::ContextRef ctx;
  std::vector<PhantomSegmentRecord> segments;
  std::optional<unfurl::volume::Volume> volume;
  unfurl::Image8 ink;
  double sheetLength = 0.0, sheetHeight = 0.0, wrapSpacing = 0.0, inkOffset = 0.0;
};

struct unfurl_merge : unfurl::capi::Object {
  static constexpr unfurl::capi::Kind kKind = unfurl::capi::Kind::Merge;
  explicit unfurl_merge(unfurl::capi::ContextRef c) : Object(kKind), ctx(std::move(c)) {}
  unfurl::capi::ContextRef ctx;
  std::vector<MeshPtr> meshes;  ///< the inputs' meshes (the result refers to them)
  std::vector<unfurl::merge::MergeInput> inputs;
  unfurl::merge::MergeResult result;
  unfurl::merge::MergeOptions options;  ///< what the merge ran with (the report names them)
  std::string json;                     ///< the seam report
};

namespace unfurl::capi {

/// `ctx` when it is a live context, else null (for error reporting before the argument check).
inline const unfurl_context* liveContext(const unfurl_context* ctx) noexcept {
  return (ctx != nullptr && ctx->kind == Kind::Context) ? ctx : nullptr;
}

/// A new volume handle of context `ctx`.
std::unique_ptr<unfurl_volume> newVolume(const unfurl_context* ctx, volume::Volume v);
/// A new mesh handle sharing `mesh`.
std::unique_ptr<unfurl_mesh> newMesh(const unfurl_context* ctx, MeshPtr mesh);
/// UNFURL_INTERPOLATION_* → the core's, INVALID_ARGUMENT otherwise.
volume::Interpolation toInterpolation(std::int32_t value, const char* function);

/// The caller's render options as the core's: sampling options, file outputs, and the neighbour
/// meshes the options point at (kept alive for the call). render.cpp.
struct CoreRender {
  texture::RenderOptions options;
  texture::RenderOutput output;
  std::vector<MeshPtr> neighbours;
};
CoreRender coreRender(const unfurl_render_options_t* in, const unfurl_context& ctx, const char* fn);
/// Writes a render's numbers into the caller's info (NULL: nothing). render.cpp.
void fillInfo(unfurl_render_info_t* info, int width, int height, const texture::RenderResult& r, const char* fn);

}  // namespace unfurl::capi
