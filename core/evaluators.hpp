// The forces of a step as evaluators for the loops of core/pair_loop.hpp: each reads what it
// needs of the model and the state and hands the physics to its stateless kernel
// (HertzContact, DipoleDipole, FieldTorque). Engine::compute_forces registers them.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <numbers>
#include <vector>

#include "engine.hpp"
#include "model.hpp"
#include "pair_loop.hpp"

namespace magalign {

// A batch of contacts on plain arrays for the vectorised kernel (HertzContact::Input's fields
// and the spring in, Result's out), of sphere pairs or of spheres and walls.
struct ContactBatch {
  static constexpr int kSize = PairBatch::kSize;
  int n = 0;
  int i[kSize], k[kSize];  // walls: the sphere and the wall (pairs: in their PairBatch)
  double nx[kSize], ny[kSize], nz[kSize], delta[kSize], li[kSize], lj[kSize], r_eff[kSize], m_eff[kSize];
  double vix[kSize], viy[kSize], viz[kSize], vjx[kSize], vjy[kSize], vjz[kSize];
  double wix[kSize], wiy[kSize], wiz[kSize], wjx[kSize], wjy[kSize], wjz[kSize];
  double hx[kSize], hy[kSize], hz[kSize];  // the springs; after the kernel, as they are after the step
  double fx[kSize], fy[kSize], fz[kSize], tix[kSize], tiy[kSize], tiz[kSize], tjx[kSize], tjy[kSize], tjz[kSize];
  double u[kSize], fn[kSize], sliding[kSize];  // energy, |F_n|, 1 while sliding
  double ri[kSize], rj[kSize], mi[kSize], mj[kSize];  // pairs: the spheres' radii and masses
};

// HertzContact::kernel over a batch's n contacts, in vector units (evaluators.cpp). Contacts
// that do not overlap come out with figures the caller throws away.
void contact_batch(const HertzContact::Params& law, double dt, ContactBatch& c);
// The geometry of b's pairs into c, from r and the radii and masses: the normal, the overlap,
// the levers to the contact point (at the middle of the overlap, or with lever_at_radius at
// the radius), R_eff and m_eff.
void pair_geometry(bool lever_at_radius, const PairBatch& b, ContactBatch& c);

// Hertz contacts over the contact list, with its tangential springs (SPEC §4), and the van der
// Waals adhesion of material.hamaker_J (within its range beyond contact too).
struct ContactPairs {
  const Model& m;
  const HertzContact::Params& law;  // the stage's (Model::contact or packing_contact)
  NeighbourList& list;  // springs and touching flags, by list slot
  const Vec3* v;        // (n_spheres x 3)
  const Vec3* w;        // (n_spheres x 3)
  double dt;            // the springs advance by v_t dt
  ForceStats& stats;
  static constexpr const Vec3* partner_vector = nullptr;

  bool interacts(int i, int j, int k, double r2) {
    const double reach = m.sphere_radius[i] + m.sphere_radius[j];
    if (r2 < reach * reach) return true;
    if (list.touching[k]) {  // parted
      list.touching[k] = 0, list.history[k].setZero();
      if (!list.rolling.empty()) list.rolling[k].setZero();
    }
    // Adhesion reaches beyond contact (the list's range covers it: Engine).
    const double range = reach + m.vdw.cutoff;
    return m.vdw.cutoff > 0 && r2 < range * range;
  }

