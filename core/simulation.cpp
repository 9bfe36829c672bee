#include "simulation.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <random>
#include <sstream>
#include <stdexcept>

#include "engine.hpp"
#include "model.hpp"
#include "observables.hpp"
#include "serialize.hpp"
#include "step_count.hpp"

namespace magalign {
namespace {

using Clock = std::chrono::steady_clock;

constexpr std::uint64_t kCheckpointMagic = 0x54504b43474c414dULL;  // "MALGCKPT"
constexpr std::uint64_t kPackingMagic = 0x4b4341504c414d47ULL;     // "GMALPACK"
constexpr int kPollSteps = 64;  // stop, progress and settle checks about every this many steps

// A portable stream of uniforms in [0, 1): mt19937_64's sequence is fixed by the standard,
// unlike the library distributions.
class Uniform {
 public:
  Uniform(std::uint64_t seed, std::uint64_t stream) : rng_(seed * 0x9E3779B97F4A7C15ULL + stream) {}
  double operator()() { return static_cast<double>(rng_() >> 11) * 0x1p-53; }

 private:
  std::mt19937_64 rng_;
};

// Random sequential addition: bodies at random, each clump in a random orientation, no two
// spheres of different bodies closer than R_i + R_j + 0.05 d, every sphere clear of the walls
// by R_max + 0.05 d (SPEC §5 "placed sparsely at random, without overlap"); spheres of many
// sizes are placed largest first. The bodies are then renumbered in space, and a model
// whose sizes vary with them.
State place_bodies(Model& m) {
  std::vector<Vec3> x, xs;  // bodies, spheres placed
  std::vector<Quat> q;
  const int n = m.n_bodies, per = m.spheres_per_body;
  if (m.sizes_vary) {  // largest first: the large spheres find room while the box is empty
    std::vector<int> order(n), new_index(n);
    for (int b = 0; b < n; ++b) order[b] = b;
    std::stable_sort(order.begin(), order.end(), [&](int a, int b) { return m.sphere_radius[a] > m.sphere_radius[b]; });
    for (int k = 0; k < n; ++k) new_index[order[k]] = k;
    renumber_bodies(m, new_index);
  }
  const double r = m.max_radius, gap = 0.05 * m.diameter, min_dist = 2 * r + gap;
  std::vector<double> rs;  // radii of the spheres placed
  const Vec3 lo(r + gap, r + gap, r + gap);
  const Vec3 hi(m.side - r - gap, m.side - r - gap, m.initial_height - r - gap);
  Uniform u(m.seed, 1), turn(m.seed, 3);
  // Hash grid of cells at least min_dist wide; as the neighbour grid's, widened so that a
  // tall sparse start box has at most about two cells per sphere (same placement, a wider
  // search), not one per min_dist^3 of its volume.
  const double max_cells = std::max(2.0 * n * per, 27.0);
  const double cell_size = std::max(min_dist, std::cbrt((hi - lo).prod() / max_cells));
  int dims[3];
  for (int a = 0; a < 3; ++a) dims[a] = static_cast<int>(std::clamp(std::floor((hi[a] - lo[a]) / cell_size), 1.0, max_cells));
  std::vector<std::vector<int>> cells(static_cast<size_t>(dims[0]) * dims[1] * dims[2]);
  auto cell = [&](const Vec3& p, int a) {
    return std::clamp(static_cast<int>((p[a] - lo[a]) / (hi[a] - lo[a]) * dims[a]), 0, dims[a] - 1);
  };
  auto cell_of = [&](const Vec3& p) -> std::vector<int>& {
    return cells[(static_cast<size_t>(cell(p, 2)) * dims[1] + cell(p, 1)) * dims[0] + cell(p, 0)];
  };
  auto free_at = [&](const Vec3& p, double rp) {
    if ((p - lo).minCoeff() < 0 || (hi - p).minCoeff() < 0) return false;
    const int cx = cell(p, 0), cy = cell(p, 1), cz = cell(p, 2);
    for (int z = std::max(cz - 1, 0); z <= std::min(cz + 1, dims[2] - 1); ++z)
      for (int y = std::max(cy - 1, 0); y <= std::min(cy + 1, dims[1] - 1); ++y)
        for (int c = std::max(cx - 1, 0); c <= std::min(cx + 1, dims[0] - 1); ++c)
          for (int k : cells[(static_cast<size_t>(z) * dims[1] + y) * dims[0] + c])
            if ((xs[k] - p).squaredNorm() < (rp + rs[k] + gap) * (rp + rs[k] + gap)) return false;
    return true;
  };
  const long max_attempts = 2000L * n + 10000;
  long attempts = 0;
  std::vector<Vec3> spheres(per);
  while (static_cast<int>(x.size()) < n) {
    if (++attempts > max_attempts) {
      std::ostringstream os;
      os << "could not place " << n << " bodies without overlap (placed " << x.size()
         << "); raise container.initial_height_d or container.side_d";
      throw std::runtime_error(os.str());
    }
    const Vec3 p(lo.x() + u() * (hi.x() - lo.x()), lo.y() + u() * (hi.y() - lo.y()),
                 lo.z() + u() * (hi.z() - lo.z()));
    Quat qb = Quat::Identity();
    if (!m.spheres_are_bodies) {
      const double u1 = turn(), u2 = turn(), u3 = turn();
      qb = random_rotation(u1, u2, u3);
    }
    bool free = true;
    const size_t first = x.size() * per;  // the body's first sphere
    for (int k = 0; free && k < per; ++k)
      free = free_at(spheres[k] = p + qb * m.sphere_offset[k], m.sphere_radius[first + k]);
    if (!free) continue;
    for (int k = 0; k < per; ++k) {
      cell_of(spheres[k]).push_back(static_cast<int>(xs.size()));
      xs.push_back(spheres[k]), rs.push_back(m.sphere_radius[first + k]);
    }
    x.push_back(p);
    q.push_back(qb);
  }
  if (m.spheres_are_bodies) {  // a sphere's orientation plays no part in placing it
    for (int b = 0; b < n; ++b) {
      const double u1 = u(), u2 = u(), u3 = u();
      q[b] = random_rotation(u1, u2, u3);
    }
  }
  State s = state_at_rest(m, std::move(x), std::move(q));
  renumber_bodies(m, sort_spatially(m, s));
  return s;
}

void check_same(const char* what, const char* key, double packed, double asked) {
  if (std::abs(packed - asked) <= 1e-12 * std::max(std::abs(packed), std::abs(asked))) return;
  std::ostringstream os;
  os << "the packing does not match the spec: " << key << " is " << asked
     << " but the packing was made with " << packed << " (" << what << ")";
  throw std::invalid_argument(os.str());
}

// A packing or checkpoint read back must have arrays of the sizes this model implies.
void check_sizes(const Model& m, const State& s, bool dynamics) {
  const size_t nb = m.n_bodies, ns = m.n_spheres;
  const NeighbourList& l = s.neighbours;
  bool ok = s.x.size() == nb && s.q.size() == nb && s.wall_history.size() == m.walls.size() * ns &&
            s.wall_touching.size() == ns && l.start.size() == ns + 1 &&
            l.j.size() == l.history.size() && l.j.size() == l.touching.size() &&
            (l.rolling.empty() || l.rolling.size() == l.j.size()) &&
            (s.wall_rolling.empty() || s.wall_rolling.size() == s.wall_history.size()) &&
            static_cast<size_t>(l.start.back()) == l.j.size() && l.start.front() == 0;
  if (dynamics)
    ok = ok && s.v.size() == nb && s.w.size() == nb && s.f.size() == nb && s.tau.size() == nb &&
         s.moment_sign.size() == nb && s.lb.size() == (m.spheres_are_bodies ? 0 : nb) &&
         (s.f_slow.empty() || s.f_slow.size() == nb) && s.tau_slow.size() == s.f_slow.size() &&
         (s.b_dip.empty() || s.b_dip.size() == ns) &&
         (l.x_ref.empty() || l.x_ref.size() == ns);
  for (size_t k = 0; ok && k < l.j.size(); ++k) ok = l.j[k] >= 0 && static_cast<size_t>(l.j[k]) < ns;
  const NeighbourList& d = s.dipole_neighbours;
  if (ok && !d.start.empty()) {
    ok = d.start.size() == ns + 1 && static_cast<size_t>(d.start.back()) == d.j.size() &&
         d.x_ref.size() == ns;
    for (size_t k = 0; ok && k < d.j.size(); ++k) ok = d.j[k] >= 0 && static_cast<size_t>(d.j[k]) < ns;
    for (size_t i = 0; ok && i < ns; ++i) ok = d.start[i] <= d.start[i + 1];
  }
  for (size_t i = 0; ok && i < ns; ++i) ok = l.start[i] <= l.start[i + 1];
  if (!ok) throw std::invalid_argument("file is corrupt or of another layout");
}

// A packing file as stored (Impl::make_packing writes it): the bed's header, its arrays,
// and the stage 1 figures.
struct PackedBed {
  int n_bodies = 0;
  double diameter = 0, body_mass = 0, side = 0, final_height = 0;
  std::string shape;                     // particles.shape
  std::vector<Vec3> offset;              // (spheres per body x 3) body frame, m
  std::vector<double> radius;            // (spheres per body) m
  std::vector<double> sphere_radius;     // (n_spheres) m, every sphere's; format 8 on (else empty)
  Vec3 easy_axis = Vec3::UnitZ();        // body frame, as packed
  std::vector<Vec3> x, wall_history;
  std::vector<Quat> q;
  std::vector<std::uint8_t> wall_touching;
  double lid_z = 0;
  NeighbourList contacts;
  Summary figures;
};

PackedBed read_packing(const std::string& blob) {
  BlobReader r(blob);
  if (r.pod<std::uint64_t>() != kPackingMagic) throw std::invalid_argument("not a magalign packing file");
  const auto version = r.pod<std::uint32_t>();
  if (version < kOldestFormatVersion || version > kFormatVersion)
    throw std::invalid_argument("packing file of an unsupported version");
  PackedBed p;
  p.n_bodies = r.pod<int>(), p.diameter = r.pod<double>(), p.body_mass = r.pod<double>();
  p.side = r.pod<double>(), p.final_height = r.pod<double>();
  p.shape = r.str(), p.offset = r.array<Vec3>(), p.radius = r.array<double>();
  p.easy_axis = r.pod<Vec3>();
  p.x = r.array<Vec3>(), p.q = r.array<Quat>();
  p.wall_history = r.array<Vec3>(), p.wall_touching = r.array<std::uint8_t>();
  p.lid_z = r.pod<double>();
  p.contacts.start = r.array<int>(), p.contacts.j = r.array<int>();
  p.contacts.history = r.array<Vec3>(), p.contacts.touching = r.array<std::uint8_t>();
  p.figures = read_summary(r, version);
  if (version >= 8) p.sphere_radius = r.array<double>(), p.contacts.rolling = r.array<Vec3>();
  if (!r.at_end() || static_cast<int>(p.x.size()) != p.n_bodies || p.q.size() != p.x.size() ||
      p.offset.empty() || p.offset.size() != p.radius.size() ||
      (version >= 8 && p.sphere_radius.size() != p.x.size() * p.offset.size()))
    throw std::invalid_argument("packing file is corrupt");
  return p;
}

// The top of the packed bed's highest sphere (m): the height of alignment.mean_field's prism,
// from the packing file, so that a resumed run takes the same as a straight one.
double packed_bed_top(const PackedBed& p) {
  const size_t per = p.offset.size();
  double top = 0;
  for (size_t b = 0; b < p.x.size(); ++b)
    for (size_t k = 0; k < per; ++k) {
      const double r = p.sphere_radius.empty() ? p.radius[k] : p.sphere_radius[b * per + k];
      top = std::max(top, (p.x[b] + p.q[b] * p.offset[k]).z() + r);
    }
  return top;
}

// The clumps of a packing must be those of the spec: its shape and its spheres (the easy
// axis may differ: stage 1 has no magnetics).
void check_shape(const PackedBed& p, const Model& m) {
  if (p.shape != m.shape)
    throw std::invalid_argument("the packing does not match the spec: particles.shape is \"" + m.shape +
                                "\" but the packing was made with \"" + p.shape + "\"");
  const auto per = static_cast<size_t>(m.spheres_per_body);
  bool same = p.offset.size() == per;
  for (size_t k = 0; same && k < per; ++k)  // (sizes that vary: order_sizes_as compares them)
    same = (p.offset[k] - m.sphere_offset[k]).norm() <= 1e-12 * m.diameter &&
           (m.sizes_vary || std::abs(p.radius[k] - m.sphere_radius[k]) <= 1e-12 * m.diameter);
  if (!same)
    throw std::invalid_argument("the packing does not match the spec: its " + m.shape +
                                " clumps have other spheres (particles.spacing_d, particles.rod_spheres, "
                                "particles.plate_kind or particles.custom_spheres differ)");
}

}  // namespace

struct Simulation::Impl {
  Spec spec;
  Model model;
  std::unique_ptr<Engine> engine;
  Stage stage = Stage::packing;
  double hold_time = 0;  // stage 1: time with the lid at its final height
  double unload_start = -1;  // stage 1: when gravity began to come down to 1 g (-1: not yet)
  std::vector<Sample> series_packing, series_alignment;
  Summary summary;
  std::string packing_blob;
  std::string failure;   // a failure found while setting up a stage
  long alignment_steps = 0, sample_steps = 1, frame_steps = 1;
  long poll_steps = kPollSteps;  // stop, progress and checkpoint checks; whole cycles in stage 2
  bool frame_due = false;    // a stage 2 frame is to be handed out
  long last_frame_step = -1; // the stage 2 step of the last frame handed out
  double dt1 = 0;            // current stage 1 step
  double next_sample_t = 0;  // stage 1 samples by time (its step varies)

