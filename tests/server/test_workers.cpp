// The worker pool against the core run directly: same series and summary whether the job
// runs straight through, is stopped and resumed, or restarts after a crash that left rows
// beyond its last checkpoint.
#include "workers.hpp"

#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <thread>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "series_columns.hpp"
#include "spec_json.hpp"

namespace magalign {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;
using namespace std::chrono_literals;

// 40 spheres: stage 1 for 20 us of settling, 0.3 us of stage 2; well under a second.
json tiny_spec() {
  return {{"name", "tiny"},
          {"particles", {{"count", 40}}},
          {"container", {{"side_d", 4.0}, {"initial_height_d", 30.0}}},
          {"packing", {{"settle_max_us", 20.0}}},
          {"alignment", {{"field_T", 1.0}, {"duration_us", 0.3}}}};
}

// The same bed run longer (about two seconds), to be stopped part way.
json longer_spec() {
  json j = tiny_spec();
  j["name"] = "longer";
  j["packing"]["settle_max_us"] = 100.0;
  j["alignment"]["duration_us"] = 1.0;
  return j;
}

struct Reference {
  std::vector<Sample> packing, alignment;
  double alpha_final = 0;
  std::string packing_blob;
};

Reference run_directly(const json& spec_json) {
  Simulation sim(parse_spec(spec_json));
  EXPECT_EQ(sim.run().status, RunStatus::completed);
  return {sim.series(Stage::packing), sim.series(Stage::alignment), sim.summary().alpha_final, sim.packing()};
}

void expect_same_series(const std::vector<Sample>& got, const std::vector<Sample>& want, const char* what) {
  ASSERT_EQ(got.size(), want.size()) << what;
  for (std::size_t i = 0; i < want.size(); ++i) {
    EXPECT_EQ(got[i].step, want[i].step) << what << " row " << i;
    EXPECT_EQ(got[i].t_s, want[i].t_s) << what << " row " << i;
    for (const auto& c : kSeriesValueColumns)
      EXPECT_EQ(got[i].*(c.member), want[i].*(c.member)) << what << " row " << i << " " << c.name;
  }
}

class WorkersTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("magalign-workers-" + std::to_string(getpid()) + "-" +
                                        ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    store_ = std::make_unique<JobStore>(dir_ / "jobs.db");
  }
  void TearDown() override {
    store_.reset();
    fs::remove_all(dir_);
  }

  std::int64_t submit(const json& spec, JobQueue& queue) {
    const Spec s = parse_spec(spec);
    const auto id = store_->create_job(s.name, spec_to_json(s).dump(), 0);
    queue.push(id, 0);
    return id;
  }

  // Polls until pred holds for the job; false after timeout.
  template <class Pred>
  bool wait_for(std::int64_t id, Pred pred, std::chrono::milliseconds timeout = 60s) {
    const auto end = std::chrono::steady_clock::now() + timeout;
    while (std::chrono::steady_clock::now() < end) {
      if (auto j = store_->job(id); j && pred(*j)) return true;
      std::this_thread::sleep_for(2ms);
    }
    return false;
  }

  void expect_matches(std::int64_t id, const Reference& ref) {
    const auto job = store_->job(id);
    ASSERT_TRUE(job);
    ASSERT_EQ(job->state, JobState::succeeded) << job->error.value_or("");
    expect_same_series(store_->series(id, Stage::packing), ref.packing, "packing");
    expect_same_series(store_->series(id, Stage::alignment), ref.alignment, "alignment");
    ASSERT_TRUE(job->summary_json);
    const json summary = json::parse(*job->summary_json);
    EXPECT_EQ(summary["alpha_final"].get<double>(), ref.alpha_final);
    EXPECT_EQ(summary["status"], "completed");
    EXPECT_EQ(store_->packing(id), ref.packing_blob);
  }

  fs::path dir_;
  std::unique_ptr<JobStore> store_;
  EventHub hub_;
};

