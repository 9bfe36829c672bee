// The two-stage protocol as a whole: determinism, checkpoint and resume, packing reuse,
// blow-ups as results, and the physics of a small packing and alignment run.
#include "simulation.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include <bit>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <regex>
#include <stdexcept>
#include <string>
#include <tuple>
#include <vector>

#include "engine.hpp"
#include "model.hpp"
#include "serialize.hpp"

namespace magalign {
namespace {

// 60 spheres in a 4 d x 4 d column; both stages short (a fraction of a second together).
Spec small_spec() {
  Spec s;
  s.name = "small";
  s.seed = 1;
  s.particles.count = 60;
  s.container.side_d = 4;
  s.container.initial_height_d = 20;
  s.alignment.duration_us = 0.1;
  s.packing.settle_max_us = 2;
  return s;
}

bool same_bits(double a, double b) {
  return std::bit_cast<std::uint64_t>(a) == std::bit_cast<std::uint64_t>(b);
}

// Every field of every sample, bit for bit; stops at the first differing sample.
#define MAGALIGN_SAMPLE_DOUBLES(X)                                                            \
  X(t_s) X(alpha) X(p2) X(ke_trans_J) X(ke_rot_J) X(e_zeeman_J) X(e_dipolar_J) X(e_elastic_J) \
  X(e_gravity_J) X(coordination) X(max_overlap_d) X(sliding_fraction) X(bed_height_d)         \
  X(packing_fraction) X(lid_height_d) X(rms_speed_m_s) X(alpha_moment) X(magnetization)

::testing::AssertionResult same_series(const std::vector<Sample>& a, const std::vector<Sample>& b) {
  if (a.size() != b.size())
    return ::testing::AssertionFailure() << "series lengths " << a.size() << " and " << b.size();
  for (size_t k = 0; k < a.size(); ++k) {
    if (a[k].stage != b[k].stage) return ::testing::AssertionFailure() << "sample " << k << ": stage";
    if (a[k].step != b[k].step)
      return ::testing::AssertionFailure() << "sample " << k << ": step " << a[k].step << " vs " << b[k].step;
#define MAGALIGN_CMP(f)                                                                  \
  if (!same_bits(a[k].f, b[k].f))                                                        \
    return ::testing::AssertionFailure() << "sample " << k << " (step " << a[k].step     \
                                         << "): " #f " " << a[k].f << " vs " << b[k].f;
    MAGALIGN_SAMPLE_DOUBLES(MAGALIGN_CMP)
#undef MAGALIGN_CMP
  }
  return ::testing::AssertionSuccess();
}

// Every field of the summary but the wall-clock timings (which no two runs share): named
// fields for a readable message, then the whole serialised summary with the timings zeroed,
// which also covers fields added later.
// compare_packing_cost: false when one run reused the other's packing (then its stage 1 cost
// is zero: it packed nothing).
::testing::AssertionResult same_summary(const Summary& a, const Summary& b,
                                        bool compare_packing_cost = true) {
#define MAGALIGN_CMP(f)                                                                   \
  if (!same_bits(static_cast<double>(a.f), static_cast<double>(b.f)))                     \
    return ::testing::AssertionFailure() << "summary." #f ": " << a.f << " vs " << b.f;
  MAGALIGN_CMP(n_bodies) MAGALIGN_CMP(dt_packing_s) MAGALIGN_CMP(steps_packing)
  MAGALIGN_CMP(lid_height_d) MAGALIGN_CMP(bed_height_d) MAGALIGN_CMP(packing_fraction_lid)
  MAGALIGN_CMP(packing_fraction_bed) MAGALIGN_CMP(coordination_packed) MAGALIGN_CMP(settled)
  MAGALIGN_CMP(packing_time_s) MAGALIGN_CMP(rms_speed_packed_m_s) MAGALIGN_CMP(dt_alignment_s)
  MAGALIGN_CMP(steps_alignment) MAGALIGN_CMP(alignment_time_s) MAGALIGN_CMP(plateaued)
  MAGALIGN_CMP(alpha_initial) MAGALIGN_CMP(alpha_final) MAGALIGN_CMP(alpha_max)
  MAGALIGN_CMP(p2_final) MAGALIGN_CMP(t90_s) MAGALIGN_CMP(coordination_final)
  MAGALIGN_CMP(sliding_fraction_final) MAGALIGN_CMP(normal_damping_ratio)
  MAGALIGN_CMP(contact_time_alignment_s) MAGALIGN_CMP(time_alignment.steps)
  if (compare_packing_cost) MAGALIGN_CMP(time_packing.steps)
#undef MAGALIGN_CMP
  if (a.cos_histogram != b.cos_histogram) return ::testing::AssertionFailure() << "summary.cos_histogram";
  auto bytes = [compare_packing_cost](Summary s) {
    for (StageTimes* t : {&s.time_packing, &s.time_alignment}) {
      const long steps = t->steps;
      *t = StageTimes{};
      t->steps = steps;
    }
    if (!compare_packing_cost) s.time_packing = StageTimes{};
    BlobWriter w;
    write_summary(w, s);
    return w.take();
  };
  if (bytes(a) != bytes(b)) return ::testing::AssertionFailure() << "serialised summaries differ";
  return ::testing::AssertionSuccess();
}

// Positions, velocities, orientations and spins of the final state, bit for bit.
::testing::AssertionResult same_bodies(const State& a, const State& b) {
  if (a.x.size() != b.x.size()) return ::testing::AssertionFailure() << "body counts";
  for (size_t i = 0; i < a.x.size(); ++i)
    for (int c = 0; c < 3; ++c)
      if (!same_bits(a.x[i][c], b.x[i][c]) || !same_bits(a.v[i][c], b.v[i][c]) ||
          !same_bits(a.w[i][c], b.w[i][c]) || !same_bits(a.q[i].coeffs()[c], b.q[i].coeffs()[c]))
        return ::testing::AssertionFailure() << "body " << i << " differs";
  return ::testing::AssertionSuccess();
}

struct Finished {
  Simulation sim;
  RunResult result;
};

Finished run_straight(const Spec& spec, const Hooks& hooks = {}) {
  Simulation sim(spec);
  RunResult r = sim.run(hooks);
  return {std::move(sim), r};
}

void expect_same_run(const Simulation& a, const Simulation& b) {
  EXPECT_EQ(a.stage(), Stage::done);
  EXPECT_EQ(b.stage(), Stage::done);
  EXPECT_TRUE(same_series(a.series(Stage::packing), b.series(Stage::packing))) << "packing series";
  EXPECT_TRUE(same_series(a.series(Stage::alignment), b.series(Stage::alignment))) << "alignment series";
  EXPECT_TRUE(same_summary(a.summary(), b.summary()));
  EXPECT_TRUE(same_bodies(a.engine().state(), b.engine().state()));
}

TEST(SimulationDeterminism, SameSpecGivesTheSameBits) {
  const Spec spec = small_spec();
  std::vector<Sample> emitted;
  Hooks hooks;
  hooks.on_sample = [&](const Sample& s) { emitted.push_back(s); };
  const Finished a = run_straight(spec, hooks);
  const Finished b = run_straight(spec);
  ASSERT_EQ(a.result.status, RunStatus::completed) << a.result.reason;
  ASSERT_EQ(b.result.status, RunStatus::completed) << b.result.reason;
  ASSERT_GT(a.sim.series(Stage::packing).size(), 5u);
  ASSERT_GT(a.sim.series(Stage::alignment).size(), 5u);
  expect_same_run(a.sim, b.sim);

  // on_sample saw every sample of both stages, in order.
  std::vector<Sample> all = a.sim.series(Stage::packing);
  all.insert(all.end(), a.sim.series(Stage::alignment).begin(), a.sim.series(Stage::alignment).end());
  EXPECT_TRUE(same_series(emitted, all));
}

TEST(SimulationDeterminism, AnotherSeedGivesAnotherRun) {
  Spec other = small_spec();
  other.seed = 2;
  const Finished a = run_straight(small_spec());
  const Finished b = run_straight(other);
  ASSERT_EQ(a.result.status, RunStatus::completed) << a.result.reason;
  ASSERT_EQ(b.result.status, RunStatus::completed) << b.result.reason;
  EXPECT_FALSE(same_series(a.sim.series(Stage::packing), b.sim.series(Stage::packing)));
  EXPECT_FALSE(same_series(a.sim.series(Stage::alignment), b.sim.series(Stage::alignment)));
  EXPECT_NE(a.sim.summary().alpha_initial, b.sim.summary().alpha_initial);
}

// Three blocks of the engine's partition (about 64 spheres each): 200 spheres in a
// 7 d x 7 d column, both stages short.
Spec threaded_spec(const std::string& shape, int dipole_every) {
  Spec s = small_spec();
  s.particles.count = shape == "sphere" ? 200 : 100;
  s.particles.shape = shape;
  s.container.side_d = 7;
  s.container.initial_height_d = 20;
  s.alignment.duration_us = 0.03;
  s.numerics.dipole_every = dipole_every;
  return s;
}

Finished run_on(const Spec& spec, int threads) {
  Simulation sim(spec, threads);
  EXPECT_EQ(sim.threads(), threads);
  RunResult r = sim.run();
  return {std::move(sim), r};
}

// Runs spec on one and on two threads, expects both to complete with the same bits, and
// returns the run on one.
Finished on_one_and_two_threads(const Spec& spec) {
  Finished one = run_on(spec, 1);
  EXPECT_EQ(one.result.status, RunStatus::completed) << one.result.reason;
  const Finished two = run_on(spec, 2);
  EXPECT_EQ(two.result.status, RunStatus::completed) << two.result.reason;
  expect_same_run(one.sim, two.sim);
  return one;
}

// DESIGN §14: a fixed partition and fixed reduction orders, so the thread count never
// changes a bit; for spheres and clumps, with the dipoles every step or every few.
class SimulationThreads : public ::testing::TestWithParam<std::tuple<std::string, int>> {};

TEST_P(SimulationThreads, OneTwoAndThreeThreadsGiveTheSameBits) {
  const auto [shape, every] = GetParam();
  const Spec spec = threaded_spec(shape, every);
  const Finished one = run_on(spec, 1);
  ASSERT_EQ(one.result.status, RunStatus::completed) << one.result.reason;
  ASSERT_GT(one.sim.series(Stage::alignment).size(), 3u);
  for (int threads : {2, 3}) {
    SCOPED_TRACE(threads);
    const Finished many = run_on(spec, threads);
    ASSERT_EQ(many.result.status, RunStatus::completed) << many.result.reason;
    expect_same_run(one.sim, many.sim);
  }
}

INSTANTIATE_TEST_SUITE_P(Shapes, SimulationThreads,
                         ::testing::Values(std::tuple{"sphere", 1}, std::tuple{"sphere", 5}, std::tuple{"dimer", 1}),
                         [](const auto& info) {
                           return std::get<0>(info.param) + "_dipoles_every_" + std::to_string(std::get<1>(info.param));
                         });

// The same with every option beyond the paper's model on, the dipoles every 5 steps, and
// with the dipole-dipole interaction off.
TEST(SimulationThreads, PhysicsOptionsGiveTheSameBitsOnAnyThreadCount) {
  for (bool dipoles : {true, false}) {
    SCOPED_TRACE(dipoles);
    Spec spec = threaded_spec("sphere", 5);
    spec.material.restitution = 0.5;
    spec.medium.viscosity_Pa_s = 1.8e-5;
    spec.alignment.field_ramp_us = 0.01;
    spec.alignment.field_ramp = "exponential";
    spec.alignment.dipoles = dipoles;
    on_one_and_two_threads(spec);
  }
}

// The fast protocol (the paper presets' stage 1): its heavier gravity, damped contacts and
// the unloading's drag give the same bits on one and two threads, and the bed settles.
TEST(SimulationThreads, FastProtocolGivesTheSameBitsOnAnyThreadCount) {
  Spec spec = threaded_spec("sphere", 5);
  spec.packing.protocol = "fast";
  spec.packing.settle_max_us = 150;
  const Finished one = on_one_and_two_threads(spec);
  EXPECT_TRUE(one.sim.summary().settled);
}

// A run stopped on two threads and resumed on one (and the other way round) ends as a
// straight run on one; the thread count may also change while a run goes on.
TEST(SimulationThreads, ResumedOnAnotherThreadCountEqualsAStraightRun) {
  const Spec spec = threaded_spec("sphere", 5);
  const Finished ref = run_on(spec, 1);
  ASSERT_EQ(ref.result.status, RunStatus::completed) << ref.result.reason;
  for (const auto& [before, after] : {std::pair{2, 1}, std::pair{1, 2}}) {
    Simulation first(spec, before);
    int polls = 0;
    Hooks stop;
    stop.stop_requested = [&] { return first.stage() == Stage::alignment && ++polls >= 4; };
    ASSERT_EQ(first.run(stop).status, RunStatus::cancelled);
    Simulation resumed = Simulation::resume(spec, first.checkpoint(), after);
    ASSERT_EQ(resumed.run().status, RunStatus::completed);
    expect_same_run(ref.sim, resumed);
  }
  Simulation changing(spec, 2);
  int polls = 0;
  Hooks h;
  h.threads = [&] { return 1 + (++polls / 7) % 3; };
  ASSERT_EQ(changing.run(h).status, RunStatus::completed);
  EXPECT_GT(polls, 14);
  expect_same_run(ref.sim, changing);
}

// Stops once `polls` stop requests have been made in `stage`.
Hooks stop_after(const Simulation* sim, Stage stage, int polls, int& count) {
  Hooks h;
  h.stop_requested = [sim, stage, polls, &count] {
    return sim->stage() == stage && ++count >= polls;
  };
  return h;
}

void check_resume(Stage stop_stage, int polls, const Spec& spec = small_spec()) {
  const Finished ref = run_straight(spec);
  ASSERT_EQ(ref.result.status, RunStatus::completed) << ref.result.reason;

  Simulation first(spec);
  int count = 0;
  const RunResult r1 = first.run(stop_after(&first, stop_stage, polls, count));
  ASSERT_EQ(r1.status, RunStatus::cancelled);
  EXPECT_EQ(r1.reason, "cancelled");
  ASSERT_EQ(r1.stage, stop_stage);
  const long stage_steps = stop_stage == Stage::packing ? ref.sim.summary().steps_packing
                                                        : ref.sim.summary().steps_alignment;
  EXPECT_GT(r1.step, stage_steps / 10);
  EXPECT_LT(r1.step, stage_steps - stage_steps / 10) << "not in the middle of the stage";

  const std::string blob = first.checkpoint();
  Simulation resumed = Simulation::resume(spec, blob);
  EXPECT_EQ(resumed.stage(), stop_stage);
  const RunResult r2 = resumed.run();
  ASSERT_EQ(r2.status, RunStatus::completed) << r2.reason;
  expect_same_run(ref.sim, resumed);

  // Calling run() again on the cancelled simulation continues it just as well.
  const RunResult r3 = first.run();
  ASSERT_EQ(r3.status, RunStatus::completed) << r3.reason;
  expect_same_run(ref.sim, first);
}

TEST(SimulationCheckpoint, ResumeMidAlignmentEqualsAStraightRun) {
  // 0.1 us at the auto step is ~2900 steps: polls every 64 steps, stop at the 20th.
  check_resume(Stage::alignment, 20);
}

TEST(SimulationCheckpoint, ResumeMidPackingEqualsAStraightRun) { check_resume(Stage::packing, 300); }

// The options beyond the paper's model (docs/model.md): a restitution dashpot, drag in a
// gas, a ramped field that is switched off again; small_spec with each.
Spec options_spec() {
  Spec s = small_spec();
  s.material.restitution = 0.5;
  s.medium.viscosity_Pa_s = 1.8e-5;
  s.alignment.field_ramp_us = 0.05;
  s.alignment.field_pulse_us = 0.06;  // off within the run's 0.1 us
  return s;
}

TEST(SimulationCheckpoint, ResumeMidAlignmentWithThePhysicsOptions) {
  check_resume(Stage::alignment, 20, options_spec());
}

// Induced moments (docs/model.md, Magnetisation): multidomain with anisotropy, and rigid
// with anisotropy in a field strong enough to switch some moments, with the dipoles every
// 1 and every 5 steps.
Spec induced_spec(const std::string& magnetization, int dipole_every) {
  Spec s = small_spec();
  s.particles.magnetization = magnetization;
  s.particles.anisotropy_field_T = 2.0;
  s.alignment.field_T = magnetization == "rigid" ? 1.5 : 0.2;
  s.alignment.field_ramp_us = 0.02;
  s.numerics.dipole_every = dipole_every;
  return s;
}

TEST(SimulationCheckpoint, ResumeMidAlignmentWithInducedMoments) {
  for (const char* mz : {"demag_limited", "rigid"}) {
    SCOPED_TRACE(mz);
    check_resume(Stage::alignment, 20, induced_spec(mz, mz == std::string("rigid") ? 1 : 10));
  }
}

TEST(SimulationThreads, InducedMomentsGiveTheSameBitsOnAnyThreadCount) {
  for (int every : {1, 5}) {
    SCOPED_TRACE(every);
    Spec spec = threaded_spec("sphere", every);
    spec.particles.magnetization = "demag_limited";
    spec.particles.anisotropy_field_T = 7.5;
    spec.alignment.field_T = 0.1;
    const Finished one = on_one_and_two_threads(spec);
    // The moments are smaller than saturation and turned out of the easy axes.
    const Summary& s = one.sim.summary();
    EXPECT_LT(s.magnetization_final, s.alpha_moment_final);
    EXPECT_GT(s.magnetization_final, 0);
  }
}

// alignment.mean_field "box" (docs/model.md, Mean field beyond the cutoff), with fixed and
// with induced moments: the same bits on one and two threads, and resumed mid-alignment;
// and it changes stage 2, not stage 1.
TEST(SimulationThreads, MeanFieldGivesTheSameBitsOnAnyThreadCount) {
  for (const char* mz : {"rigid", "demag_limited"}) {
    SCOPED_TRACE(mz);
    Spec spec = threaded_spec("sphere", 5);
    spec.particles.magnetization = mz;
    spec.alignment.field_T = 0.1;
    spec.alignment.mean_field = "box";
    const Finished one = on_one_and_two_threads(spec);
    spec.alignment.mean_field = "none";
    const Finished plain = run_on(spec, 1);
    ASSERT_EQ(plain.result.status, RunStatus::completed) << plain.result.reason;
    EXPECT_TRUE(same_series(one.sim.series(Stage::packing), plain.sim.series(Stage::packing)));
    EXPECT_FALSE(same_series(one.sim.series(Stage::alignment), plain.sim.series(Stage::alignment)));
  }
}

TEST(SimulationCheckpoint, ResumeMidAlignmentWithTheMeanField) {
  Spec rigid = small_spec();
  rigid.alignment.field_T = 0.1;
  Spec induced = induced_spec("demag_limited", 10);
  for (Spec* spec : {&rigid, &induced}) {
    SCOPED_TRACE(spec->particles.magnetization);
    spec->alignment.mean_field = "box";
    check_resume(Stage::alignment, 20, *spec);
  }
}

// The predicted remanence B_r = alpha J_s V alpha_p (SPEC §6), alpha the mean of the last
// 10 %, alpha_p the packing fraction under the lid; none without J_s.
TEST(SimulationSummary, PredictedRemanence) {
  Spec spec = small_spec();
  const Finished plain = run_straight(spec);
  EXPECT_EQ(plain.sim.summary().remanence_T, -1);
  spec.particles.polarization_T = 1.61;
  spec.particles.phase_fraction = 0.97;
  const Finished run = run_straight(spec);
  const Summary& s = run.sim.summary();
  EXPECT_GT(s.alpha_mean_last10, 0.5);
  EXPECT_EQ(s.remanence_T, s.alpha_mean_last10 * 1.61 * 0.97 * s.packing_fraction_lid);
  EXPECT_NEAR(s.packing_fraction_lid, spec.packing.filling_density_g_cm3 / spec.particles.density_g_cm3, 1e-3);
  // Rigid moments: the moments' alignment and the magnetisation are alpha's.
  EXPECT_NEAR(s.alpha_moment_final, s.alpha_final, 1e-12);
  EXPECT_NEAR(s.magnetization_final, s.alpha_final, 1e-12);
}

TEST(SimulationCheckpoint, ResumeMidPackingWithThePhysicsOptions) {
  check_resume(Stage::packing, 300, options_spec());
}

// A job interrupted many times, each time carried on from its checkpoint in a new object.
TEST(SimulationCheckpoint, ChainOfResumesEqualsAStraightRun) {
  const Spec spec = small_spec();
  const Finished ref = run_straight(spec);
  ASSERT_EQ(ref.result.status, RunStatus::completed) << ref.result.reason;
  Simulation sim(spec);
  int interruptions = 0, polls = 0;
  Hooks h;
  h.stop_requested = [&polls] { return ++polls % 37 == 0; };
  for (;;) {
    const RunResult r = sim.run(h);
    if (r.status == RunStatus::completed) break;
    ASSERT_EQ(r.status, RunStatus::cancelled) << r.reason;
    ASSERT_LT(++interruptions, 1000);
    sim = Simulation::resume(spec, sim.checkpoint());
  }
  EXPECT_GT(interruptions, 3);
  expect_same_run(ref.sim, sim);
}

TEST(SimulationCheckpoint, ResumeRefusesAnotherSpec) {
  Simulation sim(small_spec());
  Spec other = small_spec();
  other.particles.count = 61;
  try {
    Simulation::resume(other, sim.checkpoint());
    FAIL() << "no exception";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("particles.count"), std::string::npos) << e.what();
  }
  other = small_spec();
  other.seed = 9;
  EXPECT_THROW(Simulation::resume(other, sim.checkpoint()), std::invalid_argument);
}

TEST(SimulationPacking, ReusedPackingGivesTheSameAlignment) {
  const Spec spec = small_spec();
  std::string hooked;
  Hooks h;
  h.on_packing = [&](const std::string& blob) { hooked = blob; };
  const Finished ref = run_straight(spec, h);
  ASSERT_EQ(ref.result.status, RunStatus::completed) << ref.result.reason;
  EXPECT_EQ(hooked, ref.sim.packing());

  Simulation reuse = Simulation::from_packing(spec, ref.sim.packing());
  EXPECT_EQ(reuse.stage(), Stage::alignment);
  const RunResult r = reuse.run();
  ASSERT_EQ(r.status, RunStatus::completed) << r.reason;
  EXPECT_TRUE(same_series(ref.sim.series(Stage::alignment), reuse.series(Stage::alignment)));
  EXPECT_TRUE(same_summary(ref.sim.summary(), reuse.summary(), false));
  EXPECT_EQ(reuse.summary().time_packing.steps, 0);  // this run packed nothing
  EXPECT_TRUE(same_bodies(ref.sim.engine().state(), reuse.engine().state()));
}

// small_spec with time to settle, packed by the fast protocol.
Spec settling_spec() {
  Spec s = small_spec();
  s.packing.settle_max_us = 150;
  s.packing.protocol = "fast";
  return s;
}

// The fast protocol (docs/model.md, Stage 1): gravity at its settling scale until the bed
// settles under it, then down to 1 g over unload_us with the unloading's drag, then settled
// under 1 g without it, where the stage ends; the bed it leaves has the overlaps of 1 g, not
// those of the load. (What it saves is the collapse of a tall bed: docs/RESULTS.md, on the
// paper bed; this small bed settles quickly either way.)
TEST(SimulationPacking, FastProtocolSettlesLoadedThenUnloadsToOneG) {
  const Spec spec = settling_spec();
  ASSERT_EQ(spec.packing.protocol, "fast");
  Simulation sim(spec);
  std::vector<double> scale, overlap, drag;
  Hooks h;
  h.stop_requested = [&] {
    if (sim.stage() == Stage::packing) {
      scale.push_back(sim.engine().gravity_scale()), overlap.push_back(sim.engine().state().stats.max_overlap);
      drag.push_back(sim.engine().packing_viscosity());
    }
    return false;
  };
  const RunResult r = sim.run(h);
  ASSERT_EQ(r.status, RunStatus::completed) << r.reason;
  ASSERT_GT(scale.size(), 10u);
  EXPECT_EQ(scale.front(), spec.packing.gravity_scale);
  EXPECT_LT(scale.back(), 1.1) << "the stage ends with gravity down to g (the last poll before the end)";
  EXPECT_TRUE(sim.summary().settled) << "and the bed settled under it";
  EXPECT_TRUE(std::is_sorted(scale.rbegin(), scale.rend())) << "gravity only comes down";
  const auto loaded_end = std::find_if(scale.begin(), scale.end(), [&](double g) { return g < spec.packing.gravity_scale; });
  for (size_t k = 0; k < scale.size(); ++k) {
    const bool unloading = k >= size_t(loaded_end - scale.begin()) && scale[k] > 1.0;
    EXPECT_EQ(drag[k], unloading ? spec.packing.unload_viscosity_Pa_s : 0.0) << "poll " << k << ", " << scale[k] << " g";
  }
  const long unloading_polls = scale.end() - loaded_end;
  // 2 us of unloading at the steps of a loaded bed: many polls of 64 steps.
  EXPECT_GT(unloading_polls, 20);
  const double loaded_max = *std::max_element(overlap.begin() + (loaded_end - scale.begin()) / 2,
                                              overlap.begin() + (loaded_end - scale.begin()));
  // Hertz: the overlap of a resting contact goes as its load^(2/3), 1000^(2/3) = 100.
  EXPECT_LT(overlap.back(), loaded_max / 10) << "loaded " << loaded_max << " m, unloaded " << overlap.back() << " m";

}

TEST(SimulationCheckpoint, ResumeMidUnloadingEqualsAStraightRun) {
  const Spec spec = settling_spec();
  const Finished ref = run_straight(spec);
  ASSERT_EQ(ref.result.status, RunStatus::completed) << ref.result.reason;
  Simulation first(spec);
  Hooks h;
  double at = 0;
  h.stop_requested = [&] {
    at = first.engine().gravity_scale();
    return first.stage() == Stage::packing && at > 1 && at < 0.5 * spec.packing.gravity_scale;
  };
  const RunResult r1 = first.run(h);
  ASSERT_EQ(r1.status, RunStatus::cancelled);
  ASSERT_EQ(r1.stage, Stage::packing) << "stopped half way down, at " << at << " g";
  Simulation resumed = Simulation::resume(spec, first.checkpoint());
  const RunResult r2 = resumed.run();
  ASSERT_EQ(r2.status, RunStatus::completed) << r2.reason;
  expect_same_run(ref.sim, resumed);
}

TEST(SimulationPacking, AnotherSeedKeepsThePackingAndDrawsNewAxes) {
  const Spec spec = small_spec();
  const Finished ref = run_straight(spec);
  ASSERT_EQ(ref.result.status, RunStatus::completed) << ref.result.reason;
  Spec other = spec;
  other.seed = 5;
  const Simulation a = Simulation::from_packing(spec, ref.sim.packing());
  const Simulation b = Simulation::from_packing(other, ref.sim.packing());
  const State &sa = a.engine().state(), &sb = b.engine().state();
  ASSERT_EQ(sa.x.size(), sb.x.size());
  int same_axes = 0;
  for (size_t i = 0; i < sa.x.size(); ++i) {
    EXPECT_EQ(sa.x[i], sb.x[i]) << "body " << i;
    EXPECT_EQ(sa.v[i].norm(), 0.0);  // stage 2 starts at rest
    same_axes += sa.ms[i] == sb.ms[i];
  }
  EXPECT_EQ(same_axes, 0);
}

TEST(SimulationPacking, AnotherParticleCountIsRefusedByName) {
  const Finished ref = run_straight(small_spec());
  ASSERT_EQ(ref.result.status, RunStatus::completed) << ref.result.reason;
  Spec other = small_spec();
  other.particles.count = 59;
  try {
    Simulation::from_packing(other, ref.sim.packing());
    FAIL() << "no exception";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("particles.count"), std::string::npos) << e.what();
  }
  EXPECT_THROW(Simulation::from_packing(small_spec(), "not a packing"), std::invalid_argument);
}