  explicit Impl(const Spec& s) : spec(s), model(build_model(s)) {
    summary.n_bodies = model.n_bodies;
    summary.dt_packing_s = model.dt_packing;
    summary.dt_packing_min_s = model.dt_packing;
    summary.dt_alignment_s = model.dt_alignment;
    summary.contact_time_alignment_s = model.contact_time_alignment;
    summary.normal_damping_ratio = model.normal_damping_ratio;
    // A run whose step count cannot be held fails here, loudly: clamped, it would end early
    // (or after one step) and report the truncated run as done.
    const double steps = cycle_steps_in(model.duration, model.dt_alignment, model.dipole_every);
    if (!(steps <= kMaxStageSteps))
      throw std::invalid_argument(too_many_steps("alignment.dt_s", model.dt_alignment, "alignment.duration_us",
                                                 model.duration, steps));
    const double packing_steps = steps_in(model.packing_time_estimate, model.dt_packing);
    if (model.dt_packing_fixed && !(packing_steps <= kMaxStageSteps))
      throw std::invalid_argument(too_many_steps("packing.dt_s", model.dt_packing, "the stage 1 estimate",
                                                 model.packing_time_estimate, packing_steps));
    alignment_steps = static_cast<long>(steps);
  }

  static std::string too_many_steps(const char* dt_key, double dt, const char* what, double interval, double steps) {
    std::ostringstream os;
    os << dt_key << " = " << dt << " s cannot resolve the run: " << what << " (" << interval * 1e6 << " us) would take "
       << steps << " steps, more than " << kMaxStageSteps << " can be counted";
    return os.str();
  }

