// Internal: the Newton loop of ABF/ABF++ (included by abf_system.hpp).
#pragma once

#include <algorithm>
#include <chrono>
#include <cmath>
#include <string>
#include <utility>
#include <vector>

#include "unfurl/core/error.hpp"

namespace unfurl::flatten::detail {

template <typename SolveStep>
AbfResult runAbfNewton(const segment::Mesh& mesh, const AbfOptions& options, const char* stage, bool chordCapable,
                       SolveStep&& solveStep) {
  if (options.maxIterations < 0) throw InvalidInputError("ABF: maxIterations must be ≥ 0");
  if (!(options.gradientTolerance > 0)) throw InvalidInputError("ABF: gradientTolerance must be positive");
  if (!(options.minAngle > 0 && options.minAngle < 0.1)) throw InvalidInputError("ABF: minAngle must be in (0, 0.1)");
  if (!(options.exactHessianBelow >= 0)) throw InvalidInputError("ABF: exactHessianBelow must be ≥ 0");
  if (!(options.hessianFloor > 0 && options.hessianFloor <= 1))
    throw InvalidInputError("ABF: hessianFloor must be in (0, 1]");
  if (!(options.chordReduction > 0 && options.chordReduction < 1))
    throw InvalidInputError("ABF: chordReduction must be in (0, 1)");
  using Clock = std::chrono::steady_clock;
  const auto since = [](Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); };
  const auto start = Clock::now();
  AbfResult result;
  AbfSystem system = buildAbfSystem(mesh, options);
  std::vector<double> hessian, dAlpha, dLambdaTri, dLambda2;
  AbfTimings timings;
  timings.setup = since(start);
  // Everything of an iteration but the solve step is evaluation: the loop's time minus the step's.
  // The Hessian diagonal (floor: as abfHessianDiagonal) is computed for each solve and released
  // after it, not kept through the evaluations (one array per corner less at the peak).
  const auto solveTimed = [&](double floor, bool chord) {
    abfHessianDiagonal(system, floor, hessian);
    const auto t = Clock::now();
    ++timings.systems;
    if (chord) ++timings.chordSystems;
    try {
      solveStep(system, hessian, dAlpha, dLambdaTri, dLambda2, timings, chord);
    } catch (...) {
      std::vector<double>().swap(hessian);
      timings.evaluation -= since(t);
      throw;
    }
    std::vector<double>().swap(hessian);
    timings.evaluation -= since(t);
  };
  const auto phase = Clock::now();
  double gradient = evaluateAbf(system);
  options.progress.report(0.0, stage);
  const auto isTiny = [](double h) { return !(std::abs(h) > 1e-12); };
  for (int iteration = 0; iteration < options.maxIterations && !(gradient < options.gradientTolerance); ++iteration) {
    const double previous = gradient;
    // 1. Near the solution, the exact Newton step (the Lagrangian's Hessian in α is diagonal):
    //    quadratic convergence. Accepted only if it lowers the residual ‖F‖∞ (and, for ABF++, its
    //    reduced system is positive definite). Far from it the exact step can diverge.
    bool accepted = false;
    if (options.exactHessian && previous < options.exactHessianBelow) {
      abfHessianDiagonal(system, 0.0, hessian);
      const bool usable = std::none_of(hessian.begin(), hessian.end(), isTiny);
      std::vector<double>().swap(hessian);
      // 1a. A chord step (ABF++): the earlier factorization with the new system, kept only if it
      //     lowers the residual by chordReduction at least.
      if (usable && chordCapable && options.chordSteps && timings.systems > 0) {
        try {
          solveTimed(0.0, true);
          const double applied = applyAbfStep(system, dAlpha, dLambdaTri, dLambda2, options.minAngle, 1.0);
          gradient = evaluateAbf(system);
          accepted = std::isfinite(gradient) && gradient < options.chordReduction * previous;
          if (!accepted) {
            undoAbfStep(system, dAlpha, dLambdaTri, dLambda2, applied);
            gradient = evaluateAbf(system);
          }
        } catch (const SolverError&) {
          accepted = false;  // the solve failed before changing the iterate
        }
      }
      if (usable && !accepted) {
        try {
          solveTimed(0.0, false);
          const double applied = applyAbfStep(system, dAlpha, dLambdaTri, dLambda2, options.minAngle, 1.0);
          gradient = evaluateAbf(system);
          accepted = std::isfinite(gradient) && gradient < previous;
          if (!accepted) {  // take the step back (no copy of the iterate: it is large)
            undoAbfStep(system, dAlpha, dLambdaTri, dLambda2, applied);
            gradient = evaluateAbf(system);
          }
        } catch (const SolverError&) {
          accepted = false;  // the solve failed before changing the iterate
        }
      }
    }
    // 2. Otherwise a full step of the positive definite approximation (entries ≥ hessianFloor ·
    //    2w): robust, linear convergence. (A line search on the residual was tried and hurt: the
    //    residual norm is no merit function for these iterations.)
    if (!accepted) {
      solveTimed(options.hessianFloor, false);
      applyAbfStep(system, dAlpha, dLambdaTri, dLambda2, options.minAngle, 1.0);
      gradient = evaluateAbf(system);
    }
    if (!std::isfinite(gradient)) {
      throw SolverError(std::string(stage) + ": the Newton iteration diverged (non-finite residual)");
    }
    result.iterations = iteration + 1;
    result.energyHistory.push_back(abfEnergy(system));
    result.gradientHistory.push_back(gradient);
    options.progress.report(double(iteration + 1) / double(options.maxIterations), stage);
  }
  result.gradientNorm = gradient;
  result.converged = gradient < options.gradientTolerance;
  result.energy = abfEnergy(system);
  timings.evaluation += since(phase);
  result.assemblySeconds = timings.assembly;
  result.factorizationSeconds = timings.analysis + timings.factorization + timings.solve;
  result.phases = timings;
  for (std::vector<double>* scratch : {&dAlpha, &dLambdaTri, &dLambda2}) std::vector<double>().swap(*scratch);
  finishAbfResult(std::move(system), result);
  result.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return result;
}

}  // namespace unfurl::flatten::detail
