// Free spheres for the few-body tests: the model of a spec in a box so large that no wall is
// reached, without gravity, and its bodies at rest in the middle of it.
#pragma once

#include <vector>

#include "engine.hpp"
#include "model.hpp"

namespace magalign {

inline constexpr double kFreeBox = 100e-6;  // m: a hundred diameters of the default sphere

inline Model free_model(const Spec& spec) {
  Model m = build_model(spec);
  m.gravity = Vec3::Zero();
  m.side = kFreeBox;
  m.walls = box_walls(m.side);
  m.initial_height = m.final_height = kFreeBox;
  return m;
}

// The Table 1 model (or base's) for n spheres.
inline Model free_model(int n, const Spec& base = Spec{}) {
  Spec spec = base;
  spec.particles.count = n;
  return free_model(spec);
}

inline State at_rest(const Model& m) {
  return state_at_rest(m, std::vector<Vec3>(m.n_bodies, Vec3::Constant(kFreeBox / 2)),
                       std::vector<Quat>(m.n_bodies, Quat::Identity()));
}

}  // namespace magalign
