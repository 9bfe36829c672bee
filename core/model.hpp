// Everything that does not change during a run (MuJoCo's mjModel): body templates, contact
// and magnetic parameters, container, field, time steps. Built once from a validated Spec.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "dipole_dipole.hpp"
#include "hertz_contact.hpp"
#include "rolling_resistance.hpp"
#include "van_der_waals.hpp"
#include "magnetization.hpp"
#include "mean_field.hpp"
#include "spec.hpp"
#include "vec.hpp"

namespace magalign {

struct ClumpShape;  // clump.hpp

// A wall is a contact partner of infinite mass and radius (LAMMPS fix wall/gran): the plane
// x[axis] = position, facing along +axis (sign +1) or -axis (sign -1), into the box. The lid
// is the one that moves: its position and speed are the state's lid_z and lid_vz. Walls are
// axis-aligned, as the box's are, so that most spheres leave the wall loop after one box test.
struct Wall {
  int axis = 0;
  double sign = 1;
  double position = 0;  // m; the lid's is the state's lid_z
  bool lid = false;
  Vec3 normal() const {  // unit, into the box
    Vec3 n = Vec3::Zero();
    n[axis] = sign;
    return n;
  }
};
// The walls of the box [0, side]^2 x [0, lid]: x = 0, x = side, y = 0, y = side, the floor,
// the lid; the order of State::wall_history.
std::vector<Wall> box_walls(double side);

struct Model {
  // Bodies and the spheres they own. A sphere is the one-sphere clump; the pair and wall
  // loops work on spheres, forces are summed into bodies.
  int n_bodies = 0;
  int n_spheres = 0;
  std::vector<int> sphere_body;      // (n_spheres)
  std::vector<Vec3> sphere_offset;   // (n_spheres x 3) body frame, from the centre of mass
  std::vector<double> sphere_radius; // (n_spheres) m
  std::vector<double> sphere_moment; // (n_spheres) |m| in A m^2, along the body's easy axis
  std::vector<double> body_mass;     // (n_bodies) kg
  std::vector<Vec3> body_inertia;    // (n_bodies x 3) kg m^2, principal moments (body frame)
  std::vector<double> body_volume;   // (n_bodies) m^3, of the union of its spheres
  // One body (all bodies are alike), also in a model built without its arrays; with a size
  // distribution, the mean body (N mass is the bed's).
  double mass = 0, volume = 0, moment = 0;  // kg, m^3 (the union), |m| = sigma M in A m^2
  // particles.size_distribution other than monodisperse: every sphere (body) has a size of its
  // own, and the per-body arrays follow the bodies when they are renumbered (renumber_bodies).
  bool sizes_vary = false;
  Vec3 easy_axis_body{0, 0, 1};      // unit, body frame
  bool spheres_are_bodies = true;    // every body is one sphere at its centre of mass
  std::string shape = "sphere";      // particles.shape; the spheres of body b are
  int spheres_per_body = 1;          // b * spheres_per_body ... + spheres_per_body - 1

  double diameter = 0;  // m, the length unit of the spec
  double max_radius = 0;
  double min_radius = 0;  // the smallest sphere
  // What the auto time steps take for the fastest contact of a body's sphere: the smallest
  // radius, and the smallest mass a contact on any of its spheres can feel (docs/model.md;
  // M itself for a sphere).
  double contact_radius = 0, contact_mass = 0;
  // Duration of the shortest Hertz impact (particle-particle or wall) at relative speed v.
  double shortest_contact_time(double v) const;
  // Duration of the Hertz impact (particle-particle or wall, whichever is shorter) that
  // reaches this overlap, at the speed v of (2/5) k_n sqrt(R_eff) delta^(5/2) = m_eff v^2 / 2.
  double overlap_contact_time(double overlap) const;

  HertzContact::Params contact;       // particle-particle
  HertzContact::Params wall_contact;  // particle-wall (wall friction)
  bool lever_at_radius = false;       // material.contact_lever "radius": levers R, not R - delta/2
  VanDerWaals::Params vdw;            // particle-particle adhesion (hamaker 0: none)
  RollingResistance::Params rolling;  // particle and wall contacts (mu 0: none)
  Vec3 gravity{0, 0, 0};              // m/s^2
  double viscosity = 0;               // Pa s, medium.viscosity_Pa_s: Stokes drag on every sphere (0: none)

  // Container [0, side] x [0, side] x [0, lid].
  double side = 0;
  double initial_height = 0;
  double final_height = 0;  // lid stop: N m / (rho_f side^2)
  std::vector<Wall> walls;  // box_walls(side)