  // Stage 2 counts its steps in whole cycles of dipole_every steps (the dipole forces kick at
  // a cycle's ends), so that samples, frames, checkpoints and the end fall between cycles.
  // An interval beyond kMaxStageSteps is beyond the run: it never comes.
  long cycle_steps(double interval) const {
    return clamped_steps(cycle_steps_in(interval, model.dt_alignment, model.dipole_every));
  }

  int threads = 1;

  void start_packing() {
    State s = place_bodies(model);
    engine = std::make_unique<Engine>(model, std::move(s), false, false, threads);
    stage = Stage::packing;
    dt1 = packing_dt();
    failure = engine->compute_forces(dt1, summary.time_packing);
    record(engine->observe(Stage::packing));
    next_sample_t = model.packing_sample_every;
  }

  // Stage 1 auto dt (docs/model.md): an impact at twice the top speed (of the bodies or the
  // lid) lasts packing_impact_steps, capped by the resting-contact step.
  double packing_dt() {
    if (model.dt_packing_fixed) return model.dt_packing;
    const double v = 2.0 * std::max(engine->max_speed(), model.lid_schedule(engine->state().lid_z));
    // The resting-contact cap is that of the protocol's gravity; as gravity comes down, the
    // resting contacts soften (k ~ load^(1/3)) and the cap grows as (lambda / scale)^(1/6).
    // ... and the stiffest contact now, as an impact that reaches its overlap: a bed squeezed
    // by the lid holds overlaps far beyond those of its weight.
    const double cap = model.dt_packing * std::pow(model.packing_gravity_scale / gravity_scale(), 1.0 / 6.0);
    double dt = std::min(cap, model.overlap_contact_time(engine->state().stats.max_overlap) /
                                  model.packing_impact_steps);
    if (v > 0) {
      dt = std::min(dt, model.shortest_contact_time(v) / model.packing_impact_steps);
    }
    summary.dt_packing_min_s = std::min(summary.dt_packing_min_s, dt);
    return dt;
  }

