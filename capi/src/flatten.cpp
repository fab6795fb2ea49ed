// C API: flattening (every method), uv maps, distortion metrics with per-face arrays.

#include <cmath>
#include <nlohmann/json.hpp>

#include "capi_handles.hpp"
#include "unfurl/core/error.hpp"
#include "unfurl/flatten/uv_map.hpp"

using namespace unfurl;
using namespace unfurl::capi;

const flatten::DistortionMetrics& unfurl_uvmap::metrics() const {
  std::lock_guard lock(m_metricsMutex);
  if (!m_metrics) m_metrics = flatten::computeMetrics(*mesh, map.uv, {true});
  return *m_metrics;
}

namespace {

flatten::Method methodOf(std::int32_t value, const char* function) {
  switch (value) {
    case UNFURL_FLATTEN_ABF: return flatten::Method::Abf;
    case UNFURL_FLATTEN_ABFPP: return flatten::Method::AbfPlusPlus;
    case UNFURL_FLATTEN_LSCM: return flatten::Method::Lscm;
    case UNFURL_FLATTEN_MM: return flatten::Method::Mm;
    case UNFURL_FLATTEN_ISOMETRIC: return flatten::Method::Isometric;
    default: break;
  }
  badEnum(function, "method", value, "UNFURL_FLATTEN_ABF .. UNFURL_FLATTEN_ISOMETRIC");
}

std::int32_t methodCode(flatten::Method method) {
  switch (method) {
    case flatten::Method::Abf: return UNFURL_FLATTEN_ABF;
    case flatten::Method::AbfPlusPlus: return UNFURL_FLATTEN_ABFPP;
    case flatten::Method::Lscm: return UNFURL_FLATTEN_LSCM;
    case flatten::Method::Mm: return UNFURL_FLATTEN_MM;
    case flatten::Method::Isometric: return UNFURL_FLATTEN_ISOMETRIC;
  }
  return -1;
}

const std::vector<double>& faceMetric(const flatten::DistortionMetrics& m, std::int32_t which, const char* function) {
  switch (which) {
    case UNFURL_FACE_L2: return m.faceL2;
    case UNFURL_FACE_LINF: return m.faceLinf;
    case UNFURL_FACE_AREA_ERROR: return m.faceAreaError;
    case UNFURL_FACE_ANGLE_ERROR_DEG: return m.faceAngleErrorDeg;
    case UNFURL_FACE_AREA_RATIO: return m.faceAreaRatio;
    default: break;
  }
  badEnum(function, "which", which, "UNFURL_FACE_L2 .. UNFURL_FACE_AREA_RATIO");
}

}  // namespace