// State::wall_touching went from one flag per (sphere, wall) slot to one bit mask per sphere
// while the file format version stayed 1: a packing file written with the old layout must be
// refused, not read with its flags misplaced. Builds such a file from a current one.
TEST(SimulationPacking, PackingWithTheOldWallFlagLayoutIsRefused) {
  const Spec spec = small_spec();
  const Finished ref = run_straight(spec);
  ASSERT_EQ(ref.result.status, RunStatus::completed) << ref.result.reason;
  const std::string blob = ref.sim.packing();
  const size_t n = spec.particles.count;
  // magic, version, n_bodies, diameter, mass, side, final height; the shape ("sphere", its
  // one offset and radius, the easy axis); x, q and wall_history arrays (length-prefixed);
  // then wall_touching.
  const size_t shape = (8 + 6) + (8 + sizeof(Vec3)) + (8 + 8) + 3 * 8;
  const size_t at = 8 + 4 + 4 + 4 * 8 + shape + (8 + n * sizeof(Vec3)) + (8 + n * sizeof(Quat)) +
                    (8 + 6 * n * sizeof(Vec3));
  std::uint64_t len = 0;
  ASSERT_LE(at + 8 + n, blob.size());
  std::memcpy(&len, blob.data() + at, 8);
  ASSERT_EQ(len, n) << "packing layout is not the one this test knows";
  std::string old_flags(6 * n, '\0');
  for (size_t i = 0; i < n; ++i)
    for (int k = 0; k < 6; ++k) old_flags[6 * i + k] = (blob[at + 8 + i] >> k) & 1;
  const std::uint64_t old_len = 6 * n;
  std::string old_blob = blob.substr(0, at);
  old_blob.append(reinterpret_cast<const char*>(&old_len), 8);
  old_blob += old_flags;
  old_blob += blob.substr(at + 8 + n);
  EXPECT_THROW(Simulation::from_packing(spec, old_blob), std::invalid_argument);
}

