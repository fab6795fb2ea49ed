// C API: merging flattened segments into one canvas, with the seam report as JSON.
//
// And the merged canvas rendered (the core's composite renderer) with the seam's image agreement.

#include <cmath>

#include "capi_handles.hpp"
#include "unfurl/core/error.hpp"
#include "unfurl/merge/composite.hpp"
#include "unfurl/merge/seam_report.hpp"

using namespace unfurl;
using namespace unfurl::capi;

namespace {

merge::AlignmentModel modelOf(std::int32_t value, const char* function) {
  switch (value) {
    case UNFURL_ALIGN_TRANSLATION: return merge::AlignmentModel::Translation;
    case UNFURL_ALIGN_RIGID: return merge::AlignmentModel::Rigid;
    case UNFURL_ALIGN_SIMILARITY: return merge::AlignmentModel::Similarity;
    default: break;
  }
  badEnum(function, "model", value, "UNFURL_ALIGN_TRANSLATION, _RIGID, _SIMILARITY");
}

// The seam report (merge/seam_report.hpp, the CLI's schema); the segments are named as the caller
// named them.
std::string reportJson(const std::vector<merge::MergeInput>& inputs, const merge::MergeResult& r,
                       const merge::MergeOptions& options) {
  merge::SeamReportContext context;
  for (const merge::MergeInput& input : inputs) context.segments.push_back(input.name);
  return merge::seamReportJson(inputs, r, options, context);
}

}  // namespace

