// The figures of a state (SPEC §6; docs/model.md, Observables): alignment, energies,
// coordination, the cos(phi) histogram, speeds, bed height and packing fraction. Read-only
// functions of the model and the state.
#pragma once

#include <vector>

#include "engine.hpp"
#include "records.hpp"

namespace magalign {

// The unit field direction B^ (+z without a field): the axis alpha is measured against.
Vec3 field_axis(const Model& m);
// cos(phi) of body b: its moment's direction (with the moment's sign) on B^.
double cos_phi(const Model& m, const State& s, int body, const Vec3& bhat);
// alpha = sum |m_i| cos(phi_i) / sum |m_i| over the spheres (SPEC §6).
double alpha(const Model& m, const State& s);
// Counts of bodies by cos(phi), `bins` bins over [-1, 1].
std::vector<double> cos_histogram(const Model& m, const State& s, int bins);

double rms_speed(const State& s);                    // of the bodies' centres
double max_speed(const Model& m, const State& s);    // of the spheres: a turning clump's outrun its centre

// The packed bed's figures beyond a sample's (Summary::packing_fraction_bulk and the
// slices, coordination_packed_gap): spheres cut exactly by the slab planes, a clump's
// spheres each counting its share of the body's volume.
struct PackingProfile {
  double bulk = 0;
  std::vector<double> slices;
  double coordination_gap = 0;
};
PackingProfile packing_profile(const Model& m, const State& s);

// Every figure of a sample, energies from the state's last force evaluation.
Sample observe(const Model& m, const State& s, Stage stage);
// Where every sphere is and which way its moment points.
Frame frame(const Model& m, const State& s, Stage stage);

}  // namespace magalign
