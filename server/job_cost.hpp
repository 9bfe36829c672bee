// What a job will cost, estimated from its spec before it is queued (docs/api.md,
// "Limits"): the work, the memory of the run and what the store keeps of it. The
// figures are upper estimates of the sizes the core allocates, not measurements; the
// limits of ApiLimits hold each of them. No Eigen here (the HTTP layer includes it).
#pragma once

#include <nlohmann/json.hpp>

#include "spec.hpp"

namespace magalign {

class ShapeVolumes;

struct JobCost {
  double bodies = 0;
  double spheres = 0;          // bodies x spheres per body: what the pair and wall loops run over
  double steps_packing = 0;    // stage 1 at its largest step (auto: the resting-contact rule), at least
  double steps_alignment = 0;  // stage 2: duration / dt, in whole dipole cycles
  double steps = 0;            // both stages
  double sphere_steps = 0;     // spheres x steps: the work, what a user's queued jobs are bounded by in all
  double contact_pairs = 0;    // contact list entries (pairs within 2 R_max + skin in the packed bed)
  double dipole_pairs = 0;     // dipole list entries (within the cutoff + skin; all pairs without one)
  double frames = 0;           // stage 2 frames kept (snapshot_count + 1, or one every snapshot_every_us)
  double samples = 0;          // series rows, both stages
  double grid_cells = 0;       // placement grid plus the neighbour grids
  double memory_bytes = 0;     // the run in memory: model, state, lists, grids, series, one frame, a checkpoint
  double stored_bytes = 0;     // series, frames, packing and checkpoint in the store
};

// volumes: as parse_spec takes it (none: computed here).
JobCost estimate_cost(const Spec& spec, ShapeVolumes* volumes = nullptr);

// The estimate as the API shows it ("cost" of a 400 over a limit; docs/api.md).
nlohmann::json cost_to_json(const JobCost& cost);

// The same grid rule as core/neighbour_grid.cpp and the placement in core/simulation.cpp:
// cells at least `cell` wide, widened so that there are at most about two per sphere.
double capped_grid_cells(double extent_x, double extent_y, double extent_z, double cell, double spheres);

}  // namespace magalign