  std::string make_packing() const {
    const State& s = engine->state();
    BlobWriter w;
    w.pod(kPackingMagic), w.pod(kFormatVersion);
    w.pod(model.n_bodies), w.pod(model.diameter), w.pod(model.mass);
    w.pod(model.side), w.pod(model.final_height);
    const auto per = model.sphere_offset.begin() + model.spheres_per_body;
    w.str(model.shape), w.array(std::vector<Vec3>(model.sphere_offset.begin(), per));
    w.array(std::vector<double>(model.sphere_radius.begin(), model.sphere_radius.begin() + model.spheres_per_body));
    w.pod(model.easy_axis_body);
    w.array(s.x), w.array(s.q), w.array(s.wall_history), w.array(s.wall_touching);
    w.pod(s.lid_z);
    w.array(s.neighbours.start), w.array(s.neighbours.j), w.array(s.neighbours.history);
    w.array(s.neighbours.touching);
    Summary figures = summary;  // the bed's figures; wall-clock times stay with the run
    figures.time_packing = {};
    write_summary(w, figures);
    w.array(model.sphere_radius);
    w.array(s.neighbours.rolling);
    return w.take();
  }

  // Stage 2 from a packed bed at rest (SPEC §5), from a blob in both the straight-through and
  // the reuse case, so that the two cannot differ.
  void start_alignment(const std::string& blob) {
    PackedBed p = read_packing(blob);
    check_same("bodies", "particles.count", p.n_bodies, model.n_bodies);
    check_shape(p, model);
    check_same("diameter in m", "particles.diameter_um", p.diameter, model.diameter);
    check_same("body mass in kg", "particles.density_g_cm3", p.body_mass, model.mass);
    if (model.sizes_vary && p.sphere_radius.empty())
      throw std::invalid_argument("the packing does not match the spec: it was made before size distributions, of "
                                  "equal spheres; particles.size_distribution must be monodisperse");
    order_sizes_as(model, p.sphere_radius);
    check_same("container side in m", "container.side_d", p.side, model.side);
    check_same("lid height in m", "packing.filling_density_g_cm3", p.final_height, model.final_height);
    if (model.mean_field) set_mean_field_bed(model, packed_bed_top(p));
    State s = state_at_rest(model, std::move(p.x), std::move(p.q));
    s.wall_history = std::move(p.wall_history), s.wall_touching = std::move(p.wall_touching);
    s.lid_z = p.lid_z;
    s.neighbours = std::move(p.contacts);
    const Summary& packed = p.figures;
    check_sizes(model, s, false);

    const int n = model.n_bodies;
    // The gas of stage 1 has shuffled them: restore memory locality.
    renumber_bodies(model, sort_spatially(model, s));
    // Easy axes: a sphere's orientation is free (its contacts do not depend on it), so it is
    // drawn anew from this run's seed (unless alignment.easy_axes keeps the packed ones);
    // then each moment points along its axis the way that
    // has a positive projection on the field, so cos(phi) is uniform in [0, 1] (SPEC §5).
    Uniform u(model.seed, 2);
    const Vec3 bhat = field_axis(model);
    for (int b = 0; b < n; ++b) {
      if (model.spheres_are_bodies && !model.easy_axes_from_packing) {
        const double u1 = u(), u2 = u(), u3 = u();
        s.q[b] = random_rotation(u1, u2, u3);
      }
      s.moment_sign[b] = (s.q[b] * model.easy_axis_body).dot(bhat) >= 0 ? 1.0 : -1.0;
    }
    // Keep the packing figures; the stage 2 ones start now.
    const Summary keep = summary;
    summary = packed;
    summary.time_packing = keep.time_packing;  // zero unless this run packed the bed
    summary.dt_alignment_s = keep.dt_alignment_s;
    summary.contact_time_alignment_s = keep.contact_time_alignment_s;
    summary.normal_damping_ratio = keep.normal_damping_ratio;
    summary.time_alignment = {};

    engine = std::make_unique<Engine>(model, std::move(s), true, model.field.norm() > 0, threads);
    // The bed's profile with this spec's gap, also for a packing file older than format 7.
    const PackingProfile profile = packing_profile(model, engine->state());
    summary.packing_fraction_bulk = profile.bulk;
    summary.packing_fraction_slices = profile.slices;
    summary.coordination_packed_gap = profile.coordination_gap;
    stage = Stage::alignment;
    packing_blob = blob;
    failure = engine->compute_forces(model.dt_alignment, summary.time_alignment);
    sample_steps = cycle_steps(model.sample_every);
    frame_steps = snapshot_steps();
    poll_steps = cycle_steps(kPollSteps * model.dt_alignment);
    frame_due = true;
    record(engine->observe(Stage::alignment));
  }

