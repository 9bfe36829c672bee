// A job that was running each time the daemon died is not retried for ever: after
// max_crash_retries unclean restarts it fails with the reason (docs/deploy.md).
#include "job_store.hpp"

#include <unistd.h>

#include <filesystem>

#include <gtest/gtest.h>

namespace magalign {
namespace {

namespace fs = std::filesystem;

TEST(CrashRetries, AJobRunningAtEveryCrashFailsAfterItsRetries) {
  const fs::path dir = fs::temp_directory_path() / ("magalign-crash-retries-" + std::to_string(getpid()));
  fs::remove_all(dir);
  {
    JobStore store(dir / "jobs.db");
    const std::int64_t crasher = store.create_job("crasher", "{}", 0);
    const std::int64_t other = store.create_job("other", "{}", 0);
    const int retries = 2;
    for (int crash = 1; crash <= retries; ++crash) {
      ASSERT_TRUE(store.start_job(crasher, "started"));
      const JobStore::Recovery r = store.recover_running("recovered after an unclean shutdown", retries);
      EXPECT_EQ(r.requeued, std::vector<std::int64_t>{crasher}) << "crash " << crash;
      EXPECT_TRUE(r.failed.empty());
      EXPECT_EQ(store.job(crasher)->state, JobState::queued);
    }
    // The third crash with it running: no more retries.
    ASSERT_TRUE(store.start_job(crasher, "started"));
    ASSERT_TRUE(store.start_job(other, "started"));
    const JobStore::Recovery r = store.recover_running("recovered after an unclean shutdown", retries);
    EXPECT_EQ(r.requeued, std::vector<std::int64_t>{other});
    EXPECT_EQ(r.failed, std::vector<std::int64_t>{crasher});
    const JobRecord j = *store.job(crasher);
    EXPECT_EQ(j.state, JobState::failed);
    ASSERT_TRUE(j.error);
    EXPECT_NE(j.error->find("3 times"), std::string::npos) << *j.error;
    EXPECT_NE(j.error->find("max_crash_retries = 2"), std::string::npos) << *j.error;
    EXPECT_EQ(store.job(other)->state, JobState::queued);
  }
  fs::remove_all(dir);
}

}  // namespace
}  // namespace magalign
