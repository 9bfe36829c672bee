#include "engine.hpp"

#include <algorithm>
#include <bit>
#include <cassert>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <limits>
#include <numbers>
#include <sstream>
#include <utility>

#include "evaluators.hpp"
#include "observables.hpp"

namespace magalign {
namespace {

using Clock = std::chrono::steady_clock;

double seconds_since(Clock::time_point& t0) {
  const auto t1 = Clock::now();
  const double s = std::chrono::duration<double>(t1 - t0).count();
  t0 = t1;
  return s;
}

// Rotation of q by the angle |w| dt about w (exact for a free sphere). Per step the
// half-angle is tiny: the Taylor series to h^5 is then exact to round-off and far cheaper
// than sin and cos.
Quat rotate(const Quat& q, const Vec3& w, double dt) {
  const double w2 = w.squaredNorm();
  if (w2 == 0) return q;
  const double h2 = 0.25 * w2 * dt * dt;  // (half angle)^2
  double c, s_over_w;                     // cos h, sin h / |w|
  if (h2 < 1e-6) {
    c = 1 - h2 * (0.5 - h2 * (1.0 / 24));
    s_over_w = 0.5 * dt * (1 - h2 * (1.0 / 6 - h2 * (1.0 / 120)));
  } else {
    const double wn = std::sqrt(w2), h = 0.5 * wn * dt;
    c = std::cos(h);
    s_over_w = std::sin(h) / wn;
  }
  const Quat dq(c, s_over_w * w.x(), s_over_w * w.y(), s_over_w * w.z());
  Quat r = dq * q;
  // One Newton step towards unit length: keeps |q| = 1 to round-off without sqrt or divide.
  r.coeffs() *= 0.5 * (3.0 - r.squaredNorm());
  return r;
}

// A half-kick of n spheres that are bodies, on plain arrays so that the loops vectorise:
// v += (half / m) f, w += (half / I) tau, and when slow the dipoles' impulse of a cycle
// (cycle = k half), each a product and a sum on its own, so that every clone gives the same
// bits. inv_mass and inv_inertia hold each sphere's 1/m and 1/I three times, beside v and w.
MAGALIGN_TARGET_CLONES("avx512f", "avx2", "default")
void kick_spheres(int n, double half, double cycle, bool slow, const double* __restrict inv_mass,
                  const double* __restrict inv_inertia, const double* __restrict f, const double* __restrict tau,
                  const double* __restrict f_slow, const double* __restrict tau_slow, double* __restrict v,
                  double* __restrict w) {
  for (int i = 0; i < 3 * n; ++i) {
    v[i] += (half * inv_mass[i]) * f[i];
    w[i] += (half * inv_inertia[i]) * tau[i];
  }
  if (slow)
    for (int i = 0; i < 3 * n; ++i) {
      v[i] += (cycle * inv_mass[i]) * f_slow[i];
      w[i] += (cycle * inv_inertia[i]) * tau_slow[i];
    }
}

// Eight spheres at a time, one per lane of the compiler's vector types (in an AVX-512 clone
// one register): w, q -> q rotated, as rotate() within its series; a sphere beyond it by
// rotate() itself.
using Lanes = double __attribute__((vector_size(64)));
using LaneMask = long long __attribute__((vector_size(64)));  // a comparison's lanes: -1 or 0

// rotate() of n spheres' orientations q (x, y, z, w each) by their w, then (unless ms is
// null) their moments ms = moment sign (q e) as sync_block() sets them, and (unless x_ref is
// null) the largest squared distance of x from x_ref, on plain arrays. Each clone gives
// rotate()'s bits (no fused multiply-add). Returns that distance (0 without x_ref; NaN if
// any is NaN).
MAGALIGN_TARGET_CLONES("avx512f", "avx2", "default")
double rotate_spheres(int n, double dt, const double* __restrict w, const double* __restrict moment,
                      const double* __restrict sign, Vec3 axis, const double* __restrict x,
                      const double* __restrict x_ref, double* __restrict q, double* __restrict ms) {
  constexpr int L = 8;
  const double ex = axis.x(), ey = axis.y(), ez = axis.z();
  for (int i0 = 0; i0 < n; i0 += L) {
    const int m = std::min(L, n - i0);
    Lanes wx = {}, wy = {}, wz = {}, bx = {}, by = {}, bz = {}, bw = {};
    for (int l = 0; l < m; ++l) {
      const int i = i0 + l;
      wx[l] = w[3 * i], wy[l] = w[3 * i + 1], wz[l] = w[3 * i + 2];
      bx[l] = q[4 * i], by[l] = q[4 * i + 1], bz[l] = q[4 * i + 2], bw[l] = q[4 * i + 3];
    }
    const Lanes w2 = (wx * wx + wy * wy) + wz * wz;
    const Lanes h2 = 0.25 * w2 * dt * dt;
    const LaneMask big = !(h2 < 1e-6);
    const Lanes c = 1 - h2 * (0.5 - h2 * (1.0 / 24));
    const Lanes s = 0.5 * dt * (1 - h2 * (1.0 / 6 - h2 * (1.0 / 120)));
    const Lanes aw = c, ax = s * wx, ay = s * wy, az = s * wz;
    Lanes rx = (aw * bx + ay * bz) - (az * by - ax * bw), ry = (aw * by + ay * bw) + (az * bx - ax * bz);
    Lanes rz = (aw * bz - ay * bx) + (az * bw + ax * by), rw = (aw * bw - ay * by) - (az * bz + ax * bx);
    const Lanes norm = 0.5 * (3.0 - ((rx * rx + rz * rz) + (ry * ry + rw * rw)));
    const LaneMask still = w2 == 0;
    rx = still ? bx : rx * norm, ry = still ? by : ry * norm;  // lane by lane, without a branch
    rz = still ? bz : rz * norm, rw = still ? bw : rw * norm;
    for (int l = 0; l < m; ++l)
      if (big[l]) {
        const Quat r = rotate(Quat(bw[l], bx[l], by[l], bz[l]), Vec3(wx[l], wy[l], wz[l]), dt);
        rx[l] = r.x(), ry[l] = r.y(), rz[l] = r.z(), rw[l] = r.w();
      }
    for (int l = 0; l < m; ++l) {
      const int i = i0 + l;
      q[4 * i] = rx[l], q[4 * i + 1] = ry[l], q[4 * i + 2] = rz[l], q[4 * i + 3] = rw[l];
    }
    if (!ms) continue;
    Lanes u0 = ry * ez - rz * ey, u1 = rz * ex - rx * ez, u2 = rx * ey - ry * ex;
    u0 += u0, u1 += u1, u2 += u2;
    const Lanes mx = (ex + rw * u0) + (ry * u2 - rz * u1), my = (ey + rw * u1) + (rz * u0 - rx * u2),
              mz = (ez + rw * u2) + (rx * u1 - ry * u0);
    for (int l = 0; l < m; ++l) {
      const int i = i0 + l;
      const double k = moment[i] * sign[i];
      ms[3 * i] = k * mx[l], ms[3 * i + 1] = k * my[l], ms[3 * i + 2] = k * mz[l];
    }
  }
  if (!x_ref) return 0;
  std::int64_t d2 = 0;
  int nan = 0;
  for (int i = 0; i < n; ++i) {
    const double dx = x[3 * i] - x_ref[3 * i], dy = x[3 * i + 1] - x_ref[3 * i + 1], dz = x[3 * i + 2] - x_ref[3 * i + 2];
    const double e = (dx * dx + dy * dy) + dz * dz;
    nan += e != e;
    d2 = std::max(d2, std::bit_cast<std::int64_t>(e));
  }
  return nan ? NAN : std::bit_cast<double>(d2);
}

// Free rotation of a rigid body for dt (Dullweber, Reich & Leimkuhler 1997): the
// Hamiltonian sum_k L_k^2 / (2 I_k) split by body axis, each part an exact rotation about
// its axis, composed as 1(dt/2) 2(dt/2) 3(dt) 2(dt/2) 1(dt/2). Symplectic, time-reversible,
// second order; keeps |L| and the world-frame L exactly. lb: angular momentum in the
// body frame, q: body to world.
void free_rotation(Quat& q, Vec3& lb, const Vec3& inv_inertia, double dt) {
  auto about = [&](int k, double h) {
    const double phi = h * lb[k] * inv_inertia[k];
    const int a = (k + 1) % 3, b = (k + 2) % 3;
    const double c = std::cos(phi), s = std::sin(phi), la = lb[a], lbb = lb[b];
    lb[a] = c * la + s * lbb;  // L_body turns by -phi about axis k ...
    lb[b] = c * lbb - s * la;
    Vec3 axis = Vec3::Zero();  // ... as the body turns by +phi
    axis[k] = std::sin(0.5 * phi);
    q = q * Quat(std::cos(0.5 * phi), axis.x(), axis.y(), axis.z());
  };
  about(0, 0.5 * dt), about(1, 0.5 * dt), about(2, dt), about(1, 0.5 * dt), about(0, 0.5 * dt);
  q.normalize();
}

}  // namespace

State state_at_rest(const Model& m, std::vector<Vec3> x, std::vector<Quat> q) {
  State s;
  const int n = m.n_bodies;
  s.x = std::move(x);
  s.q = std::move(q);
  for (auto* a : {&s.v, &s.w, &s.f, &s.tau}) a->assign(n, Vec3::Zero());
  if (!m.spheres_are_bodies) s.lb.assign(n, Vec3::Zero());
  s.moment_sign.assign(n, 1.0);
  s.lid_z = m.initial_height;
  return s;
}

std::vector<int> sort_spatially(const Model& m, State& s) {
  const int n = m.n_bodies, per = m.spheres_per_body;
  // Cells of one diameter, numbered with the bed's longest axis slowest, so that a block of
  // consecutive bodies is a slab of the bed and its partners lie in the next few slabs.
  Vec3 lo = Vec3::Constant(INFINITY), hi = -lo;
  for (const Vec3& p : s.x) lo = lo.cwiseMin(p), hi = hi.cwiseMax(p);
  int axis[3] = {0, 1, 2};
  std::stable_sort(axis, axis + 3, [&](int a, int b) { return hi[a] - lo[a] > hi[b] - lo[b]; });
  auto cell = [&](const Vec3& p, int a) { return static_cast<long>(std::floor((p[a] - lo[a]) / m.diameter)); };
  long dims[3];
  for (int a = 0; a < 3; ++a) dims[a] = n ? cell(hi, a) + 1 : 1;
  std::vector<std::pair<long, int>> key(n);
  for (int b = 0; b < n; ++b) {
    const Vec3& p = s.x[b];
    key[b] = {(cell(p, axis[0]) * dims[axis[1]] + cell(p, axis[1])) * dims[axis[2]] + cell(p, axis[2]), b};
  }
  std::sort(key.begin(), key.end());
  std::vector<int> new_index(n), new_sphere(m.n_spheres);
  for (int k = 0; k < n; ++k) new_index[key[k].second] = k;
  for (int i = 0; i < m.n_spheres; ++i) new_sphere[i] = new_index[i / per] * per + i % per;
  auto permute = [&](auto& a, int per_body) {
    if (a.empty()) return;
    auto old = a;
    for (int b = 0; b < n; ++b)
      for (int k = 0; k < per_body; ++k) a[static_cast<size_t>(new_index[b]) * per_body + k] = old[static_cast<size_t>(b) * per_body + k];
  };
  permute(s.x, 1), permute(s.v, 1), permute(s.q, 1), permute(s.w, 1), permute(s.lb, 1);
  permute(s.f, 1), permute(s.tau, 1), permute(s.f_slow, 1), permute(s.tau_slow, 1), permute(s.moment_sign, 1);
  permute(s.wall_history, static_cast<int>(m.walls.size()) * per), permute(s.wall_touching, per);
  permute(s.wall_rolling, static_cast<int>(m.walls.size()) * per);
  renumber_touching(s.neighbours, new_sphere);
  s.dipole_neighbours = NeighbourList{};  // rebuilt before use
  s.dipole_neighbours.keeps_history = false;
  return new_index;
}

Quat random_rotation(double u1, double u2, double u3) {
  const double a = std::sqrt(1 - u1), b = std::sqrt(u1);
  const double t2 = 2 * std::numbers::pi * u2, t3 = 2 * std::numbers::pi * u3;
  return Quat(b * std::cos(t3), a * std::sin(t2), a * std::cos(t2), b * std::sin(t3));
}

Engine::Engine(const Model& model, State state, bool dipoles, bool field_on, int threads)
    : model_(&model), st_(std::move(state)), stage_two_(dipoles), dipoles_(dipoles && model.dipoles),
      field_on_(field_on), contact_(&model.contact), wall_contact_(&model.wall_contact), team_(threads) {
  const Model& m = model;
  // The contact list covers the largest pair and the adhesive range beyond contact.
  contact_cutoff_ = 2 * m.max_radius + m.vdw.cutoff + m.skin;
  dipole_cutoff_ = 0;
  if (dipoles_) {
    const double diagonal =
        std::sqrt(2 * m.side * m.side + m.initial_height * m.initial_height);
    dipole_cutoff_ = m.dipole_cutoff.value_or(2 * diagonal) + m.skin;
  }
  st_.dipole_neighbours.keeps_history = false;
  mean_field_ = dipoles_ && m.mean_field;
  assert(!mean_field_ || m.mean_field_height > 0);  // set_mean_field_bed
  if (!m.spheres_are_bodies) {
    for (auto* a : {&st_.xs, &st_.vs, &st_.ws, &st_.fs, &st_.ts}) a->assign(m.n_spheres, Vec3::Zero());
    if (dipoles_) fd_.assign(m.n_spheres, Vec3::Zero()), td_.assign(m.n_spheres, Vec3::Zero());
  }
  st_.ms.resize(m.n_spheres, Vec3::Zero());
  if (m.magnetization.induced()) {
    moment_energy_.assign(m.n_spheres, 0.0);
    if (dipoles_) {
      // A demagnetised powder when the field switches on: no dipolar field yet.
      if (st_.b_dip.size() != static_cast<size_t>(m.n_spheres)) st_.b_dip.assign(m.n_spheres, Vec3::Zero());
      field_scratch_.resize(m.n_spheres);
    }
  }
  assert(m.walls.size() <= static_cast<size_t>(WallContacts::kMaxWalls));
  st_.wall_history.resize(static_cast<size_t>(m.n_spheres) * m.walls.size(), Vec3::Zero());
  st_.wall_touching.resize(m.n_spheres, 0);
  // Rolling springs only with rolling resistance (a state stored without them starts them at 0).
  st_.neighbours.keeps_rolling = m.rolling.mu > 0;
  if (!st_.neighbours.keeps_rolling) st_.neighbours.rolling.clear(), st_.wall_rolling.clear();
  else if (st_.neighbours.rolling.size() != st_.neighbours.j.size()) st_.neighbours.rolling.assign(st_.neighbours.j.size(), Vec3::Zero());
  if (st_.neighbours.keeps_rolling) st_.wall_rolling.resize(st_.wall_history.size(), Vec3::Zero());
  for (int b = 0; b < m.n_bodies; ++b) {
    inv_mass_.push_back(1.0 / m.body_mass[b]);
    inv_inertia_.push_back(m.body_inertia[b].cwiseInverse());
    if (!m.spheres_are_bodies) continue;
    for (int a = 0; a < 3; ++a) kick_mass_.push_back(inv_mass_[b]), kick_inertia_.push_back(inv_inertia_[b].x());
  }
  // Blocks of about 64 spheres, at most 64 blocks: enough to share among threads, few enough
  // that the per-block sums stay small.
  const int count = std::clamp(m.n_spheres / 64, 1, 64);
  const int bodies_per_block = (m.n_bodies + count - 1) / std::max(count, 1);
  for (int b = 0; b < m.n_bodies; b += bodies_per_block) block_body_.push_back(b);
  block_body_.push_back(m.n_bodies);
  if (m.n_bodies == 0) block_body_ = {0, 0};
  const int k = blocks();
  wall_stats_.resize(k), wall_energy_.resize(k), zeeman_energy_.resize(k), moved2_.resize(k), block_s_.resize(k);
  if (mean_field_) mean_field_energy_.resize(k);
  moment_change_.resize(k);
  sync_spheres();
  if (dipoles_ && (st_.f_slow.size() != static_cast<size_t>(m.n_bodies))) {
    // A stage 2 state stored before the dipole forces were kept apart: its forces hold them;
    // take them out again at these positions.
    const bool held = st_.f.size() == static_cast<size_t>(m.n_bodies) && st_.step > 0;
    st_.f_slow.assign(m.n_bodies, Vec3::Zero()), st_.tau_slow.assign(m.n_bodies, Vec3::Zero());
    if (held && rebuild_if_needed(0, scratch_times_).empty()) {
      dipole_forces(st_.time);
      for (int b = 0; b < m.n_bodies; ++b) st_.f[b] -= st_.f_slow[b], st_.tau[b] -= st_.tau_slow[b];
    }
  }
}

void Engine::sync_spheres() {
  team_.run(blocks(), [&](int blk) { sync_block(blk, st_.time); });
}

void Engine::sync_block(int blk, double time) {
  const Model& m = *model_;
  for (int s = first_sphere(blk); s < first_sphere(blk + 1); ++s) {
    const int b = m.sphere_body[s];
    if (!m.spheres_are_bodies) {
      const Vec3 off = st_.q[b] * m.sphere_offset[s];
      st_.xs[s] = st_.x[b] + off;
      st_.vs[s] = st_.v[b] + st_.w[b].cross(off);
      st_.ws[s] = st_.w[b];
    }
    if (!m.magnetization.induced()) {
      st_.ms[s] = (m.sphere_moment[s] * st_.moment_sign[b]) * (st_.q[b] * m.easy_axis_body);
      continue;
    }
    set_moment(s, time);
  }
}

// An induced moment in the applied field at `time` and the dipolar field of the last
// evaluation.
void Engine::set_moment(int s, double time) {
  const Model& m = *model_;
  const int b = m.sphere_body[s];
  Vec3 field = field_on_ ? m.field_at(time) : Vec3::Zero();
  if (!st_.b_dip.empty()) field += st_.b_dip[s];
  const double r = m.sphere_radius[s];
  const MomentState ms = equilibrium_moment(m.magnetization, m.sphere_moment[s], 4.0 / 3.0 * std::numbers::pi * r * r * r,
                                            st_.q[b] * m.easy_axis_body, field, st_.moment_sign[b]);
  st_.ms[s] = ms.moment;
  moment_energy_[s] = ms.energy;
}

// The moments and their dipolar fields solve each other: B_dip from the moments, the moments
// anew in B + B_dip, until no moment changes by more than kTolerance of its saturation (or
// kMaxIterations passes). Each pass is one Jacobi sweep started from the moments of the last
// step, so that one or two passes suffice while the bed moves slowly.
void Engine::magnetize(double time) {
  constexpr int kMaxIterations = 50;
  constexpr double kTolerance = 1e-9;
  const Model& m = *model_;
  State& s = st_;
  const double rc2 = m.dipole_cutoff ? *m.dipole_cutoff * *m.dipole_cutoff : std::numeric_limits<double>::infinity();
  for (int pass = 0; pass < kMaxIterations; ++pass) {
    pair_sums(s.dipole_neighbours, dipole_sums_, [&](ForceStats&) { return DipoleFieldPairs{s.ms.data(), rc2}; });
    // The mean field beyond the cutoff belongs to the dipolar field the moments answer.
    const Vec3 b_mf = mean_field_ ? mean_field() : Vec3::Zero();
    team_.run(blocks(), [&](int b) {
      const int begin = first_sphere(b), end = first_sphere(b + 1);
      for (int i = begin; i < end; ++i) field_scratch_[i].setZero(), s.b_dip[i].setZero();
      add_sums(dipole_sums_, b, field_scratch_.data(), s.b_dip.data());
      if (mean_field_)
        for (int i = begin; i < end; ++i) s.b_dip[i] += b_mf;
      double change = 0;
      for (int i = begin; i < end; ++i) {
        const Vec3 before = s.ms[i];
        set_moment(i, time);
        change = std::max(change, (s.ms[i] - before).norm() / m.sphere_moment[i]);
      }
      moment_change_[b] = change;
    });
    double change = 0;
    for (double c : moment_change_) change = std::isnan(c) ? INFINITY : std::max(change, c);
    if (change <= kTolerance) break;
  }
}

std::string Engine::rebuild_if_needed(double displacement2, StageTimes& times) {
  const Model& m = *model_;
  auto t0 = Clock::now();
  const Vec3* x = sphere_positions(m, st_);
  // Both lists are built together from the same positions; the contact list's reference
  // positions stand for both.
  const bool stale = static_cast<int>(st_.neighbours.x_ref.size()) != m.n_spheres ||
                     st_.neighbours.cutoff != contact_cutoff_ ||
                     (dipoles_ && st_.dipole_neighbours.cutoff != dipole_cutoff_);
  const double half_skin = 0.5 * m.skin;
  if (!stale && displacement2 <= half_skin * half_skin) {  // a NaN rebuilds, which reports it
    if (contact_sums_.ghost_at.empty()) {  // lists of a resumed state
      size_sums(contact_sums_, st_.neighbours);
      if (dipoles_) size_sums(dipole_sums_, st_.dipole_neighbours);
    }
    times.neighbours_s += seconds_since(t0);
    return {};
  }
  // Every rebuild is a checkpoint of sanity: finite and inside the container.
  const double slack = m.diameter;
  for (int s = 0; s < m.n_spheres; ++s) {
    const Vec3& p = x[s];
    if (!p.allFinite()) {
      std::ostringstream os;
      os << "numerical blow-up: position of body " << m.sphere_body[s] << " is not finite";
      return os.str();
    }
    if (p.x() < -slack || p.y() < -slack || p.z() < -slack || p.x() > m.side + slack ||
        p.y() > m.side + slack || p.z() > st_.lid_z + slack) {
      std::ostringstream os;
      os << "numerical blow-up: body " << m.sphere_body[s] << " left the container";
      return os.str();
    }
  }
  // A gas (stage 1) mixes the bodies: once the blocks' sums span far more than the spheres,
  // renumber them in space again (stage 2 keeps its numbering: frames name the bodies).
  // (Not with a size distribution: the model's per-body sizes cannot follow from here.)
  if (!stage_two_ && !m.sizes_vary && !contact_sums_.ghost_at.empty() &&
      contact_sums_.span > 4 * static_cast<size_t>(m.n_spheres)) {
    sort_spatially(m, st_);
    sync_spheres();
  }
  std::vector<int> rows(block_body_.size());
  for (size_t b = 0; b < rows.size(); ++b) rows[b] = block_body_[b] * m.spheres_per_body;
  const Vec3 hi(m.side, m.side, st_.lid_z);
  build_neighbours(st_.neighbours, x, m.n_spheres, m.sphere_body, contact_cutoff_, Vec3::Zero(), hi, team_, rows);
  size_sums(contact_sums_, st_.neighbours);
  if (dipoles_) {
    build_neighbours(st_.dipole_neighbours, x, m.n_spheres, m.sphere_body, dipole_cutoff_, Vec3::Zero(), hi, team_, rows);
    size_sums(dipole_sums_, st_.dipole_neighbours);
  }
  times.neighbours_s += seconds_since(t0);
  return {};
}

void Engine::size_sums(PairSums& sums, const NeighbourList& list) const {
  const int k = blocks(), n = model_->n_spheres;
  sums.ghost_at.assign(k + 1, 0);
  sums.ghost.clear();
  sums.entry.resize(list.j.size());
  sums.span = 0;
  // A bitmap of a block's ghosts (zero between blocks), and each ghost's entry.
  std::vector<std::uint64_t> seen(n / 64 + 1, 0);
  std::vector<int> slot(n);
  for (int b = 0; b < k; ++b) {
    const int begin = first_sphere(b), end = first_sphere(b + 1), own = end - begin;
    int last = end;
    for (int kk = list.start[begin]; kk < list.start[end]; ++kk) {
      const int j = list.j[kk];
      if (j >= end) seen[j >> 6] |= std::uint64_t{1} << (j & 63), last = std::max(last, j + 1);
    }
    sums.span += static_cast<size_t>(last - begin);
    // The ghosts in ascending order.
    for (int word = end >> 6; word <= (last - 1) >> 6 && last > end; ++word)
      for (std::uint64_t bits = std::exchange(seen[word], 0); bits; bits &= bits - 1) {
        const int j = word * 64 + std::countr_zero(bits);
        slot[j] = own + static_cast<int>(sums.ghost.size()) - sums.ghost_at[b];
        sums.ghost.push_back(j);
      }
    for (int kk = list.start[begin]; kk < list.start[end]; ++kk) {
      const int j = list.j[kk];
      sums.entry[kk] = j < end ? j - begin : slot[j];
    }
    sums.ghost_at[b + 1] = static_cast<int>(sums.ghost.size());
  }
  sums.ghost_cut.assign(static_cast<size_t>(k) * (k + 1), 0);
  for (int b = 0; b < k; ++b) {
    int g = sums.ghost_at[b];
    for (int c = 0; c <= k; ++c) {
      const int first = first_sphere(c);
      while (g < sums.ghost_at[b + 1] && sums.ghost[g] < first) ++g;
      sums.ghost_cut[static_cast<size_t>(b) * (k + 1) + c] = g;
    }
  }
  sums.stats.assign(k, ForceStats{});
  sums.energy.assign(k, 0);
  sums.f.resize(static_cast<size_t>(first_sphere(k)) + sums.ghost.size());
  sums.t.resize(sums.f.size());
}

// Each block's pair loop into its own sums; make_pair(stats) gives the block's evaluator,
// which counts its contacts into stats.
template <class MakePair>
void Engine::pair_sums(const NeighbourList& list, PairSums& sums, MakePair make_pair) {
  const Vec3* x = sphere_positions(*model_, st_);
  team_.run(blocks(), [&](int b) {
    const size_t from = first_sphere(b) + sums.ghost_at[b], to = first_sphere(b + 1) + sums.ghost_at[b + 1];
    Vec3* f = sums.f.data() + from;
    Vec3* t = sums.t.data() + from;
    std::fill(f, sums.f.data() + to, Vec3::Zero());
    std::fill(t, sums.t.data() + to, Vec3::Zero());
    // The figures in locals, written once: blocks side by side in one cache line would
    // otherwise share it between threads at every pair.
    ForceStats stats;
    double energy = 0;
    auto pair = make_pair(stats);
    pair_loop(list, x, first_sphere(b), first_sphere(b + 1), pair, f, t, sums.entry.data(), energy);
    sums.stats[b] = stats;
    sums.energy[b] = energy;
  });
}

// The pair sums of every block that reaches block `block`'s spheres, added to f and t (those
// spheres' entries) in block order, the block's own last: the order of the additions is that
// of the pairs, and the entries no pair writes (zeros) are left out.
void Engine::add_sums(const PairSums& sums, int block, Vec3* f, Vec3* t) const {
  const int k = blocks();
  for (int b = 0; b < block; ++b) {
    const size_t cut = static_cast<size_t>(b) * (k + 1) + block;
    const Vec3* fb = sums.f.data() + first_sphere(b + 1);  // ghost g at fb[g]
    const Vec3* tb = sums.t.data() + first_sphere(b + 1);
    for (int g = sums.ghost_cut[cut]; g < sums.ghost_cut[cut + 1]; ++g) {
      const int i = sums.ghost[g];
      f[i] += fb[g], t[i] += tb[g];
    }
  }
  const int begin = first_sphere(block), end = first_sphere(block + 1);
  const Vec3* fb = sums.f.data() + begin + sums.ghost_at[block];
  const Vec3* tb = sums.t.data() + begin + sums.ghost_at[block];
  for (int i = begin; i < end; ++i) f[i] += fb[i - begin], t[i] += tb[i - begin];
}

// A half-kick of clump b: its forces (and, with slow, its dipole forces as the impulse of a
// cycle of dipole_every steps). Spheres that are bodies: kick_block.
void Engine::kick(int b, double half, bool slow) {
  const Model& m = *model_;
  State& s = st_;
  const double cycle = half * m.dipole_every;
  s.v[b] += (half * inv_mass_[b]) * s.f[b];
  if (slow) s.v[b] += (cycle * inv_mass_[b]) * s.f_slow[b];
  Vec3 torque = half * s.tau[b];
  if (slow) torque += cycle * s.tau_slow[b];
  s.lb[b] += s.q[b].conjugate() * torque;
  s.w[b] = s.q[b] * inv_inertia_[b].cwiseProduct(s.lb[b]);
}

// The half-kick of a block's bodies when they are spheres (kick_spheres).
void Engine::kick_block(int block, double half, bool slow) {
  State& s = st_;
  const int b0 = block_body_[block], count = block_body_[block + 1] - b0;
  auto at = [b0](std::vector<Vec3>& a) { return a.data()->data() + 3 * b0; };
  kick_spheres(count, half, half * model_->dipole_every, slow, kick_mass_.data() + 3 * b0, kick_inertia_.data() + 3 * b0, at(s.f),
               at(s.tau), slow ? at(s.f_slow) : nullptr, slow ? at(s.tau_slow) : nullptr, at(s.v), at(s.w));
}

// The dipole forces and torques on the bodies, into State::f_slow and tau_slow.
void Engine::dipole_forces(double time) {
  const Model& m = *model_;
  State& s = st_;
  if (m.magnetization.induced()) magnetize(time);
  const bool sab = m.spheres_are_bodies;
  const Vec3* x = sphere_positions(m, s);
  const double rc2 = m.dipole_cutoff ? *m.dipole_cutoff * *m.dipole_cutoff
                                     : std::numeric_limits<double>::infinity();
  pair_sums(s.dipole_neighbours, dipole_sums_, [&](ForceStats&) { return DipolePairs{s.ms.data(), rc2}; });
  Vec3* fd = sab ? s.f_slow.data() : fd_.data();
  Vec3* td = sab ? s.tau_slow.data() : td_.data();
  const Vec3 b_mf = mean_field_ ? mean_field() : Vec3::Zero();
  team_.run(blocks(), [&](int b) {
    for (int i = first_sphere(b); i < first_sphere(b + 1); ++i) fd[i].setZero(), td[i].setZero();
    add_sums(dipole_sums_, b, fd, td);
    if (mean_field_) {  // after the pairs, sphere by sphere: the same order on any thread count
      MeanFieldTorques far{s.ms.data(), b_mf};
      double energy = 0;
      one_body_loop(first_sphere(b), first_sphere(b + 1), far, fd, td, energy);
      mean_field_energy_[b] = energy;
    }
    if (sab) return;
    for (int body = block_body_[b]; body < block_body_[b + 1]; ++body) {
      s.f_slow[body].setZero(), s.tau_slow[body].setZero();
      for (int i = body * m.spheres_per_body; i < (body + 1) * m.spheres_per_body; ++i) {
        s.f_slow[body] += fd[i];
        s.tau_slow[body] += td[i] + (x[i] - s.x[body]).cross(fd[i]);
      }
    }
  });
}

// B_mf of the moments as they are: their sum in sphere order (one thread, so that no
// partition changes its bits).
Vec3 Engine::mean_field() const {
  Vec3 sum = Vec3::Zero();
  for (const Vec3& m : st_.ms) sum += m;
  return BoxMeanField::field(model_->mean_field_box, sum);
}

void Engine::set_packing_damping(bool on) {
  contact_ = on && !stage_two_ ? &model_->packing_contact : &model_->contact;
  wall_contact_ = on && !stage_two_ ? &model_->packing_wall_contact : &model_->wall_contact;
}

std::string Engine::forces(double dt, StageTimes& times, bool dipoles_due, double kick_dt, double time) {
  const Model& m = *model_;
  State& s = st_;
  double moved2 = 0;
  for (double d : moved2_) moved2 = std::isnan(d) || std::isnan(moved2) ? NAN : std::max(moved2, d);
  if (auto err = rebuild_if_needed(moved2, times); !err.empty()) return err;
  auto t0 = Clock::now();
  const bool sab = m.spheres_are_bodies;
  const Vec3* x = sphere_positions(m, s);
  const Vec3* v = sab ? s.v.data() : s.vs.data();
  const Vec3* w = sab ? s.w.data() : s.ws.data();
  Vec3* f = sab ? s.f.data() : s.fs.data();
  Vec3* t = sab ? s.tau.data() : s.ts.data();

  // The forces of a step, each an evaluator handed to its loop: a new one is registered here
  // (docs/extending.md). First the pair forces over their neighbour lists, each block into its
  // own sums...
  pair_sums(s.neighbours, contact_sums_, [&](ForceStats& stats) {
    return ContactPairs{m, *contact_, s.neighbours, v, w, dt, stats};
  });
  times.contacts_s += seconds_since(t0);
  if (dipoles_due) {
    dipole_forces(time);
    times.dipoles_s += seconds_since(t0);
  }

  const Vec3 gravity = gravity_scale_ * m.gravity;
  // ... then, per block, the pair sums added up, the one-body forces on spheres, the sums
  // into bodies (Box2D bodies owning shapes), gravity, and the closing half-kick.
  team_.run(blocks(), [&](int b) {
    const int begin = first_sphere(b), end = first_sphere(b + 1);
    auto c0 = Clock::now();
    for (int i = begin; i < end; ++i) f[i].setZero(), t[i].setZero();
    add_sums(contact_sums_, b, f, t);
    auto c1 = Clock::now();
    ForceStats wall_stats;
    double wall_energy = 0, zeeman_energy = 0;
    WallContacts walls{m, *wall_contact_, x, v, w, s.lid_z, s.lid_vz, s.wall_history.data(), s.wall_touching.data(), dt,
                       wall_stats, s.wall_rolling.empty() ? nullptr : s.wall_rolling.data()};
    one_body_loop(begin, end, walls, f, t, wall_energy);
    auto c2 = Clock::now();
    if (field_on_) {
      FieldTorques field{s.ms.data(), m.field_at(time)};
      one_body_loop(begin, end, field, f, t, zeeman_energy);
    }
    if (!moment_energy_.empty())  // induced moments: their self- and anisotropy energy
      for (int i = begin; i < end; ++i) zeeman_energy += moment_energy_[i];
    if (const double viscosity = m.viscosity + packing_viscosity_; viscosity > 0) {
      StokesDrag drag{m.sphere_radius.data(), v, w, viscosity};
      double none = 0;
      one_body_loop(begin, end, drag, f, t, none);
    }
    wall_stats_[b] = wall_stats, wall_energy_[b] = wall_energy, zeeman_energy_[b] = zeeman_energy;
    for (int body = block_body_[b]; body < block_body_[b + 1]; ++body) {
      if (!sab) {
        s.f[body].setZero(), s.tau[body].setZero();
        for (int i = body * m.spheres_per_body; i < (body + 1) * m.spheres_per_body; ++i) {
          s.f[body] += f[i];
          s.tau[body] += t[i] + (x[i] - s.x[body]).cross(f[i]);
        }
      }
      s.f[body] += m.body_mass[body] * gravity;
      if (kick_dt > 0 && !sab) kick(body, 0.5 * kick_dt, dipoles_due);
    }
    if (kick_dt > 0 && sab) kick_block(b, 0.5 * kick_dt, dipoles_due);
    auto c3 = Clock::now();
    block_s_[b] = {std::chrono::duration<double>(c1 - c0).count(), std::chrono::duration<double>(c2 - c1).count(),
                   std::chrono::duration<double>(c3 - c2).count()};
  });
  // The phase's time shared among contacts (their sums), walls, and field, gravity and the
  // kick, by the thread time each took.
  const double phase = seconds_since(t0);
  double part[3] = {0, 0, 0};
  for (const auto& bs : block_s_)
    for (int k = 0; k < 3; ++k) part[k] += bs[k];
  const double whole = part[0] + part[1] + part[2];
  if (whole > 0) {
    times.contacts_s += phase * part[0] / whole;
    times.walls_s += phase * part[1] / whole;
    times.field_s += phase * part[2] / whole;
  }

  // The figures in block order: contacts, then walls, as one loop over all would find them.
  ForceStats st;
  if (!dipoles_due) st.e_dipolar = s.stats.e_dipolar;  // of the last dipole evaluation
  else st.e_dipolar = 0;
  auto merge = [&st](const ForceStats& b, double energy) {
    st.e_elastic += energy;
    st.contacts += b.contacts, st.sliding += b.sliding;
    if (b.max_overlap > st.max_overlap) st.max_overlap = b.max_overlap, st.worst_i = b.worst_i, st.worst_j = b.worst_j;
  };
  for (int b = 0; b < blocks(); ++b) merge(contact_sums_.stats[b], contact_sums_.energy[b]);
  for (int b = 0; b < blocks(); ++b) merge(wall_stats_[b], wall_energy_[b]);
  if (dipoles_due)
    for (double e : dipole_sums_.energy) st.e_dipolar += e;
  if (dipoles_due && mean_field_)
    for (double e : mean_field_energy_) st.e_dipolar += e;
  for (double e : zeeman_energy_) st.e_zeeman += e;
  s.stats = st;

  if (st.max_overlap > m.max_overlap) {
    std::ostringstream os;
    os << "numerical blow-up: overlap of " << st.max_overlap / m.diameter
       << " d between body " << m.sphere_body[st.worst_i];
    if (st.worst_j >= 0)
      os << " and body " << m.sphere_body[st.worst_j];
    else
      os << " and wall " << (-1 - st.worst_j);
    os << " exceeds numerics.max_overlap_d = " << m.max_overlap / m.diameter;
    return os.str();
  }
  return {};
}

std::string Engine::step(double dt, StageTimes& times) {
  const Model& m = *model_;
  State& s = st_;
  auto t0 = Clock::now();
  const double half = 0.5 * dt;
  const int k = std::max(1, m.dipole_every);
  const bool cycle_starts = dipoles_ && s.step % k == 0, cycle_ends = dipoles_ && (s.step + 1) % k == 0;
  const bool sync = !m.spheres_are_bodies || dipoles_ || field_on_;
  const NeighbourList& l = s.neighbours;
  const bool have_ref = l.x_ref.size() == static_cast<size_t>(m.n_spheres);
  team_.run(blocks(), [&](int blk) {
    const int b0 = block_body_[blk], count = block_body_[blk + 1] - b0;
    if (m.spheres_are_bodies) {  // on plain arrays, in vector units
      kick_block(blk, half, cycle_starts);
      for (int b = b0; b < b0 + count; ++b) s.x[b] += dt * s.v[b];
      // Permanent moments are set here, induced ones by sync_block.
      const bool induced = m.magnetization.induced();
      const double d2 = rotate_spheres(count, dt, s.w.data()->data() + 3 * b0, m.sphere_moment.data() + b0,
                                       s.moment_sign.data() + b0, m.easy_axis_body, s.x.data()->data() + 3 * b0,
                                       have_ref ? l.x_ref.data()->data() + 3 * b0 : nullptr,
                                       s.q.data()->coeffs().data() + 4 * b0,
                                       sync && !induced ? s.ms.data()->data() + 3 * b0 : nullptr);
      if (!(sync && induced)) {
        moved2_[blk] = d2;
        return;
      }
    } else {
      for (int b = b0; b < b0 + count; ++b) {
        kick(b, half, cycle_starts);
        s.x[b] += dt * s.v[b];
        free_rotation(s.q[b], s.lb[b], inv_inertia_[b], dt);
        s.w[b] = s.q[b] * inv_inertia_[b].cwiseProduct(s.lb[b]);
      }
    }
    if (sync) sync_block(blk, s.time + dt);
    // How far the spheres have moved since the lists were built.
    double d2 = 0;
    if (have_ref) {
      const Vec3* x = sphere_positions(m, s);
      for (int i = first_sphere(blk); i < first_sphere(blk + 1); ++i) {
        const double e = (x[i] - l.x_ref[i]).squaredNorm();
        d2 = std::isnan(e) || std::isnan(d2) ? NAN : std::max(d2, e);  // NaN forces a rebuild, which reports it
      }
    }
    moved2_[blk] = d2;
  });
  s.lid_z += dt * s.lid_vz;
  times.integrate_s += seconds_since(t0);

  if (auto err = forces(dt, times, cycle_ends, dt, s.time + dt); !err.empty()) return err;
  s.time += dt;
  ++s.step;
  ++times.steps;
  return {};
}

double Engine::rms_speed() const { return magalign::rms_speed(st_); }
double Engine::max_speed() const { return magalign::max_speed(*model_, st_); }
std::vector<double> Engine::cos_histogram(int bins) const { return magalign::cos_histogram(*model_, st_, bins); }
Frame Engine::frame(Stage stage) const { return magalign::frame(*model_, st_, stage); }
Sample Engine::observe(Stage stage) const { return magalign::observe(*model_, st_, stage); }

}  // namespace magalign
