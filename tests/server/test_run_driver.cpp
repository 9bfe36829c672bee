// The run driver with a fake sink (what every run hands out, in order; stop and resume;
// a hook that throws; set-up errors), and the result folder written by FolderSink and
// read back while it grows.
#include "run_driver.hpp"

#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <stdexcept>

#include <gtest/gtest.h>

#include "presets.hpp"
#include "result_files.hpp"
#include "result_folder.hpp"
#include "spec_json.hpp"
#include "sweep_folder.hpp"

namespace magalign {
namespace {

namespace fs = std::filesystem;

// A few tens of spheres, a short settle and 0.05 us of stage 2: a second or so.
Spec tiny_spec() {
  nlohmann::json j = find_preset("quick").overlay;
  j["particles"]["count"] = 60;
  j["container"]["initial_height_d"] = 10.0;
  j["packing"]["settle_max_us"] = 5.0;
  j["alignment"]["duration_us"] = 0.05;
  j["output"]["snapshot_count"] = 4;
  return parse_spec(j);
}

// Records what the driver hands out; stops after stop_after samples, throws at throw_at.
struct FakeSink : RunSink {
  std::optional<StartKind> kind;
  std::vector<std::pair<Stage, long>> samples;  // stage, index
  std::vector<Sample> rows;
  int packings = 0, frames = 0, progresses = 0, ends = 0, checkpoints = 0;
  long stop_after = -1, throw_at = -1;
  std::optional<RunOutcome> outcome;