TEST(SimulationPacking, PackingIsUnavailableDuringStageOne) {
  Simulation sim(small_spec());
  EXPECT_THROW(sim.packing(), std::logic_error);
}

// The step number the reason names, or -1.
long reason_step(const std::string& reason) {
  std::smatch m;
  if (!std::regex_search(reason, m, std::regex("step ([0-9]+)"))) return -1;
  return std::stol(m[1]);
}

// A failed run: status failed, the reason says blow-up and names the step that failed, the
// same number as RunResult.step (the CLI prints both side by side).
void expect_blow_up(const RunResult& r, Stage stage) {
  EXPECT_EQ(r.status, RunStatus::failed);
  EXPECT_EQ(r.stage, stage);
  EXPECT_NE(r.reason.find("blow-up"), std::string::npos) << r.reason;
  EXPECT_NE(r.reason.find(stage_name(stage)), std::string::npos) << r.reason;
  EXPECT_EQ(reason_step(r.reason), r.step) << r.reason;
  EXPECT_GT(r.step, 0);
  std::printf("RunResult.step %ld, reason: %s\n", r.step, r.reason.c_str());
}

TEST(SimulationBlowUp, FarTooLargeAlignmentStepFails) {
  Spec spec = small_spec();
  spec.alignment.dt_s = 1e-8;  // ~300 x the auto step, longer than a contact
  spec.alignment.duration_us = 2;
  Simulation sim(spec);
  const RunResult r = sim.run();
  expect_blow_up(r, Stage::alignment);
  EXPECT_EQ(sim.stage(), Stage::alignment);
  EXPECT_LT(r.step, 200);
}

