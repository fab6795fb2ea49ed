// C API: meshes (load, create from arrays, save, arrays, diagnostics, cleanup, normals).

#include <limits>

#include "capi_handles.hpp"
#include "unfurl/core/error.hpp"
#include "unfurl/segment/cleanup.hpp"
#include "unfurl/segment/diagnostics.hpp"
#include "unfurl/segment/io.hpp"
#include "unfurl/segment/normals.hpp"

using namespace unfurl;
using namespace unfurl::capi;

// The arrays are handed out as plain doubles / uint32: the value types must be exactly that.
static_assert(sizeof(Vec3d) == 3 * sizeof(double) && sizeof(Vec2d) == 2 * sizeof(double));
static_assert(sizeof(segment::Face) == 3 * sizeof(std::uint32_t));

namespace unfurl::capi {

std::unique_ptr<unfurl_mesh> newMesh(const unfurl_context* ctx, MeshPtr mesh) {
  return std::make_unique<unfurl_mesh>(ContextRef(const_cast<unfurl_context*>(ctx)), std::move(mesh));
}

}  // namespace unfurl::capi

namespace {

segment::MeshFormat formatOf(std::int32_t value, const char* function) {
  switch (value) {
    case UNFURL_MESH_FORMAT_AUTO: return segment::MeshFormat::Auto;
    case UNFURL_MESH_FORMAT_OBJ: return segment::MeshFormat::Obj;
    case UNFURL_MESH_FORMAT_PLY: return segment::MeshFormat::Ply;
    case UNFURL_MESH_FORMAT_OFF: return segment::MeshFormat::Off;
    case UNFURL_MESH_FORMAT_STL: return segment::MeshFormat::Stl;
    case UNFURL_MESH_FORMAT_TIFXYZ: return segment::MeshFormat::Tifxyz;
    default: break;
  }
  badEnum(function, "format", value, "UNFURL_MESH_FORMAT_AUTO .. UNFURL_MESH_FORMAT_TIFXYZ");
}

std::int32_t verdictCode(segment::Verdict verdict) {
  switch (verdict) {
    case segment::Verdict::Empty: return UNFURL_VERDICT_EMPTY;
    case segment::Verdict::Disk: return UNFURL_VERDICT_DISK;
    case segment::Verdict::DiskWithHoles: return UNFURL_VERDICT_DISK_WITH_HOLES;
    case segment::Verdict::Closed: return UNFURL_VERDICT_CLOSED;
    case segment::Verdict::HigherGenus: return UNFURL_VERDICT_HIGHER_GENUS;
    case segment::Verdict::SeveralComponents: return UNFURL_VERDICT_SEVERAL_COMPONENTS;
    case segment::Verdict::NonManifold: return UNFURL_VERDICT_NON_MANIFOLD;
  }
  return -1;
}

// Returns a borrowed array pointer (NULL for an empty array).
template <typename T, typename Out>
const Out* borrowed(const std::vector<T>& values) {
  return values.empty() ? nullptr : reinterpret_cast<const Out*>(values.data());
}

}  // namespace

