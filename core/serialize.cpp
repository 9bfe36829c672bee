#include "serialize.hpp"

namespace magalign {

void write_state(BlobWriter& w, const State& s) {
  w.array(s.x), w.array(s.v), w.array(s.q), w.array(s.w), w.array(s.f), w.array(s.tau);
  w.array(s.lb), w.array(s.moment_sign);
  w.array(s.wall_history), w.array(s.wall_touching);
  w.pod(s.lid_z), w.pod(s.lid_vz);
  const NeighbourList& n = s.neighbours;
  w.array(n.start), w.array(n.j), w.array(n.history), w.array(n.touching), w.array(n.x_ref);
  w.pod(n.cutoff), w.pod(n.builds);
  const NeighbourList& d = s.dipole_neighbours;
  w.array(d.start), w.array(d.j), w.array(d.x_ref), w.pod(d.cutoff), w.pod(d.builds);
  w.pod(s.stats), w.pod(s.time), w.pod(s.step);
}

State read_state(BlobReader& r) {
  State s;
  s.x = r.array<Vec3>(), s.v = r.array<Vec3>(), s.q = r.array<Quat>(), s.w = r.array<Vec3>();
  s.f = r.array<Vec3>(), s.tau = r.array<Vec3>();
  s.lb = r.array<Vec3>(), s.moment_sign = r.array<double>();
  s.wall_history = r.array<Vec3>(), s.wall_touching = r.array<std::uint8_t>();
  s.lid_z = r.pod<double>(), s.lid_vz = r.pod<double>();
  NeighbourList& n = s.neighbours;
  n.start = r.array<int>(), n.j = r.array<int>(), n.history = r.array<Vec3>();
  n.touching = r.array<std::uint8_t>(), n.x_ref = r.array<Vec3>();
  n.cutoff = r.pod<double>(), n.builds = r.pod<long>();
  NeighbourList& d = s.dipole_neighbours;
  d.keeps_history = false;
  d.start = r.array<int>(), d.j = r.array<int>(), d.x_ref = r.array<Vec3>();
  d.cutoff = r.pod<double>(), d.builds = r.pod<long>();
  s.stats = r.pod<ForceStats>(), s.time = r.pod<double>(), s.step = r.pod<long>();
  return s;
}

namespace {
// Every scalar field of Summary, in one fixed order, for writing and reading alike.
template <class S, class F>
void summary_scalars(S& s, F&& f) {
  f(s.n_bodies), f(s.dt_packing_s), f(s.dt_packing_min_s), f(s.steps_packing), f(s.lid_height_d), f(s.bed_height_d);
  f(s.packing_fraction_lid), f(s.packing_fraction_bed), f(s.coordination_packed);
  f(s.settled), f(s.packing_time_s), f(s.rms_speed_packed_m_s);
  f(s.dt_alignment_s), f(s.steps_alignment), f(s.alignment_time_s), f(s.plateaued);
  f(s.alpha_initial), f(s.alpha_final), f(s.alpha_max), f(s.p2_final), f(s.t90_s);
  f(s.coordination_final), f(s.sliding_fraction_final);
  f(s.normal_damping_ratio), f(s.contact_time_alignment_s);
  f(s.time_packing), f(s.time_alignment);
}
}  // namespace

void write_summary(BlobWriter& w, const Summary& s) {
  summary_scalars(s, [&](const auto& v) { w.pod(v); });
  w.array(s.cos_histogram);
}

Summary read_summary(BlobReader& r) {
  Summary s;
  summary_scalars(s, [&](auto& v) { v = r.pod<std::decay_t<decltype(v)>>(); });
  s.cos_histogram = r.array<double>();
  return s;
}

}  // namespace magalign
