// What a run may cost the process whatever its spec: the placement grid of a tall sparse
// box stays the size of its spheres, and step counts that cannot be held fail loudly
// instead of running one step or forever.
#include "simulation.hpp"

#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <stdexcept>
#include <string>

#include <gtest/gtest.h>

namespace magalign {
namespace {

Spec small_spec() {
  Spec s;
  s.particles.count = 60;
  s.container.side_d = 4;
  s.container.initial_height_d = 20;
  s.alignment.duration_us = 0.1;
  s.packing.settle_max_us = 2;
  return s;
}

// The peak resident memory of a child process that runs f, in MB.
double child_peak_mb(void (*f)()) {
  const pid_t pid = fork();
  if (pid == 0) {
    f();
    _exit(0);
  }
  int status = 0;
  rusage use{};
  EXPECT_EQ(wait4(pid, &status, 0, &use), pid);
  EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << "the child ended with status " << status;
  return use.ru_maxrss / 1024.0;  // kB on Linux
}

// 1000 spheres sparse in a 10 d x 10 d x 200 000 d column: a grid of cells one contact wide
// over the whole start volume was 1.5e7 cells (370 MB).
TEST(RunBounds, ThePlacementGridOfATallSparseBoxIsCapped) {
  const double mb = child_peak_mb([] {
    Spec s = small_spec();
    s.particles.count = 1000;
    s.container.side_d = 10;
    s.container.initial_height_d = 2e5;
    Simulation sim(s);
    if (sim.frame().centre_m.size() != 1000) _exit(3);
  });
  EXPECT_LT(mb, 150) << "peak resident memory of placing 1000 spheres";
}

// alignment.dt_s = 1e-300 ran 1 step and reported success: the step count of stage 2
// (3e293 here) cannot be held, and the run says so before it starts.
TEST(RunBounds, AStepCountThatOverflowsFailsLoudly) {
  Spec s = small_spec();
  s.alignment.dt_s = 1e-300;
  try {
    Simulation sim(s);
    ADD_FAILURE() << "a run of 1e293 steps was set up";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("alignment.dt_s"), std::string::npos) << e.what();
  }
  Spec p = small_spec();
  p.packing.dt_s = 1e-320;  // denormal: the clock of stage 1 would never reach its end
  try {
    Simulation sim(p);
    ADD_FAILURE() << "a stage 1 of 1e314 steps was set up";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("packing.dt_s"), std::string::npos) << e.what();
  }
}

// A step the run can hold still runs, and a snapshot interval far beyond the run is the
// first and the last frame (it was max(1, lround(1e308 / dt)): undefined, every step).
TEST(RunBounds, AHugeSnapshotIntervalGivesTheFirstAndLastFrames) {
  Spec s = small_spec();
  s.output.snapshot_every_us = 1e308;
  Simulation sim(s);
  int frames = 0;
  Hooks h;
  h.on_frame = [&](const Frame&) { ++frames; };
  const RunResult r = sim.run(h);
  EXPECT_EQ(r.status, RunStatus::completed) << r.reason;
  EXPECT_EQ(frames, 2);
}

}  // namespace
}  // namespace magalign