TEST_F(WorkersTest, AJobEndsWithTheCoresSeriesAndSummary) {
  const Reference ref = run_directly(tiny_spec());
  JobQueue queue;
  WorkerPool pool(*store_, queue, hub_, {});
  auto events = hub_.subscribe(1);
  pool.start();
  const auto id = submit(tiny_spec(), queue);
  ASSERT_EQ(id, 1);
  ASSERT_TRUE(wait_for(id, [](const JobRecord& j) { return is_finished(j.state); }));
  pool.stop();
  expect_matches(id, ref);
  EXPECT_TRUE(store_->job(id)->has_packing);
  EXPECT_EQ(pool.busy(), 0);
  EXPECT_GT(pool.steps_total(), 0);
  bool saw_progress = false;
  for (const auto& e : events->wait(0ms)) saw_progress |= e.name == "progress";
  EXPECT_TRUE(saw_progress);
}

TEST_F(WorkersTest, AStoppedJobIsCheckpointedQueuedAndResumesToTheSameResult) {
  const Reference ref = run_directly(longer_spec());
  WorkerOptions opts;
  opts.progress_every_s = 0.01;
  std::int64_t id = 0;
  {
    JobQueue queue;
    WorkerPool pool(*store_, queue, hub_, opts);
    pool.start();
    id = submit(longer_spec(), queue);
    ASSERT_TRUE(wait_for(id, [](const JobRecord& j) { return j.progress > 0.1 || is_finished(j.state); }));
    pool.stop();
  }
  const auto stopped = store_->job(id);
  ASSERT_EQ(stopped->state, JobState::queued) << "the job finished before it could be stopped";
  EXPECT_NE(stopped->transitions.back().note.find("daemon shutdown"), std::string::npos);
  ASSERT_TRUE(store_->checkpoint(id));
  const long rows_before = store_->series_count(id, Stage::packing);
  EXPECT_GT(rows_before, 0);

  JobQueue queue;
  for (const QueuedJob& j : store_->queued_jobs()) queue.push(j.id, j.priority, j.owner);
  WorkerPool pool(*store_, queue, hub_, opts);
  pool.start();
  ASSERT_TRUE(wait_for(id, [](const JobRecord& j) { return is_finished(j.state); }));
  pool.stop();
  expect_matches(id, ref);
  EXPECT_NE(store_->job(id)->transitions[3].note.find("resumed from the checkpoint"), std::string::npos);
}

TEST_F(WorkersTest, AfterACrashRowsBeyondTheCheckpointAreReplacedNotDuplicated) {
  const Reference ref = run_directly(longer_spec());
  WorkerOptions opts;
  opts.progress_every_s = 0.01;
  std::int64_t id = 0;
  {
    JobQueue queue;
    WorkerPool pool(*store_, queue, hub_, opts);
    pool.start();
    id = submit(longer_spec(), queue);
    ASSERT_TRUE(wait_for(id, [](const JobRecord& j) { return j.progress > 0.1 || is_finished(j.state); }));
    pool.stop();
  }
  ASSERT_EQ(store_->job(id)->state, JobState::queued);
  // What kill -9 leaves: the job still marked running, and rows its run wrote after the
  // checkpoint (here: junk that must disappear).
  ASSERT_TRUE(store_->start_job(id, "started"));
  const long n = store_->series_count(id, Stage::packing);
  Sample junk;
  junk.stage = Stage::packing;
  junk.step = 123456789;
  store_->append_series(id, {{n, junk}, {n + 1, junk}});
  junk.stage = Stage::alignment;
  store_->append_series(id, {{0, junk}});

  EXPECT_EQ(store_->recover_running("recovered after an unclean shutdown", 3).requeued, std::vector<std::int64_t>{id});
  JobQueue queue;
  for (const QueuedJob& j : store_->queued_jobs()) queue.push(j.id, j.priority, j.owner);
  WorkerPool pool(*store_, queue, hub_, opts);
  pool.start();
  ASSERT_TRUE(wait_for(id, [](const JobRecord& j) { return is_finished(j.state); }));
  pool.stop();
  expect_matches(id, ref);
}