  // The pairs' inputs gathered, the contact kernel run over the batch in vector units
  // (evaluators.cpp), then what is per pair: the springs, rolling, the figures, adhesion.
  void evaluate(PairBatch& b) {
    ContactBatch c;
    for (int p = 0; p < b.n; ++p) {
      const int i = b.i[p], j = b.j[p];
      c.ri[p] = m.sphere_radius[i], c.rj[p] = m.sphere_radius[j];
      c.mi[p] = m.body_mass[m.sphere_body[i]], c.mj[p] = m.body_mass[m.sphere_body[j]];
      c.vix[p] = v[i].x(), c.viy[p] = v[i].y(), c.viz[p] = v[i].z();
      c.vjx[p] = v[j].x(), c.vjy[p] = v[j].y(), c.vjz[p] = v[j].z();
      c.wix[p] = w[i].x(), c.wiy[p] = w[i].y(), c.wiz[p] = w[i].z();
      c.wjx[p] = w[j].x(), c.wjy[p] = w[j].y(), c.wjz[p] = w[j].z();
      const Vec3& h = list.history[b.k[p]];
      c.hx[p] = h.x(), c.hy[p] = h.y(), c.hz[p] = h.z();
    }
    c.n = b.n;
    pair_geometry(m.lever_at_radius, b, c);
    contact_batch(law, dt, c);
    for (int p = 0; p < b.n; ++p) {
      const int i = b.i[p], j = b.j[p], k = b.k[p];
      const double delta = c.delta[p];
      const Vec3 n(c.nx[p], c.ny[p], c.nz[p]);
      if (delta > 0) {
        list.touching[k] = 1;
        list.history[k] = Vec3(c.hx[p], c.hy[p], c.hz[p]);
        b.set(p, Vec3(c.fx[p], c.fy[p], c.fz[p]), Vec3(c.tix[p], c.tiy[p], c.tiz[p]), Vec3(c.tjx[p], c.tjy[p], c.tjz[p]),
              c.u[p]);
        if (m.rolling.mu > 0)
          add_rolling(b, p, n, c.r_eff[p], c.m_eff[p], delta, w[i], w[j], c.fn[p], list.rolling[k]);
        ++stats.contacts;
        stats.sliding += c.sliding[p] > 0;
        if (delta > stats.max_overlap) stats.max_overlap = delta, stats.worst_i = i, stats.worst_j = j;
      } else {  // within the adhesive range only
        b.set(p, Vec3::Zero(), Vec3::Zero(), Vec3::Zero(), 0.0);
      }
      if (m.vdw.hamaker > 0) add_adhesion(b, p, n, c.r_eff[p], -delta);
    }
  }

  // Rolling resistance: torques only, its spring's energy into the pair's.
  void add_rolling(PairBatch& b, int p, const Vec3& n, double r_eff, double m_eff, double delta, const Vec3& w_i,
                   const Vec3& w_j, double fn, Vec3& xi) const {
    const auto r = RollingResistance::evaluate(m.rolling, law, n, r_eff, m_eff, delta, w_i, w_j, fn, xi, dt);
    b.tix[p] += r.torque_i.x(), b.tiy[p] += r.torque_i.y(), b.tiz[p] += r.torque_i.z();
    b.tjx[p] -= r.torque_i.x(), b.tjy[p] -= r.torque_i.y(), b.tjz[p] -= r.torque_i.z();
    b.u[p] += r.energy;
  }

  // Van der Waals attraction along the normal, its potential into the pair's energy.
  void add_adhesion(PairBatch& b, int p, const Vec3& n, double r_eff, double gap) const {
    const auto a = VanDerWaals::evaluate(m.vdw, r_eff, gap);
    b.fx[p] -= a.attraction * n.x(), b.fy[p] -= a.attraction * n.y(), b.fz[p] -= a.attraction * n.z();
    b.u[p] += a.energy;
  }
};

// Point dipoles over the dipole list, within the cutoff (SPEC §3).
struct DipolePairs {
  const Vec3* partner_vector;  // (n_spheres x 3) world moments, A m^2
  double cutoff2;              // m^2; infinity: every listed pair

  bool interacts(int, int, int, double r2) const { return r2 < cutoff2; }
  void evaluate(PairBatch& b) const;  // vectorised (evaluators.cpp)
};

// The dipolar field of each moment at its partners over the dipole list, within the cutoff:
// for induced moments (core/magnetization.hpp). The field at i goes into the torque slot of
// i and the field at j into j's; no force, no energy.
struct DipoleFieldPairs {
  const Vec3* partner_vector;  // (n_spheres x 3) world moments, A m^2
  double cutoff2;              // m^2; infinity: every listed pair

  bool interacts(int, int, int, double r2) const { return r2 < cutoff2; }
  void evaluate(PairBatch& b) const {
    for (int p = 0; p < b.n; ++p) {
      const Vec3 r(b.rx[p], b.ry[p], b.rz[p]);
      const Vec3 mi(b.px[p], b.py[p], b.pz[p]), mj(b.qx[p], b.qy[p], b.qz[p]);
      b.set(p, Vec3::Zero(), dipole_field(r, mj), dipole_field(r, mi), 0.0);
    }
  }
};

// The walls of the model, each a Hertz contact partner of infinite mass and radius with its
// own spring per sphere (docs/model.md).
class WallContacts {
 public:
  static constexpr int kMaxWalls = 8;  // the bits of a touching mask

