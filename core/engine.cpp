#include "engine.hpp"

#include <algorithm>
#include <cassert>
#include <chrono>
#include <cmath>
#include <numbers>
#include <sstream>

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

constexpr int kWalls = 6;

// Dipole partners of one sphere, gathered into plain arrays so that the kernel vectorises.
constexpr int kBatch = 64;
struct DipoleBatch {
  int n = 0;
  int j[kBatch];
  double rx[kBatch], ry[kBatch], rz[kBatch], mx[kBatch], my[kBatch], mz[kBatch];
  double fx[kBatch], fy[kBatch], fz[kBatch], tix[kBatch], tiy[kBatch], tiz[kBatch];
  double tjx[kBatch], tjy[kBatch], tjz[kBatch], u[kBatch];
};

// Evaluates a batch for sphere i and accumulates it in pair order (so the sums do not
// depend on the vector width). The AVX2 clone uses no FMA: results are the same bits.
__attribute__((target_clones("avx2", "default"))) void flush_dipoles(
    DipoleBatch& b, const Vec3& mi, Vec3& fi, Vec3& ti, Vec3* f, Vec3* t, double& energy) {
  const double ix = mi.x(), iy = mi.y(), iz = mi.z();
  for (int p = 0; p < b.n; ++p) {
    const auto o = DipoleDipole::kernel(b.rx[p], b.ry[p], b.rz[p], ix, iy, iz, b.mx[p],
                                        b.my[p], b.mz[p]);
    b.fx[p] = o.fx, b.fy[p] = o.fy, b.fz[p] = o.fz;
    b.tix[p] = o.tix, b.tiy[p] = o.tiy, b.tiz[p] = o.tiz;
    b.tjx[p] = o.tjx, b.tjy[p] = o.tjy, b.tjz[p] = o.tjz, b.u[p] = o.u;
  }
  for (int p = 0; p < b.n; ++p) {
    const Vec3 force(b.fx[p], b.fy[p], b.fz[p]);
    fi += force;
    f[b.j[p]] -= force;
    ti += Vec3(b.tix[p], b.tiy[p], b.tiz[p]);
    t[b.j[p]] += Vec3(b.tjx[p], b.tjy[p], b.tjz[p]);
    energy += b.u[p];
  }
  b.n = 0;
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

void sort_spatially(const Model& m, State& s) {
  const int n = m.n_bodies, per = m.spheres_per_body;
  auto cell = [&](double v) { return static_cast<long>(std::floor(v / m.diameter)); };
  const long nx = cell(m.side) + 3, ny = nx;
  std::vector<std::pair<long, int>> key(n);
  for (int b = 0; b < n; ++b) {
    const Vec3& p = s.x[b];
    key[b] = {((cell(p.z()) + 1) * ny + cell(p.y()) + 1) * nx + cell(p.x()) + 1, b};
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
  permute(s.f, 1), permute(s.tau, 1), permute(s.moment_sign, 1);
  permute(s.wall_history, kWalls * per), permute(s.wall_touching, per);
  renumber_touching(s.neighbours, new_sphere);
  s.dipole_neighbours = NeighbourList{};  // rebuilt before use
  s.dipole_neighbours.keeps_history = false;
}

Quat random_rotation(double u1, double u2, double u3) {
  const double a = std::sqrt(1 - u1), b = std::sqrt(u1);
  const double t2 = 2 * std::numbers::pi * u2, t3 = 2 * std::numbers::pi * u3;
  return Quat(b * std::cos(t3), a * std::sin(t2), a * std::cos(t2), b * std::sin(t3));
}

Engine::Engine(const Model& model, State state, bool dipoles, bool field_on)
    : model_(&model), st_(std::move(state)), dipoles_(dipoles), field_on_(field_on) {
  const Model& m = model;
  contact_cutoff_ = 2 * m.max_radius + m.skin;
  dipole_cutoff_ = 0;
  if (dipoles_) {
    const double diagonal =
        std::sqrt(2 * m.side * m.side + m.initial_height * m.initial_height);
    dipole_cutoff_ = m.dipole_cutoff.value_or(2 * diagonal) + m.skin;
  }
  st_.dipole_neighbours.keeps_history = false;
  if (!m.spheres_are_bodies) {
    for (auto* a : {&st_.xs, &st_.vs, &st_.ws, &st_.fs, &st_.ts}) a->assign(m.n_spheres, Vec3::Zero());
  }
  st_.ms.resize(m.n_spheres, Vec3::Zero());
  st_.wall_history.resize(static_cast<size_t>(m.n_spheres) * kWalls, Vec3::Zero());
  st_.wall_touching.resize(m.n_spheres, 0);
  for (int b = 0; b < m.n_bodies; ++b) {
    inv_mass_.push_back(1.0 / m.body_mass[b]);
    inv_inertia_.push_back(m.body_inertia[b].cwiseInverse());
  }
  sync_spheres();
}

void Engine::sync_spheres() {
  const Model& m = *model_;
  for (int s = 0; s < m.n_spheres; ++s) {
    const int b = m.sphere_body[s];
    if (!m.spheres_are_bodies) {
      const Vec3 off = st_.q[b] * m.sphere_offset[s];
      st_.xs[s] = st_.x[b] + off;
      st_.vs[s] = st_.v[b] + st_.w[b].cross(off);
      st_.ws[s] = st_.w[b];
    }
    st_.ms[s] = (m.sphere_moment[s] * st_.moment_sign[b]) * (st_.q[b] * m.easy_axis_body);
  }
}

std::string Engine::rebuild_if_needed(StageTimes& times, bool force) {
  const Model& m = *model_;
  auto t0 = Clock::now();
  const Vec3* x = xs();
  // Both lists are built together from the same positions; the contact list's reference
  // positions stand for both.
  const bool stale = force || static_cast<int>(st_.neighbours.x_ref.size()) != m.n_spheres ||
                     st_.neighbours.cutoff != contact_cutoff_ ||
                     (dipoles_ && st_.dipole_neighbours.cutoff != dipole_cutoff_);
  const double d2 = stale ? 0 : max_displacement2(st_.neighbours, x, m.n_spheres);
  const double half_skin = 0.5 * m.skin;
  if (!stale && d2 <= half_skin * half_skin) {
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
  const Vec3 hi(m.side, m.side, st_.lid_z);
  build_neighbours(st_.neighbours, x, m.n_spheres, m.sphere_body, contact_cutoff_, Vec3::Zero(), hi);
  if (dipoles_)
    build_neighbours(st_.dipole_neighbours, x, m.n_spheres, m.sphere_body, dipole_cutoff_, Vec3::Zero(), hi);
  times.neighbours_s += seconds_since(t0);
  return {};
}

std::string Engine::compute_forces(double dt, StageTimes& times) {
  sync_spheres();
  if (auto err = rebuild_if_needed(times, true); !err.empty()) return err;
  return forces(dt, times);
}

std::string Engine::forces(double dt, StageTimes& times) {
  const Model& m = *model_;
  State& s = st_;
  auto t0 = Clock::now();
  const bool sab = m.spheres_are_bodies;
  const Vec3* x = xs();
  const Vec3* v = sab ? s.v.data() : s.vs.data();
  const Vec3* w = sab ? s.w.data() : s.ws.data();
  Vec3* f = sab ? s.f.data() : s.fs.data();
  Vec3* t = sab ? s.tau.data() : s.ts.data();
  const int n = m.n_spheres;
  for (int i = 0; i < n; ++i) f[i].setZero(), t[i].setZero();
  ForceStats st;
  const double rc2 = dipoles_ && m.dipole_cutoff ? *m.dipole_cutoff * *m.dipole_cutoff
                                                 : std::numeric_limits<double>::infinity();

  // Contacts over the short list with its springs (Newton's third law and accumulation
  // written once for every pair evaluator)...
  NeighbourList& nl = s.neighbours;
  for (int i = 0; i < n; ++i) {
    const Vec3 xi = x[i];
    const double ri = m.sphere_radius[i];
    const double mi = m.body_mass[m.sphere_body[i]];
    Vec3 fi = Vec3::Zero(), ti = Vec3::Zero();
    for (int k = nl.start[i]; k < nl.start[i + 1]; ++k) {
      const int j = nl.j[k];
      const Vec3 r = xi - x[j];
      const double r2 = r.squaredNorm();
      const double rj = m.sphere_radius[j];
      const double reach = ri + rj;
      if (r2 < reach * reach) {
        const double dist = std::sqrt(r2);
        const double delta = reach - dist;
        const double mj = m.body_mass[m.sphere_body[j]];
        const HertzContact::Input in{r / dist, delta, ri - 0.5 * delta, rj - 0.5 * delta,
                                     ri * rj / reach, mi * mj / (mi + mj), v[i], v[j], w[i], w[j]};
        nl.touching[k] = 1;
        const auto c = HertzContact::evaluate(m.contact, in, nl.history[k], dt);
        fi += c.force;
        f[j] -= c.force;
        ti += c.torque_i;
        t[j] += c.torque_j;
        st.e_elastic += c.energy;
        ++st.contacts;
        st.sliding += c.sliding;
        if (delta > st.max_overlap) st.max_overlap = delta, st.worst_i = i, st.worst_j = j;
      } else if (nl.touching[k]) {
        nl.touching[k] = 0;
        nl.history[k].setZero();
      }
    }
    f[i] += fi;
    t[i] += ti;
  }
  // ... and dipoles over the long list, gathered per sphere into a vectorisable batch.
  if (dipoles_) {
    const NeighbourList& dl = s.dipole_neighbours;
    DipoleBatch batch;
    for (int i = 0; i < n; ++i) {
      const Vec3 xi = x[i];
      Vec3 fi = Vec3::Zero(), ti = Vec3::Zero();
      for (int k = dl.start[i]; k < dl.start[i + 1]; ++k) {
        const int j = dl.j[k];
        const Vec3 r = xi - x[j];
        if (r.squaredNorm() >= rc2) continue;
        const int p = batch.n++;
        batch.j[p] = j;
        batch.rx[p] = r.x(), batch.ry[p] = r.y(), batch.rz[p] = r.z();
        batch.mx[p] = s.ms[j].x(), batch.my[p] = s.ms[j].y(), batch.mz[p] = s.ms[j].z();
        if (batch.n == kBatch) flush_dipoles(batch, s.ms[i], fi, ti, f, t, st.e_dipolar);
      }
      if (batch.n) flush_dipoles(batch, s.ms[i], fi, ti, f, t, st.e_dipolar);
      f[i] += fi;
      t[i] += ti;
    }
  }
  times.pairs_s += seconds_since(t0);

  // Walls: the same contact law against a partner of infinite mass and radius.
  const Vec3 zero = Vec3::Zero();
  for (int i = 0; i < n; ++i) {
    const double ri = m.sphere_radius[i];
    const double gaps[kWalls] = {x[i].x(), m.side - x[i].x(), x[i].y(),
                                 m.side - x[i].y(), x[i].z(), s.lid_z - x[i].z()};
    unsigned touching = s.wall_touching[i];
    if (touching == 0 && *std::min_element(gaps, gaps + kWalls) >= ri) continue;
    const double mi = m.body_mass[m.sphere_body[i]];
    for (int k = 0; k < kWalls; ++k) {
      const size_t slot = static_cast<size_t>(i) * kWalls + k;
      const unsigned bit = 1u << k;
      const double delta = ri - gaps[k];
      if (delta <= 0) {
        if (touching & bit) touching &= ~bit, s.wall_history[slot].setZero();
        continue;
      }
      Vec3 normal = Vec3::Zero();
      normal[k / 2] = (k % 2 == 0) ? 1.0 : -1.0;
      const Vec3 wall_v = (k == 5) ? Vec3(0, 0, s.lid_vz) : zero;
      const HertzContact::Input in{normal, delta, ri - 0.5 * delta, 0.0, ri, mi,
                                   v[i], wall_v, w[i], zero};
      touching |= bit;
      const auto c = HertzContact::evaluate(m.wall_contact, in, s.wall_history[slot], dt);
      f[i] += c.force;
      t[i] += c.torque_i;
      st.e_elastic += c.energy;
      if (delta > st.max_overlap) st.max_overlap = delta, st.worst_i = i, st.worst_j = -1 - k;
    }
    s.wall_touching[i] = static_cast<std::uint8_t>(touching);
  }
  times.walls_s += seconds_since(t0);

  if (field_on_) {
    for (int i = 0; i < n; ++i) {
      const auto z = FieldTorque::evaluate(s.ms[i], m.field);
      t[i] += z.torque;
      st.e_zeeman += z.energy;
    }
  }
  // Sum sphere forces into bodies (Box2D bodies owning shapes); then gravity on bodies.
  if (!sab) {
    for (int b = 0; b < m.n_bodies; ++b) s.f[b].setZero(), s.tau[b].setZero();
    for (int i = 0; i < n; ++i) {
      const int b = m.sphere_body[i];
      s.f[b] += f[i];
      s.tau[b] += t[i] + (x[i] - s.x[b]).cross(f[i]);
    }
  }
  for (int b = 0; b < m.n_bodies; ++b) s.f[b] += m.body_mass[b] * m.gravity;
  times.field_s += seconds_since(t0);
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
  for (int b = 0; b < m.n_bodies; ++b) {
    s.v[b] += (half * inv_mass_[b]) * s.f[b];
    s.x[b] += dt * s.v[b];
  }
  if (m.spheres_are_bodies) {
    for (int b = 0; b < m.n_bodies; ++b) {
      s.w[b] += (half * inv_inertia_[b].x()) * s.tau[b];
      s.q[b] = rotate(s.q[b], s.w[b], dt);
    }
  } else {
    for (int b = 0; b < m.n_bodies; ++b) {
      s.lb[b] += half * (s.q[b].conjugate() * s.tau[b]);
      free_rotation(s.q[b], s.lb[b], inv_inertia_[b], dt);
      s.w[b] = s.q[b] * inv_inertia_[b].cwiseProduct(s.lb[b]);
    }
  }
  s.lid_z += dt * s.lid_vz;
  if (!m.spheres_are_bodies || dipoles_ || field_on_) sync_spheres();
  times.integrate_s += seconds_since(t0);

  if (auto err = rebuild_if_needed(times, false); !err.empty()) return err;
  if (auto err = forces(dt, times); !err.empty()) return err;

  t0 = Clock::now();
  for (int b = 0; b < m.n_bodies; ++b) {
    s.v[b] += (half * inv_mass_[b]) * s.f[b];
    if (m.spheres_are_bodies) {
      s.w[b] += (half * inv_inertia_[b].x()) * s.tau[b];
    } else {
      s.lb[b] += half * (s.q[b].conjugate() * s.tau[b]);
      s.w[b] = s.q[b] * inv_inertia_[b].cwiseProduct(s.lb[b]);
    }
  }
  s.time += dt;
  ++s.step;
  ++times.steps;
  times.integrate_s += seconds_since(t0);
  return {};
}

double Engine::rms_speed() const {
  double sum = 0;
  for (const Vec3& v : st_.v) sum += v.squaredNorm();
  return st_.v.empty() ? 0 : std::sqrt(sum / st_.v.size());
}

// Of the spheres: a turning clump's spheres outrun its centre.
double Engine::max_speed() const {
  double m = 0;
  for (const Vec3& v : model_->spheres_are_bodies ? st_.v : st_.vs) m = std::max(m, v.squaredNorm());
  return std::sqrt(m);
}

std::vector<double> Engine::cos_histogram(int bins) const {
  const Model& m = *model_;
  std::vector<double> h(bins, 0.0);
  const Vec3 bhat = m.field.norm() > 0 ? Vec3(m.field.normalized()) : Vec3(0, 0, 1);
  for (int b = 0; b < m.n_bodies; ++b) {
    const double c = st_.moment_sign[b] * (st_.q[b] * m.easy_axis_body).dot(bhat);
    const int k = std::clamp(static_cast<int>((c + 1) * 0.5 * bins), 0, bins - 1);
    h[k] += 1;
  }
  return h;
}

Frame Engine::frame(Stage stage) const {
  const Model& m = *model_;
  Frame fr;
  fr.stage = stage;
  fr.step = st_.step;
  fr.t_s = st_.time;
  fr.side_m = m.side;
  fr.lid_m = st_.lid_z;
  const Vec3 bhat = m.field.norm() > 0 ? Vec3(m.field.normalized()) : Vec3(0, 0, 1);
  fr.field_dir = {bhat.x(), bhat.y(), bhat.z()};
  const Vec3* x = xs();
  double weighted = 0, total = 0;  // alpha as Engine::observe defines it
  for (int i = 0; i < m.n_spheres; ++i) {
    const int b = m.sphere_body[i];
    const Vec3 d = st_.moment_sign[b] * (st_.q[b] * m.easy_axis_body);
    weighted += m.sphere_moment[i] * d.dot(bhat);
    total += m.sphere_moment[i];
    fr.centre_m.push_back({x[i].x(), x[i].y(), x[i].z()});
    fr.moment_dir.push_back({d.x(), d.y(), d.z()});
    fr.radius_m.push_back(m.sphere_radius[i]);
    fr.body.push_back(b);
  }
  fr.alpha = total > 0 ? weighted / total : 0;
  return fr;
}

Sample Engine::observe(Stage stage) const {
  const Model& m = *model_;
  const State& s = st_;
  Sample o;
  o.stage = stage;
  o.step = s.step;
  o.t_s = s.time;
  const Vec3 bhat = m.field.norm() > 0 ? Vec3(m.field.normalized()) : Vec3(0, 0, 1);
  double msum = 0, a = 0, p2 = 0;
  for (int i = 0; i < m.n_spheres; ++i) {
    const int b = m.sphere_body[i];
    const double c = s.moment_sign[b] * (s.q[b] * m.easy_axis_body).dot(bhat);
    const double mag = m.sphere_moment[i];
    msum += mag;
    a += mag * c;
    p2 += mag * 0.5 * (3 * c * c - 1);
  }
  o.alpha = msum > 0 ? a / msum : 0;
  o.p2 = msum > 0 ? p2 / msum : 0;
  for (int b = 0; b < m.n_bodies; ++b) {
    o.ke_trans_J += 0.5 * m.body_mass[b] * s.v[b].squaredNorm();
    o.ke_rot_J += m.spheres_are_bodies ? 0.5 * m.body_inertia[b].x() * s.w[b].squaredNorm()
                                       : 0.5 * s.lb[b].dot(inv_inertia_[b].cwiseProduct(s.lb[b]));
    o.e_gravity_J -= m.body_mass[b] * m.gravity.dot(s.x[b]);
  }
  o.e_zeeman_J = st_.stats.e_zeeman;
  o.e_dipolar_J = st_.stats.e_dipolar;
  o.e_elastic_J = st_.stats.e_elastic;
  o.coordination = m.n_bodies ? 2.0 * st_.stats.contacts / m.n_bodies : 0;
  o.sliding_fraction = st_.stats.contacts ? double(st_.stats.sliding) / st_.stats.contacts : 0;
  o.max_overlap_d = st_.stats.max_overlap / m.diameter;
  const Vec3* x = xs();
  double top = 0, volume = 0;
  for (int i = 0; i < m.n_spheres; ++i) top = std::max(top, x[i].z() + m.sphere_radius[i]);
  for (int b = 0; b < m.n_bodies; ++b) volume += m.body_volume[b];
  o.bed_height_d = top / m.diameter;
  o.packing_fraction = top > 0 ? volume / (m.side * m.side * top) : 0;
  o.lid_height_d = s.lid_z / m.diameter;
  o.rms_speed_m_s = rms_speed();
  return o;
}

}  // namespace magalign
