#include "observables.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

namespace magalign {

Vec3 field_axis(const Model& m) { return m.field.norm() > 0 ? Vec3(m.field.normalized()) : Vec3(0, 0, 1); }

double cos_phi(const Model& m, const State& s, int body, const Vec3& bhat) {
  return s.moment_sign[body] * (s.q[body] * m.easy_axis_body).dot(bhat);
}

double alpha(const Model& m, const State& s) {
  const Vec3 bhat = field_axis(m);
  double msum = 0, a = 0;
  for (int i = 0; i < m.n_spheres; ++i) {
    const double mag = m.sphere_moment[i];
    msum += mag;
    a += mag * cos_phi(m, s, m.sphere_body[i], bhat);
  }
  return msum > 0 ? a / msum : 0;
}

void alpha_by_size_class(const Model& m, const State& s, int classes, std::vector<double>& diameter_d,
                         std::vector<double>& alpha) {
  diameter_d.clear(), alpha.clear();
  if (!m.sizes_vary || m.n_bodies < classes) return;
  std::vector<int> order(m.n_bodies);  // spheres are bodies here
  for (int b = 0; b < m.n_bodies; ++b) order[b] = b;
  std::stable_sort(order.begin(), order.end(), [&](int a, int b) { return m.sphere_radius[a] < m.sphere_radius[b]; });
  const Vec3 bhat = field_axis(m);
  for (int c = 0; c < classes; ++c) {
    const int lo = static_cast<int>(static_cast<long>(m.n_bodies) * c / classes);
    const int hi = static_cast<int>(static_cast<long>(m.n_bodies) * (c + 1) / classes);
    double dsum = 0, msum = 0, a = 0;
    for (int k = lo; k < hi; ++k) {
      const int b = order[k];
      dsum += 2 * m.sphere_radius[b] / m.diameter;
      msum += m.sphere_moment[b];
      a += m.sphere_moment[b] * cos_phi(m, s, b, bhat);
    }
    diameter_d.push_back(dsum / std::max(1, hi - lo));
    alpha.push_back(msum > 0 ? a / msum : 0);
  }
}

void add_to_cos_histogram(std::vector<double>& h, double c) {
  const int bins = static_cast<int>(h.size());
  h[std::clamp(static_cast<int>((c + 1) * 0.5 * bins), 0, bins - 1)] += 1;
}

std::vector<double> cos_histogram(const Model& m, const State& s, int bins) {
  std::vector<double> h(bins, 0.0);
  const Vec3 bhat = field_axis(m);
  for (int b = 0; b < m.n_bodies; ++b) add_to_cos_histogram(h, cos_phi(m, s, b, bhat));
  return h;
}

void alignment_series_figures(const std::vector<Sample>& series, Summary& s) {
  if (series.empty()) return;
  s.alpha_initial = series.front().alpha;
  s.alpha_max = s.alpha_initial;
  for (const Sample& x : series) s.alpha_max = std::max(s.alpha_max, x.alpha);
  s.t90_s = s.t90_stay_s = -1;
  if (s.alpha_final > s.alpha_initial) {
    const double target = s.alpha_initial + 0.9 * (s.alpha_final - s.alpha_initial);
    for (const Sample& x : series)
      if (x.alpha >= target) {
        s.t90_s = x.t_s;
        break;
      }
    for (size_t k = series.size(); k-- > 0;) {
      if (series[k].alpha < target) break;
      s.t90_stay_s = series[k].t_s;
    }
  }
  double sum = 0;
  int count = 0;
  for (const Sample& x : series)
    if (x.t_s >= 0.9 * s.alignment_time_s) sum += x.alpha, ++count;
  s.alpha_mean_last10 = count ? sum / count : s.alpha_final;
}

double rms_speed(const State& s) {
  double sum = 0;
  for (const Vec3& v : s.v) sum += v.squaredNorm();
  return s.v.empty() ? 0 : std::sqrt(sum / s.v.size());
}

double max_speed(const Model& m, const State& s) {
  double v2 = 0;
  for (const Vec3& v : m.spheres_are_bodies ? s.v : s.vs) v2 = std::max(v2, v.squaredNorm());
  return std::sqrt(v2);
}

double predicted_remanence(const ParticlesSpec& p, const Summary& s) {
  if (!p.polarization_T) return -1;
  return s.alpha_mean_last10 * *p.polarization_T * p.phase_fraction * s.packing_fraction_lid;
}

Sample observe(const Model& m, const State& s, Stage stage) {
  Sample o;
  o.stage = stage;
  o.step = s.step;
  o.t_s = s.time;
  o.alpha = alpha(m, s);
  const Vec3 bhat = field_axis(m);
  double msum = 0, p2 = 0;
  for (int i = 0; i < m.n_spheres; ++i) {
    const double c = cos_phi(m, s, m.sphere_body[i], bhat);
    const double mag = m.sphere_moment[i];
    msum += mag;
    p2 += mag * 0.5 * (3 * c * c - 1);
  }
  o.p2 = msum > 0 ? p2 / msum : 0;
  for (int b = 0; b < m.n_bodies; ++b) {
    o.ke_trans_J += 0.5 * m.body_mass[b] * s.v[b].squaredNorm();
    o.ke_rot_J += m.spheres_are_bodies
                      ? 0.5 * m.body_inertia[b].x() * s.w[b].squaredNorm()
                      : 0.5 * s.lb[b].dot(m.body_inertia[b].cwiseInverse().cwiseProduct(s.lb[b]));
    o.e_gravity_J -= m.body_mass[b] * m.gravity.dot(s.x[b]);
  }
  o.e_zeeman_J = s.stats.e_zeeman;
  o.e_dipolar_J = s.stats.e_dipolar;
  o.e_elastic_J = s.stats.e_elastic;
  o.coordination = m.n_bodies ? 2.0 * s.stats.contacts / m.n_bodies : 0;
  o.sliding_fraction = s.stats.contacts ? double(s.stats.sliding) / s.stats.contacts : 0;
  o.max_overlap_d = s.stats.max_overlap / m.diameter;
  const Vec3* x = sphere_positions(m, s);
  double top = 0, volume = 0;
  for (int i = 0; i < m.n_spheres; ++i) top = std::max(top, x[i].z() + m.sphere_radius[i]);
  for (int b = 0; b < m.n_bodies; ++b) volume += m.body_volume[b];
  o.bed_height_d = top / m.diameter;
  o.packing_fraction = top > 0 ? volume / (m.side * m.side * top) : 0;
  o.lid_height_d = s.lid_z / m.diameter;
  o.rms_speed_m_s = rms_speed(s);
  // The moments exist in stage 2 only (stage 1 has no magnetics): 0 before.
  double along = 0, size = 0, saturation = 0;
  for (int i = 0; i < m.n_spheres && stage == Stage::alignment; ++i) {
    along += s.ms[i].dot(bhat);
    size += s.ms[i].norm();
    saturation += m.sphere_moment[i];
  }
  o.alpha_moment = size > 0 ? along / size : 0;
  o.magnetization = saturation > 0 ? along / saturation : 0;
  return o;
}

namespace {

// Volume of a sphere of radius r centred at height c below the plane at height z.
double volume_below(double c, double r, double z) {
  const double h = std::clamp(z - (c - r), 0.0, 2 * r);
  return std::numbers::pi * h * h * (3 * r - h) / 3;
}

}  // namespace

PackingProfile packing_profile(const Model& m, const State& s) {
  PackingProfile p;
  const Vec3* x = sphere_positions(m, s);
  const double d = m.diameter, base = m.side * m.side;
  double top = 0;
  for (int i = 0; i < m.n_spheres; ++i) top = std::max(top, x[i].z() + m.sphere_radius[i]);
  // Each sphere's share of its body's volume: 1 for a sphere, less where a clump's overlap.
  std::vector<double> share(m.n_bodies, 0.0);
  for (int i = 0; i < m.n_spheres; ++i) share[m.sphere_body[i]] += std::pow(m.sphere_radius[i], 3) * (4 * std::numbers::pi / 3);
  for (int b = 0; b < m.n_bodies; ++b) share[b] = share[b] > 0 ? m.body_volume[b] / share[b] : 0;
  const int n_slices = static_cast<int>(std::ceil(top / d));
  std::vector<double> slice(std::max(n_slices, 0), 0.0);
  const double lo = d, hi = top - 2 * d;
  double bulk = 0;
  for (int i = 0; i < m.n_spheres; ++i) {
    const double c = x[i].z(), r = m.sphere_radius[i], k = share[m.sphere_body[i]];
    if (hi > lo) bulk += k * (volume_below(c, r, hi) - volume_below(c, r, lo));
    const int first = std::max(0, static_cast<int>(std::floor((c - r) / d)));
    const int last = std::min(n_slices - 1, static_cast<int>(std::floor((c + r) / d)));
    for (int z = first; z <= last; ++z) slice[z] += k * (volume_below(c, r, (z + 1) * d) - volume_below(c, r, z * d));
  }
  p.bulk = hi > lo ? bulk / (base * (hi - lo)) : 0;
  for (double& v : slice) v /= base * d;
  p.slices = std::move(slice);
  // Pairs of spheres of two bodies whose gap is below the tolerance, from a list of its own.
  NeighbourList list;
  list.keeps_history = false;
  const double reach = 2 * m.max_radius + m.contact_gap;
  build_neighbours(list, x, m.n_spheres, m.sphere_body, reach, Vec3::Zero(), Vec3(m.side, m.side, std::max(top, s.lid_z)));
  long pairs = 0;
  for (int i = 0; i < m.n_spheres; ++i)
    for (int k = list.start[i]; k < list.start[i + 1]; ++k) {
      const int j = list.j[k];
      const double gap = (x[i] - x[j]).norm() - m.sphere_radius[i] - m.sphere_radius[j];
      pairs += gap < m.contact_gap;
    }
  p.coordination_gap = m.n_bodies ? 2.0 * pairs / m.n_bodies : 0;
  return p;
}

Frame frame(const Model& m, const State& s, Stage stage) {
  Frame fr;
  fr.stage = stage;
  fr.step = s.step;
  fr.t_s = s.time;
  fr.side_m = m.side;
  fr.lid_m = s.lid_z;
  const Vec3 bhat = field_axis(m);
  fr.field_dir = {bhat.x(), bhat.y(), bhat.z()};
  fr.alpha = alpha(m, s);
  const Vec3* x = sphere_positions(m, s);
  for (int i = 0; i < m.n_spheres; ++i) {
    const int b = m.sphere_body[i];
    const Vec3 d = s.moment_sign[b] * (s.q[b] * m.easy_axis_body);
    fr.centre_m.push_back({x[i].x(), x[i].y(), x[i].z()});
    fr.moment_dir.push_back({d.x(), d.y(), d.z()});
    fr.radius_m.push_back(m.sphere_radius[i]);
    fr.body.push_back(b);
  }
  return fr;
}

}  // namespace magalign
