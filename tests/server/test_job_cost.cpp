// What a job costs, estimated at submission, and the limits that hold it (docs/api.md,
// "Limits"): spheres, steps, pairs, frames, samples, grid cells, memory and stored bytes,
// each refused with its own name; and bodies whose checks must stay linear.
#include "job_cost.hpp"

#include <chrono>

#include <gtest/gtest.h>

#include "daemon_config.hpp"
#include "job_submission.hpp"
#include "presets.hpp"
#include "spec_json.hpp"
#include "sweep.hpp"

namespace magalign {
namespace {

using nlohmann::json;
using Clock = std::chrono::steady_clock;

RequestError error_of(const json& body, const ApiLimits& limits = {}) {
  try {
    parse_submission(body, limits);
  } catch (const RequestError& e) {
    return e;
  }
  ADD_FAILURE() << "accepted " << body.dump();
  return RequestError("");
}

bool has_path(const RequestError& e, const std::string& path) {
  for (const auto& d : e.details)
    if (d.value("path", "") == path) return true;
  return false;
}

json quick_with(const json& set) { return {{"preset", "quick"}, {"set", set}}; }

TEST(JobCost, ThePresetsAreWithinTheDefaultLimits) {
  for (const Preset& p : presets()) {
    ShapeVolumes volumes;
    const Spec s = parse_spec(p.overlay, &volumes);
    EXPECT_NO_THROW(check_limits(s, ApiLimits{}, &volumes)) << p.name;
    const JobCost c = estimate_cost(s, &volumes);
    EXPECT_EQ(c.spheres, s.particles.count * (s.particles.shape == "rod" ? s.particles.rod_spheres : 1)) << p.name;
    EXPECT_GT(c.steps, 1000) << p.name;
    EXPECT_GT(c.memory_bytes, 0) << p.name;
    EXPECT_GT(c.stored_bytes, 0) << p.name;
    EXPECT_EQ(c.frames, s.output.snapshot_count + 1) << p.name;
  }
}

// 100 000 rods of 100 spheres are ten million spheres, not 100 000 particles.
TEST(JobCost, ClumpsCountAsTheirSpheres) {
  const json body = {{"particles", {{"count", 100000}, {"shape", "rod"}, {"rod_spheres", 100}, {"spacing_d", 1.0}}},
                     {"container", {{"side_d", 1000.0}, {"initial_height_d", 4000.0}}}};
  const RequestError e = error_of(body);
  ASSERT_TRUE(e.limit) << e.body().dump();
  EXPECT_EQ(*e.limit, "max_spheres") << e.body().dump();
  EXPECT_TRUE(has_path(e, "/particles/rod_spheres")) << e.body().dump();
}

// packing.dt_s = 1e-15 on quick: about 10^11 steps of stage 1 (a week of wall time).
TEST(JobCost, StepsComeFromTheResolvedTimeStep) {
  const RequestError e = error_of(quick_with({{"packing.dt_s", 1e-15}}));
  ASSERT_TRUE(e.limit) << e.body().dump();
  EXPECT_EQ(*e.limit, "max_steps");
  EXPECT_TRUE(has_path(e, "/packing/dt_s")) << e.body().dump();
  ApiLimits few;
  few.max_steps = 1000;
  const RequestError auto_dt = error_of({{"preset", "quick"}}, few);
  ASSERT_TRUE(auto_dt.limit);
  EXPECT_EQ(*auto_dt.limit, "max_steps");
}

// A step that cannot resolve the run is refused where it is set: denormal and absurdly
// small steps (a step too large for the contacts fails the run as a blow-up).
TEST(JobCost, AStepThatCannotResolveTheRunIsRefused) {
  for (const char* key : {"packing.dt_s", "alignment.dt_s"})
    for (double dt : {1e-320, 1e-300, 1e-16}) {
      const RequestError e = error_of(quick_with({{key, dt}}));
      EXPECT_TRUE(has_path(e, std::string("/set/") + key) || has_path(e, key[0] == 'p' ? "/packing/dt_s" : "/alignment/dt_s"))
          << key << " " << dt << ": " << e.body().dump();
    }
}

// snapshot_every_us = 1e-12 asked for a frame every cycle: 28 344 frames instead of 11.
TEST(JobCost, SnapshotIntervalsCountAsFrames) {
  const RequestError e = error_of(quick_with({{"output.snapshot_every_us", 1e-12}}));
  ASSERT_TRUE(e.limit) << e.body().dump();
  EXPECT_EQ(*e.limit, "max_frames");
  EXPECT_TRUE(has_path(e, "/output/snapshot_every_us")) << e.body().dump();
  // Longer than the run: the first and the last frame only.
  ShapeVolumes v;
  Spec s = parse_submission(quick_with({{"output.snapshot_every_us", 1e308}}), {}, &v).spec;
  EXPECT_EQ(estimate_cost(s, &v).frames, 2);
}

// All-pairs dipoles at 100 000 bodies: 5e9 pairs, beyond the int offsets of the lists.
TEST(JobCost, AllPairDipolesCountTheirPairs) {
  const json body = {{"particles", {{"count", 100000}}},
                     {"container", {{"side_d", 100.0}, {"initial_height_d", 400.0}}},
                     {"alignment", {{"dipole_cutoff_d", "none"}}}};
  const RequestError e = error_of(body);
  ASSERT_TRUE(e.limit) << e.body().dump();
  EXPECT_EQ(*e.limit, "max_pairs");
  EXPECT_TRUE(has_path(e, "/alignment/dipole_cutoff_d")) << e.body().dump();
  ApiLimits huge;
  huge.max_pairs = 1e12;
  const RequestError offsets = error_of(body, huge);
  EXPECT_TRUE(has_path(offsets, "/alignment/dipole_cutoff_d")) << offsets.body().dump();
}

TEST(JobCost, MemorySamplesGridAndStoredBytesHaveTheirLimits) {
  const auto refused_by = [](ApiLimits l, const json& body) {
    const RequestError e = error_of(body, l);
    return e.limit.value_or("(none)");
  };
  ApiLimits l;
  l.max_memory_mb = 1;
  EXPECT_EQ(refused_by(l, {{"preset", "paper-1.4T"}}), "max_memory_mb");
  l = {};
  l.max_stored_mb = 1;
  EXPECT_EQ(refused_by(l, quick_with({{"output.snapshot_count", 1000}})), "max_stored_mb");
  l = {};
  l.max_samples = 100;
  EXPECT_EQ(refused_by(l, {{"preset", "quick"}}), "max_samples");
  l = {};
  l.max_grid_cells = 100;
  EXPECT_EQ(refused_by(l, {{"preset", "quick"}}), "max_grid_cells");
}

// The start box of 100 x 100 x 4700 d took the daemon to 1 GB: its placement grid is now
// capped like the neighbour grid, and the estimate says so.
TEST(JobCost, ATallSparseBoxCostsItsSpheresNotItsVolume) {
  Spec s;
  s.particles.count = 10000;
  s.container.side_d = 100;
  s.container.initial_height_d = 4700;
  const JobCost c = estimate_cost(s, nullptr);
  EXPECT_LT(c.grid_cells, 10.0 * c.spheres);
  EXPECT_LT(c.memory_bytes, 100e6);
}

// The volume of a custom clump is integrated over columns 1/200 of its smallest radius
// wide: 50 overlapping pairs of spheres of 0.001 d along 98 d asked for 8e9 columns (and
// int counts beyond their range). The columns are capped; the check takes well under a second.
TEST(JobCost, ACustomClumpOfTinySpheresIsMeasuredInBoundedTime) {
  json spheres = json::array();
  for (int k = 0; k < 50; ++k)
    for (double dx : {0.0, 0.001}) spheres.push_back({{"offset_d", {2.0 * k + dx - 49, 0, 0}}, {"radius_d", 0.001}});
  const json body = {{"particles", {{"count", 10}, {"shape", "custom"}, {"custom_spheres", spheres}}},
                     {"container", {{"side_d", 300.0}, {"initial_height_d", 400.0}}}};
  const auto t0 = Clock::now();
  try {
    parse_submission(body, ApiLimits{});
  } catch (const RequestError&) {
  }
  EXPECT_LT(std::chrono::duration<double>(Clock::now() - t0).count(), 5.0);
}

TEST(JobCost, TheLimitsAreDaemonFlagsAndConfigKeys) {
  const DaemonConfig c = parse_daemon_args({"--max-steps", "5000", "--max-spheres", "700", "--max-pairs", "1e6",
                                            "--max-frames", "50", "--max-samples", "9000", "--max-grid-cells", "4000",
                                            "--max-memory-mb", "300", "--max-stored-mb", "20"});
  EXPECT_EQ(c.limits.max_steps, 5000);
  EXPECT_EQ(c.limits.max_spheres, 700);
  EXPECT_EQ(c.limits.max_pairs, 1e6);
  EXPECT_EQ(c.limits.max_frames, 50);
  EXPECT_EQ(c.limits.max_samples, 9000);
  EXPECT_EQ(c.limits.max_grid_cells, 4000);
  EXPECT_EQ(c.limits.max_memory_mb, 300);
  EXPECT_EQ(c.limits.max_stored_mb, 20);
  EXPECT_THROW(parse_daemon_args({"--max-steps", "0"}), ConfigError);
}

// A sweep is held to the limits point by point.
TEST(JobCost, EverySweepPointIsHeldToTheLimits) {
  const json body = {{"base", {{"preset", "quick"}}},
                     {"axes", json::array({{{"path", "packing.dt_s"}, {"values", {1e-9, 1e-15}}}})}};
  try {
    parse_sweep(body, ApiLimits{});
    ADD_FAILURE() << "accepted";
  } catch (const RequestError& e) {
    ASSERT_TRUE(e.limit) << e.body().dump();
    EXPECT_EQ(*e.limit, "max_steps");
  }
}

// 60 000 unknown keys in "set" held a core for 104 s: bodies are refused past a number of
// keys, and what is under it is checked in linear time.
TEST(BodyChecks, ManyKeysAreCappedAndCheckedInLinearTime) {
  json set = json::object();
  for (int i = 0; i < 60000; ++i) set["particles.k" + std::to_string(i)] = 1;
  const auto t0 = Clock::now();
  const RequestError e = error_of({{"preset", "quick"}, {"set", set}});
  EXPECT_LT(std::chrono::duration<double>(Clock::now() - t0).count(), 2.0);
  ASSERT_TRUE(e.limit) << e.body().dump().substr(0, 400);
  EXPECT_EQ(*e.limit, "max_body_keys");
  EXPECT_EQ(e.details.size(), 1u);

  // Under the cap, every unknown key is reported at /set/KEY, fast.
  json some = json::object();
  for (int i = 0; i < kMaxBodyKeys - 10; ++i) some["particles.k" + std::to_string(i)] = 1;
  const auto t1 = Clock::now();
  const RequestError f = error_of({{"preset", "quick"}, {"set", some}});
  EXPECT_LT(std::chrono::duration<double>(Clock::now() - t1).count(), 1.0);
  EXPECT_EQ(f.details.size(), some.size());
  EXPECT_TRUE(has_path(f, "/set/particles.k7")) << f.body().dump().substr(0, 400);
}

}  // namespace
}  // namespace magalign
