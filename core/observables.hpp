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
// A bed whose sizes vary: its bodies in `classes` classes of equal count by diameter
// (smallest first), each class's mean diameter (in d) and alpha; both empty for equal sizes.
void alpha_by_size_class(const Model& m, const State& s, int classes, std::vector<double>& diameter_d,
                         std::vector<double>& alpha);
// Counts of bodies by cos(phi), `bins` bins over [-1, 1].
std::vector<double> cos_histogram(const Model& m, const State& s, int bins);
// One body's cos(phi) into a histogram of bins over [-1, 1].
void add_to_cos_histogram(std::vector<double>& h, double c);
// What the stage 2 series gives the summary, s.alpha_final and s.alignment_time_s set:
// alpha_initial (the first sample), alpha_max; t90_s, the first time alpha reached
// alpha_0 + 0.9 (alpha_final - alpha_0), and t90_stay_s, its last entry into that band (-1
// if never or if alpha did not rise); alpha_mean_last10, the mean over the last 10 % of the
// run.
void alignment_series_figures(const std::vector<Sample>& series, Summary& s);

// The predicted remanence B_r = alpha_mean_last10 J_s V alpha_p (SPEC §6; J_s
// particles.polarization_T, V particles.phase_fraction, alpha_p packing_fraction_lid) of a
// summary whose figures are set; -1 without J_s.
double predicted_remanence(const ParticlesSpec& p, const Summary& s);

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