  // law: the stage's wall contacts (Model::wall_contact or packing_wall_contact); rolling:
  // (n_spheres * walls x 3) the rolling springs, with Model::rolling on (else nullptr).
  WallContacts(const Model& m, const HertzContact::Params& law, const Vec3* x, const Vec3* v, const Vec3* w,
               double lid_z, double lid_vz, Vec3* history, std::uint8_t* touching, double dt, ForceStats& stats,
               Vec3* rolling = nullptr)
      : m_(m), law_(law), radius_(m.sphere_radius.data()), x_(x), v_(v), w_(w), history_(history), rolling_(rolling),
        touching_(touching), dt_(dt), stats_(stats),
        walls_(static_cast<int>(m.walls.size())) {
    // Where each wall is and how fast it moves in this evaluation: the lid's from the state.
    for (int k = 0; k < walls_; ++k) {
      const Wall& wall = m.walls[k];
      axis_[k] = wall.axis;
      sign_[k] = wall.sign;
      position_[k] = wall.lid ? lid_z : wall.position;
      normal_[k] = wall.normal();
      velocity_[k] = wall.lid ? Vec3(0, 0, lid_vz) : Vec3::Zero();
      if (wall.sign > 0) low_[wall.axis] = std::max(low_[wall.axis], position_[k]);
      else high_[wall.axis] = std::min(high_[wall.axis], position_[k]);
    }
  }

  // Spheres touching a wall, or within their radius of one.
  bool acts_on(int i) const {
    const Vec3& p = x_[i];
    const double room = std::min(std::min(std::min(p.x() - low_.x(), high_.x() - p.x()),
                                          std::min(p.y() - low_.y(), high_.y() - p.y())),
                                 std::min(p.z() - low_.z(), high_.z() - p.z()));
    return (touching_[i] != 0) | (room < radius_[i]);
  }

  // The contacts of the spheres take[0 ... count-1] with the walls, in sphere and then wall
  // order, through the vectorised kernel a batch at a time.
  void evaluate_batch(const int* take, int count, Vec3* f, Vec3* t, double& energy) {
    ContactBatch& c = batch_;
    c.n = 0;
    for (int s = 0; s < count; ++s) {
      const int i = take[s];
      const double ri = radius_[i];
      unsigned bits = touching_[i];
      const Vec3& p = x_[i];
      const double mi = m_.body_mass[m_.sphere_body[i]];
      Vec3* springs = history_ + static_cast<size_t>(i) * walls_;
      for (int k = 0; k < walls_; ++k) {
        const unsigned bit = 1u << k;
        const double delta = ri - sign_[k] * (p[axis_[k]] - position_[k]);
        if (delta <= 0) {
          if (bits & bit) {
            bits &= ~bit, springs[k].setZero();
            if (rolling_) rolling_[static_cast<size_t>(i) * walls_ + k].setZero();
          }
          continue;
        }
        bits |= bit;
        // A wall: the partner of infinite mass and radius, at rest or moving as the lid.
        const int e = c.n++;
        c.i[e] = i, c.k[e] = k;
        c.nx[e] = normal_[k].x(), c.ny[e] = normal_[k].y(), c.nz[e] = normal_[k].z(), c.delta[e] = delta;
        c.li[e] = m_.lever_at_radius ? ri : ri - 0.5 * delta, c.lj[e] = 0.0, c.r_eff[e] = ri, c.m_eff[e] = mi;
        c.vix[e] = v_[i].x(), c.viy[e] = v_[i].y(), c.viz[e] = v_[i].z();
        c.vjx[e] = velocity_[k].x(), c.vjy[e] = velocity_[k].y(), c.vjz[e] = velocity_[k].z();
        c.wix[e] = w_[i].x(), c.wiy[e] = w_[i].y(), c.wiz[e] = w_[i].z(), c.wjx[e] = 0.0, c.wjy[e] = 0.0, c.wjz[e] = 0.0;
        c.hx[e] = springs[k].x(), c.hy[e] = springs[k].y(), c.hz[e] = springs[k].z();
        if (c.n == ContactBatch::kSize) flush(f, t, energy);
      }
      touching_[i] = static_cast<std::uint8_t>(bits);
    }
    if (c.n) flush(f, t, energy);
  }

