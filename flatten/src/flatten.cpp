#include "unfurl/flatten/flatten.hpp"

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>
#include <numeric>
#include <string>

#include "blas_threads.hpp"
#include "flatten_topology.hpp"
#include "unfurl/core/error.hpp"
#include "unfurl/flatten/tutte.hpp"
#include "unfurl/segment/cleanup.hpp"
#include "unfurl/segment/diagnostics.hpp"
#include "unfurl/segment/topology.hpp"
#include "untangle.hpp"

namespace unfurl::flatten {
namespace {

using namespace detail;  // the input checks of flatten_topology.hpp

double secondsSince(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

// Faces with non-positive signed UV area, or any non-finite UV.
std::size_t countFlips(const segment::Mesh& mesh, const std::vector<Vec2d>& uv) {
  std::size_t flips = 0;
  for (std::size_t f = 0; f < mesh.faces.size(); ++f) {
    const double a = signedUvArea(mesh, uv, f);
    flips += !(a > 0.0);
  }
  return flips;
}

struct ComponentResult {
  std::vector<Vec2d> uv;
  Method used;
  bool fellBack = false;
  std::string fallbackReason;
  Method start = Method::AbfPlusPlus;  ///< isometric: the start's method; else = used
  std::string startReason;
  std::string note;
  bool converged = true;
  int iterations = 0;
  double gradientNorm = 0.0, energy = 0.0, angleSeconds = 0.0, reconstructionSeconds = 0.0;
  AbfPhaseSeconds abfPhases;
  std::array<double, 3> reconstructionPhases{};  ///< assembly, factorization, solve
  std::vector<double> energyHistory;
  std::string isometricStart, isometricSolver, isometricStop, lscmPins;
  int isometricFactorizations = 0, isometricNewtonSteps = 0;
  LscmSpectralSolve spectral;  ///< of the lscm() run, if it solved the spectral map
};

ComponentResult flattenComponent(const segment::Mesh& mesh, const FlattenOptions& options,
                                 const LscmOptions& lscmOptions, const Progress& progress);

// A candidate start of the isometric solver: flip-free and rescaled by its best uniform scale.
struct IsometricCandidate {
  std::string name;
  std::vector<Vec2d> uv;
  double energy = 0.0;  // symmetric Dirichlet excess after scaling (+inf: folds)
};

IsometricCandidate scaledCandidate(const segment::Mesh& mesh, std::string name, std::vector<Vec2d> uv) {
  IsometricCandidate c{std::move(name), std::move(uv), std::numeric_limits<double>::infinity()};
  if (countFlips(mesh, c.uv) > 0) return c;
  double scale = 1.0;
  c.energy = symmetricDirichletEnergy(mesh, c.uv, &scale);
  if (std::isfinite(c.energy)) {
    for (Vec2d& p : c.uv) p = p * scale;
  }
  return c;
}

// Method::Isometric: a flip-free start (options.isometricStart), then SLIM (or the earlier solver).
ComponentResult flattenIsometricComponent(const segment::Mesh& mesh, const FlattenOptions& options,
                                          const LscmOptions& lscmOptions, const Progress& progress) {
  ComponentResult r;
  r.used = Method::Isometric;
  const auto t0 = std::chrono::steady_clock::now();
  const Progress startProgress = progress.sub(0.0, 0.3);
  IsometricCandidate chosen;
  chosen.energy = std::numeric_limits<double>::infinity();
  std::vector<std::string> rejected;
  const auto consider = [&](IsometricCandidate c) {
    if (!std::isfinite(c.energy)) {
      rejected.push_back(c.name);
      return;
    }
    if (c.energy < chosen.energy) chosen = std::move(c);
  };
  const IsometricStart mode = options.isometricStart;
  if (mode == IsometricStart::Auto || mode == IsometricStart::Tutte) {
    for (const TutteWeights w : {TutteWeights::CotanClamped, TutteWeights::Uniform}) {
      if (mode == IsometricStart::Tutte && w == TutteWeights::Uniform && std::isfinite(chosen.energy)) break;
      TutteOptions to;
      to.weights = w;
      to.progress =
          startProgress.sub(w == TutteWeights::CotanClamped ? 0.0 : 0.3, w == TutteWeights::CotanClamped ? 0.3 : 0.6);
      try {
        consider(scaledCandidate(mesh, tutteWeightsName(w), tutteMap(mesh, to).uv));
      } catch (const TopologyError&) {
        rejected.push_back(tutteWeightsName(w));  // more than one boundary loop (holes not filled)
      }
    }
  }
  if (mode == IsometricStart::Auto || mode == IsometricStart::Lscm) {
    LscmOptions lo = lscmOptions;
    lo.progress = startProgress.sub(0.6, 1.0);
    LscmResult l = lscm(mesh, lo);
    r.lscmPins = lscmPinsName(l.pinStrategy);
    r.spectral = l.spectral;
    consider(scaledCandidate(mesh, "lscm", std::move(l.uv)));
  }
  if (mode == IsometricStart::AbfPlusPlus || !std::isfinite(chosen.energy)) {
    if (mode != IsometricStart::AbfPlusPlus) {
      r.note = "isometric: no flip-free start among the candidates; started from ABF++";
    }
    FlattenOptions abf = options;
    abf.method = Method::AbfPlusPlus;
    ComponentResult a = flattenComponent(mesh, abf, lscmOptions, progress.sub(0.0, 0.5));
    const std::string name = a.fellBack ? "lscm" : "abfpp";
    if (a.fellBack) {
      r.lscmPins = a.lscmPins;
      r.spectral = a.spectral;
    }
    a.start = a.used;
    if (a.fellBack) a.startReason = a.fallbackReason;
    // ABF++'s map as it is (not rescaled), exactly as the earlier path started: a flip check only.
    if (const std::size_t flips = countFlips(mesh, a.uv); flips > 0) {
      // The map is the start's: that method is the one that ran, and the skip is a fallback.
      const std::string skipped =
          "isometric skipped: its starting map (" + name + ") has " + std::to_string(flips) + " flipped faces";
      a.note = skipped;
      a.fallbackReason = a.fellBack ? skipped + "; " + a.fallbackReason : skipped;
      a.fellBack = true;
      return a;
    }
    r.start = a.used;
    r.startReason = a.startReason;
    if (a.used != Method::AbfPlusPlus) {
      r.note = std::string("isometric started from ") + methodName(a.used) + ": " + a.startReason;
    }
    const double energy = symmetricDirichletEnergy(mesh, a.uv);
    chosen = IsometricCandidate{name, std::move(a.uv), energy};
  } else {
    // One of the candidates (Tutte or LSCM), chosen for the lowest energy among the flip-free ones.
    r.start = chosen.name == "lscm" ? Method::Lscm : Method::Isometric;
    r.startReason = chosen.name + ": the lowest symmetric Dirichlet energy of the flip-free candidate starts";
  }
  r.angleSeconds = secondsSince(t0);
  r.isometricStart = chosen.name;
  const auto t1 = std::chrono::steady_clock::now();
  const bool slim = options.isometricSolver == IsometricSolver::Slim ||
                    (options.isometricSolver == IsometricSolver::Auto && mesh.faceCount() <= options.slimMaxFaces);
  r.isometricSolver = slim ? "slim" : "constant-proxy";
  if (slim) {
    SlimOptions so = options.slim;
    so.progress = progress.sub(0.3, 1.0);
    SlimResult sr = flattenSlim(mesh, chosen.uv, so);
    r.uv = std::move(sr.uv);
    r.converged = sr.converged;
    r.iterations = sr.iterations;
    r.energy = sr.energy;
    r.energyHistory = std::move(sr.energyHistory);
    r.isometricStop = slimStopName(sr.stop);
    r.isometricFactorizations = sr.factorizations;
    r.isometricNewtonSteps = sr.newtonIterations;
    if (sr.newtonIterations > 0) r.isometricSolver = "slim+newton";
  } else {
    IsometricOptions io = options.isometric;
    io.progress = progress.sub(0.3, 1.0);
    IsometricResult ir = flattenIsometric(mesh, chosen.uv, io);
    r.uv = std::move(ir.uv);
    r.converged = ir.converged;
    r.iterations = ir.iterations;
    r.energy = ir.energy;
    r.energyHistory = std::move(ir.energyHistory);
    r.isometricStop = ir.converged ? "converged" : ir.lineSearchStalled ? "stalled" : "max-iterations";
    r.isometricFactorizations = 1;  // its fixed Laplacian
  }
  r.reconstructionSeconds = secondsSince(t1);
  return r;
}

ComponentResult flattenComponent(const segment::Mesh& mesh, const FlattenOptions& options,
                                 const LscmOptions& lscmOptions, const Progress& progress) {
  ComponentResult r;
  r.used = options.method;
  r.start = options.method;
  if (options.method == Method::Mm) {
    MassSpringOptions mm = options.massSpring;
    mm.progress = progress;
    MassSpringResult m = flattenMassSpring(mesh, mm);
    r.uv = std::move(m.uv);
    r.converged = m.converged;
    r.iterations = m.relaxIterations;
    r.energy = m.energy;
    r.angleSeconds = m.unfurlSeconds + m.collideSeconds;
    r.reconstructionSeconds = m.relaxSeconds;
    char text[400];
    std::snprintf(text, sizeof text,
                  "mm: unfurl %d steps, collide %d steps (%s), relax %d iterations (stopped: %s); %zu folded faces "
                  "after relax%s",
                  m.unfurlSteps, m.collideSteps, m.collideSettled ? "settled" : "not settled", m.relaxIterations,
                  relaxStopName(m.relaxStop), m.flippedAfterRelax,
                  m.untangleRounds > 0
                      ? (", untangled in " + std::to_string(m.untangleRounds) + " rounds (" +
                         std::to_string(m.untangledVertices) + " vertices moved) to " + std::to_string(m.flippedFaces))
                            .c_str()
                      : "");
    r.note = text;
    return r;
  }
  if (options.method == Method::Isometric) return flattenIsometricComponent(mesh, options, lscmOptions, progress);
  LscmOptions lscmOpts = lscmOptions;
  if (options.method != Method::Lscm) {
    AbfOptions abfOpts = options.abf;
    abfOpts.progress = progress.sub(0.0, 0.8);
    const auto start = std::chrono::steady_clock::now();
    try {
      const AbfResult angles =
          options.method == Method::Abf ? solveAnglesAbf(mesh, abfOpts) : solveAnglesAbfPlusPlus(mesh, abfOpts);
      r.angleSeconds = secondsSince(start);
      r.converged = angles.converged;
      r.iterations = angles.iterations;
      r.gradientNorm = angles.gradientNorm;
      r.energy = angles.energy;
      r.energyHistory = angles.energyHistory;
      r.abfPhases = angles.phases;
      lscmOpts.progress = progress.sub(0.8, 1.0);
      const auto t0 = std::chrono::steady_clock::now();
      LscmResult l = lscmFromAngles(mesh, angles.angles, lscmOpts);
      r.reconstructionSeconds = secondsSince(t0);
      r.reconstructionPhases = {l.assemblySeconds, l.factorSeconds, l.solveSeconds};
      r.uv = std::move(l.uv);
      if (angles.converged || !options.fallbackToLscm) return r;
      // Not converged: the map is kept only if it is usable (flip-free, finite); else LSCM.
      char reason[240];
      const std::size_t flips = countFlips(mesh, r.uv);
      std::snprintf(reason, sizeof reason, "%s did not converge in %d iterations (gradient %.3g > tolerance %.3g)%s",
                    methodName(options.method), angles.iterations, angles.gradientNorm, options.abf.gradientTolerance,
                    flips == 0 ? "; its map is flip-free and was kept" : "");
      if (flips == 0) {
        r.note = reason;
        return r;
      }
      r.fallbackReason = std::string(reason) + "; its map has " + std::to_string(flips) + " flipped faces";
    } catch (const SolverError& e) {
      if (!options.fallbackToLscm) throw;
      r.angleSeconds = secondsSince(start);
      r.fallbackReason = std::string(methodName(options.method)) + " failed: " + e.what();
    }
    r.fellBack = true;
    r.used = Method::Lscm;
    r.start = Method::Lscm;
  }
  lscmOpts.progress = progress.sub(options.method == Method::Lscm ? 0.0 : 0.8, 1.0);
  const auto t0 = std::chrono::steady_clock::now();
  const LscmResult l = lscm(mesh, lscmOpts);
  r.reconstructionSeconds = secondsSince(t0);
  r.reconstructionPhases = {l.assemblySeconds, l.factorSeconds, l.solveSeconds};
  r.uv = l.uv;
  r.lscmPins = lscmPinsName(l.pinStrategy);
  r.spectral = l.spectral;
  if (options.method == Method::Lscm) {
    r.energy = l.energy;
    r.converged = l.converged;  // false only for a kept spectral map that did not converge
    r.iterations = l.spectral.iterations;
  }
  return r;
}

}  // namespace

const char* methodName(Method method) noexcept {
  switch (method) {
    case Method::Abf: return "abf";
    case Method::AbfPlusPlus: return "abfpp";
    case Method::Lscm: return "lscm";
    case Method::Mm: return "mm";
    case Method::Isometric: return "isometric";
  }
  return "unknown";
}

const char* isometricStartName(IsometricStart start) noexcept {
  switch (start) {
    case IsometricStart::Auto: return "auto";
    case IsometricStart::Tutte: return "tutte";
    case IsometricStart::Lscm: return "lscm";
    case IsometricStart::AbfPlusPlus: return "abfpp";
  }
  return "unknown";
}

const char* isometricSolverName(IsometricSolver solver) noexcept {
  switch (solver) {
    case IsometricSolver::Auto: return "auto";
    case IsometricSolver::Slim: return "slim";
    case IsometricSolver::ConstantProxy: return "constant-proxy";
  }
  return "unknown";
}

Method methodFromName(const std::string& name) {
  for (Method m : {Method::Abf, Method::AbfPlusPlus, Method::Lscm, Method::Mm, Method::Isometric}) {
    if (name == methodName(m)) return m;
  }
  if (name == "abf++") return Method::AbfPlusPlus;
  throw InvalidInputError("unknown flattening method '" + name + "' (expected abf, abfpp, lscm, mm or isometric)");
}

FlattenResult flatten(const segment::Mesh& given, const FlattenOptions& options) {
  const auto start = std::chrono::steady_clock::now();
  given.validate();
  if (options.blasThreads < -1) {
    throw InvalidInputError("flatten: blasThreads must be ≥ −1 (0: automatic, −1: the BLAS's own setting)");
  }
  const detail::ScopedBlasRequest blas(options.blasThreads);
  FlattenResult result;
  result.blasLibrary = detail::blasLibrary().name;
  if (options.repair) {
    options.progress.report(0.0, "repairing topology");
    segment::RepairOptions repairOptions = options.repairOptions;
    if (repairOptions.minBoundaryRatio > 0.0)
      repairOptions.minBoundaryRatio = std::max(repairOptions.minBoundaryRatio, options.minBoundaryRatio);
    result.repair = segment::repairMesh(given, repairOptions);
    result.repaired = true;
    for (std::string& line : result.repair.describe()) result.notes.push_back(std::move(line));
    if (!result.repair.changed()) result.notes.push_back("repair: nothing to repair");
  }
  const segment::Mesh& input = options.repair ? result.repair.mesh : given;
  result.method = options.method;
  result.usedMethod = options.method;
  result.startMethod = options.method;
  options.progress.report(0.0, "checking topology");
  segment::MeshDiagnostics d = segment::diagnose(input);
  checkTopology(d);

  const segment::Mesh* mesh = &input;
  segment::Mesh oriented;
  if (d.inconsistentEdges > 0) {
    if (!options.orientConsistently) {
      throw TopologyError("cannot flatten: " + std::to_string(d.inconsistentEdges) +
                          " edges are inconsistently oriented (enable reorientation or run cleanup)");
    }
    oriented = input;
    segment::CleanupOptions only;
    only.weldVertices = only.dropDegenerateFaces = only.dropDuplicateFaces = only.dropUnreferencedVertices = false;
    only.orientConsistently = true;
    result.reorientedFaces = segment::cleanup(oriented, only).flippedFaces;
    result.orientedFaces = oriented.faces;
    result.notes.push_back("reoriented " + std::to_string(result.reorientedFaces) +
                           " faces to a consistent orientation");
    mesh = &oriented;
  }

  // One component using every vertex (the usual segment) is flattened in place, without a copy.
  const bool whole = d.components == 1 && d.unreferencedVertices == 0;
  std::vector<Component> components = whole ? std::vector<Component>(1) : splitComponents(*mesh);
  result.components = components.size();
  if (components.size() > 1 && options.lscm.pins) {
    throw InvalidInputError("LSCM pins cannot be given for a mesh with " + std::to_string(components.size()) +
                            " components");
  }
  std::vector<Vec2d> uv(input.positions.size(), Vec2d{});
  double offsetX = 0.0;
  for (std::size_t i = 0; i < components.size(); ++i) {
    Component& c = components[i];
    const segment::Mesh& part = whole ? *mesh : c.mesh;
    const segment::MeshDiagnostics cd = components.size() == 1 ? d : segment::diagnose(part);
    checkComponentTopology(cd, i, components.size());
    const std::string which = components.size() > 1 ? "component " + std::to_string(i) + " of the mesh" : "the mesh";
    const std::vector<BoundaryLoop> loops = boundaryLoops(part);
    checkNotNearlyClosed(part, loops.front(), options.minBoundaryRatio, which);
    const segment::Mesh* work = &part;
    segment::Mesh filledMesh;
    if (options.fillHoles && loops.size() > 1) {
      filledMesh = part;
      const std::size_t filled = fillHoles(filledMesh, loops);
      work = &filledMesh;
      result.notes.push_back("filled " + std::to_string(filled) + " holes of " + which +
                             " virtually while flattening (as Blender does)");
    }
    LscmOptions lscmOptions = options.lscm;
    if (lscmOptions.pins) {
      // Pins are given in input vertex numbers; map them into the component.
      auto& pins = *lscmOptions.pins;
      for (auto& p : pins) {
        if (whole) continue;
        const auto it = std::find(c.vertices.begin(), c.vertices.end(), p);
        if (it == c.vertices.end()) {
          throw InvalidInputError("LSCM pin vertex " + std::to_string(p) + " is not on a face");
        }
        p = std::uint32_t(it - c.vertices.begin());
      }
    }
    const double lo = double(i) / double(components.size()), hi = double(i + 1) / double(components.size());
    ComponentResult cr = flattenComponent(*work, options, lscmOptions, options.progress.sub(lo, hi));
    if (options.repair) {
      if (const std::size_t flips = countFlips(*work, cr.uv); flips > 0) {
        // Repair promises a usable map: a Tutte embedding (flip-free) improved by the isometric
        // iterations, which keep it flip-free.
        std::vector<Vec2d> start = detail::tutteDisk(*work);
        const std::size_t tutteFlips = countFlips(*work, start);
        char text[320];
        if (tutteFlips == 0) {
          IsometricOptions iso = options.isometric;
          const IsometricResult i = flattenIsometric(*work, start, iso);
          const std::size_t after = countFlips(*work, i.uv);
          std::snprintf(text, sizeof text,
                        "repair: %s: the %s map had %zu flipped faces; re-flattened from a Tutte embedding with %d "
                        "isometric iterations (%s), %zu flipped faces",
                        which.c_str(), methodName(cr.used), flips, i.iterations,
                        i.converged ? "converged" : "not converged", after);
          cr.uv = i.uv;
          cr.converged = i.converged;
          cr.iterations += i.iterations;
          cr.used = Method::Isometric;
          // The map is the isometric solver's now: the result names the method that made it.
          result.usedMethod = Method::Isometric;
        } else {
          std::snprintf(text, sizeof text,
                        "repair: %s: the %s map has %zu flipped faces and its Tutte embedding %zu (rounding): kept "
                        "the %s map",
                        which.c_str(), methodName(cr.used), flips, tutteFlips, methodName(cr.used));
        }
        result.notes.push_back(text);
      }
    }
    filledMesh = segment::Mesh{};
    cr.uv.resize(part.positions.size());  // drops the virtual fill vertices, if any
    NormalizeOptions normalize = options.normalize;
    if (components.size() > 1) normalize.moveToOrigin = true;
    UvMap placed = normalizeUvMap(part, std::move(cr.uv), normalize);
    if (whole) {
      uv = std::move(placed.uv);
    } else {
      for (std::size_t v = 0; v < c.vertices.size(); ++v) uv[c.vertices[v]] = placed.uv[v] + Vec2d{offsetX, 0.0};
    }
    offsetX += (placed.max.x - placed.min.x) + options.componentGap;
    const std::string prefix = components.size() > 1 ? "component " + std::to_string(i) + ": " : std::string();
    // What produced the map: the component's method (the substitution wins when components differ).
    if (i == 0 || cr.used != options.method) result.usedMethod = cr.used;
    if (i == 0 || cr.start != options.method) result.startMethod = cr.start;
    if (cr.fellBack) {
      result.fellBack = true;
      result.fallbackReason += (result.fallbackReason.empty() ? "" : "; ") + prefix + cr.fallbackReason;
    }
    if (!cr.startReason.empty()) {
      result.startReason += (result.startReason.empty() ? "" : "; ") + prefix + cr.startReason;
    }
    result.converged = result.converged && cr.converged;
    if (!cr.note.empty()) result.notes.push_back(cr.note);
    result.iterations += cr.iterations;
    result.gradientNorm = std::max(result.gradientNorm, cr.gradientNorm);
    result.energy += cr.energy;
    result.angleSeconds += cr.angleSeconds;
    result.reconstructionSeconds += cr.reconstructionSeconds;
    result.abfPhases += cr.abfPhases;
    result.reconstructionAssemblySeconds += cr.reconstructionPhases[0];
    result.reconstructionFactorSeconds += cr.reconstructionPhases[1];
    result.reconstructionSolveSeconds += cr.reconstructionPhases[2];
    if (i == 0) result.energyHistory = cr.energyHistory;
    const auto join = [](std::string& into, const std::string& part) {
      if (!part.empty()) into += (into.empty() ? "" : ",") + part;
    };
    join(result.isometricStart, cr.isometricStart);
    join(result.isometricSolver, cr.isometricSolver);
    join(result.isometricStop, cr.isometricStop);
    result.isometricFactorizations += cr.isometricFactorizations;
    result.isometricNewtonSteps += cr.isometricNewtonSteps;
    join(result.lscmPins, cr.lscmPins);
    if (cr.spectral.ran) {
      LscmSpectralSolve& sp = result.lscmSpectral;
      sp.converged = sp.ran ? sp.converged && cr.spectral.converged : cr.spectral.converged;
      sp.ran = true;
      sp.iterations += cr.spectral.iterations;
      sp.eigenvalue = std::max(sp.eigenvalue, cr.spectral.eigenvalue);
      sp.change = std::max(sp.change, cr.spectral.change);
      sp.seconds += cr.spectral.seconds;
      if (!cr.spectral.converged) {
        char text[240];
        std::snprintf(
            text, sizeof text,
            "%slscm: the spectral eigen-iteration did not converge in %d iterations (relative Rayleigh "
            "change %.3g > tolerance %.3g); %s",
            prefix.c_str(), cr.spectral.iterations, cr.spectral.change, options.lscm.spectralTolerance,
            cr.lscmPins == "spectral" ? "its map was kept (no other candidate)" : "a pinned map was kept instead");
        result.notes.push_back(text);
      }
    }
    if (components.size() == 1) {
      result.map.scale = placed.scale;
      result.map.rotation = placed.rotation;
    }
  }
  if (components.size() > 1) {
    result.notes.push_back("flattened " + std::to_string(components.size()) +
                           " components separately, packed side by side");
  }
  // Final bookkeeping over the whole map (each component was already normalized on its own).
  result.map.uv = std::move(uv);
  result.map.min = {INFINITY, INFINITY};
  result.map.max = {-INFINITY, -INFINITY};
  for (const auto& t : input.faces) {
    for (auto v : t) {
      const Vec2d p = result.map.uv[v];
      result.map.min = {std::min(result.map.min.x, p.x), std::min(result.map.min.y, p.y)};
      result.map.max = {std::max(result.map.max.x, p.x), std::max(result.map.max.y, p.y)};
    }
  }
  result.blasThreads = blas.used();
  result.seconds = secondsSince(start);
  options.progress.report(1.0, "flattened");
  return result;
}

}  // namespace unfurl::flatten