TEST(SimulationBlowUp, OverlapBeyondTheLimitFails) {
  Spec spec = small_spec();
  spec.numerics.max_overlap_d = 1e-6;  // any real contact exceeds it
  Simulation sim(spec);
  const RunResult r = sim.run();
  expect_blow_up(r, Stage::packing);
  EXPECT_NE(r.reason.find("overlap"), std::string::npos) << r.reason;
  EXPECT_NE(r.reason.find("numerics.max_overlap_d"), std::string::npos) << r.reason;
}

// The engine names the pair; a NaN is caught at the next neighbour check.
TEST(SimulationBlowUp, EngineReportsOverlapAndNaN) {
  Spec spec;
  spec.particles.count = 2;
  spec.numerics.max_overlap_d = 1e-3;
  Model m = build_model(spec);
  m.gravity = Vec3::Zero();
  State s;
  const double d = m.diameter;
  s.x = {Vec3(5 * d, 5 * d, 5 * d), Vec3(5.99 * d, 5 * d, 5 * d)};  // overlap 0.01 d
  s.v = {Vec3::Zero(), Vec3::Zero()};
  s.q = {Quat::Identity(), Quat::Identity()};
  s.w = s.f = s.tau = s.v;
  s.moment_sign = {1.0, 1.0};
  s.lid_z = m.initial_height;
  {
    Engine e(m, s, false, false);
    StageTimes t;
    const std::string err = e.compute_forces(1e-11, t);
    EXPECT_NE(err.find("blow-up"), std::string::npos) << err;
    EXPECT_NE(err.find("body 0 and body 1"), std::string::npos) << err;
  }
  s.x[1] = Vec3(7 * d, 5 * d, 5 * d);
  s.v[1] = Vec3(std::nan(""), 0, 0);
  Engine e(m, s, false, false);
  StageTimes t;
  ASSERT_EQ(e.compute_forces(1e-11, t), "");
  const std::string err = e.step(1e-11, t);
  EXPECT_NE(err.find("blow-up"), std::string::npos) << err;
  EXPECT_NE(err.find("not finite"), std::string::npos) << err;
}

