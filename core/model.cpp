#include "model.hpp"

#include <algorithm>
#include <cassert>
#include <cmath>
#include <numbers>
#include <stdexcept>

#include <Eigen/Eigenvalues>

#include "clump.hpp"
#include "size_distribution.hpp"

namespace magalign {

Model build_model(const Spec& s, bool figures_only, const ClumpShape* shape) {
  Model m;
  const double d = s.particles.diameter_um * 1e-6;
  const double R = 0.5 * d;
  const double rho = s.particles.density_g_cm3 * 1e3;
  const double sigma = s.particles.specific_magnetization_Am2_kg;

  m.n_bodies = s.particles.count;
  m.shape = s.particles.shape;
  m.diameter = d;
  // The body's spheres (offsets in the body frame, radii, moments) and inertia; then every
  // body is a copy.
  std::vector<Vec3> offset;
  std::vector<double> radius, moment;
  Vec3 inertia;
  if (s.particles.shape == "sphere") {
    m.mass = rho * std::numbers::pi / 6.0 * d * d * d;
    m.volume = 4.0 / 3.0 * std::numbers::pi * R * R * R;
    offset = {Vec3::Zero()}, radius = {R}, moment = {sigma * m.mass};
    inertia = Vec3::Constant(0.4 * m.mass * R * R);
    m.max_radius = m.min_radius = m.contact_radius = R;
    m.contact_mass = m.mass;
  } else {
    // A clump (docs/model.md): each sphere carries sigma x its share of the mass, shared by
    // volume, so that the body's moment is sigma M also where spheres overlap.
    const ClumpShape k = shape ? *shape : clump_shape(s.particles);
    const int per = static_cast<int>(k.offset.size());
    m.mass = rho * k.volume * d * d * d;
    m.volume = k.volume * d * d * d;
    double sum_v = 0;
    for (double r : k.radius) sum_v += r * r * r;
    m.spheres_are_bodies = false;
    m.spheres_per_body = per;
    inertia = rho * std::pow(d, 5) * k.inertia;
    // A push n on a sphere at r moves it as a point of mass 1 / (1/M + (r x n)^T I^-1 (r x n));
    // the largest term over n is the top eigenvalue of S^T I^-1 S, S = [r]_x.
    double lever = 0;
    m.contact_radius = INFINITY;
    for (int j = 0; j < per; ++j) {
      offset.push_back(d * k.offset[j]);
      radius.push_back(d * k.radius[j]);
      moment.push_back(sigma * m.mass * k.radius[j] * k.radius[j] * k.radius[j] / sum_v);
      m.max_radius = std::max(m.max_radius, d * k.radius[j]);
      m.contact_radius = std::min(m.contact_radius, d * k.radius[j]);
      m.min_radius = m.contact_radius;
      const Vec3& r = offset.back();
      Eigen::Matrix3d S;
      S << 0, -r.z(), r.y(), r.z(), 0, -r.x(), -r.y(), r.x(), 0;
      const Eigen::Matrix3d A = S.transpose() * inertia.cwiseInverse().asDiagonal() * S;
      lever = std::max(lever, Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(A).eigenvalues().maxCoeff());
    }
    m.easy_axis_body = k.easy_axis;
    m.contact_mass = 1.0 / (1.0 / m.mass + lever);
  }
  m.moment = sigma * m.mass;
  const int per = m.spheres_per_body;
  m.n_spheres = m.n_bodies * per;
  if (!figures_only) {
    m.sphere_body.reserve(m.n_spheres), m.sphere_offset.reserve(m.n_spheres);
    m.sphere_radius.reserve(m.n_spheres), m.sphere_moment.reserve(m.n_spheres);
    for (int i = 0; i < m.n_spheres; ++i) {
      m.sphere_body.push_back(i / per);
      m.sphere_offset.push_back(offset[i % per]);
      m.sphere_radius.push_back(radius[i % per]);
      m.sphere_moment.push_back(moment[i % per]);
    }
    m.body_mass.assign(m.n_bodies, m.mass);
    m.body_inertia.assign(m.n_bodies, inertia);
    m.body_volume.assign(m.n_bodies, m.volume);
  }
  // A size distribution (spheres only, the parser sees to it): each body its own diameter,
  // mass, inertia and moment sigma x its mass; the auto time steps take the smallest.
  const std::vector<double> sizes = body_diameters_d(s.particles, m.n_bodies, s.seed);
  // The stage 2 speed scale's body (below): the one body, or the smallest of a distribution.
  double e_moment = m.moment, e_diameter = d, e_inertia = inertia.minCoeff();
  if (!sizes.empty()) {
    m.sizes_vary = true;
    double sum_mass = 0, sum_volume = 0;
    m.max_radius = 0, m.min_radius = INFINITY;
    for (int b = 0; b < m.n_bodies; ++b) {
      const double r = 0.5 * d * sizes[b];
      const double volume = 4.0 / 3.0 * std::numbers::pi * r * r * r, mass = rho * volume;
      sum_mass += mass, sum_volume += volume;
      m.max_radius = std::max(m.max_radius, r), m.min_radius = std::min(m.min_radius, r);
      if (figures_only) continue;
      m.sphere_radius[b] = r, m.sphere_moment[b] = sigma * mass;
      m.body_mass[b] = mass, m.body_volume[b] = volume;
      m.body_inertia[b] = Vec3::Constant(0.4 * mass * r * r);
    }
    m.mass = sum_mass / m.n_bodies, m.volume = sum_volume / m.n_bodies, m.moment = sigma * m.mass;
    m.contact_radius = m.min_radius;
    m.contact_mass = rho * 4.0 / 3.0 * std::numbers::pi * std::pow(m.min_radius, 3);
    e_moment = sigma * m.contact_mass, e_diameter = 2 * m.min_radius;
    e_inertia = 0.4 * m.contact_mass * m.min_radius * m.min_radius;
  }

  const double E = s.material.youngs_modulus_GPa * 1e9;
  m.contact.kn = s.material.kn_over_E * E;
  m.contact.kt = s.material.kt_over_kn * m.contact.kn;
  m.contact.gamma_n = s.material.gamma_n_per_s_m;
  m.contact.gamma_t = s.material.gammat_over_gamman * m.contact.gamma_n;
  m.contact.mu = s.material.friction;
  if (s.material.restitution) {
    m.contact.gamma_n = m.contact.gamma_t = 0;
    m.contact.eta = HertzContact::restitution_eta(*s.material.restitution);
    m.contact.eta_t_over_n = s.material.gammat_over_gamman;
  }
  m.viscosity = s.medium.viscosity_Pa_s;
  m.wall_contact = m.contact;
  m.wall_contact.mu = s.material.wall_friction.value_or(s.material.friction);
  m.lever_at_radius = s.material.contact_lever == "radius";
  m.vdw.hamaker = s.material.hamaker_J;
  m.vdw.min_separation = s.material.vdw_min_separation_nm * 1e-9;
  m.vdw.cutoff = s.material.hamaker_J > 0 ? s.material.vdw_cutoff_d * d : 0.0;
  m.rolling.mu = s.material.rolling_friction;
  m.rolling.k_over_kt = s.material.rolling_stiffness_over_kt;
  m.rolling.c_over_ct = s.material.rolling_damping_over_gammat;
  m.gravity = Vec3(0, 0, -s.packing.gravity_m_s2);

  m.side = s.container.side_d * d;
  m.initial_height = s.container.initial_height_d * d;
  const double rho_f = s.packing.filling_density_g_cm3 * 1e3;
  m.final_height = m.n_bodies * m.mass / (rho_f * m.side * m.side);
  m.walls = box_walls(m.side);

  m.lid_speed = s.packing.lid_speed_m_s;
  m.lid_slow_speed = s.packing.lid_slow_speed_m_s;
  m.slow_zone = s.packing.slow_zone_d * d;
  m.settle_rms_speed = s.packing.settle_rms_speed_m_s;
  m.settle_max_time = s.packing.settle_max_us * 1e-6;
  m.packing_sample_every = s.output.packing_sample_every_us * 1e-6;
  // The lid's travel at full speed, then the slow zone, then the longest settling.
  const double slow = std::min(m.slow_zone, std::max(0.0, m.initial_height - m.final_height));
  const double fast = std::max(0.0, m.initial_height - m.final_height - slow);
  const bool fast_protocol = s.packing.protocol == "fast";
  m.packing_gravity_scale = fast_protocol ? s.packing.gravity_scale : 1.0;
  m.unload_viscosity = fast_protocol ? s.packing.unload_viscosity_Pa_s : 0.0;
  m.unload_time = fast_protocol ? s.packing.unload_us * 1e-6 : 0.0;
  const double lid_travel = fast / m.lid_speed + slow / m.lid_slow_speed;
  m.packing_time_estimate = lid_travel + m.settle_max_time;
  m.packing_progress_time =
      fast_protocol ? lid_travel + m.settle_max_time / std::sqrt(m.packing_gravity_scale) + m.unload_time
                    : m.packing_time_estimate;

  Vec3 dir(s.alignment.field_direction[0], s.alignment.field_direction[1],
           s.alignment.field_direction[2]);
  m.field = s.alignment.field_T * dir.normalized();
  m.easy_axes_from_packing = s.alignment.easy_axes == "packing";
  m.field_ramp = s.alignment.field_ramp_us * 1e-6;
  m.field_ramp_exponential = s.alignment.field_ramp == "exponential";
  if (s.alignment.field_pulse_us) m.field_pulse = *s.alignment.field_pulse_us * 1e-6;
  m.dipoles = s.alignment.dipoles;
  m.magnetization.demag_limited = s.particles.magnetization == "demag_limited";
  if (s.particles.anisotropy_field_T) m.magnetization.anisotropy_field = *s.particles.anisotropy_field_T;
  if (s.alignment.dipole_cutoff_d) m.dipole_cutoff = *s.alignment.dipole_cutoff_d * d;
  m.mean_field = s.alignment.mean_field == "box";
  m.duration = s.alignment.duration_us * 1e-6;
  m.plateau = s.alignment.plateau;
  m.sample_every = s.output.sample_every_us * 1e-6;

  m.skin = s.numerics.skin_d * d;
  m.max_overlap = s.numerics.max_overlap_d * d;
  m.dipole_every = s.numerics.dipole_every;
  m.histogram_bins = s.output.histogram_bins;
  m.contact_gap = s.output.contact_gap_d * d;
  m.seed = s.seed;

  // auto dt: the shortest Hertz contact (particle-particle or wall) at the stage's impact
  // speed lasts at least contact_steps steps (SPEC §5).
  const double steps = s.numerics.contact_steps;
  const double rc = m.contact_radius, mc = m.contact_mass;
  // Stage 1, resting-contact rule: a contact at the bottom of the bed, loaded by the weight
  // of the column above it (final height / d spheres), oscillates with the linearised Hertz
  // stiffness; its half period pi sqrt(m_eff / k) lasts contact_steps steps. Without
  // gravity, the impact rule at the slow lid speed stands in.
  m.packing_impact_steps = s.packing.impact_steps;
  // The weight is that of the settling gravity (packing.gravity_scale in the fast protocol).
  const double weight = std::max(1.0, m.final_height / d) * (m.mass / m.spheres_per_body) *
                        s.packing.gravity_m_s2 * m.packing_gravity_scale;
  double dt_rest = m.shortest_contact_time(2.0 * m.lid_slow_speed) / m.packing_impact_steps;
  m.packing_contact = m.contact, m.packing_wall_contact = m.wall_contact;
  if (weight > 0) {
    const HertzContact::Resting rest = HertzContact::at_rest(m.contact.kn, rc / 2, weight);
    dt_rest = std::numbers::pi * std::sqrt(mc / 2 / rest.stiffness) / steps;
    // The fast protocol's contacts: the gamma dashpots of the material's law, with gamma_n such
    // that this contact resting under 1 g has packing.damping_ratio,
    // zeta = m_eff gamma_n sqrt(R_eff delta) / (2 sqrt(k m_eff)).
    if (fast_protocol) {
      const HertzContact::Resting rest1 = HertzContact::at_rest(m.contact.kn, rc / 2, weight / m.packing_gravity_scale);
      const double gamma_n = 2 * s.packing.damping_ratio * std::sqrt(rest1.stiffness * (mc / 2)) /
                             ((mc / 2) * std::sqrt(rc / 2 * rest1.overlap));
      for (HertzContact::Params* c : {&m.packing_contact, &m.packing_wall_contact}) {
        c->eta = c->eta_t_over_n = 0;
        c->gamma_n = gamma_n;
        c->gamma_t = s.material.gammat_over_gamman * gamma_n;
      }
    }
  }
  m.dt_packing_fixed = s.packing.dt_s.has_value();
  m.dt_packing = s.packing.dt_s.value_or(dt_rest);

  // Stage 2: the speed scale is that of a pair that turns all the magnetic energy it can
  // release (Zeeman |m|B plus a head-to-tail contact 2 mu0 m^2 / (4 pi d^3)) into relative
  // motion; the field rotation period must also be resolved by 100 steps. With a size
  // distribution, the smallest sphere's (the speed does not depend on the size, the rotation
  // rate grows as 1/d).
  const double e_mag = e_moment * s.alignment.field_T +
                       2.0 * kMu0Over4Pi * e_moment * e_moment / (e_diameter * e_diameter * e_diameter);
  const double magnetic_speed = std::max(std::sqrt(2.0 * e_mag / (mc / 2)), 1e-3);
  m.contact_time_alignment = m.shortest_contact_time(magnetic_speed);
  const double omega = std::sqrt(e_mag / e_inertia);
  const double dt_rot = omega > 0 ? 2.0 * std::numbers::pi / omega / 100.0 : m.dt_packing;
  m.dt_alignment =
      s.alignment.dt_s.value_or(std::min(m.contact_time_alignment / steps, dt_rot));

  // Normal damping ratio zeta = c / (2 sqrt(k m_eff)) of a particle contact resting under a
  // head-to-tail dipole pull 6 mu0 m^2 / (4 pi (2R)^4) (the moment of a body's first sphere)
  // or its weight, whichever is larger: linearised Hertz stiffness k, dashpot
  // c = m_eff gamma_n sqrt(R_eff delta) (SPEC §4 note).
  const double r_eff = m.max_radius / 2, m_eff = m.mass / 2;
  const double pull = std::max(6 * kMu0Over4Pi * moment[0] * moment[0] / std::pow(2 * m.max_radius, 4),
                               m.mass * m.gravity.norm());
  if (pull > 0 && m.contact.kn > 0) {
    const HertzContact::Resting rest = HertzContact::at_rest(m.contact.kn, r_eff, pull);
    const double c = m.contact.eta > 0
                         ? m.contact.eta * std::sqrt(m_eff * m.contact.kn * std::sqrt(r_eff * rest.overlap))
                         : m_eff * m.contact.gamma_n * std::sqrt(r_eff * rest.overlap);
    m.normal_damping_ratio = c / (2 * std::sqrt(rest.stiffness * m_eff));
  }
  return m;
}

void set_mean_field_bed(Model& m, double height) {
  assert(height > 0);
  m.mean_field_height = height;
  m.mean_field_box = BoxMeanField::of_prism(m.side, m.side, height);
}

void renumber_bodies(Model& m, const std::vector<int>& new_index) {
  if (!m.sizes_vary) return;
  auto permute = [&](auto& a) {
    auto old = a;
    for (size_t b = 0; b < new_index.size(); ++b) a[new_index[b]] = old[b];
  };
  permute(m.sphere_radius), permute(m.sphere_moment), permute(m.body_mass), permute(m.body_inertia);
  permute(m.body_volume);
}

void order_sizes_as(Model& m, const std::vector<double>& radius) {
  if (!m.sizes_vary) return;
  const int n = m.n_bodies;
  auto by_size = [](const std::vector<double>& r) {
    std::vector<int> k(r.size());
    for (size_t i = 0; i < k.size(); ++i) k[i] = static_cast<int>(i);
    std::stable_sort(k.begin(), k.end(), [&](int a, int b) { return r[a] < r[b]; });
    return k;
  };
  bool same = static_cast<int>(radius.size()) == n;
  std::vector<int> mine = by_size(m.sphere_radius), theirs = same ? by_size(radius) : std::vector<int>{};
  for (int k = 0; same && k < n; ++k)
    same = std::abs(m.sphere_radius[mine[k]] - radius[theirs[k]]) <= 1e-12 * m.diameter;
  if (!same)
    throw std::invalid_argument("the stored bed does not match the spec: its sphere sizes are not those of "
                                "particles.size_distribution (with particles.count and seed)");
  // The model's k-th smallest body goes where the stored bed has its k-th smallest.
  std::vector<int> new_index(n);
  for (int k = 0; k < n; ++k) new_index[mine[k]] = theirs[k];
  renumber_bodies(m, new_index);
}

std::vector<Wall> box_walls(double side) {
  return {{0, 1, 0, false}, {0, -1, side, false}, {1, 1, 0, false},
          {1, -1, side, false}, {2, 1, 0, false}, {2, -1, 0, true}};
}

Vec3 Model::field_at(double t) const {
  if (t >= field_pulse) return Vec3::Zero();
  if (!(field_ramp > 0) || (!field_ramp_exponential && t >= field_ramp)) return field;
  const double share = field_ramp_exponential ? -std::expm1(-t / field_ramp) : t / field_ramp;
  return share * field;
}

double Model::lid_schedule(double lid_z) const {
  const double gap = lid_z - final_height;
  if (gap <= 0) return 0;
  return gap > slow_zone ? lid_speed : lid_slow_speed;
}

double Model::overlap_contact_time(double overlap) const {
  if (!(overlap > 0)) return INFINITY;
  auto duration = [&](double r_eff, double m_eff) {
    const double v = std::sqrt(0.8 * contact.kn * std::sqrt(r_eff) * std::pow(overlap, 2.5) / m_eff);
    return HertzContact::contact_time(contact.kn, r_eff, m_eff, v);
  };
  return std::min(duration(contact_radius / 2, contact_mass / 2), duration(contact_radius, contact_mass));
}

double Model::shortest_contact_time(double v) const {
  return std::min(HertzContact::contact_time(contact.kn, contact_radius / 2, contact_mass / 2, v),
                  HertzContact::contact_time(contact.kn, contact_radius, contact_mass, v));
}

}  // namespace magalign
