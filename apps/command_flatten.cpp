// unfurl flatten MESH --method abf|abfpp|lscm|mm|isometric -o OUT.obj: one flattening, measured.

#include <cstdio>
#include <filesystem>

#include "cli.hpp"
#include "metrics_report.hpp"
#include "render_args.hpp"
#include "unfurl/core/stream_reader.hpp"
#include "unfurl/flatten/error_images.hpp"
#include "unfurl/flatten/flatten.hpp"
#include "unfurl/flatten/metrics.hpp"
#include "unfurl/flatten/metrics_json.hpp"
#include "unfurl/segment/io.hpp"

namespace unfurl::cli {
namespace {

// Every change of --repair, with input indices.
Json repairJson(const segment::RepairResult& r) {
  Json cuts = Json::array();
  for (const auto& c : r.cuts) {
    cuts.push_back({{"reason", segment::cutReasonName(c.reason)},
                    {"genus", c.genus},
                    {"edges", c.edges.size()},
                    {"length", c.length},
                    {"vertex_pairs", c.edges}});
  }
  Json splits = Json::array();
  for (const auto& s : r.splitVertices) splits.push_back({{"vertex", s.vertex}, {"copies", s.copies}});
  return {{"changed", r.changed()},
          {"dropped_degenerate_faces", r.droppedDegenerateFaces},
          {"dropped_duplicate_faces", r.droppedDuplicateFaces},
          {"non_manifold_edges", r.nonManifoldEdges},
          {"dropped_non_manifold_faces", r.droppedNonManifoldFaces},
          {"split_vertices", splits},
          {"flipped_faces", r.flippedFaces.size()},
          {"cuts", cuts},
          {"added_vertices", r.addedVertices},
          {"charts", r.components},
          {"vertices", r.mesh.vertexCount()},
          {"faces", r.mesh.faceCount()}};
}

}  // namespace

int runFlatten(const std::vector<std::string>& arguments) {
  std::vector<OptionSpec> specs = {
      {"method", 'm', "NAME",
       "abf, abfpp (default), lscm, mm (mass-spring) or isometric (Tutte/LSCM start, then SLIM, finished "
       "by projected Newton steps)"},
      {"max-iterations", 0, "N", "ABF/ABF++ Newton iterations at most (default 30)"},
      {"gradient-tolerance", 0, "T", "ABF/ABF++ stop when the gradient norm is below T (default 1e-10)"},
      {"uniform-weights", 0, "", "ABF/ABF++ energy weights 1 instead of the optimal-angle weights"},
      {"pins", 0, "A,B|NAME",
       "LSCM pins: two vertices (0-based) or a choice: best (default: every candidate pair and spectral, the "
       "lowest L2 kept), farthest-3d, geodesic, arc-halfway, arc-halfway-other, count-halfway, rotated, or "
       "spectral (no pins: spectral conformal map, Mullen et al. 2008)"},
      {"no-fallback", 0, "", "fail instead of falling back to LSCM when ABF/ABF++ does not converge"},
      {"no-align", 0, "", "keep the solver's rotation (default: main axis horizontal)"},
      {"repair", 0, "",
       "repair non-manifold, non-orientable, closed or higher-genus input instead of refusing it (splits, "
       "drops and cuts are reported; the output is the repaired mesh)"},
      {"images", 0, "DIR", "write the error images (L2 stretch, area error, angle error) into DIR"},
      {"blas-threads", 0, "N",
       "threads of the BLAS behind the sparse factorizations (OpenBLAS, MKL, BLIS; default 0: automatic). Not "
       "tied to --threads; other counts change the map by rounding only"}};
  specs.insert(specs.end(), kOrientOptions.begin(), kOrientOptions.end());
  Args args("flatten", "MESH --method abf|abfpp|lscm|mm|isometric [options] -o OUT.obj", specs);
  if (!args.parse(arguments, 1, 1)) return kExitOk;
  const Output out{args.json(), args.quiet()};
  const std::filesystem::path input = args.positional()[0];
  flatten::FlattenOptions options;
  try {
    options.method = flatten::methodFromName(args.value("method", "abfpp"));
  } catch (const InvalidInputError& e) {
    throw UsageError(e.what());
  }
  options.abf.maxIterations = int(args.integer("max-iterations", options.abf.maxIterations));
  options.abf.gradientTolerance = args.number("gradient-tolerance", options.abf.gradientTolerance);
  options.abf.optimalAngleWeights = !args.has("uniform-weights");
  options.fallbackToLscm = !args.has("no-fallback");
  options.normalize.alignMainAxis = !args.has("no-align");
  options.repair = args.has("repair");
  const long long blasThreads = args.integer("blas-threads", 0);
  if (blasThreads < 0 || blasThreads > 4096) throw UsageError("--blas-threads must be in [0, 4096] (0: automatic)");
  options.blasThreads = int(blasThreads);
  if (args.has("pins")) {
    const std::string pins = args.value("pins");
    const auto comma = pins.find(',');
    if (comma == std::string::npos) {
      try {
        options.lscm.pinChoice = flatten::lscmPinsFromName(pins);
      } catch (const InvalidInputError& e) {
        throw UsageError(std::string("--pins needs two vertex indices 'A,B' or a choice: ") + e.what());
      }
    } else {
      std::uint64_t a = 0, b = 0;
      if (!parseNumber(pins.substr(0, comma), a) || !parseNumber(pins.substr(comma + 1), b) || a > 0xffffffffu ||
          b > 0xffffffffu) {
        throw UsageError("--pins needs two vertex indices 'A,B' or a choice name");
      }
      options.lscm.pins = std::array<std::uint32_t, 2>{std::uint32_t(a), std::uint32_t(b)};
    }
  }
  std::filesystem::path output = args.value("output");
  if (output.empty()) output = input.stem().string() + "_" + flatten::methodName(options.method) + ".obj";

  const double start = nowSeconds();
  ProgressBar bar(!args.quiet());
  options.progress = bar.progress();
  segment::ReadOptions readOptions;
  readOptions.progress = options.progress.sub(0.0, 0.05);
  segment::ReadResult read = segment::readMesh(input, readOptions);
  for (const auto& w : read.warnings) out.warn(input.string() + ": " + w);
  options.progress = bar.progress().sub(0.05, 1.0);
  flatten::FlattenResult result;
  try {
    result = flatten::flatten(read.mesh, options);
  } catch (const Error& e) {
    throw Error(e.status(), input.string() + ": " + e.what());
  }
  bar.finish();
  const double seconds = nowSeconds() - start;
  if (result.repaired) read.mesh = result.repair.mesh;                        // write and measure as flattened
  if (!result.orientedFaces.empty()) read.mesh.faces = result.orientedFaces;  // write and measure as flattened
  const Json orientation = applyOrientation(args, false, read.mesh, result.map, out);
  const flatten::DistortionMetrics m = flatten::computeMetrics(read.mesh, result.map.uv);

  Json j;
  j["method"] = flatten::methodName(result.method);
  j["converged"] = result.converged;
  j["iterations"] = result.iterations;
  j["fallback"] = result.fellBack ? Json(flatten::methodName(result.usedMethod)) : Json(nullptr);
  j["fallback_reason"] = result.fellBack ? Json(result.fallbackReason) : Json(nullptr);
  j["isometric_start"] = result.isometricStart.empty() ? Json(nullptr) : Json(result.isometricStart);
  j["isometric_solver"] = result.isometricSolver.empty() ? Json(nullptr) : Json(result.isometricSolver);
  j["isometric_stop"] = result.isometricStop.empty() ? Json(nullptr) : Json(result.isometricStop);
  j["isometric_factorizations"] = result.isometricSolver.empty() ? Json(nullptr) : Json(result.isometricFactorizations);
  j["isometric_newton_steps"] = result.isometricSolver.empty() ? Json(nullptr) : Json(result.isometricNewtonSteps);
  // ABF/ABF++: the Newton systems solved, and how many of them were chord steps on an earlier
  // factorization (the others were factored afresh).
  j["abf_newton"] = result.abfPhases.systems > 0
                        ? Json{{"systems", result.abfPhases.systems}, {"chord_systems", result.abfPhases.chordSystems}}
                        : Json(nullptr);
  j["lscm_pins"] = result.lscmPins.empty() ? Json(nullptr) : Json(result.lscmPins);
  j["lscm_spectral"] = result.lscmSpectral.ran ? Json{{"converged", result.lscmSpectral.converged},
                                                      {"iterations", result.lscmSpectral.iterations},
                                                      {"eigenvalue", result.lscmSpectral.eigenvalue},
                                                      {"relative_change", result.lscmSpectral.change},
                                                      {"seconds", result.lscmSpectral.seconds}}
                                               : Json(nullptr);
  j["used_method"] = flatten::methodName(result.usedMethod);
  // The start of the isometric solver, named exactly (tutte-cotan, tutte-uniform, lscm, abfpp).
  j["start_method"] = result.method == flatten::Method::Isometric && !result.isometricStart.empty()
                          ? Json(result.isometricStart)
                          : Json(nullptr);
  j["start_reason"] = result.startReason.empty() ? Json(nullptr) : Json(result.startReason);
  j["seconds"] = seconds;
  j["peak_rss_mb"] = peakRssMb();
  j["scale"] = result.map.scale;
  const Json metrics = metricsObject(m);
  for (const auto& [key, value] : metrics.items()) j[key] = value;
  j["output"] = output.string();
  j["input"] = input.string();
  j["vertices"] = read.mesh.vertexCount();
  j["faces"] = read.mesh.faceCount();
  j["components"] = result.components;
  j["gradient_norm"] = result.gradientNorm;
  j["energy"] = result.energy;
  j["flatten_seconds"] = result.seconds;
  j["angle_seconds"] = result.angleSeconds;
  j["reconstruction_seconds"] = result.reconstructionSeconds;
  j["blas_library"] = result.blasLibrary;
  j["blas_threads"] = result.blasThreads;
  j["width"] = result.map.max.x - result.map.min.x;
  j["height"] = result.map.max.y - result.map.min.y;
  j["notes"] = result.notes;
  if (result.repaired) j["repair"] = repairJson(result.repair);
  j["orientation"] = orientation;
  j["warnings"] = Json::array();
  for (const auto& w : read.warnings) j["warnings"].push_back(input.string() + ": " + w);
  flatten::writeUvObj(output, read.mesh, result.map, {}, j.dump());
  if (args.has("images")) writeImages(out, args.value("images"), read.mesh, result.map.uv, m, j);

  for (const auto& note : result.notes) {  // every repair on stderr, --json or not
    if (note.rfind("repair:", 0) == 0) out.warn(note);
  }
  if (args.json()) {
    printJson(j);
    return kExitOk;
  }
  char line[240];
  std::snprintf(line, sizeof line, "%s: %zu faces flattened with %s in %.2f s (%d iterations, %s)",
                input.string().c_str(), read.mesh.faceCount(), flatten::methodName(result.usedMethod), seconds,
                result.iterations, result.converged ? "converged" : "not converged");
  out.say(line);
  if (result.fellBack)
    out.say(std::string("fell back to ") + flatten::methodName(result.usedMethod) + ": " + result.fallbackReason);
  if (!result.isometricStart.empty()) {
    out.say("isometric: " + result.isometricSolver + " from " + result.isometricStart + ", stopped by " +
            result.isometricStop);
  }
  if (!result.lscmPins.empty()) out.say("lscm pins: " + result.lscmPins);
  if (result.lscmSpectral.ran) {
    std::snprintf(line, sizeof line, "lscm spectral: %d iterations, %s, eigenvalue %.6g",
                  result.lscmSpectral.iterations, result.lscmSpectral.converged ? "converged" : "not converged",
                  result.lscmSpectral.eigenvalue);
    out.say(line);
  }
  for (const auto& note : result.notes) {
    if (note.rfind("repair:", 0) != 0) out.say(note);
  }
  sayMetrics(out, m);
  std::snprintf(line, sizeof line, "wrote %s (%.1f x %.1f voxels)", output.string().c_str(),
                result.map.max.x - result.map.min.x, result.map.max.y - result.map.min.y);
  out.say(line);
  return kExitOk;
}

}  // namespace unfurl::cli