// Above the bed's natural density (about 4 g/cm3) the lid squeezes a jammed bed: its
// overlaps grow far beyond those of its weight (here to about 0.07 d), and stage 1's step
// follows the stiffest contact. Packed at 4.2 g/cm3 (a packing fraction of 0.56), the run
// ends without blowing up and the bed's energy does not grow once the lid stands. (At
// 4.5 g/cm3 this bed jams near 0.54 and the lid, which moves on regardless, presses the
// rest into overlaps beyond numerics.max_overlap_d: a physical end, reported as such.)
TEST(SimulationIntegration, SqueezedBedStaysResolved) {
  Spec spec;
  spec.particles.count = 200;
  spec.container.side_d = 6;
  spec.container.initial_height_d = 40;
  spec.packing.filling_density_g_cm3 = 4.2;
  spec.packing.settle_max_us = 20;
  spec.alignment.duration_us = 0.01;
  Simulation sim(spec);
  const RunResult r = sim.run();
  ASSERT_EQ(r.status, RunStatus::completed) << r.reason;
  const Model m = build_model(spec);
  const Summary& sum = sim.summary();
  EXPECT_NEAR(sum.packing_fraction_lid, 0.56, 0.01);
  double worst = 0, energy_at_stop = -1, most_energy = 0;
  for (const Sample& x : sim.series(Stage::packing)) {
    worst = std::max(worst, x.max_overlap_d);
    const double e = x.ke_trans_J + x.ke_rot_J + x.e_elastic_J;
    if (x.lid_height_d > sum.lid_height_d) continue;
    if (energy_at_stop < 0) energy_at_stop = e;
    most_energy = std::max(most_energy, e);
  }
  EXPECT_GT(worst, 0.01) << "the bed was not squeezed";
  ASSERT_GT(energy_at_stop, 0) << "the lid never stopped";
  // Once the lid stands, nothing feeds the bed: its energy may only fall.
  EXPECT_LT(most_energy, 1.05 * energy_at_stop);
  EXPECT_LE(sum.dt_packing_min_s, m.overlap_contact_time(worst * m.diameter) / m.packing_impact_steps * (1 + 1e-9));
}

