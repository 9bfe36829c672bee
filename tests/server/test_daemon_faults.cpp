// magalignd end to end when its storage fails under a running job: the database locked by
// another process for longer than the daemon waits, and a full disk (a small tmpfs; root
// only). A failed write must leave the job in a state that ends: queued again from its
// checkpoint, or cancelled when asked, or failed with the reason; never "running" with no
// worker (issue 15, finding 5).
#include <sqlite3.h>
#include <sys/mount.h>

#include <map>
#include <random>

#include "daemon_harness.hpp"

namespace e2e {
namespace {

std::vector<std::string> notes_of(const json& job) {
  std::vector<std::string> out;
  for (const auto& t : job["transitions"]) out.push_back(t.value("state", "") + ": " + t.value("note", ""));
  return out;
}

bool any_note(const json& job, const std::string& part) {
  for (const auto& n : notes_of(job))
    if (n.find(part) != std::string::npos) return true;
  return false;
}

// Another process takes the database's write lock for 8 s while a job writes its series
// (the daemon waits 5 s for a lock): the job goes back to the queue and then succeeds,
// where it used to fail for good.
TEST(DaemonFaults, DatabaseLockedByAnotherProcess) {
  Daemon d(workers(1, 0.3));
  d.start();
  const auto id = d.submit(long_spec("locked", 12));
  d.wait_job(id, [](const json& j) { return j.value("progress", 0.0) > 0.05; }, "under way", 60s);
  sqlite3* db = nullptr;
  ASSERT_EQ(sqlite3_open(d.db_path().c_str(), &db), SQLITE_OK);
  sqlite3_busy_timeout(db, 10000);
  ASSERT_EQ(sqlite3_exec(db, "BEGIN IMMEDIATE", nullptr, nullptr, nullptr), SQLITE_OK) << sqlite3_errmsg(db);
  std::this_thread::sleep_for(8s);
  EXPECT_EQ(d.job(id).value("state", ""), "running") << "a job that cannot write is still running (or queued)";
  sqlite3_exec(db, "COMMIT", nullptr, nullptr, nullptr);
  sqlite3_close(db);
  const json done = d.wait_finished(id, 120s);
  EXPECT_EQ(done.value("state", ""), "succeeded") << done.dump().substr(0, 1500);
  EXPECT_TRUE(any_note(done, "queued again after a failed write")) << done["transitions"].dump();
  EXPECT_NE(d.stderr_log().find("database is locked"), std::string::npos);
}

// A database on a 6 MiB tmpfs, filled while a job runs.
class FullDisk : public ::testing::Test {
 protected:
  void SetUp() override {
    if (::geteuid() != 0) GTEST_SKIP() << "needs root to mount a tmpfs (the CI machine runs the suite as root)";
    fs::create_directories(mount_);
    if (::mount("tmpfs", mount_.c_str(), "tmpfs", 0, "size=6m") != 0)
      GTEST_SKIP() << "cannot mount a tmpfs here: " << std::strerror(errno);
    mounted_ = true;
    d_.options().extra_args = {"--db", (mount_ / "t.db").string()};
    d_.start();
  }
  void TearDown() override {
    if (d_.running()) d_.kill9();
    if (mounted_) ::umount2(mount_.c_str(), MNT_DETACH);
  }
  // Fills the file system to the last byte.
  void fill() {
    std::ofstream out(mount_ / "filler", std::ios::binary);
    const std::string block(4096, 'x');
    while (out.write(block.data(), block.size())) {
    }
    out.close();
    std::ofstream small(mount_ / "filler2", std::ios::binary);
    while (small.put('x')) {
    }
  }
  void free_space() {
    std::error_code ec;
    fs::remove(mount_ / "filler", ec);
    fs::remove(mount_ / "filler2", ec);
  }
  TempDir dir_;
  fs::path mount_ = dir_.path() / "fs";
  bool mounted_ = false;
  Daemon d_{workers(1, 0.3)};
};

// The disk fills under a running job: it does not stay running without a worker; once
// space is back it runs again from its checkpoint and succeeds.
TEST_F(FullDisk, TheJobResumesWhenSpaceReturns) {
  const auto id = d_.submit(long_spec("full", 12));
  d_.wait_job(id, [](const json& j) { return j.value("progress", 0.0) > 0.05; }, "under way", 60s);
  fill();
  // Its writes fail now; give it time to notice.
  EXPECT_TRUE(poll_until([&] { return d_.stderr_log().find("cannot write to the database") != std::string::npos; }, 20s))
      << d_.stderr_log();
  free_space();
  const json done = d_.wait_finished(id, 120s);
  EXPECT_EQ(done.value("state", ""), "succeeded") << done.dump().substr(0, 1500);
  EXPECT_TRUE(any_note(done, "queued again after a failed write")) << done["transitions"].dump();
}

// Cancel and delete work on a job whose writes fail: cancel is taken at once (202), the job
// ends cancelled as soon as that can be written, and can then be deleted.
TEST_F(FullDisk, CancelAndDeleteWork) {
  const auto id = d_.submit(long_spec("full", 12));
  d_.wait_job(id, [](const json& j) { return j.value("progress", 0.0) > 0.05; }, "under way", 60s);
  fill();
  EXPECT_TRUE(poll_until([&] { return d_.stderr_log().find("cannot write to the database") != std::string::npos; }, 20s));
  const Reply c = d_.post_empty("/jobs/" + std::to_string(id) + "/cancel");
  EXPECT_TRUE(c.status == 202 || c.status == 200) << describe(c);
  free_space();
  const json done = d_.wait_finished(id, 60s);
  EXPECT_EQ(done.value("state", ""), "cancelled") << done.dump().substr(0, 1500);
  EXPECT_EQ(d_.del("/jobs/" + std::to_string(id)).status, 200);
  EXPECT_EQ(d_.get("/jobs/" + std::to_string(id)).status, 404);
}

// What a finished job answers, byte for byte: its summary and its series as CSV.
std::string result_bytes(const Daemon& d, std::int64_t id) {
  const std::string base = "/jobs/" + std::to_string(id);
  const Reply summary = d.get(base + "/summary"), series = d.get(base + "/series?format=csv");
  if (summary.status != 200 || series.status != 200) return "";
  return summary.body + "\n----\n" + series.body;
}

// kill -9 at random moments while short jobs are submitted and run (16 jobs and 3 kills
// here, a fixed seed; MAGALIGN_FAULT_JOBS=50 gives 50 jobs and 8 kills: scripts/fault-bench.sh):
// afterwards every job that was
// acknowledged (201) is there and finished (succeeded; a job that failed would have to
// fail the same again), and every result read once the job had succeeded reads back the
// same, byte for byte, after the last kill.
TEST(DaemonFaults, KilledAtRandomMomentsLosesNoAcknowledgedJob) {
  const int jobs = std::getenv("MAGALIGN_FAULT_JOBS") ? std::atoi(std::getenv("MAGALIGN_FAULT_JOBS")) : 16;
  const int max_kills = std::max(1, jobs * 8 / 50);
  Daemon d(workers(2, 0.2));
  d.start();
  std::mt19937 rng(15);
  std::uniform_int_distribution<int> pause_ms(0, 600);
  std::vector<std::int64_t> acknowledged;
  std::map<std::int64_t, std::string> read_when_finished;  // "" for a job that failed
  auto read_finished = [&] {
    for (const std::int64_t id : acknowledged) {
      if (read_when_finished.count(id)) continue;
      const Reply r = d.get("/jobs/" + std::to_string(id));
      const std::string state = r.status == 200 ? r.j.value("state", "") : "";
      if (state == "failed") read_when_finished[id] = "";
      if (state == "succeeded") {
        const std::string bytes = result_bytes(d, id);
        if (!bytes.empty()) read_when_finished[id] = bytes;
      }
    }
  };
  int kills = 0;
  for (int i = 0; i < jobs; ++i) {
    const Reply r = d.post_json("/jobs", small_spec("k" + std::to_string(i), 0.05, 100 + i));
    ASSERT_EQ(r.status, 201) << describe(r);
    acknowledged.push_back(r.j.value("id", std::int64_t{0}));
    if (i % 6 == 5 && kills < max_kills) {
      std::this_thread::sleep_for(std::chrono::milliseconds(pause_ms(rng)));
      read_finished();
      d.kill9();
      ++kills;
      d.start();
    }
  }
  ASSERT_EQ(kills, max_kills);
  ASSERT_TRUE(poll_until(
      [&] {
        read_finished();
        return read_when_finished.size() == acknowledged.size();
      },
      120s, 200ms))
      << read_when_finished.size() << " of " << acknowledged.size() << " acknowledged jobs finished";
  d.kill9();
  d.start();
  const Reply list = d.get("/jobs?limit=1000");
  EXPECT_EQ(list.j.value("total", -1), static_cast<int>(acknowledged.size()));
  int succeeded = 0;
  for (const auto& [id, bytes] : read_when_finished) {
    EXPECT_EQ(d.job(id).value("state", ""), bytes.empty() ? "failed" : "succeeded") << "job " << id;
    if (bytes.empty()) continue;
    ++succeeded;
    const std::string again = result_bytes(d, id);
    EXPECT_EQ(again, bytes) << "job " << id << " reads back differently: " << first_difference(bytes, again);
  }
  EXPECT_EQ(succeeded, jobs);
}

}  // namespace
}  // namespace e2e
