// unfurl info FILE: diagnostics of a segment mesh.

#include "cli.hpp"
#include "unfurl/segment/diagnostics.hpp"
#include "unfurl/segment/io.hpp"

namespace unfurl::cli {

Json diagnosticsJson(const segment::MeshDiagnostics& d) {
  Json j;
  j["vertices"] = d.vertices;
  j["faces"] = d.faces;
  j["components"] = d.components;
  j["boundary_loops"] = d.boundaryLoops;
  j["boundary_loop_lengths"] = d.boundaryLoopLengths;
  j["euler_characteristic"] = d.eulerCharacteristic;
  j["genus"] = d.genus;
  j["non_manifold_edges"] = d.nonManifoldEdges;
  j["non_manifold_vertices"] = d.nonManifoldVertices;
  j["inconsistent_edges"] = d.inconsistentEdges;
  j["degenerate_faces"] = d.degenerateFaces;
  j["duplicate_faces"] = d.duplicateFaces;
  j["unreferenced_vertices"] = d.unreferencedVertices;
  j["nonfinite_vertices"] = d.nonfiniteVertices;
  j["area"] = d.area;
  if (d.bbox.empty()) {
    j["bbox"] = nullptr;
  } else {
    j["bbox"] = {{d.bbox.min.x, d.bbox.min.y, d.bbox.min.z}, {d.bbox.max.x, d.bbox.max.y, d.bbox.max.z}};
  }
  j["verdict"] = segment::verdictName(d.verdict);
  // Additional keys (the contract allows adding, never renaming).
  j["orientable"] = d.orientable;
  j["edges"] = d.edges;
  j["boundary_edges"] = d.boundaryEdges;
  j["stored_vertices"] = d.storedVertices;
  j["mean_edge_length"] = d.meanEdgeLength;
  return j;
}

int runInfo(const std::vector<std::string>& arguments) {
  Args args("info", "FILE [--json]", {});
  if (!args.parse(arguments, 1, 1)) return kExitOk;
  const Output out{args.json(), args.quiet()};
  const std::filesystem::path path = args.positional()[0];
  ProgressBar bar(!args.quiet());
  segment::ReadOptions options;
  options.progress = bar.progress();
  const segment::ReadResult read = segment::readMesh(path, options);
  bar.finish();
  for (const auto& w : read.warnings) out.warn(path.string() + ": " + w);
  const segment::MeshDiagnostics d = segment::diagnose(read.mesh);
  if (args.json()) {
    Json j;
    j["kind"] = "mesh";
    j["path"] = path.string();
    j["format"] = segment::formatName(read.format);
    const Json diagnostics = diagnosticsJson(d);
    for (const auto& [key, value] : diagnostics.items()) j[key] = value;
    j["source_faces"] = read.sourceFaces;
    j["has_normals"] = read.mesh.hasNormals();
    j["has_uvs"] = read.mesh.hasUvs();
    j["warnings"] = read.warnings;
    printJson(j);
  } else {
    std::string title = path.string() + " (" + segment::formatName(read.format) + ")";
    if (read.sourceFaces != read.mesh.faceCount()) {
      title += ": " + std::to_string(read.sourceFaces) + " polygons in the file, fan-triangulated";
    }
    out.say(title);
    out.say(segment::describe(d));
  }
  return kExitOk;
}

}  // namespace unfurl::cli