  long snapshot_steps() const {
    const double every = spec.output.snapshot_every_us ? *spec.output.snapshot_every_us * 1e-6
                                                       : model.duration / spec.output.snapshot_count;
    return cycle_steps(every);
  }

  // A stage 2 step that gets a frame: the k-th of snapshot_count evenly spaced ones (rounded
  // to steps, so the last is the end), or multiples of snapshot_every_us when that is set.
  bool frame_step(long step) const {
    if (spec.output.snapshot_every_us) return step % frame_steps == 0;
    const long count = spec.output.snapshot_count, cycle = std::max(1, model.dipole_every);
    const long k = std::lround(double(step) * count / alignment_steps);
    for (long c = std::max(0L, k - 1); c <= k + 1; ++c)
      if (cycle * std::lround(double(c) * alignment_steps / count / cycle) == step) return true;
    return false;
  }

  void record(const Sample& s) {
    (s.stage == Stage::packing ? series_packing : series_alignment).push_back(s);
    last_sample = s;
    fresh_sample = true;
  }
  Sample last_sample;
  bool fresh_sample = false;

  void finish_packing() {
    const Sample o = engine->observe(Stage::packing);
    if (series_packing.empty() || series_packing.back().step != o.step) record(o);
    Summary& s = summary;
    s.steps_packing = engine->state().step;
    s.packing_time_s = engine->state().time;
    s.lid_height_d = o.lid_height_d;
    s.bed_height_d = o.bed_height_d;
    s.packing_fraction_bed = o.packing_fraction;
    s.packing_fraction_lid = o.bed_height_d > 0 ? o.packing_fraction * o.bed_height_d / o.lid_height_d : 0;
    s.coordination_packed = o.coordination;
    const PackingProfile profile = packing_profile(model, engine->state());
    s.packing_fraction_bulk = profile.bulk;
    s.packing_fraction_slices = profile.slices;
    s.coordination_packed_gap = profile.coordination_gap;
    s.rms_speed_packed_m_s = o.rms_speed_m_s;
  }

  void finish_alignment(bool plateaued) {
    const Sample o = engine->observe(Stage::alignment);
    if (series_alignment.back().step != o.step) record(o);
    Summary& s = summary;
    s.steps_alignment = engine->state().step;
    s.alignment_time_s = engine->state().time;
    s.plateaued = plateaued;
    s.alpha_final = o.alpha;
    s.p2_final = o.p2;
    s.alpha_moment_final = o.alpha_moment;
    s.magnetization_final = o.magnetization;
    alignment_series_figures(series_alignment, s);
    s.remanence_T = predicted_remanence(spec.particles, s);
    s.cos_histogram = engine->cos_histogram(model.histogram_bins);
    alpha_by_size_class(model, engine->state(), 3, s.size_class_diameter_d, s.alpha_by_size_class);
    s.coordination_final = o.coordination;
    s.sliding_fraction_final = o.sliding_fraction;
  }

  // SPEC §5 plateau: the mean alpha of the last window and of the one before differ by
  // less than the tolerance.
  bool plateau_reached() const {
    if (!model.plateau.enabled) return false;
    const double t = engine->state().time, w = model.plateau.window_us * 1e-6;
    if (t < 2 * w) return false;
    double sum[2] = {0, 0};
    int cnt[2] = {0, 0};
    for (auto it = series_alignment.rbegin(); it != series_alignment.rend(); ++it) {
      const int k = it->t_s > t - w ? 0 : (it->t_s > t - 2 * w ? 1 : 2);
      if (k == 2) break;
      sum[k] += it->alpha, ++cnt[k];
    }
    if (cnt[0] == 0 || cnt[1] == 0) return false;
    return std::abs(sum[0] / cnt[0] - sum[1] / cnt[1]) < model.plateau.tolerance;
  }

