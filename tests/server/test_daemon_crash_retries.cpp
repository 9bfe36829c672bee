// A job running every time the daemon dies (a job that brings magalignd down looks the same
// from the store) is queued again max_crash_retries times, then failed with the reason; a
// job queued behind it is untouched and runs once it is out of the way.
#include "daemon_harness.hpp"

namespace e2e {
namespace {

class DaemonCrashRetries : public DaemonTest {};

TEST_F(DaemonCrashRetries, AJobRunningAtEveryKillFailsAfterItsRetries) {
  DaemonOptions o = workers(1);
  o.extra_args = {"--max-crash-retries", "2"};
  Daemon& d = start_daemon(o);
  const std::int64_t id = d.submit(long_spec("crasher", 2000));
  const std::int64_t behind = d.submit(small_spec("behind"));
  // Killed while it runs at the first start and at the two retries.
  for (int kill = 1; kill <= 3; ++kill) {
    d.wait_state(id, "running", 60s);
    d.kill9();
    d.start();
  }
  const json j = d.wait_state(id, "failed", 30s);
  const std::string error = j.value("error", "");
  EXPECT_NE(error.find("3 times"), std::string::npos) << error;
  EXPECT_NE(error.find("max_crash_retries = 2"), std::string::npos) << error;
  std::vector<std::string> states;
  for (const auto& t : j["transitions"]) states.push_back(t.value("state", ""));
  EXPECT_EQ(states, (std::vector<std::string>{"queued", "running", "queued", "running", "queued", "running", "failed"}))
      << j["transitions"].dump();
  EXPECT_NE(d.stderr_log().find("job " + std::to_string(id) + " was running when the daemon died, more than"),
            std::string::npos)
      << d.stderr_log();
  const json b = d.wait_finished(behind, 60s);
  EXPECT_EQ(b.value("state", ""), "succeeded") << b.dump().substr(0, 800);
}

}  // namespace
}  // namespace e2e
