// The per-step state (MuJoCo's mjData) and the step: neighbours, contacts, dipoles, walls,
// field, integrate. The force loops are core/pair_loop.hpp, their evaluators
// core/evaluators.hpp, the figures of a state core/observables.hpp.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "model.hpp"
#include "neighbour_grid.hpp"
#include "records.hpp"
#include "thread_team.hpp"

namespace magalign {

// Outputs of the last force evaluation that observables need.
struct ForceStats {
  double e_elastic = 0, e_dipolar = 0, e_zeeman = 0;  // e_dipolar: the pairs and alignment.mean_field's E_mf
  long contacts = 0, sliding = 0;  // particle-particle
  double max_overlap = 0;
  int worst_i = -1, worst_j = -1;  // the pair (or sphere and wall: j = -1 - wall) of max_overlap
};

struct State {
  // Bodies.
  std::vector<Vec3> x;      // (n_bodies x 3) centre of mass, m
  std::vector<Vec3> v;      // (n_bodies x 3) m/s
  std::vector<Quat> q;      // (n_bodies) body-to-world rotation
  std::vector<Vec3> w;      // (n_bodies x 3) angular velocity, rad/s
  std::vector<Vec3> lb;     // (n_bodies x 3) clumps: angular momentum in the body frame, kg m^2/s (empty for spheres)
  std::vector<Vec3> f;      // (n_bodies x 3) force of the last evaluation, N: every force but the dipoles'
  std::vector<Vec3> tau;    // (n_bodies x 3) torque about the centre of mass, N m: likewise
  // The dipole forces and torques of their last evaluation (stage 2; empty otherwise): with
  // Model::dipole_every = k they act as impulses every k steps (r-RESPA, docs/model.md).
  std::vector<Vec3> f_slow, tau_slow;  // (n_bodies x 3)
  std::vector<double> moment_sign;  // (n_bodies) +1/-1: which way along the easy axis m points
  // Stage 2 with induced moments and dipoles (Model::magnetization): the neighbours' dipolar
  // field at each sphere, T, of the last dipole evaluation; empty otherwise.
  std::vector<Vec3> b_dip;  // (n_spheres x 3)
  // Spheres (empty when every body is one sphere: then the body arrays are used).
  std::vector<Vec3> xs, vs, ws, fs, ts;  // (n_spheres x 3)
  std::vector<Vec3> ms;     // (n_spheres x 3) world moments, A m^2 (always filled)
  // Walls: Model::walls (x=0, x=side, y=0, y=side, z=0 (floor), z=lid).
  std::vector<Vec3> wall_history;          // (n_spheres*walls x 3) tangential springs, m
  std::vector<std::uint8_t> wall_touching; // (n_spheres) bit k set while touching wall k
  std::vector<Vec3> wall_rolling;          // (n_spheres*walls x 3) rolling springs, m (rolling resistance; else empty)
  double lid_z = 0, lid_vz = 0;
  NeighbourList neighbours;         // contact range (2 R_max + skin), with the springs
  NeighbourList dipole_neighbours;  // dipole range (r_c + skin) in stage 2; empty otherwise
  ForceStats stats;  // of the last force evaluation
  double time = 0;   // stage time, s
  long step = 0;     // steps in this stage
};

// Sphere positions: the body arrays when every body is one sphere.
inline const Vec3* sphere_positions(const Model& m, const State& s) {
  return m.spheres_are_bodies ? s.x.data() : s.xs.data();
}

class Engine {
 public:
  // dipoles: stage 2, with the dipole list and pair forces unless Model::dipoles is false;
  // field_on: the field torque; threads:
  // how many threads share the loops (the result does not depend on it).
  Engine(const Model& model, State state, bool dipoles, bool field_on, int threads = 1);

  const Model& model() const { return *model_; }
  const State& state() const { return st_; }
  State& state() { return st_; }

  void set_threads(int threads) { team_.resize(threads); }
  // Gravity in units of Model::gravity (stage 1's fast protocol settles under more of it).
  void set_gravity_scale(double scale) { gravity_scale_ = scale; }
  double gravity_scale() const { return gravity_scale_; }
  // Stage 1: the packing contacts (Model::packing_contact, packing_wall_contact) in place of
  // the material's, from the fast protocol's unloading on.
  void set_packing_damping(bool on);
  // Stage 1: a Stokes drag of this viscosity (Pa s) on every sphere besides the medium's
  // (the fast protocol's unloading; 0: none).
  void set_packing_viscosity(double viscosity) { packing_viscosity_ = viscosity; }
  double packing_viscosity() const { return packing_viscosity_; }
  int threads() const { return team_.size(); }

  // One velocity-Verlet step of length dt; with dipoles, the dipole forces kick at the start
  // and end of every cycle of Model::dipole_every steps (State::step counts them). Returns an
  // empty string, or why it blew up.
  std::string step(double dt, StageTimes& times);
  // Refresh sphere positions, velocities and moments from the bodies (after the state was
  // changed from outside).
  void sync_spheres();
  // Forces and torques at the current positions, the dipoles' too, the neighbour lists
  // rebuilt first where spheres have moved too far (at the start of a stage; steps do the
  // same within); dt is the stage's step, by which the tangential springs advance. Empty, or
  // why it blew up.
  std::string compute_forces(double dt, StageTimes& times) { return forces(dt, times, dipoles_, 0.0, st_.time); }

