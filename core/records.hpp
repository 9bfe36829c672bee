// The plain records a run hands out: samples, frames, progress, per-stage times, the summary
// and the run's status. No behaviour but their names and a rate; the engine and the
// protocol fill them.
#pragma once

#include <array>
#include <string>
#include <vector>

namespace magalign {

enum class Stage { packing = 1, alignment = 2, done = 3 };
const char* stage_name(Stage s);

// One row of a time series (SPEC §6). Energies in J, lengths in diameters.
struct Sample {
  Stage stage = Stage::packing;
  long step = 0;
  double t_s = 0;  // stage time: 0 when the stage starts (stage 2: when the field switches on)
  double alpha = 0, p2 = 0;
  double ke_trans_J = 0, ke_rot_J = 0;
  double e_zeeman_J = 0, e_dipolar_J = 0, e_elastic_J = 0, e_gravity_J = 0;
  double coordination = 0;      // mean contacts per body (walls not counted)
  double max_overlap_d = 0;     // largest overlap, particles and walls
  double sliding_fraction = 0;  // share of particle contacts at the Coulomb limit
  double bed_height_d = 0;      // top of the highest sphere
  double packing_fraction = 0;  // sphere volume / (side^2 x bed height)
  double lid_height_d = 0;
  double rms_speed_m_s = 0;
  // The moments (docs/model.md, Magnetisation): sum m_i . B^ / sum |m_i|, the alignment of the
  // moments in the field (alpha is that of the easy axes, what remains once the field is
  // off); and sum m_i . B^ / sum m_s,i, the in-field magnetisation over saturation. Both equal
  // alpha for rigid moments.
  double alpha_moment = 0, magnetization = 0;
};

// Where every sphere is and which way its moment points at one instant: what a picture of
// the bed needs, and nothing of the engine's internals.
struct Frame {
  Stage stage = Stage::alignment;
  long step = 0;
  double t_s = 0;  // stage time
  double alpha = 0;
  double side_m = 0, lid_m = 0;                    // container [0, side]^2 x [0, lid]
  std::array<double, 3> field_dir = {0, 0, 1};     // unit
  std::vector<std::array<double, 3>> centre_m;     // (n_spheres x 3)
  std::vector<std::array<double, 3>> moment_dir;   // (n_spheres x 3) unit, along +-easy axis
  std::vector<double> radius_m;                    // (n_spheres)
  std::vector<int> body;                           // (n_spheres) owning body
};

struct Progress {
  Stage stage = Stage::packing;
  double fraction = 0;  // 0..1 over the whole run
  double alpha = 0;
  double t_s = 0;       // stage time
  long step = 0;        // steps done in this stage
};

// Wall-clock seconds per named phase of a step (DESIGN §6): neighbour lists, the contact
// and the dipole pair loops, the walls, the applied fields (magnetic and gravity), the
// integrator (with the sums of sphere forces into bodies), and the samples.
struct StageTimes {
  double neighbours_s = 0, contacts_s = 0, dipoles_s = 0, walls_s = 0, field_s = 0,
         integrate_s = 0, observe_s = 0, total_s = 0;
  long steps = 0;
  double particle_steps_per_s(int n_bodies) const;
};

struct Summary {
  int n_bodies = 0;
  // stage 1
  double dt_packing_s = 0;      // largest stage 1 step (the resting-contact rule, or fixed)
  double dt_packing_min_s = 0;  // smallest stage 1 step the impact rule took
  long steps_packing = 0;
  double lid_height_d = 0, bed_height_d = 0;
  double packing_fraction_lid = 0;  // sphere volume / volume under the lid
  double packing_fraction_bed = 0;  // sphere volume / volume under the bed top
  double coordination_packed = 0;
  // The bulk of the bed: sphere volume between 1 d above the floor and 2 d below the bed top
  // over that volume (0 for a bed under 3 d); the packing fraction of each 1 d slice from the
  // floor up; contacts per body counting gaps below output.contact_gap_d (docs/model.md).
  double packing_fraction_bulk = 0;
  std::vector<double> packing_fraction_slices;
  double coordination_packed_gap = 0;
  bool settled = false;             // false: stage 1 ended on settle_max_us
  double packing_time_s = 0;        // simulated
  double rms_speed_packed_m_s = 0;
  // stage 2
  double dt_alignment_s = 0;
  long steps_alignment = 0;
  double alignment_time_s = 0;  // simulated
  bool plateaued = false;
  double alpha_initial = 0, alpha_final = 0, alpha_max = 0, p2_final = 0;
  double t90_s = -1;  // first time alpha reached alpha_0 + 0.9 (alpha_final - alpha_0); -1 if never
  double t90_stay_s = -1;  // the last entry into that band (alpha stays there from then on); -1 if none
  double alpha_mean_last10 = 0;  // mean alpha of the samples in the last 10 % of stage 2
  double alpha_moment_final = 0, magnetization_final = 0;  // the last sample's (Sample)
  // Predicted remanence B_r = alpha_mean_last10 J_s V alpha_p (SPEC §6; alpha_p the packing
  // fraction under the lid) when particles.polarization_T gives J_s; -1 otherwise.
  double remanence_T = -1;
  std::vector<double> cos_histogram;  // final cos(phi) counts, bins over [-1, 1]
  double coordination_final = 0, sliding_fraction_final = 0;
  // A size distribution's bodies in three classes of equal count by diameter (smallest first):
  // each class's mean diameter in d and its alpha (|m|-weighted); empty for equal spheres.
  std::vector<double> size_class_diameter_d, alpha_by_size_class;
  // contact physics worth reporting (SPEC §4 note)
  double normal_damping_ratio = 0;  // gamma_n m_eff sqrt(R delta) / (2 sqrt(k m_eff)) at rest overlap
  double contact_time_alignment_s = 0;
  // cost
  StageTimes time_packing, time_alignment;
};

enum class RunStatus { completed, cancelled, failed };
const char* status_name(RunStatus s);

struct RunResult {
  RunStatus status = RunStatus::completed;
  std::string reason;  // failed: what blew up; cancelled: "cancelled"
  Stage stage = Stage::packing;
  long step = 0;
};

}  // namespace magalign
