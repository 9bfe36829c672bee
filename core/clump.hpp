// The rigid shape of a body: a clump of spheres (SPEC §1), its mass properties and
// principal frame. Lengths in particle diameters d; mass properties per unit density.
#pragma once

#include <vector>

#include <Eigen/Core>

#include "spec.hpp"
#include "vec.hpp"

namespace magalign {

// Volume, centre and second moments of a union of spheres (overlaps counted once), in the
// frame and units of the spheres given.
struct UnionMassProperties {
  double volume = 0;
  Vec3 centre = Vec3::Zero();
  Eigen::Matrix3d inertia = Eigen::Matrix3d::Zero();  // about the centre, per unit density
};
UnionMassProperties union_mass_properties(const std::vector<Vec3>& centres,
                                          const std::vector<double>& radii);

struct ClumpShape {
  std::vector<Vec3> offset;     // (n x 3) d, principal frame, from the centre of mass
  std::vector<double> radius;   // (n) d
  Vec3 easy_axis{0, 0, 1};      // unit, principal frame
  double volume = 0;            // union, d^3
  Vec3 inertia = Vec3::Zero();  // principal moments per unit density, d^5
};

// The spheres of particles.shape in the shape frame (docs/model.md), in d.
void shape_spheres(const ParticlesSpec& p, std::vector<Vec3>& centres, std::vector<double>& radii);

// The clump of particles.shape, moved to its centre of mass and turned into its principal
// frame (axes by ascending moment); the easy axis turned with it.
ClumpShape clump_shape(const ParticlesSpec& p);

}  // namespace magalign
