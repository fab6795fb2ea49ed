// C API: merging flattened segments into one canvas, with the seam report as JSON.
//
// And the merged canvas rendered (the core's composite renderer) with the seam's image agreement.

#include <cmath>
#include <nlohmann/json.hpp>

#include "capi_handles.hpp"
#include "unfurl/core/error.hpp"
#include "unfurl/texture/composite.hpp"

using namespace unfurl;
using namespace unfurl::capi;

namespace {

using Json = nlohmann::ordered_json;

texture::AlignmentModel modelOf(std::int32_t value, const char* function) {
  switch (value) {
    case UNFURL_ALIGN_TRANSLATION: return texture::AlignmentModel::Translation;
    case UNFURL_ALIGN_RIGID: return texture::AlignmentModel::Rigid;
    case UNFURL_ALIGN_SIMILARITY: return texture::AlignmentModel::Similarity;
    default: break;
  }
  badEnum(function, "model", value, "UNFURL_ALIGN_TRANSLATION, _RIGID, _SIMILARITY");
}

// A number, or null when not finite (JSON has no NaN / infinity).
Json number(double value) { return std::isfinite(value) ? Json(value) : Json(nullptr); }

Json statsJson(const texture::DisplacementStats& s) {
  return {{"count", s.count},
          {"weight", number(s.weight)},
          {"mean", {number(s.mean.x), number(s.mean.y)}},
          {"rms", number(s.rms)},
          {"p95", number(s.p95)},
          {"max", number(s.max)},
          {"baseline_shift", number(s.baselineShift)}};
}

// The seam report; the pair keys follow the `unfurl merge --json` contract of FORMATS.md.
std::string reportJson(const std::vector<texture::MergeInput>& inputs, const texture::MergeResult& r) {
  Json segments = Json::array();
  for (std::size_t i = 0; i < r.segments.size(); ++i) {
    const texture::MergedSegment& s = r.segments[i];
    const texture::Similarity2& t = r.alignment.placements[i].transform;
    segments.push_back({{"name", inputs[i].name},
                        {"placed", s.placed},
                        {"l2", number(s.l2)},
                        {"independent_l2", number(s.independentL2)},
                        {"transform",
                         {{"angle", number(t.angle())},
                          {"scale", number(t.scale())},
                          {"translation", {number(t.t.x), number(t.t.y)}}}},
                        {"warped", !r.alignment.placements[i].warp.empty()},
                        {"iterations", s.iterations},
                        {"converged", s.converged},
                        {"constraint_rms", number(s.constraintRms)}});
  }
  Json pairs = Json::array();
  for (const texture::PairSeam& p : r.pairs) {
    pairs.push_back({{"a", p.a},
                     {"b", p.b},
                     {"name_a", inputs[p.a].name},
                     {"name_b", inputs[p.b].name},
                     {"overlaps", p.overlaps},
                     {"overlap_area", number(p.areaA)},
                     {"area_a", number(p.areaA)},
                     {"area_b", number(p.areaB)},
                     {"fraction_a", number(p.fractionA)},
                     {"fraction_b", number(p.fractionB)},
                     {"correspondences", p.correspondences},
                     {"before", statsJson(p.before)},
                     {"seam", statsJson(p.after)},
                     {"seam_line", statsJson(p.seamLine)},
                     {"ncc_before", number(p.nccBefore)},
                     {"ncc_after", number(p.nccAfter)}});
  }
  Json pairRms = Json::array();
  for (double v : r.alignment.pairRms) pairRms.push_back(number(v));
  Json j;
  j["segments"] = segments;
  j["pairs"] = pairs;
  j["alignment"] = {{"converged", r.alignment.converged},
                    {"iterations", r.alignment.iterations},
                    {"rms", number(r.alignment.rms)},
                    {"rms_without_warp", number(r.alignment.rmsWithoutWarp)},
                    {"pair_rms", pairRms},
                    {"unplaced", r.alignment.unplaced}};
  j["seam_rms"] = number(r.seamRms);
  j["canvas_min"] = {number(r.canvasMin.x), number(r.canvasMin.y)};
  j["canvas_max"] = {number(r.canvasMax.x), number(r.canvasMax.y)};
  j["seconds"] = r.seconds;
  return j.dump(2);
}

}  // namespace

extern "C" {

unfurl_status_t unfurl_merge_options_init(unfurl_merge_options_t* options, size_t struct_size) {
  const texture::MergeOptions core;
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
    texture::MergeOptions m;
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
      texture::MergeInput input;
      input.name = names != nullptr && names[i] != nullptr ? std::string(names[i]) : "segment_" + std::to_string(i);
      input.mesh = u.mesh.get();
      input.uv = u.map.uv;
      h->inputs.push_back(std::move(input));
    }
    c.run([&] { h->result = texture::mergeSegments(h->inputs, m); });
    h->json = reportJson(h->inputs, h->result);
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
    const texture::MergeResult& r = m.result;
    unfurl_merge_info_t i{};
    i.segments = r.segments.size();
    i.pairs = r.pairs.size();
    for (const texture::PairSeam& p : r.pairs) i.overlapping_pairs += p.overlaps ? 1 : 0;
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
  const texture::CompositeOptions core;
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
    texture::CompositeOptions co;
    if (o.mode != UNFURL_COMPOSITE_FEATHER && o.mode != UNFURL_COMPOSITE_LOWER_STRETCH) {
      badEnum(fn, "composite.mode", o.mode, "UNFURL_COMPOSITE_FEATHER, _LOWER_STRETCH");
    }
    co.mode =
        o.mode == UNFURL_COMPOSITE_FEATHER ? texture::CompositeMode::Feather : texture::CompositeMode::LowerStretch;
    co.featherWidth = o.feather_width;
    if (o.sources_path != nullptr) co.sourceImagePath = std::filesystem::u8path(o.sources_path);
    std::vector<texture::CompositeSource> sources;
    for (std::size_t i = 0; i < m.inputs.size(); ++i) {
      if (m.result.segments[i].placed) sources.push_back({m.inputs[i].mesh, m.result.segments[i].canvasUv});
    }
    texture::CompositeResult r;
    texture::MergeResult measured = m.result;
    m.ctx->run([&] {
      texture::RenderOptions agreement = c.options;
      agreement.progress = {};
      texture::measureImageAgreement(v.volume, m.inputs, measured, agreement);
      r = texture::renderComposite(v.volume, sources, measured.canvasMin, measured.canvasMax, c.options, co,
                                   std::filesystem::u8path(path), c.output);
    });
    m.result = std::move(measured);
    m.json = reportJson(m.inputs, m.result);
    fillInfo(info, r.render.grid.width, r.render.grid.height, r.render, fn);
  });
}

}  // extern "C"