  // Stage 1.
  double lid_speed = 0, lid_slow_speed = 0, slow_zone = 0;
  // The lid's scheduled speed (> 0, downwards) at height lid_z: fast while far above its
  // final height, slow within slow_zone of it, 0 once there.
  double lid_schedule(double lid_z) const;
  // Longest stage 1 expected, s: the lid's travel at its two speeds plus settle_max_time.
  double packing_time_estimate = 0;
  // The stage 1 time that progress reports count on, s: packing_time_estimate; in the fast
  // protocol the lid's travel, settle_max_time / sqrt(gravity scale) (settling times go as
  // 1 / sqrt(gravity)) and the unloading.
  double packing_progress_time = 0;
  double settle_rms_speed = 0, settle_max_time = 0;
  // Stage 1 dt: fixed if the spec sets it, else adapted every few steps so that an impact at
  // twice the current top speed lasts packing_impact_steps, but never above dt_packing (the
  // resting-contact rule, SPEC §5).
  double dt_packing = 0;
  bool dt_packing_fixed = false;
  double packing_impact_steps = 10;
  double packing_sample_every = 0;
  // The protocol (packing.protocol, docs/model.md): gravity packing_gravity_scale × gravity
  // until the bed settles at the speed scale of that gravity; then the packing contacts, and
  // gravity down to 1 × over unload_time with a Stokes drag of unload_viscosity (Pa s); then
  // settled under 1 ×. The paper's protocol: scale 1, unload_time 0, no drag, the packing
  // contacts those of stage 2.
  double packing_gravity_scale = 1, unload_time = 0, unload_viscosity = 0;
  HertzContact::Params packing_contact, packing_wall_contact;

  // Stage 2.
  Vec3 field{0, 0, 0};                   // T, at full strength
  // The field's rise (alignment.field_ramp_us): 0, a step; else linear over field_ramp
  // seconds, or exponential with that time constant.
  double field_ramp = 0;
  bool field_ramp_exponential = false;
  double field_pulse = INFINITY;         // s (alignment.field_pulse_us): the field is 0 from then on
  Vec3 field_at(double t) const;         // the applied field at stage 2 time t
  bool dipoles = true;                   // alignment.dipoles: false, no dipole-dipole interaction
  // particles.magnetization and anisotropy_field_T: with magnetization.induced(), every
  // moment is the energy minimum in the applied plus the neighbours' dipolar field
  // (core/magnetization.hpp); else sphere_moment along +-easy axis.
  Magnetization magnetization;
  std::optional<double> dipole_cutoff;   // m; nullopt: all pairs
  // alignment.mean_field "box": the demagnetising mean field of the bed beyond the cutoff
  // (core/mean_field.hpp) acts with the dipoles. Its prism (the container's base times the
  // bed's height at the start of stage 2) is set by set_mean_field_bed once the bed is known.
  bool mean_field = false;
  double mean_field_height = 0;  // m; 0: not set yet
  BoxMeanField::Params mean_field_box;
  bool easy_axes_from_packing = false;   // alignment.easy_axes "packing": spheres keep the packed axes
  double duration = 0;
  PlateauSpec plateau;
  double dt_alignment = 0;
  double sample_every = 0;
  double contact_time_alignment = 0;     // tau_c at the magnetic speed scale
  // Normal damping ratio of a particle contact resting under a head-to-tail dipole pull (or
  // its weight, if larger): SPEC §4 note, tiny; energy leaves by friction.
  double normal_damping_ratio = 0;

  double skin = 0;
  double max_overlap = 0;
  int dipole_every = 1;  // stage 2 steps per dipole evaluation (r-RESPA)
  int histogram_bins = 20;
  double contact_gap = 0;  // m, output.contact_gap_d: the packing figures' coordination within this gap
  std::uint64_t seed = 1;
};

// Derived constants and the `auto` time steps (docs/model.md). With figures_only, every
// constant but no per-body and per-sphere arrays: what validating a spec needs, without
// allocating for two million spheres; such a model cannot be stepped. shape: the clump's
// shape when the caller has it already (clump_shape(spec.particles)), else computed here.
Model build_model(const Spec& spec, bool figures_only = false, const ClumpShape* shape = nullptr);

// alignment.mean_field "box": the prism of the bed of this height (m, the top of its highest
// sphere at the start of stage 2) on the container's base, fixed for the run.
void set_mean_field_bed(Model& m, double height);

// With Model::sizes_vary: the per-body and per-sphere arrays renumbered as the bodies
// (new_index[old] = new, sort_spatially's); otherwise nothing to do.
void renumber_bodies(Model& m, const std::vector<int>& new_index);
// With Model::sizes_vary: the bodies' sizes put in the order of a stored bed (a packing or a
// checkpoint: its sphere radii, m). Throws std::invalid_argument naming
// particles.size_distribution if the stored sizes are not the model's.
void order_sizes_as(Model& m, const std::vector<double>& sphere_radius);

}  // namespace magalign
