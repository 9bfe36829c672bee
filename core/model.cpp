#include "model.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

namespace magalign {

Model build_model(const Spec& s) {
  Model m;
  const double d = s.particles.diameter_um * 1e-6;
  const double R = 0.5 * d;
  const double rho = s.particles.density_g_cm3 * 1e3;
  const double mass = rho * std::numbers::pi / 6.0 * d * d * d;
  const double moment = s.particles.specific_magnetization_Am2_kg * mass;

  m.n_bodies = s.particles.count;
  m.n_spheres = s.particles.count;
  m.sphere_body.resize(m.n_spheres);
  for (int i = 0; i < m.n_spheres; ++i) m.sphere_body[i] = i;
  m.sphere_offset.assign(m.n_spheres, Vec3::Zero());
  m.sphere_radius.assign(m.n_spheres, R);
  m.sphere_moment.assign(m.n_spheres, moment);
  m.body_mass.assign(m.n_bodies, mass);
  m.body_inertia.assign(m.n_bodies, 0.4 * mass * R * R);
  m.spheres_are_bodies = true;
  m.diameter = d;
  m.max_radius = R;

  const double E = s.material.youngs_modulus_GPa * 1e9;
  m.contact.kn = s.material.kn_over_E * E;
  m.contact.kt = s.material.kt_over_kn * m.contact.kn;
  m.contact.gamma_n = s.material.gamma_n_per_s_m;
  m.contact.gamma_t = s.material.gammat_over_gamman * m.contact.gamma_n;
  m.contact.mu = s.material.friction;
  m.wall_contact = m.contact;
  m.wall_contact.mu = s.material.wall_friction.value_or(s.material.friction);
  m.gravity = Vec3(0, 0, -s.packing.gravity_m_s2);

  m.side = s.container.side_d * d;
  m.initial_height = s.container.initial_height_d * d;
  const double rho_f = s.packing.filling_density_g_cm3 * 1e3;
  m.final_height = m.n_bodies * mass / (rho_f * m.side * m.side);

  m.lid_speed = s.packing.lid_speed_m_s;
  m.lid_slow_speed = s.packing.lid_slow_speed_m_s;
  m.slow_zone = s.packing.slow_zone_d * d;
  m.settle_rms_speed = s.packing.settle_rms_speed_m_s;
  m.settle_max_time = s.packing.settle_max_us * 1e-6;
  m.packing_sample_every = s.output.packing_sample_every_us * 1e-6;

  Vec3 dir(s.alignment.field_direction[0], s.alignment.field_direction[1],
           s.alignment.field_direction[2]);
  m.field = s.alignment.field_T * dir.normalized();
  if (s.alignment.dipole_cutoff_d) m.dipole_cutoff = *s.alignment.dipole_cutoff_d * d;
  m.duration = s.alignment.duration_us * 1e-6;
  m.plateau = s.alignment.plateau;
  m.sample_every = s.output.sample_every_us * 1e-6;

  m.skin = s.numerics.skin_d * d;
  m.max_overlap = s.numerics.max_overlap_d * d;
  m.histogram_bins = s.output.histogram_bins;
  m.seed = s.seed;

  // auto dt: the shortest Hertz contact (particle-particle or wall) at the stage's impact
  // speed lasts at least contact_steps steps (SPEC §5).
  const double steps = s.numerics.contact_steps;
  auto shortest_contact = [&](double v) {
    return std::min(HertzContact::contact_time(m.contact.kn, R / 2, mass / 2, v),
                    HertzContact::contact_time(m.contact.kn, R, mass, v));
  };
  // Stage 1, resting-contact rule: a contact at the bottom of the bed, loaded by the weight
  // of the column above it (final height / d bodies), oscillates with the linearised Hertz
  // stiffness k = 1.5 k_n sqrt(R_eff delta); its half period pi sqrt(m_eff / k) lasts
  // contact_steps steps. Without gravity, the impact rule at the slow lid speed stands in.
  m.packing_impact_steps = s.packing.impact_steps;
  const double weight = std::max(1.0, m.final_height / d) * mass * s.packing.gravity_m_s2;
  double dt_rest = shortest_contact(2.0 * m.lid_slow_speed) / m.packing_impact_steps;
  if (weight > 0) {
    const double delta = std::pow(weight / (m.contact.kn * std::sqrt(R / 2)), 2.0 / 3.0);
    const double k_lin = 1.5 * m.contact.kn * std::sqrt(R / 2 * delta);
    dt_rest = std::numbers::pi * std::sqrt(mass / 2 / k_lin) / steps;
  }
  m.dt_packing_fixed = s.packing.dt_s.has_value();
  m.dt_packing = s.packing.dt_s.value_or(dt_rest);

  // Stage 2: the speed scale is that of a pair that turns all the magnetic energy it can
  // release (Zeeman |m|B plus a head-to-tail contact 2 mu0 m^2 / (4 pi d^3)) into relative
  // motion; the field rotation period must also be resolved by 100 steps.
  const double e_mag = moment * s.alignment.field_T + 2.0 * kMu0Over4Pi * moment * moment / (d * d * d);
  const double magnetic_speed = std::max(std::sqrt(2.0 * e_mag / (mass / 2)), 1e-3);
  m.contact_time_alignment = shortest_contact(magnetic_speed);
  const double omega = std::sqrt(e_mag / m.body_inertia[0]);
  const double dt_rot = omega > 0 ? 2.0 * std::numbers::pi / omega / 100.0 : m.dt_packing;
  m.dt_alignment =
      s.alignment.dt_s.value_or(std::min(m.contact_time_alignment / steps, dt_rot));
  return m;
}

}  // namespace magalign
