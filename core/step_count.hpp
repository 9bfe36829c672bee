// Step counts from intervals, in doubles until they are known to fit: a spec's intervals
// and steps are free numbers, and lround of a ratio beyond a long is undefined. Used by
// the simulation, the LAMMPS deck and the cost estimate of a job (server/job_cost.cpp).
#pragma once

#include <algorithm>
#include <cmath>

namespace magalign {

// Most steps a stage may count; a step count above it (or not finite) is an error, never
// a clamp that would end a run early and report it as done.
inline constexpr double kMaxStageSteps = 1e15;

// Steps of dt in interval, rounded, at least one, as a double (may exceed kMaxStageSteps).
inline double steps_in(double interval, double dt) { return std::max(1.0, std::round(interval / dt)); }

// Stage 2 steps of an interval in whole dipole cycles of `every` steps, at least one.
inline double cycle_steps_in(double interval, double dt, int every) {
  const double k = std::max(1, every);
  return k * steps_in(interval, k * dt);
}

// A step count held to [1, kMaxStageSteps] as a long: for intervals where "more than a
// run" means "never" (a sample or frame interval beyond the end).
inline long clamped_steps(double steps) {
  return static_cast<long>(std::clamp(std::isfinite(steps) ? steps : kMaxStageSteps, 1.0, kMaxStageSteps));
}

}  // namespace magalign