TEST(SimulationIntegration, PackingReachesTheLidAndStaysInTheBox) {
  const Spec spec = small_spec();
  const Model model = build_model(spec);
  Simulation sim(spec);
  const Simulation* p = &sim;
  int checked = 0;
  Hooks h;
  // Called as stage 1 ends, before stage 2 replaces the engine.
  h.on_packing = [&](const std::string&) {
    const State& s = p->engine().state();
    EXPECT_EQ(s.lid_z, model.final_height);
    for (const Vec3& x : s.x) {
      EXPECT_GE(x.x(), 0.0);
      EXPECT_LE(x.x(), model.side);
      EXPECT_GE(x.y(), 0.0);
      EXPECT_LE(x.y(), model.side);
      EXPECT_GE(x.z(), 0.0);
      EXPECT_LE(x.z(), s.lid_z);
    }
    ++checked;
  };
  const RunResult r = sim.run(h);
  ASSERT_EQ(r.status, RunStatus::completed) << r.reason;
  EXPECT_EQ(checked, 1);
  const Summary& s = sim.summary();
  EXPECT_DOUBLE_EQ(s.lid_height_d, model.final_height / model.diameter);
  // h = N m / (rho_f side^2) = 60 (pi/6) 7.5 d / (3.4 x 16) = 4.3312 d for this spec.
  EXPECT_NEAR(s.lid_height_d, 60 * 3.14159265358979 / 6 * 7.5 / (3.4 * 16), 1e-9);
  EXPECT_LE(s.bed_height_d, s.lid_height_d + spec.numerics.max_overlap_d);
  EXPECT_GT(s.packing_fraction_lid, 0);
  std::printf("lid %.4f d, bed %.4f d, packing fraction (bed) %.3f, coordination %.2f, rms %.3g m/s, "
              "settled %d, stage 1 %.3g us in %ld steps\n",
              s.lid_height_d, s.bed_height_d, s.packing_fraction_bed, s.coordination_packed,
              s.rms_speed_packed_m_s, s.settled, s.packing_time_s * 1e6, s.steps_packing);
}

