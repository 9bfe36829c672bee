// The job spec as plain C++: what a user asks for, in the units of the JSON keys.
// Every default is the paper's (SPEC §1–§5, Table 1). Validation happens at the edge
// (server/spec_json.cpp); core/ only asserts.
#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

namespace magalign {

// One sphere of a custom clump, in units of the diameter d.
struct CustomSphere {
  std::array<double, 3> offset_d = {0.0, 0.0, 0.0};
  double radius_d = 0.5;
  bool operator==(const CustomSphere&) const = default;
};

// One class of a table of sizes (particles.size_distribution.table).
struct SizeClass {
  double diameter_d = 1.0;  // in units of particles.diameter_um
  double fraction = 1.0;    // share of the bodies (or of the volume), any positive weight
  bool operator==(const SizeClass&) const = default;
};

// The spread of sphere sizes (docs/model.md, Size distributions). The bed holds the
// distribution's N quantiles (stratified); the seed shuffles them among the bodies.
struct SizeDistributionSpec {
  std::string kind = "monodisperse";  // monodisperse, lognormal or table
  double gsd = 1.5;                   // lognormal: geometric standard deviation, > 1
  // lognormal: the distribution cut to these quantiles of the untruncated one.
  std::array<double, 2> truncate_quantiles = {0.01, 0.99};
  std::vector<SizeClass> table;       // table: its classes
  std::string fractions = "number";   // table: the fractions are of the bodies or of the volume
  bool operator==(const SizeDistributionSpec&) const = default;
};

struct ParticlesSpec {
  int count = 1000;
  double diameter_um = 1.0;  // the length unit d; a size distribution's median
  double density_g_cm3 = 7.5;                   // Table 1: sintered Nd-Fe-B
  double specific_magnetization_Am2_kg = 148.6;  // Table 1: sigma
  // A body is a sphere of diameter d or a rigid clump of spheres (docs/model.md, Clumps).
  std::string shape = "sphere";                 // sphere, dimer, rod, plate or custom
  double spacing_d = 1.0;                       // dimer, rod, plate: centre distance of neighbours
  int rod_spheres = 3;                          // rod: spheres in the line
  std::string plate_kind = "hexagon";           // plate: triangle (3 spheres) or hexagon (7)
  std::vector<CustomSphere> custom_spheres;     // custom: the spheres, shape frame
  std::array<double, 3> easy_axis_body = {0.0, 0.0, 1.0};  // shape frame, unit (the parser normalises)
  SizeDistributionSpec size_distribution;   // spheres only
  // How a sphere's moment answers the field (docs/model.md, Magnetisation): "rigid", |m| =
  // sigma * mass along the easy axis (the paper); "demag_limited", a multidomain sphere whose
  // moment along the easy axis follows the internal field up to saturation. Set, the
  // anisotropy field mu0 H_A (T) lets the moment turn out of the easy axis (Stoner-Wohlfarth);
  // unset, it stays on the axis. Either non-default: spheres only.
  std::string magnetization = "rigid";
  std::optional<double> anisotropy_field_T;
  // Set: the summary predicts the remanence B_r = alpha J_s V alpha_p (SPEC §6) with this
  // saturation polarisation J_s (T) and main-phase volume fraction V.
  std::optional<double> polarization_T;
  double phase_fraction = 1.0;
};

struct MaterialSpec {
  double youngs_modulus_GPa = 150.0;  // Table 1: E
  double kn_over_E = 0.733;           // Table 1: k_n = 0.733 E
  double kt_over_kn = 2.0 / 3.0;      // Table 1: k_t = 2/3 k_n
  double gamma_n_per_s_m = 5e7;       // Table 1: gamma_n, 1/(s m)
  double gammat_over_gamman = 2.0 / 7.0;
  double friction = 0.3;                     // mu between particles
  std::optional<double> wall_friction;       // unset: same as friction
  // Where the contact point sits for the relative velocity and the torques:
  // "overlap_middle" (R - delta/2, exact angular momentum) or "radius" (R, as LAMMPS
  // gran/hertz/history and fix wall/gran do; docs/lammps.md).
  std::string contact_lever = "overlap_middle";
  // Unset: the dashpot is gamma_n's (SPEC §4). Set: a normal dashpot that gives a head-on
  // impact this coefficient of restitution at any speed, in place of gamma_n (LAMMPS pair
  // granular damping coeff_restitution; docs/model.md); the tangential one is
  // gammat_over_gamman times it.
  std::optional<double> restitution;
  // Van der Waals adhesion between particles (docs/model.md, Cohesion), off at 0: the
  // Hamaker constant, the separation at which the force saturates (contact, DMT), and the
  // gap beyond which it is cut off.
  double hamaker_J = 0;
  double vdw_min_separation_nm = 0.4;
  double vdw_cutoff_d = 0.05;
  // Rolling resistance of particle and wall contacts (docs/model.md, Rolling resistance), off
  // at 0: the slider's coefficient mu_r (torque cap mu_r R_eff F_n), the spring's and the
  // dashpot's scale against the tangential ones.
  double rolling_friction = 0;
  double rolling_stiffness_over_kt = 1;
  double rolling_damping_over_gammat = 1;
};

// The gas around the particles (docs/model.md, Stokes drag).
struct MediumSpec {
  double viscosity_Pa_s = 0;  // 0: vacuum (the paper); air 1.8e-5
};

struct ContainerSpec {
  double side_d = 10.0;             // square base, in particle diameters
  double initial_height_d = 200.0;  // lid start height, in diameters
};

// The lid's speeds under packing.protocol "fast" when the spec does not give them.
inline constexpr double kFastLidSpeed_m_s = 20.0, kFastLidSlowSpeed_m_s = 2.0;

struct PackingSpec {
  double filling_density_g_cm3 = 3.4;  // target rho_f; the lid stops at h = N m / (rho_f side^2)
  double gravity_m_s2 = 9.81;          // along -z
  // Under packing.protocol "fast" the spec parser takes kFastLidSpeed_m_s and
  // kFastLidSlowSpeed_m_s when these keys are absent.
  double lid_speed_m_s = 5.0;          // fast lid while far above its final height
  double lid_slow_speed_m_s = 0.5;     // slow lid for the last slow_zone_d
  double slow_zone_d = 5.0;
  double settle_rms_speed_m_s = 1e-4;  // settled when the rms body speed falls below this
  double settle_max_us = 5000.0;       // or after this long with the lid at its final height
  double impact_steps = 10.0;          // auto dt: an impact at the current top speed lasts this many steps
  std::optional<double> dt_s;          // unset: auto (impact rule, capped by the resting-contact rule)
  // The protocol (docs/model.md, Stage 1): "fast" settles the bed under gravity_scale × g,
  // then brings gravity down to g over unload_us with its contacts damped to damping_ratio and
  // a Stokes drag of unload_viscosity_Pa_s, and lets it settle under g with the damped
  // contacts; "paper" is the paper's, 1 g and the material's damping throughout (the four
  // keys below then take no part).
  std::string protocol = "paper";
  double gravity_scale = 1e4;           // "fast": the settling gravity in units of gravity_m_s2
  double damping_ratio = 0.3;           // "fast": from the unloading on; of the dt rule's resting contact under g
  double unload_viscosity_Pa_s = 1e-3;  // "fast": the unloading's Stokes drag (water's viscosity)
  double unload_us = 10.0;              // "fast": gravity from gravity_scale × g down to g over this long
};

struct PlateauSpec {
  bool enabled = false;
  double window_us = 0.5;      // compare the mean alpha of the last two windows
  double tolerance = 1e-3;     // stop when they differ by less than this
};

struct AlignmentSpec {
  double field_T = 1.4;
  std::array<double, 3> field_direction = {0.0, 0.0, 1.0};  // normalised by the parser
  double duration_us = 3.0;
  PlateauSpec plateau;
  std::optional<double> dt_s;                   // unset: auto (contact-time rule, magnetic speed)
  std::optional<double> dipole_cutoff_d = 2.5;  // unset ("none"): all pairs interact
  // "box": the demagnetising mean field of the bed beyond the cutoff, mu0 (1/3 - N) M of a
  // uniformly magnetised prism (docs/model.md, Mean field beyond the cutoff); "none": the
  // cutoff's remainder is left out (the paper).
  std::string mean_field = "none";
  // Spheres' easy axes at the start: "random" (drawn from the seed, SPEC §5) or "packing"
  // (as the packing file holds them: a bed imported with its moments, docs/lammps.md).
  std::string easy_axes = "random";
  // false: no dipole-dipole interaction at all (the field still turns every moment).
  bool dipoles = true;
  // The field's rise from 0 at t = 0: 0 is the paper's step; "linear" reaches field_T at
  // field_ramp_us, "exponential" is B (1 - exp(-t / field_ramp_us)).
  double field_ramp_us = 0;
  std::string field_ramp = "linear";
  // unset ("none"): the field stays on to the end; else it is switched off (to 0 at once)
  // field_pulse_us after it came on, and the run goes on in zero field.
  std::optional<double> field_pulse_us;
};

struct NumericsSpec {
  double skin_d = 0.1;            // Verlet skin, in diameters
  double contact_steps = 50.0;    // tau_c >= contact_steps * dt (SPEC §5)
  double max_overlap_d = 0.1;     // larger overlap = numerical blow-up
  // Stage 2: the dipole forces are evaluated every this many steps and act as impulses
  // between (r-RESPA; docs/model.md); contacts, walls and the field every step.
  int dipole_every = 10;
  // Threads of one run; 0 ("auto"): what the machine (or the daemon's share) allows. The
  // result does not depend on it.
  int threads = 0;
};
inline constexpr int kMaxThreads = 256;

struct OutputSpec {
  double sample_every_us = 0.01;          // stage 2 series interval
  double packing_sample_every_us = 1.0;   // stage 1 series interval
  int histogram_bins = 20;                // cos(phi) histogram in the summary
  int snapshot_count = 10;                // stage 2 frames for pictures, evenly spaced, plus t = 0
  std::optional<double> snapshot_every_us;  // unset ("auto"): duration / snapshot_count
  // The packing figures' second coordination number counts pairs closer than this gap.
  double contact_gap_d = 0.01;
};

struct Spec {
  std::string name;
  std::uint64_t seed = 1;
  // What runs the model: "magalign" (this engine) or "lammps" (the deck of docs/lammps.md
  // run by LAMMPS under MPI; the results come back as this engine's would).
  std::string engine = "magalign";
  ParticlesSpec particles;
  MaterialSpec material;
  MediumSpec medium;
  ContainerSpec container;
  PackingSpec packing;
  AlignmentSpec alignment;
  NumericsSpec numerics;
  OutputSpec output;
};

}  // namespace magalign
