#include "job_store.hpp"

#include <sqlite3.h>
#include <sys/mount.h>
#include <unistd.h>

#include <cmath>
#include <cstring>
#include <fstream>
#include <filesystem>
#include <limits>
#include <memory>
#include <string>

#include <gtest/gtest.h>

namespace magalign {
namespace {

namespace fs = std::filesystem;

// A fresh folder per test, removed afterwards.
class JobStoreTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("magalign-store-" + std::to_string(getpid()) + "-" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  fs::path db() const { return dir_ / "sub" / "jobs.db"; }

  // Runs one statement on its own connection; returns the first column of the first row.
  std::string raw(const std::string& sql) const {
    sqlite3* h = nullptr;
    EXPECT_EQ(sqlite3_open(db().string().c_str(), &h), SQLITE_OK);
    sqlite3_stmt* st = nullptr;
    EXPECT_EQ(sqlite3_prepare_v2(h, sql.c_str(), -1, &st, nullptr), SQLITE_OK) << sqlite3_errmsg(h);
    std::string out;
    if (sqlite3_step(st) == SQLITE_ROW && sqlite3_column_text(st, 0))
      out = reinterpret_cast<const char*>(sqlite3_column_text(st, 0));
    sqlite3_finalize(st);
    sqlite3_close(h);
    return out;
  }

  fs::path dir_;
};

Sample sample(Stage stage, long step, double alpha) {
  Sample s;
  s.stage = stage;
  s.step = step;
  s.t_s = step * 1e-11;
  s.alpha = alpha;
  s.p2 = alpha / 3;
  s.ke_trans_J = 1e-12 * step;
  s.e_gravity_J = 2.3234225257638287e-16;
  s.rms_speed_m_s = 0.1 + step;
  return s;
}

TEST_F(JobStoreTest, MigratesAnEmptyFileAndCreatesItsFolder) {
  JobStore store(db());
  EXPECT_TRUE(fs::exists(db()));
  EXPECT_EQ(store.schema_version(), JobStore::kSchemaVersion);
  EXPECT_GE(JobStore::kSchemaVersion, 1);
  EXPECT_EQ(raw("PRAGMA journal_mode"), "wal");
  for (const char* table :
       {"jobs", "transitions", "series", "summaries", "packings", "checkpoints", "frames", "sweeps", "schema_version"})
    EXPECT_EQ(raw(std::string("SELECT name FROM sqlite_master WHERE type = 'table' AND name = '") + table + "'"), table);
  EXPECT_EQ(raw("SELECT COUNT(*) FROM schema_version"), "1");
}

TEST_F(JobStoreTest, ReopeningDoesNotMigrateAgainAndKeepsData) {
  std::int64_t id = 0;
  {
    JobStore store(db());
    id = store.create_job("kept", R"({"name":"kept"})", 3);
    store.append_series(id, {{0, sample(Stage::packing, 0, 0.5)}});
    store.save_packing(id, std::string("bed\0bytes", 9));
  }
  JobStore store(db());
  EXPECT_EQ(store.schema_version(), JobStore::kSchemaVersion);
  EXPECT_EQ(raw("SELECT COUNT(*) FROM schema_version"), "1");
  auto job = store.job(id);
  ASSERT_TRUE(job);
  EXPECT_EQ(job->name, "kept");
  EXPECT_EQ(job->priority, 3);
  EXPECT_EQ(job->state, JobState::queued);
  EXPECT_TRUE(job->has_packing);
  EXPECT_EQ(store.packing(id), std::string("bed\0bytes", 9));
  EXPECT_EQ(store.series_count(id, Stage::packing), 1);
}

TEST_F(JobStoreTest, RefusesADatabaseFromANewerVersion) {
  { JobStore store(db()); }
  raw("UPDATE schema_version SET version = 99");
  EXPECT_EQ(raw("SELECT version FROM schema_version"), "99");
  try {
    JobStore store(db());
    FAIL() << "opened a database of schema version 99";
  } catch (const StoreError& e) {
    EXPECT_NE(std::string(e.what()).find("schema version 99"), std::string::npos) << e.what();
  }
}

TEST_F(JobStoreTest, ASecondStoreOnTheSameFileIsRefusedUntilTheFirstCloses) {
  auto first = std::make_unique<JobStore>(db());
  try {
    JobStore second(db());
    FAIL() << "two stores opened one database";
  } catch (const StoreError& e) {
    EXPECT_NE(std::string(e.what()).find("in use"), std::string::npos) << e.what();
  }
  first.reset();
  EXPECT_NO_THROW(JobStore{db()});
}

// A database on a read-only file system (a tmpfs remounted read-only; root only) is
// refused naming the cause, not blamed on another process.
TEST_F(JobStoreTest, AReadOnlyFileSystemIsNamedAsSuch) {
  if (::geteuid() != 0) GTEST_SKIP() << "needs root to mount a tmpfs";
  const fs::path mnt = dir_ / "ro";
  fs::create_directories(mnt);
  if (::mount("tmpfs", mnt.c_str(), "tmpfs", 0, "size=1m") != 0) GTEST_SKIP() << "cannot mount a tmpfs here";
  { JobStore{mnt / "jobs.db"}; }
  ASSERT_EQ(::mount(nullptr, mnt.c_str(), nullptr, MS_REMOUNT | MS_RDONLY, nullptr), 0) << std::strerror(errno);
  try {
    JobStore store(mnt / "jobs.db");
    ADD_FAILURE() << "opened a database on a read-only file system";
  } catch (const StoreError& e) {
    const std::string what = e.what();
    EXPECT_EQ(what.find("another process"), std::string::npos) << what;
    EXPECT_NE(what.find("Read-only file system"), std::string::npos) << what;
  }
  ::umount2(mnt.c_str(), MNT_DETACH);
}

TEST_F(JobStoreTest, NotADatabaseIsAStoreError) {
  fs::create_directories(db().parent_path());
  { std::ofstream(db()) << "this is not sqlite, just text long enough to be read as a header........"; }
  EXPECT_THROW(JobStore{db()}, StoreError);
}

TEST_F(JobStoreTest, SeriesRoundTripsExactlyAndAppendIsIdempotent) {
  JobStore store(db());
  const auto id = store.create_job("s", "{}", 0);
  Sample odd = sample(Stage::alignment, 7, 0.1 + 0.2);  // not representable in few digits
  odd.e_dipolar_J = std::numeric_limits<double>::quiet_NaN();
  odd.coordination = -0.0;
  store.append_series(id, {{0, sample(Stage::alignment, 0, 0.5)}, {1, odd}});
  store.append_series(id, {{1, odd}});  // a repeated batch replaces, never duplicates
  EXPECT_EQ(store.series_count(id, Stage::alignment), 2);
  EXPECT_EQ(store.series_count(id, Stage::packing), 0);
  const auto rows = store.series(id, Stage::alignment);
  ASSERT_EQ(rows.size(), 2u);
  EXPECT_EQ(rows[1].step, 7);
  EXPECT_EQ(rows[1].alpha, 0.1 + 0.2);
  EXPECT_EQ(rows[1].t_s, odd.t_s);
  EXPECT_EQ(rows[1].e_gravity_J, odd.e_gravity_J);
  EXPECT_EQ(rows[1].rms_speed_m_s, odd.rms_speed_m_s);
  EXPECT_TRUE(std::isnan(rows[1].e_dipolar_J));
  EXPECT_EQ(rows[1].stage, Stage::alignment);
  const auto tail = store.series(id, Stage::alignment, 1);
  ASSERT_EQ(tail.size(), 1u);
  EXPECT_EQ(tail[0].step, 7);
}

TEST_F(JobStoreTest, ReplaceSeriesLeavesExactlyTheGivenSamples) {
  JobStore store(db());
  const auto id = store.create_job("r", "{}", 0);
  const auto other = store.create_job("other", "{}", 0);
  std::vector<SeriesRow> rows;
  for (long i = 0; i < 10; ++i) rows.push_back({i, sample(Stage::alignment, i * 10, 0.5 + i * 0.01)});
  store.append_series(id, rows);
  store.append_series(id, {{0, sample(Stage::packing, 0, 0.1)}});
  store.append_series(other, rows);
  // As after a crash: the checkpoint knew 2 packing and 4 alignment samples.
  std::vector<Sample> packing = {sample(Stage::packing, 0, 0.1), sample(Stage::packing, 5, 0.2)};
  std::vector<Sample> alignment;
  for (long i = 0; i < 4; ++i) alignment.push_back(rows[i].sample);
  store.replace_series(id, packing, alignment);
  EXPECT_EQ(store.series_count(id, Stage::packing), 2);
  EXPECT_EQ(store.series_count(id, Stage::alignment), 4);
  EXPECT_EQ(store.series(id, Stage::alignment).back().step, 30);
  EXPECT_EQ(store.series_count(other, Stage::alignment), 10);  // untouched
  store.reset_run(id);
  EXPECT_EQ(store.series_count(id, Stage::packing), 0);
  EXPECT_EQ(store.series_count(id, Stage::alignment), 0);
}

TEST_F(JobStoreTest, TransitionsAreRecordedInOrderWithTheirNotes) {
  JobStore store(db());
  std::vector<std::pair<std::int64_t, JobState>> heard;
  store.set_transition_listener([&](const JobRecord& j, const Transition& t) {
    EXPECT_EQ(j.state, t.state);
    heard.emplace_back(j.id, t.state);
  });
  const auto id = store.create_job("t", "{}", 0);
  EXPECT_TRUE(store.start_job(id, "started"));
  EXPECT_FALSE(store.start_job(id, "again"));  // only a queued job starts
  store.update_progress(id, Stage::alignment, 0.5, 0.8);
  store.requeue(id, "daemon shutdown", StoredCheckpoint{"state", Stage::alignment, 128, 1.5, 0});
  auto cp = store.checkpoint(id);
  ASSERT_TRUE(cp);
  EXPECT_EQ(cp->blob, "state");
  EXPECT_EQ(cp->step, 128);
  EXPECT_EQ(cp->stage, Stage::alignment);
  EXPECT_DOUBLE_EQ(cp->wall_s, 1.5);
  EXPECT_TRUE(store.start_job(id, "resumed"));
  store.finish_succeeded(id, R"({"alpha_final": 0.97, "t90_s": null, "wall_time_s": 2.5})");
  EXPECT_FALSE(store.checkpoint(id)) << "a finished job keeps no checkpoint";

  const auto job = store.job(id);
  ASSERT_TRUE(job);
  EXPECT_EQ(job->state, JobState::succeeded);
  EXPECT_EQ(job->stage, Stage::done);
  EXPECT_EQ(job->progress, 1.0);
  EXPECT_EQ(job->alpha, 0.97);
  ASSERT_TRUE(job->summary_json);
  ASSERT_TRUE(job->started_ms && job->finished_ms);
  EXPECT_LE(job->created_ms, *job->started_ms);
  EXPECT_LE(*job->started_ms, *job->finished_ms);
  std::vector<std::pair<JobState, std::string>> seen;
  for (const auto& t : job->transitions) seen.emplace_back(t.state, t.note);
  const std::vector<std::pair<JobState, std::string>> expected = {{JobState::queued, "submitted"},
                                                                  {JobState::running, "started"},
                                                                  {JobState::queued, "daemon shutdown"},
                                                                  {JobState::running, "resumed"},
                                                                  {JobState::succeeded, "completed"}};
  EXPECT_EQ(seen, expected);
  for (std::size_t i = 1; i < job->transitions.size(); ++i)
    EXPECT_LE(job->transitions[i - 1].at_ms, job->transitions[i].at_ms);
  ASSERT_EQ(heard.size(), expected.size());
  for (std::size_t i = 0; i < heard.size(); ++i) EXPECT_EQ(heard[i].second, expected[i].first);
}

TEST_F(JobStoreTest, FailedJobsKeepTheirReason) {
  JobStore store(db());
  const auto id = store.create_job("f", "{}", 0);
  store.start_job(id, "started");
  store.save_checkpoint(id, {"x", Stage::packing, 64, 0.1, 0});
  store.finish_failed(id, "numerical blow-up (packing step 1)");
  const auto job = store.job(id);
  EXPECT_EQ(job->state, JobState::failed);
  EXPECT_EQ(job->error, "numerical blow-up (packing step 1)");
  EXPECT_FALSE(job->summary_json);
  EXPECT_FALSE(store.checkpoint(id));
}

// The summary's figures fill the table's columns: a run read back from its folder is
// stored as the run itself stores it.
TEST_F(JobStoreTest, SummaryColumnsComeFromTheSummary) {
  JobStore store(db());
  const auto id = store.create_job("s", "{}", 0);
  store.start_job(id, "started");
  store.finish_succeeded(id, R"({"alpha_final": 0.5, "t90_s": 1e-4, "wall_time_s": 3, "particle_steps_per_s": 7})");
  EXPECT_EQ(store.job(id)->alpha, 0.5);
  EXPECT_THROW(store.finish_succeeded(store.create_job("t", "{}", 0), "[1]"), StoreError);
}

TEST_F(JobStoreTest, ResourcesAndSlurmJobsAreKept) {
  const SlurmJobRecord rec{0, 4242, 2, true};
  std::int64_t id = 0;
  {
    JobStore store(db());
    id = store.create_job("r", "{}", 0, 0, std::nullopt, 0, JobResources{30, 4});
    store.create_job("plain", "{}", 0);
    SlurmJobRecord r = rec;
    r.job = id;
    store.save_slurm_job(r);
  }
  JobStore store(db());
  EXPECT_EQ(store.job(id)->resources, (JobResources{30, 4}));
  EXPECT_EQ(store.job(id + 1)->resources, JobResources{});
  ASSERT_EQ(store.slurm_jobs().size(), 1u);
  EXPECT_EQ(store.slurm_jobs()[0], (SlurmJobRecord{id, 4242, 2, true}));
  store.forget_slurm_job(id);
  EXPECT_TRUE(store.slurm_jobs().empty());
}

TEST_F(JobStoreTest, CancelDeleteAndRecovery) {
  JobStore store(db());
  const auto queued = store.create_job("q", "{}", 0);
  const auto running = store.create_job("r", "{}", 0);
  const auto done = store.create_job("d", "{}", 0);
  store.start_job(running, "started");
  store.start_job(done, "started");
  store.finish_succeeded(done, "{}");

  EXPECT_EQ(store.cancel_if_queued(queued), JobStore::CancelResult::cancelled);
  EXPECT_EQ(store.cancel_if_queued(queued), JobStore::CancelResult::already_cancelled);
  EXPECT_EQ(store.cancel_if_queued(running), JobStore::CancelResult::running);
  EXPECT_EQ(store.cancel_if_queued(done), JobStore::CancelResult::finished);
  EXPECT_EQ(store.cancel_if_queued(999), JobStore::CancelResult::not_found);
  EXPECT_FALSE(store.start_job(queued, "started")) << "a cancelled job never starts";

  EXPECT_EQ(store.delete_job(running), JobStore::DeleteResult::not_finished);
  EXPECT_EQ(store.delete_job(999), JobStore::DeleteResult::not_found);
  store.append_series(done, {{0, sample(Stage::alignment, 0, 0.5)}});
  store.save_packing(done, "bed");
  EXPECT_EQ(store.delete_job(done), JobStore::DeleteResult::deleted);
  EXPECT_FALSE(store.job(done));
  EXPECT_EQ(raw("SELECT COUNT(*) FROM series WHERE job_id = " + std::to_string(done)), "0");
  EXPECT_EQ(raw("SELECT COUNT(*) FROM packings WHERE job_id = " + std::to_string(done)), "0");
  EXPECT_EQ(raw("SELECT COUNT(*) FROM transitions WHERE job_id = " + std::to_string(done)), "0");

  // A crash left `running` behind: the next open puts it back in the queue.
  const auto recovered = store.recover_running("recovered after an unclean shutdown", 3);
  EXPECT_EQ(recovered.requeued, std::vector<std::int64_t>{running});
  EXPECT_EQ(store.job(running)->state, JobState::queued);
  EXPECT_EQ(store.job(running)->transitions.back().note, "recovered after an unclean shutdown");
  EXPECT_TRUE(store.recover_running("again", 3).requeued.empty());
}

TEST_F(JobStoreTest, ListsNewestFirstWithFilterPagingAndCounts) {
  JobStore store(db());
  std::vector<std::int64_t> ids;
  for (int i = 0; i < 5; ++i) ids.push_back(store.create_job("j" + std::to_string(i), "{}", i % 2 ? 5 : 0));
  store.start_job(ids[1], "started");
  auto all = store.list_jobs(std::nullopt, 3, 0);
  EXPECT_EQ(all.total, 5);
  ASSERT_EQ(all.jobs.size(), 3u);
  EXPECT_EQ(all.jobs[0].id, ids[4]);
  EXPECT_EQ(all.jobs[2].id, ids[2]);
  auto page2 = store.list_jobs(std::nullopt, 3, 3);
  ASSERT_EQ(page2.jobs.size(), 2u);
  EXPECT_EQ(page2.jobs[1].id, ids[0]);
  auto queued = store.list_jobs(JobState::queued, 50, 0);
  EXPECT_EQ(queued.total, 4);
  auto counts = store.count_by_state();
  EXPECT_EQ(counts[JobState::queued], 4);
  EXPECT_EQ(counts[JobState::running], 1);
  EXPECT_EQ(counts[JobState::failed], 0);
  // Queue order: priority 5 first (ids[3]), then the rest oldest first.
  const auto order = store.queued_jobs();
  ASSERT_EQ(order.size(), 4u);
  EXPECT_EQ(order[0].id, ids[3]);
  EXPECT_EQ(order[0].priority, 5);
  EXPECT_EQ(order[1].id, ids[0]);
  EXPECT_EQ(order[3].id, ids[4]);
}

TEST_F(JobStoreTest, RefusesNewJobsWhenTheQueueIsFull) {
  JobStore store(db());
  store.create_job("a", "{}", 0, 2);
  const auto b = store.create_job("b", "{}", 0, 2);
  try {
    store.create_job("c", "{}", 0, 2);
    FAIL() << "a third queued job was accepted";
  } catch (const QueueFull& e) {
    EXPECT_EQ(e.limit, 2u);
    EXPECT_NE(std::string(e.what()).find("max_queued_jobs = 2"), std::string::npos);
  }
  store.start_job(b, "started");  // one fewer waiting
  EXPECT_NO_THROW(store.create_job("c", "{}", 0, 2));
}

TEST_F(JobStoreTest, PackingMovesTheStageOnAndCheckpointsAreReplaced) {
  JobStore store(db());
  const auto id = store.create_job("p", "{}", 0);
  EXPECT_FALSE(store.job(id)->has_packing);
  EXPECT_FALSE(store.packing(id));
  store.save_packing(id, "bed");
  EXPECT_TRUE(store.job(id)->has_packing);
  EXPECT_EQ(store.job(id)->stage, Stage::alignment);
  store.save_checkpoint(id, {"one", Stage::packing, 64, 1, 0});
  store.save_checkpoint(id, {"two", Stage::alignment, 128, 2, 0});
  EXPECT_EQ(store.checkpoint(id)->blob, "two");
  EXPECT_EQ(raw("SELECT COUNT(*) FROM checkpoints"), "1");
}

TEST_F(JobStoreTest, FramesAreKeptOncePerStepWithTheirPicturesAndGoWithTheRun) {
  JobStore store(db());
  const auto id = store.create_job("f", "{}", 0);
  const auto other = store.create_job("g", "{}", 0);
  store.save_frame(id, {100, 2e-9, 0.75, true}, "frame at 100");
  store.save_frame(id, {0, 0, 0.5, true}, "frame at 0");  // has_png is not taken from here
  store.save_frame(other, {0, 0, 0.1, false}, "other");
  auto frames = store.frames(id);
  ASSERT_EQ(frames.size(), 2u);
  EXPECT_EQ(frames[0].step, 0);
  EXPECT_EQ(frames[1].step, 100);
  EXPECT_EQ(frames[1].t_s, 2e-9);
  EXPECT_EQ(frames[1].alpha, 0.75);
  EXPECT_FALSE(frames[0].has_png);
  EXPECT_EQ(store.frame_blob(id, 100), "frame at 100");
  EXPECT_FALSE(store.frame_blob(id, 50));
  EXPECT_FALSE(store.frame_png(id, 100));

  store.save_frame_png(id, 100, "png of 100");
  EXPECT_EQ(store.frame_png(id, 100), "png of 100");
  EXPECT_TRUE(store.frames(id)[1].has_png);
  // A resumed run emits the frame again: the stored one stays, with its picture.
  store.save_frame(id, {100, 2e-9, 0.75, false}, "frame at 100");
  EXPECT_EQ(store.frame_png(id, 100), "png of 100");
  EXPECT_EQ(store.frames(id).size(), 2u);
  EXPECT_EQ(store.frames_without_png(), (std::vector<std::pair<std::int64_t, long>>{{id, 0}, {other, 0}}));
  store.save_frame_png(id, 7, "no such frame");  // nothing happens
  EXPECT_EQ(raw("SELECT COUNT(*) FROM frames"), "3");

  store.reset_run(id);  // a fresh start drops them
  EXPECT_TRUE(store.frames(id).empty());
  store.start_job(other, "started");
  store.finish_cancelled(other, "cancelled");
  ASSERT_EQ(store.delete_job(other), JobStore::DeleteResult::deleted);
  EXPECT_EQ(raw("SELECT COUNT(*) FROM frames"), "0");
}

TEST_F(JobStoreTest, ASweepsFollowersWaitForTheirPackingOrAreReleasedWhenItWillNotCome) {
  JobStore store(db());
  NewSweep n{"s", R"({"axes":[]})", 2, 5, {}};
  n.jobs = {{"a", "{}", "[1]", std::nullopt}, {"b", "{}", "[2]", std::nullopt}, {"c", "{}", "[3]", 0u}, {"d", "{}", "[4]", 1u}};
  const CreatedSweep c = store.create_sweep(n);
  ASSERT_EQ(c.job_ids.size(), 4u);
  const auto a = c.job_ids[0], b = c.job_ids[1], cc = c.job_ids[2], d = c.job_ids[3];
  EXPECT_EQ(store.job(cc)->packing_from, a);
  EXPECT_EQ(store.job(cc)->sweep_id, c.id);
  EXPECT_EQ(store.job(cc)->priority, 5);
  // Only the two that pack their own bed are ready.
  EXPECT_EQ(store.queued_jobs(), (std::vector<QueuedJob>{{a, 5, ""}, {b, 5, ""}}));
  EXPECT_THROW(store.create_sweep(n, 7), QueueFull) << "4 queued + 4 new > 7";
  EXPECT_EQ(store.list_sweeps(10, 0).size(), 1u) << "all or nothing";

  store.start_job(a, "started");
  store.save_packing(a, "bed a");
  EXPECT_EQ(store.followers_ready(a), (std::vector<QueuedJob>{{cc, 5, ""}}));
  EXPECT_EQ(store.release_followers(a).size(), 0u) << "a has its packing: c starts from it";
  EXPECT_EQ(store.queued_jobs().size(), 2u);  // b and c

  store.start_job(b, "started");
  EXPECT_EQ(store.release_followers(b).size(), 0u) << "b is still running";
  store.finish_failed(b, "blew up in stage 1");
  EXPECT_EQ(store.release_followers(std::nullopt), (std::vector<QueuedJob>{{d, 5, ""}}));
  EXPECT_FALSE(store.job(d)->packing_from) << "d packs its own bed now";

  const auto sweep = store.sweep(c.id);
  ASSERT_TRUE(sweep);
  EXPECT_EQ(sweep->name, "s");
  EXPECT_EQ(sweep->packings_planned, 2u);
  ASSERT_EQ(sweep->jobs.size(), 4u);
  EXPECT_EQ(sweep->jobs[0].values_json, "[1]");
  EXPECT_TRUE(sweep->jobs[0].has_packing);
  EXPECT_EQ(sweep->jobs[1].state, JobState::failed);
  EXPECT_FALSE(store.sweep(c.id + 1));
  EXPECT_FALSE(sweep->owner);
}

TEST_F(JobStoreTest, ASweepAndItsJobsRecordTheOwnerAndCountAgainstItsQuota) {
  JobStore store(db());
  NewSweep n{"s", R"({"axes":[]})", 1, 0, {}};
  n.jobs = {{"a", "{}", "[1]", std::nullopt}, {"b", "{}", "[2]", 0u}};
  const CreatedSweep c = store.create_sweep(n, 0, std::string("alice"), 3);
  EXPECT_EQ(store.sweep(c.id)->owner, "alice");
  EXPECT_EQ(store.job(c.job_ids[1])->owner, "alice");
  EXPECT_EQ(store.followers_ready(c.job_ids[0]), (std::vector<QueuedJob>{{c.job_ids[1], 0, "alice"}}));
  EXPECT_EQ(store.list_sweeps(10, 0, std::string("bob")).size(), 0u);
  EXPECT_EQ(store.list_sweeps(10, 0, std::string("alice")).size(), 1u);
  try {
    store.create_sweep(n, 0, std::string("alice"), 3);
    FAIL() << "2 + 2 jobs over a quota of 3 were accepted";
  } catch (const QueueFull& e) {
    EXPECT_EQ(e.name, "max_jobs");
  }
  EXPECT_EQ(store.list_sweeps(10, 0).size(), 1u) << "all or nothing";
}

TEST_F(JobStoreTest, UsersTokensAndRevoke) {
  JobStore store(db());
  UserRecord alice;
  alice.name = "alice";
  alice.quota.max_jobs = 3;
  const NewToken t1 = make_token();
  store.add_user(alice, t1.stored);
  EXPECT_THROW(store.add_user(alice, make_token().stored), StoreError) << "names are unique";
  const auto found = store.user_by_token(t1.stored.id);
  ASSERT_TRUE(found);
  EXPECT_EQ(found->first.name, "alice");
  EXPECT_FALSE(found->first.admin);
  EXPECT_EQ(found->first.quota.max_jobs, 3);
  EXPECT_FALSE(found->first.quota.max_particles);
  EXPECT_TRUE(token_matches(found->second, parse_token(t1.text)->secret));
  EXPECT_EQ(raw("SELECT COUNT(*) FROM users WHERE token_hash LIKE '%" + parse_token(t1.text)->secret + "%'"), "0")
      << "only the salted hash is stored";

  alice.admin = true;
  alice.quota.max_jobs.reset();
  alice.quota.max_simulated_us = 50;
  EXPECT_TRUE(store.update_user(alice));
  EXPECT_TRUE(store.user("alice")->admin);
  EXPECT_FALSE(store.user("alice")->quota.max_jobs);
  EXPECT_EQ(store.user("alice")->quota.max_simulated_us, 50);

  EXPECT_TRUE(store.revoke_user("alice"));
  EXPECT_FALSE(store.user_by_token(t1.stored.id)) << "a revoked token finds nobody";
  EXPECT_TRUE(store.user("alice")->revoked_ms);
  const NewToken t2 = make_token();
  EXPECT_TRUE(store.set_token("alice", t2.stored));
  EXPECT_TRUE(store.user_by_token(t2.stored.id));
  EXPECT_FALSE(store.user("alice")->revoked_ms);
  EXPECT_FALSE(store.revoke_user("nobody"));
  EXPECT_FALSE(store.set_token("nobody", t2.stored));
  ASSERT_EQ(store.users().size(), 1u);
}

TEST_F(JobStoreTest, JobsRecordTheirOwnerAndListsFilterByIt) {
  JobStore store(db());
  const auto legacy = store.create_job("legacy", "{}", 0);
  const auto a = store.create_job("a", "{}", 0, 0, std::string("alice"));
  store.create_job("b", "{}", 0, 0, std::string("bob"));
  EXPECT_FALSE(store.job(legacy)->owner);
  EXPECT_EQ(store.job(a)->owner, "alice");
  const auto mine = store.list_jobs(std::nullopt, 50, 0, std::string("alice"));
  ASSERT_EQ(mine.total, 1);
  EXPECT_EQ(mine.jobs.at(0).id, a);
  EXPECT_EQ(store.list_jobs(JobState::queued, 50, 0).total, 3);
  EXPECT_EQ(store.list_jobs(JobState::running, 50, 0, std::string("alice")).total, 0);
  const auto queued = store.queued_jobs();
  ASSERT_EQ(queued.size(), 3u);
  EXPECT_EQ(queued[0].owner, "");
  EXPECT_EQ(queued[1].owner, "alice");
}

TEST_F(JobStoreTest, AnOwnersQueuedAndRunningJobsAreCappedByItsQuota) {
  JobStore store(db());
  const auto first = store.create_job("1", "{}", 0, 0, std::string("alice"), 2);
  store.create_job("2", "{}", 0, 0, std::string("alice"), 2);
  store.start_job(first, "started");  // running counts too
  try {
    store.create_job("3", "{}", 0, 0, std::string("alice"), 2);
    FAIL() << "a third job was accepted";
  } catch (const QueueFull& e) {
    EXPECT_EQ(e.name, "max_jobs");
    EXPECT_EQ(e.limit, 2u);
  }
  EXPECT_NO_THROW(store.create_job("b", "{}", 0, 0, std::string("bob"), 2)) << "the quota is per user";
  store.finish_failed(first, "x");
  EXPECT_NO_THROW(store.create_job("3", "{}", 0, 0, std::string("alice"), 2)) << "a finished job frees a place";
}

TEST_F(JobStoreTest, ASharedStoreOpensTheFileOfARunningDaemonAndBacksItUp) {
  JobStore daemon(db());
  const auto id = daemon.create_job("kept", R"({"name":"kept"})", 0);
  {
    JobStore admin(db(), JobStore::Open::shared);
    UserRecord u;
    u.name = "carol";
    admin.add_user(u, make_token().stored);
    admin.backup_to(dir_ / "copy.db");
  }
  EXPECT_TRUE(daemon.user("carol")) << "the daemon sees a user added from outside at once";
  EXPECT_THROW(JobStore{db()}, StoreError) << "a second exclusive store is still refused";
  daemon.create_job("after", "{}", 0);
  JobStore copy(dir_ / "copy.db");
  EXPECT_EQ(copy.job(id)->name, "kept");
  EXPECT_EQ(copy.list_jobs(std::nullopt, 50, 0).total, 1) << "the copy is the database when it was taken";
  EXPECT_TRUE(copy.user("carol"));
  EXPECT_FALSE(fs::exists(dir_ / "copy.db.tmp"));
}

TEST(JobStateNames, RoundTrip) {
  for (JobState s : kAllJobStates) EXPECT_EQ(parse_job_state(job_state_name(s)), s);
  EXPECT_FALSE(parse_job_state("done"));
  EXPECT_TRUE(is_finished(JobState::cancelled));
  EXPECT_FALSE(is_finished(JobState::queued));
}

}  // namespace
}  // namespace magalign