TEST(SimulationIntegration, AlignmentRaisesAlphaFromOneHalf) {
  Spec spec;
  spec.particles.count = 250;
  spec.container.side_d = 6;
  spec.container.initial_height_d = 30;
  spec.packing.settle_max_us = 1;
  spec.alignment.field_T = 1.0;
  spec.alignment.duration_us = 0.2;
  Simulation sim(spec);
  const Simulation* p = &sim;
  std::vector<double> cos_start;
  Hooks h;
  // The first stage 2 sample: the bed at rest with its fresh easy axes.
  h.on_sample = [&](const Sample& o) {
    if (o.stage != Stage::alignment || o.step != 0) return;
    const State& s = p->engine().state();
    for (size_t b = 0; b < s.x.size(); ++b) cos_start.push_back(s.ms[b].normalized().z());
  };
  const RunResult r = sim.run(h);
  ASSERT_EQ(r.status, RunStatus::completed) << r.reason;
  const Summary& s = sim.summary();
  std::printf("alpha %.3f -> %.3f (max %.3f), t90 %.3g us, coordination %.2f, sliding %.2f\n",
              s.alpha_initial, s.alpha_final, s.alpha_max, s.t90_s * 1e6, s.coordination_final,
              s.sliding_fraction_final);
  // Initial axes uniform in cos(phi) over [0, 1] (SPEC §5): mean 0.5 with sigma 0.29/sqrt(250).
  ASSERT_EQ(cos_start.size(), 250u);
  int below_half = 0;
  for (double c : cos_start) {
    EXPECT_GE(c, 0.0);
    below_half += c < 0.5;
  }
  EXPECT_NEAR(below_half / 250.0, 0.5, 0.1);
  EXPECT_NEAR(s.alpha_initial, 0.5, 0.1);
  EXPECT_EQ(s.alpha_initial, sim.series(Stage::alignment).front().alpha);
  EXPECT_GT(s.alpha_final, s.alpha_initial + 0.2);
  EXPECT_GE(s.alpha_max, s.alpha_final);
  EXPECT_LE(s.alpha_max, 1.0);
  EXPECT_GT(s.t90_s, 0);
  EXPECT_LT(s.t90_s, 0.2e-6);

  // t90 by its definition (SPEC §6): the first sample at alpha_0 + 0.9 (alpha_final - alpha_0).
  const double target = s.alpha_initial + 0.9 * (s.alpha_final - s.alpha_initial);
  double t90 = -1;
  for (const Sample& o : sim.series(Stage::alignment))
    if (o.alpha >= target) {
      t90 = o.t_s;
      break;
    }
  EXPECT_EQ(s.t90_s, t90);
  // The final histogram of cos(phi) over [-1, 1] holds every body, and its mean is alpha.
  ASSERT_EQ(s.cos_histogram.size(), static_cast<size_t>(spec.output.histogram_bins));
  double count = 0, mean = 0;
  const double width = 2.0 / s.cos_histogram.size();
  for (size_t k = 0; k < s.cos_histogram.size(); ++k) {
    count += s.cos_histogram[k];
    mean += s.cos_histogram[k] * (-1 + (k + 0.5) * width);
  }
  EXPECT_EQ(count, 250);
  EXPECT_NEAR(mean / count, s.alpha_final, 0.5 * width);

  // Friction and damping only take energy out (the walls and lid are at rest in stage 2):
  // the total energy never rises from one sample to the next. Allowed: 1e-6 of |E(0)|, for
  // the small jumps of pairs crossing the dipole cutoff.
  const auto& series = sim.series(Stage::alignment);
  auto total = [](const Sample& o) {
    return o.ke_trans_J + o.ke_rot_J + o.e_zeeman_J + o.e_dipolar_J + o.e_elastic_J + o.e_gravity_J;
  };
  const double e0 = total(series.front());
  for (size_t k = 1; k < series.size(); ++k)
    EXPECT_LE(total(series[k]), total(series[k - 1]) + 1e-6 * std::abs(e0)) << "sample " << k;
  EXPECT_LT(total(series.back()), e0 - 0.1 * std::abs(e0));  // and much of it has gone
}

// SPEC §5 plateau: with a tolerance no change can exceed, the run stops at the first sample
// after two windows.
TEST(SimulationIntegration, PlateauStopsAfterTwoWindows) {
  Spec spec = small_spec();
  spec.alignment.duration_us = 1.0;
  spec.alignment.plateau.enabled = true;
  spec.alignment.plateau.window_us = 0.02;
  spec.alignment.plateau.tolerance = 2.0;
  Simulation sim(spec);
  const RunResult r = sim.run();
  ASSERT_EQ(r.status, RunStatus::completed) << r.reason;
  const Summary& s = sim.summary();
  EXPECT_TRUE(s.plateaued);
  EXPECT_GE(s.alignment_time_s, 0.04e-6);
  EXPECT_LT(s.alignment_time_s, 0.04e-6 + 1.5 * spec.output.sample_every_us * 1e-6);

  // And with a tolerance nothing meets, it runs its full duration.
  spec.alignment.duration_us = 0.1;
  spec.alignment.plateau.tolerance = 0.0;
  Simulation full(spec);
  ASSERT_EQ(full.run().status, RunStatus::completed);
  EXPECT_FALSE(full.summary().plateaued);
  // To the nearest whole cycle of the dipoles.
  EXPECT_NEAR(full.summary().alignment_time_s, 0.1e-6, 0.5 * spec.numerics.dipole_every * full.summary().dt_alignment_s);
}