TEST_F(WorkersTest, ACheckpointThatCannotBeUsedMeansAStartOver) {
  const Reference ref = run_directly(tiny_spec());
  JobQueue queue;
  const auto id = submit(tiny_spec(), queue);
  store_->save_checkpoint(id, {"not a checkpoint", Stage::alignment, 64, 1.0, 0});
  store_->append_series(id, {{0, Sample{}}});
  WorkerPool pool(*store_, queue, hub_, {});
  pool.start();
  ASSERT_TRUE(wait_for(id, [](const JobRecord& j) { return is_finished(j.state); }));
  pool.stop();
  expect_matches(id, ref);
  EXPECT_NE(store_->job(id)->transitions[1].note.find("started over"), std::string::npos);
}

TEST_F(WorkersTest, ACancelledRunningJobStopsWithinASecond) {
  JobQueue queue;
  WorkerPool pool(*store_, queue, hub_, {});
  pool.start();
  const auto id = submit(longer_spec(), queue);
  ASSERT_TRUE(wait_for(id, [](const JobRecord& j) { return j.state == JobState::running; }));
  ASSERT_EQ(store_->cancel_if_queued(id), JobStore::CancelResult::running);
  const auto t0 = std::chrono::steady_clock::now();
  ASSERT_TRUE(pool.cancel(id));
  EXPECT_TRUE(wait_for(id, [](const JobRecord& j) { return j.state == JobState::cancelled; }, 1s));
  EXPECT_LT(std::chrono::steady_clock::now() - t0, 1s);
  const auto freed = std::chrono::steady_clock::now() + 1s;
  while (pool.busy() > 0 && std::chrono::steady_clock::now() < freed) std::this_thread::sleep_for(2ms);
  EXPECT_EQ(pool.busy(), 0);
  EXPECT_FALSE(store_->checkpoint(id));
  EXPECT_FALSE(pool.cancel(id));
}

TEST_F(WorkersTest, AFailedRunEndsFailedWithItsReasonAndThePoolRunsOn) {
  const Reference ref = run_directly(tiny_spec());
  JobQueue queue;
  WorkerPool pool(*store_, queue, hub_, {.threads = 1});
  pool.start();
  json bad = tiny_spec();
  bad["name"] = "blows up";
  bad["packing"]["dt_s"] = 1e-7;  // far above the contact time: the first impacts overlap too far
  const auto failing = submit(bad, queue);
  const auto good = submit(tiny_spec(), queue);
  ASSERT_TRUE(wait_for(good, [](const JobRecord& j) { return is_finished(j.state); }));
  pool.stop();
  const auto f = store_->job(failing);
  EXPECT_EQ(f->state, JobState::failed);
  ASSERT_TRUE(f->error);
  EXPECT_NE(f->error->find("blow-up"), std::string::npos) << *f->error;
  EXPECT_FALSE(f->summary_json);
  expect_matches(good, ref);
}

// Younger than its window, the meter divides by its age; older, by the window; amounts
// older than the window drop out.
TEST(RateMeter, AveragesOverTheWindow) {
  using Clock = std::chrono::steady_clock;
  const auto before = Clock::now();
  RateMeter young(10);
  const auto made = Clock::now();
  EXPECT_EQ(young.per_second(), 0);
  young.add(1000);
  std::this_thread::sleep_for(20ms);
  const auto t0 = Clock::now();
  const double rate = young.per_second();
  const auto t1 = Clock::now();
  auto seconds = [](auto a, auto b) { return std::chrono::duration<double>(b - a).count(); };
  EXPECT_GE(rate, 1000 / seconds(before, t1));
  EXPECT_LE(rate, 1000 / seconds(made, t0));

  RateMeter old(0.2);
  std::this_thread::sleep_for(220ms);
  old.add(1000);
  EXPECT_EQ(old.per_second(), 1000 / 0.2);
  std::this_thread::sleep_for(220ms);
  EXPECT_EQ(old.per_second(), 0) << "an amount older than the window still counts";
}

}  // namespace
}  // namespace magalign