extern "C" {

const char* unfurl_flatten_method_string(int32_t method) {
  if (method < UNFURL_FLATTEN_ABF || method > UNFURL_FLATTEN_ISOMETRIC) return "unknown";
  return flatten::methodName(methodOf(method, "unfurl_flatten_method_string"));
}

unfurl_status_t unfurl_flatten_options_init(unfurl_flatten_options_t* options, size_t struct_size) {
  const flatten::FlattenOptions core;
  unfurl_flatten_options_t d{};
  d.method = UNFURL_FLATTEN_ABFPP;
  d.fallback_to_lscm = core.fallbackToLscm ? 1 : 0;
  d.orient_consistently = core.orientConsistently ? 1 : 0;
  d.fill_holes = core.fillHoles ? 1 : 0;
  d.up[0] = core.normalize.up.x, d.up[1] = core.normalize.up.y, d.up[2] = core.normalize.up.z;
  d.align_main_axis = core.normalize.alignMainAxis ? 1 : 0;
  d.abf_max_iterations = core.abf.maxIterations;
  d.abf_gradient_tolerance = core.abf.gradientTolerance;
  d.isometric_max_iterations = core.isometric.maxIterations;
  d.isometric_exponent = core.isometric.exponent;
  d.component_gap = core.componentGap;
  const flatten::OrientOptions orient;
  d.up_axis = int32_t(orient.up);  // UNFURL_UP_* are flatten::UpAxis in order
  d.flip = int32_t(orient.flip);   // UNFURL_FLIP_* are flatten::ImageFlip in order
  d.flip_normals = orient.flipNormals ? 1 : 0;
  d.look_along_normals = orient.lookAlongNormal ? 1 : 0;
  return initOptions(options, struct_size, d, "unfurl_flatten_options_init");
}

unfurl_status_t unfurl_flatten(const unfurl_mesh_t* mesh, const unfurl_flatten_options_t* options,
                               unfurl_uvmap_t** out) {
  constexpr const char* fn = "unfurl_flatten";
  return entry(contextOf(mesh), [&] {
    notNull(out, fn, "out");
    *out = nullptr;
    const unfurl_mesh& m = handle(mesh, fn, "mesh");
    unfurl_flatten_options_t d{};
    unfurl_flatten_options_init(&d, sizeof d);
    const unfurl_flatten_options_t o = readOptions(options, d, fn, "options");
    flatten::FlattenOptions f;
    f.method = methodOf(o.method, fn);
    f.fallbackToLscm = flag(o.fallback_to_lscm, fn, "fallback_to_lscm");
    f.orientConsistently = flag(o.orient_consistently, fn, "orient_consistently");
    f.fillHoles = flag(o.fill_holes, fn, "fill_holes");
    f.normalize.up = {o.up[0], o.up[1], o.up[2]};
    f.normalize.alignMainAxis = flag(o.align_main_axis, fn, "align_main_axis");
    f.abf.maxIterations = o.abf_max_iterations;
    f.abf.gradientTolerance = o.abf_gradient_tolerance;
    f.isometric.maxIterations = o.isometric_max_iterations;
    f.isometric.exponent = o.isometric_exponent;
    f.componentGap = o.component_gap;
    flatten::OrientOptions orient;
    if (o.up_axis < UNFURL_UP_NONE || o.up_axis > UNFURL_UP_NEG_Z) {
      throw ArgumentError(std::string(fn) + ": up_axis " + std::to_string(o.up_axis) + " is not one of UNFURL_UP_*");
    }
    if (o.flip < UNFURL_FLIP_NONE || o.flip > UNFURL_FLIP_VERTICAL) {
      throw ArgumentError(std::string(fn) + ": flip " + std::to_string(o.flip) + " is not one of UNFURL_FLIP_*");
    }
    orient.up = flatten::UpAxis(o.up_axis);
    orient.flip = flatten::ImageFlip(o.flip);
    orient.flipNormals = flag(o.flip_normals, fn, "flip_normals");
    orient.lookAlongNormal = flag(o.look_along_normals, fn, "look_along_normals");
    f.progress = progressOf(m.ctx->callbacks());
    flatten::FlattenResult r;
    m.ctx->run([&] { r = flatten::flatten(*m.mesh, f); });
    // The oriented map needs its own mesh: orientUvMap reverses the faces of a mirrored map and
    // gives a mesh without normals the ones it is sampled along.
    auto flattened = std::make_shared<segment::Mesh>(*m.mesh);
    if (!r.orientedFaces.empty()) flattened->faces = r.orientedFaces;
    flatten::OrientResult orientation;
    m.ctx->run([&] { orientation = flatten::orientUvMap(*flattened, r.map, orient); });
    auto h = std::make_unique<unfurl_uvmap>(m.ctx, std::move(flattened));
    h->map = std::move(r.map);
    FlattenRecord& rec = h->record;
    rec.method = methodCode(r.method);
    rec.usedMethod = methodCode(r.usedMethod);
    rec.fellBack = r.fellBack;
    rec.converged = r.converged;
    rec.iterations = r.iterations;
    rec.components = r.components;
    rec.reorientedFaces = r.reorientedFaces;
    rec.gradientNorm = r.gradientNorm;
    rec.energy = r.energy;
    rec.seconds = r.seconds;
    rec.fallbackReason = r.fallbackReason;
    rec.orient = orient;
    rec.orientation = orientation;
    rec.oriented = true;
    for (const std::string& note : r.notes) logMessage(*m.ctx, UNFURL_LOG_INFO, std::string(fn) + ": " + note);
    if (r.fellBack)
      logMessage(*m.ctx, UNFURL_LOG_WARNING,
                 std::string(fn) + ": fell back to " + flatten::methodName(r.usedMethod) + ": " + r.fallbackReason);
    giveOut(out, std::move(h));
  });
}

unfurl_status_t unfurl_uvmap_create(const unfurl_mesh_t* mesh, const double* uvs, unfurl_uvmap_t** out) {
  constexpr const char* fn = "unfurl_uvmap_create";
  return entry(contextOf(mesh), [&] {
    notNull(out, fn, "out");
    *out = nullptr;
    const unfurl_mesh& m = handle(mesh, fn, "mesh");
    const std::size_t n = m.mesh->vertexCount();
    if (n > 0) notNull(uvs, fn, "uvs");
    auto h = std::make_unique<unfurl_uvmap>(m.ctx, m.mesh);
    h->map.uv.resize(n);
    Box3d box;
    for (std::size_t v = 0; v < n; ++v) {
      const Vec2d uv{uvs[2 * v], uvs[2 * v + 1]};
      if (!std::isfinite(uv.x) || !std::isfinite(uv.y)) {
        throw InvalidInputError(std::string(fn) + ": uv of vertex " + std::to_string(v) + " is not finite");
      }
      h->map.uv[v] = uv;
      box.add({uv.x, uv.y, 0.0});
    }
    if (box.empty() || !(box.max.x > box.min.x) || !(box.max.y > box.min.y)) {
      throw InvalidInputError(std::string(fn) + ": the uvs' bounding box has zero area");
    }
    h->map.min = {box.min.x, box.min.y};
    h->map.max = {box.max.x, box.max.y};
    giveOut(out, std::move(h));
  });
}

void unfurl_uvmap_retain(unfurl_uvmap_t* uvmap) {
  if (uvmap != nullptr && uvmap->kind == Kind::UvMap) retainObject(uvmap);
}
void unfurl_uvmap_release(unfurl_uvmap_t* uvmap) {
  if (uvmap != nullptr && uvmap->kind == Kind::UvMap) releaseObject(uvmap);
}

unfurl_status_t unfurl_uvmap_get_info(const unfurl_uvmap_t* uvmap, unfurl_flatten_info_t* info) {
  constexpr const char* fn = "unfurl_uvmap_get_info";
  return entry(contextOf(uvmap), [&] {
    const unfurl_uvmap& u = handle(uvmap, fn, "uvmap");
    const FlattenRecord& rec = u.record;
    unfurl_flatten_info_t r{};
    r.method = rec.method;
    r.used_method = rec.usedMethod;
    r.fell_back = rec.fellBack ? 1 : 0;
    r.converged = rec.converged ? 1 : 0;
    r.iterations = rec.iterations;
    r.components = rec.components;
    r.reoriented_faces = rec.reorientedFaces;
    r.gradient_norm = rec.gradientNorm;
    r.energy = rec.energy;
    r.seconds = rec.seconds;
    r.scale = u.map.scale;
    r.rotation = u.map.rotation;
    r.uv_min[0] = u.map.min.x, r.uv_min[1] = u.map.min.y;
    r.uv_max[0] = u.map.max.x, r.uv_max[1] = u.map.max.y;
    r.fallback_reason = rec.fallbackReason.c_str();
    r.up_applied = rec.orientation.upApplied ? 1 : 0;
    r.mirrored = rec.orientation.mirrored ? 1 : 0;
    r.orientation_rotation = rec.orientation.rotation;
    writeResult(info, r, fn, "info");
  });
}

unfurl_status_t unfurl_uvmap_get_uvs(const unfurl_uvmap_t* uvmap, const double** uvs, size_t* count) {
  constexpr const char* fn = "unfurl_uvmap_get_uvs";
  return entry(contextOf(uvmap), [&] {
    const unfurl_uvmap& u = handle(uvmap, fn, "uvmap");
    notNull(uvs, fn, "uvs");
    notNull(count, fn, "count");
    *uvs = u.map.uv.empty() ? nullptr : &u.map.uv.front().x;
    *count = u.map.uv.size();
  });
}

unfurl_status_t unfurl_uvmap_get_mesh(const unfurl_uvmap_t* uvmap, unfurl_mesh_t** mesh) {
  constexpr const char* fn = "unfurl_uvmap_get_mesh";
  return entry(contextOf(uvmap), [&] {
    notNull(mesh, fn, "mesh");
    *mesh = nullptr;
    const unfurl_uvmap& u = handle(uvmap, fn, "uvmap");
    giveOut(mesh, newMesh(u.ctx.get(), u.mesh));
  });
}

unfurl_status_t unfurl_uvmap_save(const unfurl_uvmap_t* uvmap, const char* path) {
  constexpr const char* fn = "unfurl_uvmap_save";
  return entry(contextOf(uvmap), [&] {
    const unfurl_uvmap& u = handle(uvmap, fn, "uvmap");
    notNull(path, fn, "path");
    nlohmann::ordered_json j;
    const FlattenRecord& rec = u.record;
    if (rec.method >= 0) {
      j["method"] = unfurl_flatten_method_string(rec.method);
      j["used_method"] = unfurl_flatten_method_string(rec.usedMethod);
      j["converged"] = rec.converged;
      j["iterations"] = rec.iterations;
      j["fallback_reason"] =
          rec.fallbackReason.empty() ? nlohmann::ordered_json(nullptr) : nlohmann::ordered_json(rec.fallbackReason);
      j["seconds"] = rec.seconds;
    }
    if (rec.oriented) {  // the keys of the CLI's sidecar "orientation" block
      j["orientation"] = {{"up", flatten::upAxisName(rec.orient.up)}, {"flip", flatten::imageFlipName(rec.orient.flip)},
                          {"flip_normals", rec.orient.flipNormals},   {"look_along_normal", rec.orient.lookAlongNormal},
                          {"up_applied", rec.orientation.upApplied},  {"rotation", rec.orientation.rotation},
                          {"mirrored", rec.orientation.mirrored}};
    }
    j["written_by"] = "unfurl C API";
    flatten::writeUvObj(std::filesystem::u8path(path), *u.mesh, u.map, {}, j.dump());
  });
}

unfurl_status_t unfurl_uvmap_compute_metrics(const unfurl_uvmap_t* uvmap, unfurl_metrics_t* metrics) {
  constexpr const char* fn = "unfurl_uvmap_compute_metrics";
  return entry(contextOf(uvmap), [&] {
    const unfurl_uvmap& u = handle(uvmap, fn, "uvmap");
    notNull(metrics, fn, "metrics");
    const flatten::DistortionMetrics* m = nullptr;
    u.ctx->run([&] { m = &u.metrics(); });
    unfurl_metrics_t r{};
    r.scale = m->scale;
    r.l2 = m->l2;
    r.linf = m->linf;
    r.f_deg = m->fDeg;
    r.f_abf = m->fAbf;
    r.e = m->e;
    r.flips = m->flips;
    r.degenerate = m->degenerate;
    r.angle_error_mean_deg = m->angleErrorMeanDeg;
    r.angle_error_max_deg = m->angleErrorMaxDeg;
    r.area_ratio_p1 = m->areaRatioP1;
    r.area_ratio_p50 = m->areaRatioP50;
    r.area_ratio_p99 = m->areaRatioP99;
    writeResult(metrics, r, fn, "metrics");
  });
}

unfurl_status_t unfurl_uvmap_get_face_metric(const unfurl_uvmap_t* uvmap, int32_t which, double* buffer,
                                             size_t capacity, size_t* count) {
  constexpr const char* fn = "unfurl_uvmap_get_face_metric";
  return entry(contextOf(uvmap), [&] {
    const unfurl_uvmap& u = handle(uvmap, fn, "uvmap");
    notNull(count, fn, "count");
    if (which < UNFURL_FACE_L2 || which > UNFURL_FACE_AREA_RATIO) {
      badEnum(fn, "which", which, "UNFURL_FACE_L2 .. UNFURL_FACE_AREA_RATIO");
    }
    const flatten::DistortionMetrics* m = nullptr;
    u.ctx->run([&] { m = &u.metrics(); });
    const std::vector<double>& values = faceMetric(*m, which, fn);
    *count = values.size();
    if (buffer == nullptr) return;
    if (capacity < values.size()) {
      throw BufferTooSmallError(std::string(fn) + ": the buffer holds " + std::to_string(capacity) + " doubles, " +
                                std::to_string(values.size()) + " faces need as many");
    }
    std::copy(values.begin(), values.end(), buffer);
  });
}

}  // extern "C"