  // The figures of the state (core/observables.hpp).
  Sample observe(Stage stage) const;
  Frame frame(Stage stage) const;
  std::vector<double> cos_histogram(int bins) const;
  double rms_speed() const;
  double max_speed() const;

 private:
  // The sums of one pair loop per block of rows (core/pair_loop.hpp): block b's own spheres,
  // then its ghosts (the partners beyond the block, in sphere order), so that a step zeroes
  // and adds up only what the pairs can write; added up per sphere in block order, so that
  // the sums never depend on which thread ran a block. Block b's entries start at
  // first_sphere(b) + ghost_at[b] in f and t, its ghosts' at first_sphere(b + 1) + ghost_at[b].
  struct PairSums {
    std::vector<Vec3> f, t;         // the blocks' entries one after another
    std::vector<int> ghost;         // the blocks' ghosts one after another
    std::vector<int> ghost_at;      // (blocks + 1) where block b's ghosts start; empty: not sized yet
    std::vector<int> ghost_cut;     // (blocks x (blocks + 1)) [b][c]: block b's first ghost in block c or later
    std::vector<int> entry;         // (list pairs) the partner's entry in its block's f and t
    size_t span = 0;                // the blocks from their first sphere to their last partner: how far the numbering has mixed
    std::vector<ForceStats> stats;  // (blocks)
    std::vector<double> energy;     // (blocks)
  };

  // forces at stage time `time`, and with kick_dt > 0 the closing half-kick of a step of
  // that length.
  std::string forces(double dt, StageTimes& times, bool dipoles_due, double kick_dt, double time);
  std::string rebuild_if_needed(double displacement2, StageTimes& times);
  void dipole_forces(double time);
  // Induced moments: the dipolar fields and moments solved together (fixed-point iteration,
  // docs/model.md) at stage time `time`.
  void magnetize(double time);
  Vec3 mean_field() const;  // alignment.mean_field: B_mf of the current moments (T)
  void sync_block(int block, double time);  // sync_spheres for one block's spheres
  void set_moment(int sphere, double time);  // an induced moment (core/magnetization.hpp)
  void size_sums(PairSums& sums, const NeighbourList& list) const;
  template <class MakePair>
  void pair_sums(const NeighbourList& list, PairSums& sums, MakePair make_pair);
  void add_sums(const PairSums& sums, int block, Vec3* f, Vec3* t) const;
  void kick(int body, double half, bool slow);         // a clump
  void kick_block(int block, double half, bool slow);  // a block of spheres that are bodies
  int blocks() const { return static_cast<int>(block_body_.size()) - 1; }
  int first_sphere(int block) const { return block_body_[block] * model_->spheres_per_body; }

  const Model* model_;
  State st_;
  // stage_two_: the constructor's dipoles (the bodies keep their numbering); dipoles_: and
  // the model has dipole-dipole interaction.
  bool stage_two_, dipoles_, field_on_;
  bool mean_field_ = false;  // dipoles_ and Model::mean_field
  // The contact laws in use: the material's, or in stage 1 the packing ones.
  const HertzContact::Params *contact_, *wall_contact_;
  double gravity_scale_ = 1;
  double packing_viscosity_ = 0;
  double contact_cutoff_, dipole_cutoff_;  // list ranges including the skin
  std::vector<double> inv_mass_;    // (n_bodies)
  std::vector<Vec3> inv_inertia_;   // (n_bodies x 3) principal, body frame
  // Spheres that are bodies: 1/m and 1/I of each, three times, beside v and w (kick_block).
  std::vector<double> kick_mass_, kick_inertia_;
  ThreadTeam team_;
  // The fixed partition of the loops: block b holds bodies block_body_[b] ... block_body_[b+1]-1
  // and their spheres. It depends on the bed only (DESIGN §14).
  std::vector<int> block_body_;
  PairSums contact_sums_, dipole_sums_;
  std::vector<Vec3> fd_, td_;          // clumps: dipole forces and torques per sphere (n_spheres x 3)
  // Induced moments: each sphere's self- and anisotropy energy (n_spheres), set with its
  // moment; the pair loop's unused force sums of the field pass (n_spheres x 3); the
  // largest moment change of each block in an iteration.
  std::vector<double> moment_energy_;
  std::vector<Vec3> field_scratch_;
  std::vector<double> moment_change_;
  std::vector<ForceStats> wall_stats_;  // (blocks)
  std::vector<double> mean_field_energy_;  // (blocks) E_mf's share of each block's spheres; mean field only
  std::vector<double> wall_energy_, zeeman_energy_, moved2_;  // (blocks)
  std::vector<std::array<double, 3>> block_s_;  // (blocks) thread seconds of a task's parts
  StageTimes scratch_times_;                    // of work outside the stages' clocks
};

// Bodies at rest at x with orientations q (n_bodies each), moments along +ê, the lid at the
// container's initial height.
State state_at_rest(const Model& m, std::vector<Vec3> x, std::vector<Quat> q);

// Renumbers the bodies in the order of a grid of one-diameter cells, the bed's longest axis
// slowest, so that neighbours sit close in memory; a body's spheres move with it. Returns
// the renumbering (new_index[old] = new), for renumber_bodies of a model whose sizes vary.
std::vector<int> sort_spatially(const Model& m, State& s);

// A uniformly random rotation from three uniforms in [0, 1) (Shoemake).
Quat random_rotation(double u1, double u2, double u3);

}  // namespace magalign
