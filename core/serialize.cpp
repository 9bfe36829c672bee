#include "serialize.hpp"

namespace magalign {
namespace {

// Each record's fields in their stored order, for writing and reading alike. The sizes are
// a tripwire: a field added to a record must be added here too, with a new format version.
static_assert(sizeof(Vec3) == 24 && sizeof(Quat) == 32, "Eigen types are stored raw");

static_assert(sizeof(ForceStats) == 56, "a new ForceStats field: store it below");
template <class S, class F>
void force_stats_fields(S& s, F&& f) {
  f(s.e_elastic), f(s.e_dipolar), f(s.e_zeeman), f(s.contacts), f(s.sliding), f(s.max_overlap);
  f(s.worst_i), f(s.worst_j);
}

// Formats 4 and 5 store a sample as the raw struct was laid out: the stage and 4 bytes of
// padding, then the step and the figures.
static_assert(sizeof(Sample) == 160, "a new Sample field: store it below");
template <class S, class F>
void sample_fields(S& s, F&& f) {
  f(s.step), f(s.t_s), f(s.alpha), f(s.p2), f(s.ke_trans_J), f(s.ke_rot_J), f(s.e_zeeman_J);
  f(s.e_dipolar_J), f(s.e_elastic_J), f(s.e_gravity_J), f(s.coordination), f(s.max_overlap_d);
  f(s.sliding_fraction), f(s.bed_height_d), f(s.packing_fraction), f(s.lid_height_d), f(s.rms_speed_m_s);
}
// Format 8 on, after them (older files: unknown, 0).
template <class S, class F>
void sample_fields_v8(S& s, F&& f) {
  f(s.alpha_moment), f(s.magnetization);
}

static_assert(sizeof(StageTimes) == 72, "a new StageTimes field: store it below");
template <class S, class F>
void stage_times_fields(S& s, F&& f) {
  f(s.neighbours_s), f(s.contacts_s), f(s.dipoles_s), f(s.walls_s), f(s.field_s), f(s.integrate_s);
  f(s.observe_s), f(s.total_s), f(s.steps);
}
// Format 4: one time for both pair loops, read as the contacts'.
template <class S, class F>
void stage_times_fields_v4(S& s, F&& f) {
  f(s.neighbours_s), f(s.contacts_s), f(s.walls_s), f(s.field_s), f(s.integrate_s), f(s.observe_s);
  f(s.total_s), f(s.steps);
}

static_assert(sizeof(Summary) == 496, "a new Summary field: store it below");
template <class S, class F>
void summary_scalars(S& s, F&& f) {
  f(s.n_bodies), f(s.dt_packing_s), f(s.dt_packing_min_s), f(s.steps_packing), f(s.lid_height_d), f(s.bed_height_d);
  f(s.packing_fraction_lid), f(s.packing_fraction_bed), f(s.coordination_packed);
  f(s.settled), f(s.packing_time_s), f(s.rms_speed_packed_m_s);
  f(s.dt_alignment_s), f(s.steps_alignment), f(s.alignment_time_s), f(s.plateaued);
  f(s.alpha_initial), f(s.alpha_final), f(s.alpha_max), f(s.p2_final), f(s.t90_s);
  f(s.coordination_final), f(s.sliding_fraction_final);
  f(s.normal_damping_ratio), f(s.contact_time_alignment_s);
}
// Format 7 on, after the histogram (the slices follow them).
template <class S, class F>
void summary_scalars_v7(S& s, F&& f) {
  f(s.packing_fraction_bulk), f(s.coordination_packed_gap), f(s.t90_stay_s), f(s.alpha_mean_last10);
}
// Format 8 on, after the slices (older files: 0, 0 and no remanence).
template <class S, class F>
void summary_scalars_v8(S& s, F&& f) {
  f(s.alpha_moment_final), f(s.magnetization_final), f(s.remanence_T);
}

auto writer(BlobWriter& w) {
  return [&w](const auto& v) { w.pod(v); };
}
auto reader(BlobReader& r) {
  return [&r](auto& v) { v = r.pod<std::decay_t<decltype(v)>>(); };
}

}  // namespace

static_assert(sizeof(NeighbourList) == 176 && sizeof(State) == 920, "a new State field: store it below");

void write_state(BlobWriter& w, const State& s) {
  w.array(s.x), w.array(s.v), w.array(s.q), w.array(s.w), w.array(s.f), w.array(s.tau);
  w.array(s.f_slow), w.array(s.tau_slow);
  w.array(s.lb), w.array(s.moment_sign);
  w.array(s.wall_history), w.array(s.wall_touching), w.array(s.wall_rolling);
  w.pod(s.lid_z), w.pod(s.lid_vz);
  const NeighbourList& n = s.neighbours;
  w.array(n.start), w.array(n.j), w.array(n.history), w.array(n.touching), w.array(n.rolling), w.array(n.x_ref);
  w.pod(n.cutoff), w.pod(n.builds);
  const NeighbourList& d = s.dipole_neighbours;
  w.array(d.start), w.array(d.j), w.array(d.x_ref), w.pod(d.cutoff), w.pod(d.builds);
  force_stats_fields(s.stats, writer(w));
  w.pod(s.time), w.pod(s.step);
  w.array(s.b_dip);
}

State read_state(BlobReader& r, std::uint32_t version) {
  State s;
  s.x = r.array<Vec3>(), s.v = r.array<Vec3>(), s.q = r.array<Quat>(), s.w = r.array<Vec3>();
  s.f = r.array<Vec3>(), s.tau = r.array<Vec3>();
  if (version >= 6) s.f_slow = r.array<Vec3>(), s.tau_slow = r.array<Vec3>();  // format 5: in f and tau
  s.lb = r.array<Vec3>(), s.moment_sign = r.array<double>();
  s.wall_history = r.array<Vec3>(), s.wall_touching = r.array<std::uint8_t>();
  if (version >= 8) s.wall_rolling = r.array<Vec3>();
  s.lid_z = r.pod<double>(), s.lid_vz = r.pod<double>();
  NeighbourList& n = s.neighbours;
  n.start = r.array<int>(), n.j = r.array<int>(), n.history = r.array<Vec3>();
  n.touching = r.array<std::uint8_t>();
  if (version >= 8) n.rolling = r.array<Vec3>();
  n.x_ref = r.array<Vec3>();
  n.cutoff = r.pod<double>(), n.builds = r.pod<long>();
  NeighbourList& d = s.dipole_neighbours;
  d.keeps_history = false;
  d.start = r.array<int>(), d.j = r.array<int>(), d.x_ref = r.array<Vec3>();
  d.cutoff = r.pod<double>(), d.builds = r.pod<long>();
  force_stats_fields(s.stats, reader(r));
  s.time = r.pod<double>(), s.step = r.pod<long>();
  if (version >= 8) s.b_dip = r.array<Vec3>();
  return s;
}

void write_samples(BlobWriter& w, const std::vector<Sample>& series) {
  w.pod<std::uint64_t>(series.size());
  for (const Sample& s : series) {
    w.pod(s.stage), w.pod(std::uint32_t{0});
    sample_fields(s, writer(w));
    sample_fields_v8(s, writer(w));
  }
}

std::vector<Sample> read_samples(BlobReader& r, std::uint32_t version) {
  const auto n = r.pod<std::uint64_t>();
  std::vector<Sample> series;
  for (std::uint64_t k = 0; k < n; ++k) {
    Sample s;
    s.stage = r.pod<Stage>();
    r.pod<std::uint32_t>();
    sample_fields(s, reader(r));
    if (version >= 8) sample_fields_v8(s, reader(r));
    series.push_back(s);
  }
  return series;
}

void write_summary(BlobWriter& w, const Summary& s) {
  summary_scalars(s, writer(w));
  stage_times_fields(s.time_packing, writer(w));
  stage_times_fields(s.time_alignment, writer(w));
  w.array(s.cos_histogram);
  summary_scalars_v7(s, writer(w));
  w.array(s.packing_fraction_slices);
  w.array(s.size_class_diameter_d), w.array(s.alpha_by_size_class);
  summary_scalars_v8(s, writer(w));
}

Summary read_summary(BlobReader& r, std::uint32_t version) {
  Summary s;
  summary_scalars(s, reader(r));
  for (StageTimes* t : {&s.time_packing, &s.time_alignment}) {
    if (version == 4) stage_times_fields_v4(*t, reader(r));
    else stage_times_fields(*t, reader(r));
  }
  s.cos_histogram = r.array<double>();
  if (version >= 7) {
    summary_scalars_v7(s, reader(r));
    s.packing_fraction_slices = r.array<double>();
  }
  if (version >= 8) {
    s.size_class_diameter_d = r.array<double>(), s.alpha_by_size_class = r.array<double>();
    summary_scalars_v8(s, reader(r));
  }
  return s;
}

}  // namespace magalign