 private:
  // The kernel over the batch, then each contact's spring, force, torque, energy, rolling
  // and figures in the batch's order.
  void flush(Vec3* f, Vec3* t, double& energy) {
    ContactBatch& c = batch_;
    contact_batch(law_, dt_, c);
    for (int e = 0; e < c.n; ++e) {
      const int i = c.i[e], k = c.k[e];
      history_[static_cast<size_t>(i) * walls_ + k] = Vec3(c.hx[e], c.hy[e], c.hz[e]);
      f[i] += Vec3(c.fx[e], c.fy[e], c.fz[e]);
      t[i] += Vec3(c.tix[e], c.tiy[e], c.tiz[e]);
      energy += c.u[e];
      if (rolling_) {  // a wall: R_eff = R_i, m_eff = m_i, at rest
        const auto r = RollingResistance::evaluate(m_.rolling, law_, normal_[k], c.r_eff[e], c.m_eff[e], c.delta[e],
                                                   w_[i], Vec3::Zero(), c.fn[e],
                                                   rolling_[static_cast<size_t>(i) * walls_ + k], dt_);
        t[i] += r.torque_i;
        energy += r.energy;
      }
      if (c.delta[e] > stats_.max_overlap) stats_.max_overlap = c.delta[e], stats_.worst_i = i, stats_.worst_j = -1 - k;
    }
    c.n = 0;
  }

  const Model& m_;
  const HertzContact::Params& law_;
  const double* radius_;  // (n_spheres)
  const Vec3* x_;  // (n_spheres x 3)
  const Vec3* v_;
  const Vec3* w_;
  Vec3* history_;           // (n_spheres * walls x 3)
  Vec3* rolling_;           // (n_spheres * walls x 3) or nullptr
  std::uint8_t* touching_;  // (n_spheres) bit k while touching wall k
  double dt_;
  ForceStats& stats_;
  int walls_;
  int axis_[kMaxWalls];
  double sign_[kMaxWalls], position_[kMaxWalls];
  Vec3 normal_[kMaxWalls], velocity_[kMaxWalls];
  // The box the walls leave free, per axis: the innermost wall facing + and facing -.
  Vec3 low_ = Vec3::Constant(-INFINITY), high_ = Vec3::Constant(INFINITY);
  ContactBatch batch_;
};

// Torque and Zeeman energy of every moment in the applied field (SPEC §2).
struct FieldTorques {
  const Vec3* moment;  // (n_spheres x 3)
  Vec3 field;          // T

  bool acts_on(int) const { return true; }
  void evaluate(int i, Vec3&, Vec3& t, double& energy) const {
    const auto z = FieldTorque::evaluate(moment[i], field);
    t += z.torque;
    energy += z.energy;
  }
};

// The bed's mean field beyond the dipole cutoff on every moment (alignment.mean_field,
// core/mean_field.hpp): torque m x B_mf, and each moment's half of the pair-like energy,
// -1/2 m . B_mf, so that the spheres' shares add up to E_mf.
struct MeanFieldTorques {
  const Vec3* moment;  // (n_spheres x 3)
  Vec3 field;          // T, B_mf of the current moments

  bool acts_on(int) const { return true; }
  void evaluate(int i, Vec3&, Vec3& t, double& energy) const {
    const auto z = FieldTorque::evaluate(moment[i], field);
    t += z.torque;
    energy += 0.5 * z.energy;
  }
};

// Stokes drag of a still gas on every sphere (medium.viscosity_Pa_s; docs/model.md):
// F = -6 pi eta R v, T = -8 pi eta R^3 w, no energy (it only takes).
struct StokesDrag {
  const double* radius;  // (n_spheres)
  const Vec3* v;         // (n_spheres x 3)
  const Vec3* w;
  double viscosity;      // Pa s

  bool acts_on(int) const { return true; }
  void evaluate(int i, Vec3& f, Vec3& t, double&) const {
    const double r = radius[i];
    f -= (6 * std::numbers::pi * viscosity * r) * v[i];
    t -= (8 * std::numbers::pi * viscosity * r * r * r) * w[i];
  }
};

}  // namespace magalign
