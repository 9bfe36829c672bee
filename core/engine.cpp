#include "engine.hpp"

#include <algorithm>
#include <cassert>
#include <chrono>
#include <cmath>
#include <limits>
#include <numbers>
#include <sstream>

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
  permute(s.wall_history, static_cast<int>(m.walls.size()) * per), permute(s.wall_touching, per);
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
  assert(m.walls.size() <= static_cast<size_t>(WallContacts::kMaxWalls));
  st_.wall_history.resize(static_cast<size_t>(m.n_spheres) * m.walls.size(), Vec3::Zero());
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

std::string Engine::rebuild_if_needed(StageTimes& times) {
  const Model& m = *model_;
  auto t0 = Clock::now();
  const Vec3* x = sphere_positions(m, st_);
  // Both lists are built together from the same positions; the contact list's reference
  // positions stand for both.
  const bool stale = static_cast<int>(st_.neighbours.x_ref.size()) != m.n_spheres ||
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
  if (auto err = rebuild_if_needed(times); !err.empty()) return err;
  const Model& m = *model_;
  State& s = st_;
  auto t0 = Clock::now();
  const bool sab = m.spheres_are_bodies;
  const Vec3* x = sphere_positions(m, s);
  const Vec3* v = sab ? s.v.data() : s.vs.data();
  const Vec3* w = sab ? s.w.data() : s.ws.data();
  Vec3* f = sab ? s.f.data() : s.fs.data();
  Vec3* t = sab ? s.tau.data() : s.ts.data();
  const int n = m.n_spheres;
  for (int i = 0; i < n; ++i) f[i].setZero(), t[i].setZero();
  ForceStats st;

  // The forces of a step, each an evaluator handed to its loop: a new one is registered here
  // (docs/extending.md). First the pair forces over their neighbour lists...
  ContactPairs contacts{m, s.neighbours, v, w, dt, st};
  pair_loop(s.neighbours, x, n, contacts, f, t, st.e_elastic);
  times.contacts_s += seconds_since(t0);
  if (dipoles_) {
    const double rc2 = m.dipole_cutoff ? *m.dipole_cutoff * *m.dipole_cutoff
                                       : std::numeric_limits<double>::infinity();
    DipolePairs dipoles{s.ms.data(), rc2};
    pair_loop(s.dipole_neighbours, x, n, dipoles, f, t, st.e_dipolar);
  }
  times.dipoles_s += seconds_since(t0);
  // ... and the one-body forces on spheres.
  WallContacts walls{m, x, v, w, s.lid_z, s.lid_vz, s.wall_history.data(), s.wall_touching.data(), dt, st};
  one_body_loop(n, walls, f, t, st.e_elastic);
  times.walls_s += seconds_since(t0);
  if (field_on_) {
    FieldTorques field{s.ms.data(), m.field};
    one_body_loop(n, field, f, t, st.e_zeeman);
  }
  times.field_s += seconds_since(t0);

  // Sphere forces summed into their bodies (Box2D bodies owning shapes)...
  if (!sab) {
    for (int b = 0; b < m.n_bodies; ++b) s.f[b].setZero(), s.tau[b].setZero();
    for (int i = 0; i < n; ++i) {
      const int b = m.sphere_body[i];
      s.f[b] += f[i];
      s.tau[b] += t[i] + (x[i] - s.x[b]).cross(f[i]);
    }
  }
  times.integrate_s += seconds_since(t0);
  // ... then gravity on the bodies.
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

  if (auto err = compute_forces(dt, times); !err.empty()) return err;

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

double Engine::rms_speed() const { return magalign::rms_speed(st_); }
double Engine::max_speed() const { return magalign::max_speed(*model_, st_); }
std::vector<double> Engine::cos_histogram(int bins) const { return magalign::cos_histogram(*model_, st_, bins); }
Frame Engine::frame(Stage stage) const { return magalign::frame(*model_, st_, stage); }
Sample Engine::observe(Stage stage) const { return magalign::observe(*model_, st_, stage); }

}  // namespace magalign