extern "C" {

unfurl_status_t unfurl_mesh_load_options_init(unfurl_mesh_load_options_t* options, size_t struct_size) {
  unfurl_mesh_load_options_t d{};
  d.format = UNFURL_MESH_FORMAT_AUTO;
  d.tifxyz_check_scale = 0;
  d.stl_weld_tolerance = 0.0;
  d.tifxyz_scale_tolerance = 2.0;
  return initOptions(options, struct_size, d, "unfurl_mesh_load_options_init");
}

unfurl_status_t unfurl_mesh_load(unfurl_context_t* ctx, const char* path, const unfurl_mesh_load_options_t* options,
                                 unfurl_mesh_t** out) {
  constexpr const char* fn = "unfurl_mesh_load";
  return entry(liveContext(ctx), [&] {
    notNull(out, fn, "out");
    *out = nullptr;
    const unfurl_context& c = handle<unfurl_context>(ctx, fn, "ctx");
    notNull(path, fn, "path");
    unfurl_mesh_load_options_t d{};
    unfurl_mesh_load_options_init(&d, sizeof d);
    const unfurl_mesh_load_options_t o = readOptions(options, d, fn, "options");
    segment::ReadOptions read;
    read.format = formatOf(o.format, fn);
    read.tifxyzCheckScale = flag(o.tifxyz_check_scale, fn, "tifxyz_check_scale");
    read.stlWeldTolerance = o.stl_weld_tolerance;
    read.tifxyzScaleTolerance = o.tifxyz_scale_tolerance;
    read.progress = progressOf(c.callbacks());
    const std::filesystem::path file = std::filesystem::u8path(path);
    segment::ReadResult r;
    c.run([&] { r = segment::readMesh(file, read); });
    for (const std::string& w : r.warnings) logMessage(c, UNFURL_LOG_WARNING, file.string() + ": " + w);
    giveOut(out, newMesh(ctx, std::make_shared<const segment::Mesh>(std::move(r.mesh))));
  });
}

unfurl_status_t unfurl_mesh_create(unfurl_context_t* ctx, size_t vertex_count, const double* positions,
                                   size_t face_count, const uint32_t* faces, const double* uvs, unfurl_mesh_t** out) {
  constexpr const char* fn = "unfurl_mesh_create";
  return entry(liveContext(ctx), [&] {
    notNull(out, fn, "out");
    *out = nullptr;
    handle<unfurl_context>(ctx, fn, "ctx");
    if (vertex_count > 0) notNull(positions, fn, "positions");
    if (face_count > 0) notNull(faces, fn, "faces");
    if (vertex_count > std::numeric_limits<std::uint32_t>::max()) {
      throw ArgumentError(std::string(fn) + ": " + std::to_string(vertex_count) +
                          " vertices, more than uint32 face indices can address");
    }
    if (face_count > std::numeric_limits<std::uint32_t>::max()) {
      throw ArgumentError(std::string(fn) + ": " + std::to_string(face_count) + " faces is beyond the limit");
    }
    auto mesh = std::make_shared<segment::Mesh>();
    mesh->positions.resize(vertex_count);
    for (std::size_t v = 0; v < vertex_count; ++v) {
      mesh->positions[v] = {positions[3 * v], positions[3 * v + 1], positions[3 * v + 2]};
    }
    mesh->faces.resize(face_count);
    for (std::size_t f = 0; f < face_count; ++f) mesh->faces[f] = {faces[3 * f], faces[3 * f + 1], faces[3 * f + 2]};
    if (uvs != nullptr) {
      mesh->uvs.resize(vertex_count);
      for (std::size_t v = 0; v < vertex_count; ++v) mesh->uvs[v] = {uvs[2 * v], uvs[2 * v + 1]};
    }
    mesh->validate("unfurl_mesh_create");
    giveOut(out, newMesh(ctx, std::move(mesh)));
  });
}

void unfurl_mesh_retain(unfurl_mesh_t* mesh) {
  if (mesh != nullptr && mesh->kind == Kind::Mesh) retainObject(mesh);
}
void unfurl_mesh_release(unfurl_mesh_t* mesh) {
  if (mesh != nullptr && mesh->kind == Kind::Mesh) releaseObject(mesh);
}

unfurl_status_t unfurl_mesh_save(const unfurl_mesh_t* mesh, const char* path) {
  constexpr const char* fn = "unfurl_mesh_save";
  return entry(contextOf(mesh), [&] {
    const unfurl_mesh& m = handle(mesh, fn, "mesh");
    notNull(path, fn, "path");
    segment::writeMesh(std::filesystem::u8path(path), *m.mesh);
  });
}

unfurl_status_t unfurl_mesh_get_counts(const unfurl_mesh_t* mesh, size_t* vertices, size_t* faces) {
  return entry(contextOf(mesh), [&] {
    const unfurl_mesh& m = handle(mesh, "unfurl_mesh_get_counts", "mesh");
    if (vertices != nullptr) *vertices = m.mesh->vertexCount();
    if (faces != nullptr) *faces = m.mesh->faceCount();
  });
}

unfurl_status_t unfurl_mesh_get_positions(const unfurl_mesh_t* mesh, const double** positions) {
  constexpr const char* fn = "unfurl_mesh_get_positions";
  return entry(contextOf(mesh), [&] {
    const unfurl_mesh& m = handle(mesh, fn, "mesh");
    *notNull(positions, fn, "positions") = borrowed<Vec3d, double>(m.mesh->positions);
  });
}

unfurl_status_t unfurl_mesh_get_faces(const unfurl_mesh_t* mesh, const uint32_t** faces) {
  constexpr const char* fn = "unfurl_mesh_get_faces";
  return entry(contextOf(mesh), [&] {
    const unfurl_mesh& m = handle(mesh, fn, "mesh");
    *notNull(faces, fn, "faces") = borrowed<segment::Face, std::uint32_t>(m.mesh->faces);
  });
}

unfurl_status_t unfurl_mesh_get_normals(const unfurl_mesh_t* mesh, const double** normals) {
  constexpr const char* fn = "unfurl_mesh_get_normals";
  return entry(contextOf(mesh), [&] {
    const unfurl_mesh& m = handle(mesh, fn, "mesh");
    *notNull(normals, fn, "normals") = borrowed<Vec3d, double>(m.mesh->normals);
  });
}

unfurl_status_t unfurl_mesh_get_uvs(const unfurl_mesh_t* mesh, const double** uvs) {
  constexpr const char* fn = "unfurl_mesh_get_uvs";
  return entry(contextOf(mesh), [&] {
    const unfurl_mesh& m = handle(mesh, fn, "mesh");
    *notNull(uvs, fn, "uvs") = borrowed<Vec2d, double>(m.mesh->uvs);
  });
}

const char* unfurl_verdict_string(int32_t verdict) {
  switch (verdict) {
    case UNFURL_VERDICT_EMPTY: return segment::verdictName(segment::Verdict::Empty);
    case UNFURL_VERDICT_DISK: return segment::verdictName(segment::Verdict::Disk);
    case UNFURL_VERDICT_DISK_WITH_HOLES: return segment::verdictName(segment::Verdict::DiskWithHoles);
    case UNFURL_VERDICT_CLOSED: return segment::verdictName(segment::Verdict::Closed);
    case UNFURL_VERDICT_HIGHER_GENUS: return segment::verdictName(segment::Verdict::HigherGenus);
    case UNFURL_VERDICT_SEVERAL_COMPONENTS: return segment::verdictName(segment::Verdict::SeveralComponents);
    case UNFURL_VERDICT_NON_MANIFOLD: return segment::verdictName(segment::Verdict::NonManifold);
    default: break;
  }
  return "unknown";
}

unfurl_status_t unfurl_mesh_diagnose(const unfurl_mesh_t* mesh, unfurl_mesh_diagnostics_t* diagnostics) {
  constexpr const char* fn = "unfurl_mesh_diagnose";
  return entry(contextOf(mesh), [&] {
    const unfurl_mesh& m = handle(mesh, fn, "mesh");
    notNull(diagnostics, fn, "diagnostics");
    const segment::MeshDiagnostics d = segment::diagnose(*m.mesh);
    unfurl_mesh_diagnostics_t r{};
    r.vertices = d.vertices;
    r.stored_vertices = d.storedVertices;
    r.faces = d.faces;
    r.edges = d.edges;
    r.components = d.components;
    r.boundary_loops = d.boundaryLoops;
    r.longest_boundary_loop = d.boundaryLoopLengths.empty() ? 0 : d.boundaryLoopLengths.front();
    r.euler_characteristic = d.eulerCharacteristic;
    r.genus = d.genus;
    r.non_manifold_edges = d.nonManifoldEdges;
    r.non_manifold_vertices = d.nonManifoldVertices;
    r.inconsistent_edges = d.inconsistentEdges;
    r.boundary_edges = d.boundaryEdges;
    r.degenerate_faces = d.degenerateFaces;
    r.duplicate_faces = d.duplicateFaces;
    r.unreferenced_vertices = d.unreferencedVertices;
    r.nonfinite_vertices = d.nonfiniteVertices;
    if (!d.bbox.empty()) {
      const Vec3d lo = d.bbox.min, hi = d.bbox.max;
      r.bbox_min[0] = lo.x, r.bbox_min[1] = lo.y, r.bbox_min[2] = lo.z;
      r.bbox_max[0] = hi.x, r.bbox_max[1] = hi.y, r.bbox_max[2] = hi.z;
    }
    r.area = d.area;
    r.mean_edge_length = d.meanEdgeLength;
    r.orientable = d.orientable ? 1 : 0;
    r.verdict = verdictCode(d.verdict);
    writeResult(diagnostics, r, fn, "diagnostics");
  });
}

unfurl_status_t unfurl_cleanup_options_init(unfurl_cleanup_options_t* options, size_t struct_size) {
  unfurl_cleanup_options_t d{};
  d.weld_tolerance = 0.0;
  d.weld_vertices = 1;
  d.drop_degenerate_faces = 1;
  d.drop_duplicate_faces = 1;
  d.orient_consistently = 1;
  d.keep_largest_component = 0;
  d.drop_unreferenced_vertices = 1;
  return initOptions(options, struct_size, d, "unfurl_cleanup_options_init");
}

unfurl_status_t unfurl_mesh_clean(const unfurl_mesh_t* mesh, const unfurl_cleanup_options_t* options,
                                  unfurl_cleanup_report_t* report, unfurl_mesh_t** out) {
  constexpr const char* fn = "unfurl_mesh_clean";
  return entry(contextOf(mesh), [&] {
    notNull(out, fn, "out");
    *out = nullptr;
    const unfurl_mesh& m = handle(mesh, fn, "mesh");
    unfurl_cleanup_options_t d{};
    unfurl_cleanup_options_init(&d, sizeof d);
    const unfurl_cleanup_options_t o = readOptions(options, d, fn, "options");
    segment::CleanupOptions clean;
    clean.weldVertices = flag(o.weld_vertices, fn, "weld_vertices");
    clean.weldTolerance = o.weld_tolerance;
    clean.dropDegenerateFaces = flag(o.drop_degenerate_faces, fn, "drop_degenerate_faces");
    clean.dropDuplicateFaces = flag(o.drop_duplicate_faces, fn, "drop_duplicate_faces");
    clean.orientConsistently = flag(o.orient_consistently, fn, "orient_consistently");
    clean.keepLargestComponent = flag(o.keep_largest_component, fn, "keep_largest_component");
    clean.dropUnreferencedVertices = flag(o.drop_unreferenced_vertices, fn, "drop_unreferenced_vertices");
    clean.progress = progressOf(m.ctx->callbacks());
    auto copy = std::make_shared<segment::Mesh>(*m.mesh);
    segment::CleanupReport r;
    m.ctx->run([&] { r = segment::cleanup(*copy, clean); });
    if (report != nullptr) {
      unfurl_cleanup_report_t c{};
      c.welded_vertices = r.weldedVertices;
      c.dropped_degenerate_faces = r.droppedDegenerateFaces;
      c.dropped_duplicate_faces = r.droppedDuplicateFaces;
      c.flipped_faces = r.flippedFaces;
      c.non_orientable_components = r.nonOrientableComponents;
      c.dropped_components = r.droppedComponents;
      c.dropped_component_faces = r.droppedComponentFaces;
      c.dropped_unreferenced_vertices = r.droppedUnreferencedVertices;
      writeResult(report, c, fn, "report");
    }
    giveOut(out, newMesh(m.ctx.get(), std::move(copy)));
  });
}

unfurl_status_t unfurl_normal_options_init(unfurl_normal_options_t* options, size_t struct_size) {
  unfurl_normal_options_t d{};
  d.smoothing_radius = 0.0;
  d.weighting = UNFURL_NORMALS_ANGLE;
  d.orient_consistently = 1;
  return initOptions(options, struct_size, d, "unfurl_normal_options_init");
}

unfurl_status_t unfurl_mesh_compute_normals(const unfurl_mesh_t* mesh, const unfurl_normal_options_t* options,
                                            unfurl_mesh_t** out) {
  constexpr const char* fn = "unfurl_mesh_compute_normals";
  return entry(contextOf(mesh), [&] {
    notNull(out, fn, "out");
    *out = nullptr;
    const unfurl_mesh& m = handle(mesh, fn, "mesh");
    unfurl_normal_options_t d{};
    unfurl_normal_options_init(&d, sizeof d);
    const unfurl_normal_options_t o = readOptions(options, d, fn, "options");
    segment::NormalOptions normals;
    if (o.weighting == UNFURL_NORMALS_AREA) {
      normals.weighting = segment::NormalWeighting::Area;
    } else if (o.weighting == UNFURL_NORMALS_ANGLE) {
      normals.weighting = segment::NormalWeighting::Angle;
    } else {
      badEnum(fn, "weighting", o.weighting, "UNFURL_NORMALS_AREA, UNFURL_NORMALS_ANGLE");
    }
    normals.orientConsistently = flag(o.orient_consistently, fn, "orient_consistently");
    normals.smoothingRadius = o.smoothing_radius;
    normals.progress = progressOf(m.ctx->callbacks());
    auto copy = std::make_shared<segment::Mesh>(*m.mesh);
    m.ctx->run([&] { segment::computeVertexNormals(*copy, normals); });
    giveOut(out, newMesh(m.ctx.get(), std::move(copy)));
  });
}

}  // extern "C"
