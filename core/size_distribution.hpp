// The diameters of a bed of spheres of particles.size_distribution (docs/model.md, Size
// distributions): the N quantiles of the distribution (stratified: the k-th body takes the
// quantile (k + 1/2) / N of the truncated distribution, a table its classes by largest
// remainder), shuffled among the bodies by the seed. Every seed thus has the same powder;
// the auto time steps and the lid height do not depend on it.
#pragma once

#include <cstdint>
#include <vector>

#include "spec.hpp"

namespace magalign {

// The standard normal quantile: x with Phi(x) = p, p in (0, 1) (Acklam's rational
// approximation refined by one Halley step: to round-off).
double normal_quantile(double p);

// The diameters of n bodies in units of particles.diameter_um, in body order; empty for
// "monodisperse" (every body is d).
std::vector<double> body_diameters_d(const ParticlesSpec& p, int n, std::uint64_t seed);

}  // namespace magalign