// SPEC §4 note: the Table 1 normal damping ratio of a 1 um contact is tiny. For a contact
// held by the head-to-tail pull F = 6 mu0 m^2 / (4 pi d^4) = 2.05e-7 N: delta =
// (F / (k_n sqrt(R/2)))^(2/3) = 2.40e-10 m, k = 1.5 k_n sqrt(R/2 delta) = 1.28e3 N/m,
// c = (m/2) gamma_n sqrt(R/2 delta) = 7.6e-16 kg/s, zeta = c / (2 sqrt(k m/2)) = 2.4e-10.
// alpha_mean_last10 is the mean over the samples of the last 10 % of stage 2; t90_stay the
// sample after the last one below the 90 % band, never before the first crossing t90_s.
TEST(SimulationSummary, MeanOfTheLastTenthAndLastEntryIntoTheBand) {
  const Finished run = run_straight(small_spec());
  ASSERT_EQ(run.result.status, RunStatus::completed) << run.result.reason;
  const Summary& s = run.sim.summary();
  const auto& series = run.sim.series(Stage::alignment);
  double sum = 0;
  int n = 0;
  for (const Sample& x : series)
    if (x.t_s >= 0.9 * s.alignment_time_s) sum += x.alpha, ++n;
  ASSERT_GT(n, 1);
  EXPECT_EQ(s.alpha_mean_last10, sum / n);
  ASSERT_GT(s.alpha_final, s.alpha_initial);
  ASSERT_GE(s.t90_s, 0);
  EXPECT_GE(s.t90_stay_s, s.t90_s);
  const double target = s.alpha_initial + 0.9 * (s.alpha_final - s.alpha_initial);
  for (size_t k = 0; k < series.size(); ++k) {
    if (series[k].t_s >= s.t90_stay_s) {
      EXPECT_GE(series[k].alpha, target) << series[k].t_s;
    }
    if (series[k].t_s == s.t90_stay_s && k > 0) {
      EXPECT_LT(series[k - 1].alpha, target);
    }
  }
  // The packing figures: a bulk fraction and slices up to the bed top.
  EXPECT_GT(s.packing_fraction_bulk, 0.3);
  EXPECT_LT(s.packing_fraction_bulk, 0.7);
  EXPECT_EQ(s.packing_fraction_slices.size(), static_cast<size_t>(std::ceil(s.bed_height_d)));
  EXPECT_GE(s.coordination_packed_gap, s.coordination_packed);
}

TEST(SimulationSummary, NormalDampingRatioOfTheTableOneContact) {
  Simulation sim(small_spec());
  const double zeta = sim.summary().normal_damping_ratio;
  std::printf("normal damping ratio %.3g\n", zeta);
  EXPECT_NEAR(zeta, 2.4e-10, 0.05e-10);
}

}  // namespace
}  // namespace magalign

namespace magalign {
namespace {

// Frames for pictures: one at t = 0, then every duration / snapshot_count, the last at the
// end; each matches the series sample of its step; a resumed run hands out the rest.
TEST(SimulationFrames, StartEveryIntervalAndEnd) {
  Spec spec = small_spec();
  spec.output.snapshot_count = 4;
  Simulation sim(spec);
  std::vector<Frame> frames;
  Hooks h;
  h.on_frame = [&](const Frame& f) { frames.push_back(f); };
  ASSERT_EQ(sim.run(h).status, RunStatus::completed);
  const long steps = sim.summary().steps_alignment;
  ASSERT_EQ(frames.size(), 5u);
  EXPECT_EQ(frames.front().step, 0);
  EXPECT_EQ(frames.back().step, steps);
  for (size_t k = 0; k < frames.size(); ++k) {
    const Frame& f = frames[k];
    EXPECT_EQ(f.stage, Stage::alignment);
    EXPECT_EQ(f.step, std::lround(double(k) * steps / 4.0)) << k;
    ASSERT_EQ(f.centre_m.size(), 60u);
    ASSERT_EQ(f.moment_dir.size(), 60u);
    double alpha = 0;
    for (size_t i = 0; i < f.centre_m.size(); ++i) {
      const auto& d = f.moment_dir[i];
      EXPECT_NEAR(d[0] * d[0] + d[1] * d[1] + d[2] * d[2], 1.0, 1e-12);
      EXPECT_GE(f.centre_m[i][2], 0.0);
      EXPECT_LE(f.centre_m[i][2], f.lid_m);
      alpha += d[0] * f.field_dir[0] + d[1] * f.field_dir[1] + d[2] * f.field_dir[2];
    }
    EXPECT_NEAR(alpha / 60, f.alpha, 1e-12);
  }
  EXPECT_NEAR(frames.front().alpha, sim.series(Stage::alignment).front().alpha, 1e-15);
  EXPECT_NEAR(frames.back().alpha, sim.summary().alpha_final, 1e-15);

  // Stop after the second frame, resume: the remaining frames are the same.
  Simulation first(spec);
  std::vector<Frame> got;
  Hooks stop;
  stop.on_frame = [&](const Frame& f) { got.push_back(f); };
  stop.stop_requested = [&] { return got.size() >= 2; };
  ASSERT_EQ(first.run(stop).status, RunStatus::cancelled);
  const size_t before = got.size();
  Simulation resumed = Simulation::resume(spec, first.checkpoint());
  Hooks rest;
  rest.on_frame = [&](const Frame& f) { got.push_back(f); };
  ASSERT_EQ(resumed.run(rest).status, RunStatus::completed);
  ASSERT_EQ(got.size(), frames.size()) << before << " before the stop";
  for (size_t k = 0; k < got.size(); ++k) {
    EXPECT_EQ(got[k].step, frames[k].step);
    EXPECT_EQ(got[k].alpha, frames[k].alpha);
    EXPECT_EQ(got[k].centre_m, frames[k].centre_m);
  }
}

}  // namespace
}  // namespace magalign

namespace magalign {
namespace {

TEST(SimulationFrames, PackingFrameIsTheBedOfThePackingFile) {
  const Spec spec = small_spec();
  Simulation sim(spec);
  ASSERT_EQ(sim.run().status, RunStatus::completed);
  const Frame f = Simulation::packing_frame(sim.packing());
  ASSERT_EQ(f.centre_m.size(), 60u);
  EXPECT_EQ(f.stage, Stage::packing);
  EXPECT_DOUBLE_EQ(f.radius_m[0], 0.5e-6);
  EXPECT_DOUBLE_EQ(f.side_m, 4e-6);
  EXPECT_NEAR(f.lid_m / 1e-6, sim.summary().lid_height_d, 1e-9);
  // Stage 2 starts from the same positions (velocities zeroed, axes drawn anew).
  const Frame s2 = Simulation::from_packing(spec, sim.packing()).frame();
  std::vector<std::array<double, 3>> a = f.centre_m, b = s2.centre_m;
  std::sort(a.begin(), a.end()), std::sort(b.begin(), b.end());
  EXPECT_EQ(a, b);
  EXPECT_THROW(Simulation::packing_frame("not a packing"), std::invalid_argument);
}

}  // namespace
}  // namespace magalign