extern "C" {

unfurl_status_t unfurl_merge_options_init(unfurl_merge_options_t* options, size_t struct_size) {
  const merge::MergeOptions core;
  unfurl_merge_options_t d{};
  d.model = UNFURL_ALIGN_RIGID;
  d.seam_aware = core.seamAware ? 1 : 0;
  d.warp = core.alignment.warp ? 1 : 0;
  d.fixed_segment = core.alignment.fixedSegment;
  d.overlap_tolerance = core.overlap.tolerance;
  d.overlap_spacing = core.overlap.spacing;
  d.max_normal_angle_deg = core.overlap.maxNormalAngleDeg;
  d.seam_weight = core.seamWeight;
  d.seam_band = core.seamBand;
  d.huber_delta = core.alignment.huberDelta;
  d.text_direction[0] = core.textDirection.x;
  d.text_direction[1] = core.textDirection.y;
  return initOptions(options, struct_size, d, "unfurl_merge_options_init");
}

unfurl_status_t unfurl_merge_segments(unfurl_context_t* ctx, size_t count, const unfurl_uvmap_t* const* segments,
                                      const char* const* names, const unfurl_merge_options_t* options,
                                      unfurl_merge_t** out) {
  constexpr const char* fn = "unfurl_merge_segments";
  return entry(liveContext(ctx), [&] {
    notNull(out, fn, "out");
    *out = nullptr;
    const unfurl_context& c = handle<unfurl_context>(ctx, fn, "ctx");
    if (count > 0) notNull(segments, fn, "segments");
    unfurl_merge_options_t d{};
    unfurl_merge_options_init(&d, sizeof d);
    const unfurl_merge_options_t o = readOptions(options, d, fn, "options");
    merge::MergeOptions m;
    m.alignment.model = modelOf(o.model, fn);
    m.seamAware = flag(o.seam_aware, fn, "seam_aware");
    m.alignment.warp = flag(o.warp, fn, "warp");
    if (o.fixed_segment >= count) {
      throw ArgumentError(std::string(fn) + ": fixed_segment " + std::to_string(o.fixed_segment) +
                          " is not one of the " + std::to_string(count) + " segments");
    }
    m.alignment.fixedSegment = std::size_t(o.fixed_segment);
    m.overlap.tolerance = o.overlap_tolerance;
    m.overlap.spacing = o.overlap_spacing;
    m.overlap.maxNormalAngleDeg = o.max_normal_angle_deg;
    m.seamWeight = o.seam_weight;
    m.seamBand = o.seam_band;
    m.alignment.huberDelta = o.huber_delta;
    m.textDirection = {o.text_direction[0], o.text_direction[1]};
    m.progress = progressOf(c.callbacks());

    auto h = std::make_unique<unfurl_merge>(ContextRef(ctx));
    for (std::size_t i = 0; i < count; ++i) {
      const std::string what = "segments[" + std::to_string(i) + "]";
      const unfurl_uvmap& u = handle(segments[i], fn, what.c_str());
      h->meshes.push_back(u.mesh);
      merge::MergeInput input;
      input.name = names != nullptr && names[i] != nullptr ? std::string(names[i]) : "segment_" + std::to_string(i);
      input.mesh = u.mesh.get();
      input.uv = u.map.uv;
      h->inputs.push_back(std::move(input));
    }
    c.run([&] { h->result = merge::mergeSegments(h->inputs, m); });
    for (const std::string& w : h->result.warnings) logMessage(c, UNFURL_LOG_WARNING, w);
    h->options = m;
    h->options.progress = {};  // the report reads the options only
    h->json = reportJson(h->inputs, h->result, h->options);
    giveOut(out, std::move(h));
  });
}

void unfurl_merge_retain(unfurl_merge_t* merge) {
  if (merge != nullptr && merge->kind == Kind::Merge) retainObject(merge);
}
void unfurl_merge_release(unfurl_merge_t* merge) {
  if (merge != nullptr && merge->kind == Kind::Merge) releaseObject(merge);
}

unfurl_status_t unfurl_merge_get_info(const unfurl_merge_t* merge, unfurl_merge_info_t* info) {
  constexpr const char* fn = "unfurl_merge_get_info";
  return entry(contextOf(merge), [&] {
    const unfurl_merge& m = handle(merge, fn, "merge");
    const merge::MergeResult& r = m.result;
    unfurl_merge_info_t i{};
    i.segments = r.segments.size();
    i.pairs = r.pairs.size();
    for (const merge::PairSeam& p : r.pairs) i.overlapping_pairs += p.overlaps ? 1 : 0;
    i.unplaced = r.alignment.unplaced;
    i.seam_rms = r.seamRms;
    i.canvas_min[0] = r.canvasMin.x, i.canvas_min[1] = r.canvasMin.y;
    i.canvas_max[0] = r.canvasMax.x, i.canvas_max[1] = r.canvasMax.y;
    i.seconds = r.seconds;
    i.alignment_converged = r.alignment.converged ? 1 : 0;
    writeResult(info, i, fn, "info");
  });
}

unfurl_status_t unfurl_merge_get_report_json(const unfurl_merge_t* merge, const char** json) {
  constexpr const char* fn = "unfurl_merge_get_report_json";
  return entry(contextOf(merge), [&] {
    const unfurl_merge& m = handle(merge, fn, "merge");
    *notNull(json, fn, "json") = m.json.c_str();
  });
}

unfurl_status_t unfurl_merge_get_canvas_uvs(const unfurl_merge_t* merge, size_t index, const double** uvs,
                                            size_t* count) {
  constexpr const char* fn = "unfurl_merge_get_canvas_uvs";
  return entry(contextOf(merge), [&] {
    const unfurl_merge& m = handle(merge, fn, "merge");
    notNull(uvs, fn, "uvs");
    notNull(count, fn, "count");
    if (index >= m.result.segments.size()) {
      throw ArgumentError(std::string(fn) + ": index " + std::to_string(index) + " is not one of the " +
                          std::to_string(m.result.segments.size()) + " segments");
    }
    const std::vector<Vec2d>& uv = m.result.segments[index].canvasUv;
    *uvs = uv.empty() ? nullptr : &uv.front().x;
    *count = uv.size();
  });
}

unfurl_status_t unfurl_composite_options_init(unfurl_composite_options_t* options, size_t struct_size) {
  const merge::CompositeOptions core;
  unfurl_composite_options_t d{};
  d.mode = UNFURL_COMPOSITE_FEATHER;
  d.feather_width = core.featherWidth;
  return initOptions(options, struct_size, d, "unfurl_composite_options_init");
}

unfurl_status_t unfurl_merge_render(unfurl_merge_t* merge, const unfurl_volume_t* volume,
                                    const unfurl_render_options_t* options, const unfurl_composite_options_t* composite,
                                    const char* path, unfurl_render_info_t* info) {
  constexpr const char* fn = "unfurl_merge_render";
  return entry(contextOf(merge), [&] {
    unfurl_merge& m = const_cast<unfurl_merge&>(handle(static_cast<const unfurl_merge_t*>(merge), fn, "merge"));
    const unfurl_volume& v = handle(volume, fn, "volume");
    notNull(path, fn, "path");
    CoreRender c = coreRender(options, *m.ctx, fn);
    unfurl_composite_options_t d{};
    unfurl_composite_options_init(&d, sizeof d);
    const unfurl_composite_options_t o = readOptions(composite, d, fn, "composite");
    merge::CompositeOptions co;
    if (o.mode != UNFURL_COMPOSITE_FEATHER && o.mode != UNFURL_COMPOSITE_LOWER_STRETCH) {
      badEnum(fn, "composite.mode", o.mode, "UNFURL_COMPOSITE_FEATHER, _LOWER_STRETCH");
    }
    co.mode = o.mode == UNFURL_COMPOSITE_FEATHER ? merge::CompositeMode::Feather : merge::CompositeMode::LowerStretch;
    co.featherWidth = o.feather_width;
    if (o.sources_path != nullptr) co.sourceImagePath = std::filesystem::u8path(o.sources_path);
    std::vector<merge::CompositeSource> sources;
    for (std::size_t i = 0; i < m.inputs.size(); ++i) {
      if (m.result.segments[i].placed) sources.push_back({m.inputs[i].mesh, m.result.segments[i].canvasUv});
    }
    merge::CompositeResult r;
    merge::MergeResult measured = m.result;
    m.ctx->run([&] {
      texture::RenderOptions agreement = c.options;
      agreement.progress = {};
      merge::measureImageAgreement(v.volume, m.inputs, measured, agreement);
      r = merge::renderComposite(v.volume, sources, measured.canvasMin, measured.canvasMax, c.options, co,
                                 std::filesystem::u8path(path), c.output);
    });
    m.result = std::move(measured);
    m.json = reportJson(m.inputs, m.result, m.options);
    fillInfo(info, r.render.grid.width, r.render.grid.height, r.render, fn);
  });
}

}  // extern "C"