  void begin(const OpenedRun& run) override { kind = run.kind; }
  void sample(const Sample& s, long index) override {
    if (static_cast<long>(samples.size()) == throw_at) throw std::runtime_error("disk full");
    samples.emplace_back(s.stage, index);
    rows.push_back(s);
  }
  void progress(const Progress&) override { ++progresses; }
  void packing(const std::string&) override { ++packings; }
  void frame(const Frame&) override { ++frames; }
  void checkpoint(const RunCheckpoint&) override { ++checkpoints; }
  bool stop_requested() override { return stop_after >= 0 && static_cast<long>(samples.size()) >= stop_after; }
  void end(const RunOutcome& o) override {
    ++ends;
    outcome = o;
  }
};

RunOptions quiet_options() {
  RunOptions o;
  o.progress_every_s = 0;
  return o;
}

// Every sample once, indices 0, 1, ... per stage, stage 1 before stage 2.
void expect_whole_series(const FakeSink& sink, const Simulation& sim) {
  for (Stage stage : {Stage::packing, Stage::alignment}) {
    long next = 0;
    for (const auto& [s, index] : sink.samples)
      if (s == stage) {
        EXPECT_EQ(index, next++) << stage_name(stage);
      }
    EXPECT_EQ(next, static_cast<long>(sim.series(stage).size())) << stage_name(stage);
  }
}

TEST(RunDriver, AFreshRunHandsOutEveryProductOnceAndEndsCompleted) {
  const Spec spec = tiny_spec();
  OpenedRun run = open_run(spec, {});
  EXPECT_EQ(run.kind, StartKind::fresh);
  FakeSink sink;
  const RunOutcome o = drive_run(run, sink, quiet_options());
  EXPECT_EQ(sink.kind, StartKind::fresh);
  EXPECT_EQ(o.result.status, RunStatus::completed) << o.result.reason;
  EXPECT_EQ(sink.ends, 1);
  EXPECT_EQ(sink.packings, 1);
  EXPECT_EQ(sink.frames, 5) << "t = 0, four snapshots, the end at the last";
  EXPECT_GT(sink.progresses, 0);
  EXPECT_FALSE(o.checkpoint);
  EXPECT_FALSE(o.packing_source);
  expect_whole_series(sink, run.sim);
  EXPECT_EQ(sink.outcome->summary.alpha_final, run.sim.summary().alpha_final);
  const nlohmann::json j = outcome_json(o, spec);
  EXPECT_EQ(j["status"], "completed");
  EXPECT_EQ(j["alpha_final"], o.summary.alpha_final);
  EXPECT_FALSE(j.contains("packing_source"));
}

TEST(RunDriver, AStoppedRunEndsWithACheckpointThatResumesToTheSameBits) {
  const Spec spec = tiny_spec();
  OpenedRun straight = open_run(spec, {});
  FakeSink all;
  drive_run(straight, all);

  OpenedRun first = open_run(spec, {});
  FakeSink part;
  part.stop_after = static_cast<long>(all.samples.size()) - 3;  // in stage 2
  const RunOutcome stopped = drive_run(first, part);
  ASSERT_EQ(stopped.result.status, RunStatus::cancelled);
  ASSERT_TRUE(stopped.checkpoint);
  EXPECT_EQ(stopped.checkpoint->stage, Stage::alignment);
  EXPECT_GT(stopped.wall_s, 0);

  RunStart start;
  start.checkpoint = RunStart::Checkpoint{stopped.checkpoint->blob, 100.0, "elsewhere"};
  OpenedRun second = open_run(spec, start);
  EXPECT_EQ(second.kind, StartKind::resumed);
  EXPECT_FALSE(second.packing_source) << "this run packed its own bed";
  FakeSink rest;
  const RunOutcome o = drive_run(second, rest);
  ASSERT_EQ(o.result.status, RunStatus::completed);
  EXPECT_EQ(rest.packings, 0);
  EXPECT_GE(o.wall_s, 100.0) << "the wall time before the checkpoint counts";
  // The checkpoint holds the samples up to it: the resumed run hands out only newer ones.
  ASSERT_FALSE(rest.samples.empty());
  for (const auto& [stage, index] : rest.samples)
    EXPECT_GE(index, static_cast<long>(first.sim.series(stage).size())) << stage_name(stage);
  ASSERT_EQ(second.sim.series(Stage::alignment).size(), straight.sim.series(Stage::alignment).size());
  for (std::size_t k = 0; k < straight.sim.series(Stage::alignment).size(); ++k)
    EXPECT_EQ(second.sim.series(Stage::alignment)[k].alpha, straight.sim.series(Stage::alignment)[k].alpha) << k;
  EXPECT_EQ(o.summary.alpha_final, straight.sim.summary().alpha_final);
}

TEST(RunDriver, AHookThatThrowsStopsTheRunWhichEndsWithItsCheckpoint) {
  OpenedRun run = open_run(tiny_spec(), {});
  FakeSink sink;
  sink.throw_at = 3;
  EXPECT_THROW(drive_run(run, sink), std::runtime_error);
  ASSERT_EQ(sink.ends, 1);
  EXPECT_TRUE(sink.outcome->sink_error);
  EXPECT_EQ(sink.outcome->result.status, RunStatus::cancelled);
  EXPECT_TRUE(sink.outcome->checkpoint) << "nothing is lost";
}

TEST(RunDriver, SetUpErrorsSayWhatWasWrong) {
  const Spec spec = tiny_spec();
  RunStart bad_checkpoint;
  bad_checkpoint.checkpoint = RunStart::Checkpoint{"not a checkpoint", 0, std::nullopt};
  try {
    open_run(spec, bad_checkpoint);
    FAIL() << "no error";
  } catch (const RunSetupError& e) {
    EXPECT_EQ(e.from, RunSetupError::From::checkpoint);
  }
  // The daemon sets an unusable checkpoint aside and says why.
  bad_checkpoint.checkpoint_must_fit = false;
  const OpenedRun over = open_run(spec, bad_checkpoint);
  EXPECT_EQ(over.kind, StartKind::fresh);
  EXPECT_NE(over.checkpoint_problem.find("not a magalign checkpoint"), std::string::npos) << over.checkpoint_problem;

  RunStart bad_packing;
  bad_packing.packing = "not a packing";
  try {
    open_run(spec, bad_packing);
    FAIL() << "no error";
  } catch (const RunSetupError& e) {
    EXPECT_EQ(e.from, RunSetupError::From::packing);
  }
}

TEST(RunDriver, ASharedPackingIsNamedInTheSummary) {
  const Spec spec = tiny_spec();
  OpenedRun packer = open_run(spec, {});
  FakeSink sink;
  drive_run(packer, sink);
  RunStart start;
  start.packing = packer.sim.packing();
  start.packing_source = "job 7";
  OpenedRun run = open_run(spec, start);
  EXPECT_EQ(run.kind, StartKind::from_packing);
  FakeSink second;
  const RunOutcome o = drive_run(run, second);
  EXPECT_EQ(second.packings, 0);
  EXPECT_EQ(outcome_json(o, spec)["packing_source"], "job 7");
  EXPECT_EQ(o.summary.alpha_final, packer.sim.summary().alpha_final) << "the same bed and seed align the same";
}

class ResultFolderTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("magalign_folder_" + std::to_string(::getpid()) + "_" +
                                        ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  fs::path dir_;
};

// A sink that stops the run in stage 2 and looks at the folder while the run goes on.
struct WatchedSink : FolderSink {
  using FolderSink::FolderSink;
  std::size_t seen_rows[2] = {0, 0};  // packing, alignment
  bool stop = false;
  void progress(const Progress& p) override {
    FolderSink::progress(p);
    const bool packing = p.stage == Stage::packing;
    const auto rows = folder().series(packing ? Stage::packing : Stage::alignment);
    EXPECT_GE(rows.size(), seen_rows[!packing]);
    seen_rows[!packing] = rows.size();
    EXPECT_FALSE(folder().summary()) << "summary.json before the end";
    stop = !packing && rows.size() >= 3;
  }
  bool stop_requested() override { return stop; }
};

TEST_F(ResultFolderTest, AGrowingFolderReadsBackAndAnInterruptedOneResumes) {
  const Spec spec = tiny_spec();
  const ResultFolder folder(dir_);
  OpenedRun run = open_run(spec, {});
  WatchedSink sink(folder, spec);
  const RunOutcome stopped = drive_run(run, sink, quiet_options());
  ASSERT_EQ(stopped.result.status, RunStatus::cancelled);
  EXPECT_GT(sink.seen_rows[0], 1u) << "stage 1 rows were readable while the run went on";
  EXPECT_GE(sink.seen_rows[1], 3u) << "stage 2 rows were readable while the run went on";

  // What an interrupted run leaves: its series, progress, checkpoint with its wall time, and
  // a summary that says so.
  EXPECT_EQ(folder.spec_json(), spec_to_json(spec));
  EXPECT_EQ(folder.summary()->value("status", ""), "cancelled");
  for (Stage s : {Stage::packing, Stage::alignment}) {
    const auto rows = folder.series(s);
    ASSERT_EQ(rows.size(), run.sim.series(s).size()) << stage_name(s);
    for (std::size_t k = 0; k < rows.size(); ++k) {
      EXPECT_EQ(rows[k].alpha, run.sim.series(s)[k].alpha);
      EXPECT_EQ(rows[k].rms_speed_m_s, run.sim.series(s)[k].rms_speed_m_s);
      EXPECT_EQ(rows[k].step, run.sim.series(s)[k].step);
    }
    EXPECT_EQ(folder.series(s, 2).size(), rows.size() - 2);
  }
  ASSERT_TRUE(folder.progress());
  EXPECT_EQ(folder.progress()->stage, Stage::alignment);
  const auto checkpoint = folder.checkpoint();
  ASSERT_TRUE(checkpoint);
  EXPECT_EQ(checkpoint->wall_s, stopped.wall_s);
  EXPECT_GE(folder.frames().size(), 1u) << "the frame at t = 0 at least";
  EXPECT_FALSE(folder.holds_finished_run_of(spec));

  // A row still being written is not read.
  { std::ofstream(folder.series_file(Stage::alignment), std::ios::app) << "1e-9,12"; }
  EXPECT_EQ(folder.series(Stage::alignment).size(), run.sim.series(Stage::alignment).size());

  RunStart start;
  start.checkpoint = folder.checkpoint();
  OpenedRun resumed = open_run(spec, start);
  FolderSink rest(folder, spec);
  const RunOutcome o = drive_run(resumed, rest);
  ASSERT_EQ(o.result.status, RunStatus::completed);
  EXPECT_TRUE(folder.holds_finished_run_of(spec));
  EXPECT_FALSE(folder.checkpoint()) << "a finished run leaves nothing to resume";
  EXPECT_FALSE(fs::exists(folder.checkpoint_info_file()));
  EXPECT_EQ(folder.series(Stage::alignment).size(), resumed.sim.series(Stage::alignment).size());
  EXPECT_EQ(folder.frames().size(), 5u);
  EXPECT_EQ(folder.summary()->value("alpha_final", 0.0), o.summary.alpha_final);
}

// A sweep stopped after its first point picks up where it stopped: the finished point is
// kept, the other starts from its packing, and the table has both.
TEST_F(ResultFolderTest, AStoppedSweepFolderFinishesOnTheNextRun) {
  nlohmann::json base = {{"preset", "quick"},
                         {"set",
                          {{"particles.count", 60},
                           {"container.initial_height_d", 10.0},
                           {"packing.settle_max_us", 5.0},
                           {"alignment.duration_us", 0.02}}}};
  ApiLimits limits;
  const SweepRequest sweep =
      parse_sweep({{"name", "f"}, {"base", base}, {"axes", {{{"path", "alignment.field_T"}, {"values", {0.5, 1.0}}}}}}, limits);
  ASSERT_EQ(sweep.points.size(), 2u);
  ASSERT_EQ(sweep.points[1].packing_from, 0u);
  bool stop = false;
  SweepFolderOptions options;
  options.stop_requested = [&] { return stop; };
  options.on_point = [&](std::size_t, std::size_t, const SweepPointResult&) { stop = true; };
  const SweepFolderResult first = run_sweep_in_folder(sweep, dir_, options);
  EXPECT_EQ(first.points[0].state, SweepPointResult::State::succeeded);
  EXPECT_EQ(first.points[0].how, "packed");
  EXPECT_EQ(first.points[1].state, SweepPointResult::State::interrupted);
  EXPECT_TRUE(fs::exists(dir_ / "sweep.csv"));

  stop = false;
  options.on_point = nullptr;
  const SweepFolderResult second = run_sweep_in_folder(sweep, dir_, options);
  EXPECT_EQ(second.points[0].how, "kept");
  EXPECT_EQ(second.points[0].alpha_final, first.points[0].alpha_final);
  EXPECT_EQ(second.points[1].state, SweepPointResult::State::succeeded) << second.points[1].why;
  EXPECT_EQ(second.points[1].how, "from the packing of point 0");
  ASSERT_EQ(second.table.rows.size(), 2u);
  EXPECT_EQ(*second.table.rows[1].mean, *second.points[1].alpha_final);
  const auto summary = ResultFolder(sweep_point_folder(dir_, 1)).summary();
  EXPECT_NE(summary->value("packing_source", "").find("point-000"), std::string::npos);
}

TEST_F(ResultFolderTest, ASeriesWithAnotherHeaderIsRefusedByName) {
  fs::create_directories(dir_);
  std::ofstream(dir_ / "series.csv") << "t_s,step,alpha\n0,0,0.5\n";
  try {
    ResultFolder(dir_).series(Stage::alignment);
    FAIL() << "no error";
  } catch (const FileError& e) {
    EXPECT_NE(std::string(e.what()).find("series.csv"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace magalign