  // Stage 1 gravity, in units of the model's: the settling gravity of the protocol until the
  // bed has settled under it, then down to 1 geometrically over the unloading time,
  // lambda^(1 - t / unload_time), so that it falls by the same fraction in every period of
  // the bed's contacts (a linear ramp would drop the last g at once).
  double gravity_scale() const {
    const double lambda = model.packing_gravity_scale;
    if (unload_start < 0) return lambda;
    const double t = engine->state().time - unload_start;
    if (!(t < model.unload_time)) return 1.0;
    return std::pow(lambda, 1.0 - t / model.unload_time);
  }
  bool unloading() const { return unload_start >= 0 && engine->state().time - unload_start < model.unload_time; }

  // Stage 1 ends with the lid at its final height and the bed settled under g: its rms speed
  // below the settling speed. The paper's protocol: the first time it is. The fast one: once
  // the bed has settled under the protocol's gravity (below the settling speed times
  // sqrt(scale), the speed scale of that gravity), gravity has come down to g with the damped
  // contacts and the unloading's drag, and the bed has settled under g with the damped
  // contacts alone. settle_max_time with the lid there ends it in any case (summary.settled
  // says which).
  bool settled() const { return engine->rms_speed() < model.settle_rms_speed; }
  bool packing_done() const { return unload_start >= 0 && !unloading() && settled(); }

  // Stage 1 lid: on its schedule, stopping exactly at its final height, then held there.
  void set_lid_speed() {
    State& s = engine->state();
    const double gap = s.lid_z - model.final_height;
    if (gap <= 0) {
      s.lid_z = model.final_height;
      s.lid_vz = 0;
      return;
    }
    s.lid_vz = -std::min(model.lid_schedule(s.lid_z), gap / dt1);
  }

  // Whole-run progress, weighting each stage by its (estimated) number of steps.
  double fraction() const {
    const double est1 = model.packing_progress_time / model.dt_packing;
    const double w1 = stage == Stage::packing ? est1 : double(summary.steps_packing);
    const double f1 = stage == Stage::packing ? std::min(engine->state().time / model.packing_progress_time, 1.0) : 1.0;
    const double f2 = stage == Stage::alignment ? double(engine->state().step) / alignment_steps
                                                 : (stage == Stage::done ? 1.0 : 0.0);
    return std::clamp((w1 * f1 + alignment_steps * f2) / (w1 + alignment_steps), 0.0, 1.0);
  }

  // allowed: what the machine or the daemon gives this run; numerics.threads may take fewer.
  void set_threads(int allowed) {
    allowed = std::max(1, allowed);
    threads = spec.numerics.threads > 0 ? std::min(spec.numerics.threads, allowed) : allowed;
    if (engine && engine->threads() != threads) engine->set_threads(threads);
  }

  std::string checkpoint() const {
    BlobWriter w;
    w.pod(kCheckpointMagic), w.pod(kFormatVersion);
    w.pod(model.n_bodies), w.pod(model.seed), w.pod(model.dt_packing), w.pod(model.dt_alignment);
    w.pod(stage), w.pod(hold_time), w.pod(dt1), w.pod(next_sample_t), w.pod(unload_start);
    w.array(model.sphere_radius);
    write_state(w, engine->state());
    write_samples(w, series_packing), write_samples(w, series_alignment);
    write_summary(w, summary);
    w.str(packing_blob);
    return w.take();
  }
};

Simulation::Simulation() = default;
Simulation::Simulation(Simulation&&) noexcept = default;
Simulation& Simulation::operator=(Simulation&&) noexcept = default;
Simulation::~Simulation() = default;

Simulation::Simulation(const Spec& spec, int threads) : impl_(std::make_unique<Impl>(spec)) {
  impl_->threads = std::max(1, threads);
  impl_->start_packing();
}

Simulation Simulation::from_packing(const Spec& spec, const std::string& blob, int threads) {
  Simulation sim;
  sim.impl_ = std::make_unique<Impl>(spec);
  sim.impl_->threads = std::max(1, threads);
  sim.impl_->start_alignment(blob);
  return sim;
}

Simulation Simulation::resume(const Spec& spec, const std::string& blob, int threads) {
  Simulation sim;
  sim.impl_ = std::make_unique<Impl>(spec);
  Impl& I = *sim.impl_;
  I.threads = std::max(1, threads);
  BlobReader r(blob);
  if (r.pod<std::uint64_t>() != kCheckpointMagic) throw std::invalid_argument("not a magalign checkpoint");
  const auto version = r.pod<std::uint32_t>();
  if (version < kOldestFormatVersion || version > kFormatVersion)
    throw std::invalid_argument("checkpoint of an unsupported version");
  check_same("bodies", "particles.count", r.pod<int>(), I.model.n_bodies);
  if (r.pod<std::uint64_t>() != I.model.seed) throw std::invalid_argument("the checkpoint was made with another seed");
  check_same("stage 1 time step", "packing.dt_s", r.pod<double>(), I.model.dt_packing);
  check_same("stage 2 time step", "alignment.dt_s", r.pod<double>(), I.model.dt_alignment);
  I.stage = r.pod<Stage>();
  I.hold_time = r.pod<double>();
  I.dt1 = r.pod<double>();
  I.next_sample_t = r.pod<double>();
  if (version >= 8) {
    I.unload_start = r.pod<double>();
    order_sizes_as(I.model, r.array<double>());
  } else if (I.model.sizes_vary) {
    throw std::invalid_argument("the checkpoint was made before size distributions; particles.size_distribution "
                                "must be monodisperse");
  }
  State s = read_state(r, version);
  I.series_packing = read_samples(r, version);
  I.series_alignment = read_samples(r, version);
  I.summary = read_summary(r, version);
  I.packing_blob = r.str();
  if (!r.at_end()) throw std::invalid_argument("checkpoint is corrupt");
  check_sizes(I.model, s, true);
  const bool s2 = I.stage != Stage::packing;
  if (s2 && I.model.mean_field) set_mean_field_bed(I.model, packed_bed_top(read_packing(I.packing_blob)));
  I.engine = std::make_unique<Engine>(I.model, std::move(s), s2, s2 && I.model.field.norm() > 0, I.threads);
  if (s2) I.sample_steps = I.cycle_steps(I.model.sample_every);
  if (s2) I.frame_steps = I.snapshot_steps();
  if (s2) I.poll_steps = I.cycle_steps(kPollSteps * I.model.dt_alignment);
  return sim;
}

RunResult Simulation::run(const Hooks& hooks) {
  Impl& I = *impl_;
  RunResult res;
  // step: the stage step that failed (0: the force evaluation that starts the stage).
  auto fail = [&](const std::string& why, long step) {
    res.status = RunStatus::failed;
    res.reason = why;
    res.stage = I.stage;
    res.step = step;
    return res;
  };
  if (!I.failure.empty()) return fail(I.failure + " (" + stage_name(I.stage) + " step 0)", 0);
  auto last_progress = Clock::now(), last_checkpoint = Clock::now();
  auto stage_start = Clock::now();
  auto stage_times = [&]() -> StageTimes& {
    return I.stage == Stage::packing ? I.summary.time_packing : I.summary.time_alignment;
  };
  auto close_stage_clock = [&]() {
    const auto now = Clock::now();
    stage_times().total_s += std::chrono::duration<double>(now - stage_start).count();
    stage_start = now;
  };
  auto emit = [&]() {
    if (I.fresh_sample && hooks.on_sample) hooks.on_sample(I.last_sample);
    I.fresh_sample = false;
    if (I.frame_due && I.stage != Stage::packing && I.engine->state().step != I.last_frame_step) {
      I.last_frame_step = I.engine->state().step;
      if (hooks.on_frame) hooks.on_frame(I.engine->frame(Stage::alignment));
    }
    I.frame_due = false;
  };
  emit();

  while (I.stage != Stage::done) {
    Engine& e = *I.engine;
    const bool packing = I.stage == Stage::packing;
    const double dt = packing ? I.dt1 : I.model.dt_alignment;
    if (packing) {
      I.set_lid_speed(), e.set_gravity_scale(I.gravity_scale()), e.set_packing_damping(I.unload_start >= 0);
      e.set_packing_viscosity(I.unloading() ? I.model.unload_viscosity : 0.0);
    }
    if (auto err = e.step(dt, stage_times()); !err.empty()) {
      close_stage_clock();
      const long failed_step = e.state().step + 1;
      std::ostringstream os;
      os << err << " (" << stage_name(I.stage) << " step " << failed_step << ")";
      return fail(os.str(), failed_step);
    }
    const long step = e.state().step;
    if (packing && !(e.state().time + dt > e.state().time)) {
      close_stage_clock();
      std::ostringstream os;
      os << "the step " << dt << " s no longer advances the clock at t = " << e.state().time << " s (packing step " << step
         << "); the run cannot go on";
      return fail(os.str(), step);
    }
    if (packing && e.state().lid_z <= I.model.final_height) I.hold_time += dt;
    if (!packing && I.frame_step(step)) I.frame_due = true;
    if (packing ? e.state().time >= I.next_sample_t : step % I.sample_steps == 0) {
      if (packing) I.next_sample_t += I.model.packing_sample_every;
      auto t0 = Clock::now();
      I.record(e.observe(I.stage));
      stage_times().observe_s += std::chrono::duration<double>(Clock::now() - t0).count();
      emit();
    }
    if (I.frame_due) emit();
    const bool poll = step % I.poll_steps == 0;
    if (packing && poll && e.state().lid_z <= I.model.final_height && I.unload_start < 0 &&
        e.rms_speed() < I.model.settle_rms_speed * std::sqrt(I.model.packing_gravity_scale))
      I.unload_start = e.state().time;
    if (packing && poll && e.state().lid_z <= I.model.final_height &&
        (I.packing_done() || I.hold_time >= I.model.settle_max_time)) {
      I.summary.settled = I.settled();
      I.finish_packing();
      emit();
      close_stage_clock();
      I.packing_blob = I.make_packing();
      if (hooks.on_packing) hooks.on_packing(I.packing_blob);
      const std::string blob = I.packing_blob;
      I.start_alignment(blob);
      emit();
      if (!I.failure.empty()) return fail(I.failure + " (alignment step 0)", 0);
      continue;
    }
    if (packing && poll) I.dt1 = I.packing_dt();
    if (!packing) {
      const bool plateau = step % I.sample_steps == 0 && I.plateau_reached();
      if (plateau || step >= I.alignment_steps) {
        I.frame_due = true;  // the end always has a frame
        I.finish_alignment(plateau);
        emit();
        close_stage_clock();
        I.stage = Stage::done;
        break;
      }
    }
    if (poll) {
      if (hooks.threads) I.set_threads(hooks.threads());
      const auto now = Clock::now();
      if (hooks.on_progress &&
          std::chrono::duration<double>(now - last_progress).count() >= hooks.progress_every_s) {
        last_progress = now;
        hooks.on_progress({I.stage, I.fraction(), I.last_sample.alpha, e.state().time, step});
      }
      if (hooks.on_checkpoint && hooks.checkpoint_every_s > 0 &&
          std::chrono::duration<double>(now - last_checkpoint).count() >= hooks.checkpoint_every_s) {
        last_checkpoint = now;
        close_stage_clock();
        hooks.on_checkpoint(I.checkpoint());
      }
      if (hooks.stop_requested && hooks.stop_requested()) {
        close_stage_clock();
        res.status = RunStatus::cancelled;
        res.reason = "cancelled";
        res.stage = I.stage;
        res.step = step;
        return res;
      }
    }
  }
  if (hooks.on_progress) hooks.on_progress({Stage::done, 1.0, I.summary.alpha_final, I.engine->state().time, I.engine->state().step});
  res.stage = Stage::done;
  res.step = I.engine->state().step;
  return res;
}

std::string Simulation::checkpoint() const { return impl_->checkpoint(); }
void Simulation::set_threads(int threads) { impl_->set_threads(threads); }
int Simulation::threads() const { return impl_->threads; }
Frame Simulation::packing_frame(const std::string& blob) {
  const PackedBed p = read_packing(blob);
  Frame f;
  f.stage = Stage::packing;
  f.side_m = p.side;
  f.lid_m = p.lid_z;
  for (int b = 0; b < p.n_bodies; ++b) {
    const Vec3 d = p.q[b] * p.easy_axis;
    for (size_t k = 0; k < p.offset.size(); ++k) {
      const Vec3 c = p.x[b] + p.q[b] * p.offset[k];
      f.centre_m.push_back({c.x(), c.y(), c.z()});
      f.moment_dir.push_back({d.x(), d.y(), d.z()});
      f.radius_m.push_back(p.sphere_radius.empty() ? p.radius[k] : p.sphere_radius[b * p.offset.size() + k]);
      f.body.push_back(b);
    }
    f.alpha += d.z() / p.n_bodies;
  }
  return f;
}

std::string Simulation::packing_of_bed(const Spec& spec, const std::vector<std::array<double, 3>>& centre_m,
                                       const std::vector<std::array<double, 3>>& axis_dir) {
  Simulation sim;
  sim.impl_ = std::make_unique<Impl>(spec);
  Impl& I = *sim.impl_;
  const Model& m = I.model;
  if (!m.spheres_are_bodies) throw std::invalid_argument("particles.shape: a bed from elsewhere must be of spheres");
  if (m.sizes_vary)
    throw std::invalid_argument("particles.size_distribution: a bed from elsewhere must be of equal spheres");
  check_same("bodies", "particles.count", static_cast<double>(centre_m.size()), m.n_bodies);
  std::vector<Vec3> x;
  std::vector<Quat> q;
  for (size_t b = 0; b < centre_m.size(); ++b) {
    x.emplace_back(centre_m[b][0], centre_m[b][1], centre_m[b][2]);
    const Vec3 a = axis_dir.empty() ? Vec3::UnitZ() : Vec3(axis_dir[b][0], axis_dir[b][1], axis_dir[b][2]);
    q.push_back(Quat::FromTwoVectors(m.easy_axis_body, a).normalized());
  }
  State s = state_at_rest(m, std::move(x), std::move(q));
  s.lid_z = m.final_height;
  s.wall_history.assign(m.walls.size() * m.n_spheres, Vec3::Zero());
  s.wall_touching.assign(m.n_spheres, 0);
  s.neighbours.start.assign(m.n_spheres + 1, 0);
  I.engine = std::make_unique<Engine>(m, std::move(s), false, false);
  I.failure = I.engine->compute_forces(m.dt_packing, I.summary.time_packing);
  if (!I.failure.empty()) throw std::invalid_argument("the bed does not fit the spec: " + I.failure);
  I.finish_packing();
  return I.make_packing();
}

Frame Simulation::frame() const { return impl_->engine->frame(impl_->stage == Stage::packing ? Stage::packing : Stage::alignment); }
std::string Simulation::packing() const {
  if (impl_->packing_blob.empty()) throw std::logic_error("stage 1 has not ended yet");
  return impl_->packing_blob;
}
Stage Simulation::stage() const { return impl_->stage; }
const Summary& Simulation::summary() const { return impl_->summary; }
const std::vector<Sample>& Simulation::series(Stage s) const {
  return s == Stage::packing ? impl_->series_packing : impl_->series_alignment;
}
const Engine& Simulation::engine() const { return *impl_->engine; }

}  // namespace magalign
