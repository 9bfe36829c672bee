// magalignd end to end: a crash (kill -9) or a shutdown (SIGTERM) in the middle of a job,
// then a restart on the same database. The job finishes with the series and summary of an
// uninterrupted run (docs/api.md, "Signals" and "Crash"), and every job is still listed.
#include <algorithm>
#include <map>
#include <set>
#include <thread>

#include "daemon_harness.hpp"

namespace e2e {
namespace {

std::string id_path(std::int64_t id, const std::string& rest = "") { return "/jobs/" + std::to_string(id) + rest; }

// About 4 s of wall time here, nearly all in stage 2: room to interrupt it after a second
// also on a machine twice as fast.
json resume_spec() { return long_spec("resume", 6.0); }

// About 4 s of wall time here, most of it in stage 1 (a long settle after the lid stops).
json long_packing_spec() {
  json s = small_spec("resume-packing", 0.2);
  s["packing"]["settle_max_us"] = 1000;
  return s;
}

// Waits until the job has been running in stage for at least seconds (so periodic
// checkpoints of that stage exist, when they are due that often); fails when it ends or
// leaves the stage first.
json wait_deep_in(const Daemon& d, std::int64_t id, const std::string& stage, double seconds) {
  std::optional<Clock::time_point> since;
  return d.wait_job(
      id,
      [&](const json& j) {
        const std::string s = j.value("state", "");
        if (s != "queued" && s != "running")
          throw std::runtime_error("the job ended (" + s + ") before it could be interrupted; make it longer");
        if (s == "running" && j.value("stage", "") == stage && !since) since = Clock::now();
        if (since && j.value("stage", "") != stage)
          throw std::runtime_error("the job left stage " + stage + " before it could be interrupted; make it longer");
        return since && seconds_since(*since) >= seconds;
      },
      "running deep in stage " + stage, 60s);
}
json wait_deep_in_alignment(const Daemon& d, std::int64_t id, double seconds) {
  return wait_deep_in(d, id, "alignment", seconds);
}

std::map<std::string, std::string> csv_series(const Daemon& d, std::int64_t id) {
  std::map<std::string, std::string> out;
  for (const std::string stage : {"packing", "alignment"}) {
    const Reply r = d.get(id_path(id, "/series?format=csv&stage=" + stage));
    EXPECT_EQ(r.status, 200) << describe(r);
    out[stage] = r.body;
  }
  return out;
}

// Polls a resumed job to its end, remembering the stages it reported while running.
json follow_to_end(const Daemon& d, std::int64_t id, std::set<std::string>& running_stages) {
  return d.wait_job(
      id,
      [&](const json& j) {
        const std::string s = j.value("state", "");
        if (s == "running") running_stages.insert(j.value("stage", ""));
        return s == "succeeded" || s == "failed" || s == "cancelled";
      },
      "finished", 120s);
}

// The interrupted job against the reference job of an uninterrupted daemon.
void expect_same_run(const Daemon& d, std::int64_t id, const Daemon& ref, std::int64_t ref_id) {
  const json a = d.job(id), b = ref.job(ref_id);
  ASSERT_EQ(a.value("state", ""), "succeeded") << a.dump().substr(0, 1000);
  ASSERT_EQ(b.value("state", ""), "succeeded") << b.dump().substr(0, 1000);
  const auto sa = csv_series(d, id), sb = csv_series(ref, ref_id);
  for (const std::string stage : {"packing", "alignment"}) {
    EXPECT_GT(std::count(sa.at(stage).begin(), sa.at(stage).end(), '\n'), 2) << stage;
    EXPECT_TRUE(sa.at(stage) == sb.at(stage))
        << "the " << stage << " series of the interrupted job differs from the uninterrupted one at "
        << first_difference(sa.at(stage), sb.at(stage));
  }
  EXPECT_EQ(physics_of_summary(a["summary"]), physics_of_summary(b["summary"]));
  EXPECT_EQ(a["alpha"], b["alpha"]);
  EXPECT_EQ(d.get(id_path(id, "/packing")).body, ref.get(id_path(ref_id, "/packing")).body);
  // The frames too: a resumed run emits those after its checkpoint again, stored once.
  auto frames = [](const Daemon& daemon, std::int64_t job) {
    json out = json::array();
    const Reply list = daemon.get(id_path(job, "/snapshots"));
    for (const auto& f : list.j["snapshots"])
      out.push_back({f["step"], f["t_s"], f["alpha"]});
    return out;
  };
  const json fa = frames(d, id);
  EXPECT_GE(fa.size(), 2u);
  EXPECT_EQ(fa, frames(ref, ref_id));
}

// The states of the transitions list, oldest first.
std::vector<std::string> transition_states(const json& job) {
  std::vector<std::string> s;
  for (const auto& t : job["transitions"]) s.push_back(t.value("state", ""));
  return s;
}

class DaemonRestart : public DaemonTest {};

TEST_F(DaemonRestart, KillNineMidRunThenRestartFinishesWithTheSameSeries) {
  Daemon& ref = start_daemon();
  Daemon& d = start_daemon(workers(1, 0.3));
  const auto ref_id = ref.submit(resume_spec());
  const auto id = d.submit(resume_spec());

  const json before = wait_deep_in_alignment(d, id, 1.0);
  d.kill9();
  d.start();
  std::set<std::string> stages;
  const json after = follow_to_end(d, id, stages);
  ASSERT_EQ(after.value("state", ""), "succeeded") << after.dump().substr(0, 1500);
  EXPECT_EQ(stages.count("packing"), 0u)
      << "the job ran stage 1 again: it did not resume from its stage 2 checkpoint";
  EXPECT_EQ(after["started_at"], before["started_at"]) << "started_at is the first start";
  const auto states = transition_states(after);
  EXPECT_EQ(states, (std::vector<std::string>{"queued", "running", "queued", "running", "succeeded"}))
      << after["transitions"].dump();
  ref.wait_finished(ref_id, 120s);
  expect_same_run(d, id, ref, ref_id);
}

TEST_F(DaemonRestart, KillNineInStageOneThenRestartFinishesWithTheSameSeries) {
  Daemon& ref = start_daemon();
  Daemon& d = start_daemon(workers(1, 0.3));
  const auto ref_id = ref.submit(long_packing_spec());
  const auto id = d.submit(long_packing_spec());
  const auto behind = d.submit(small_spec("behind"));  // queued at the crash, untouched by it

  const json before = wait_deep_in(d, id, "packing", 1.2);
  EXPECT_GT(d.get(id_path(id, "/series?stage=packing")).j.value("total", 0L), 0) << "stage 1 rows grow while it runs";
  EXPECT_FALSE(before.value("has_packing", true));
  EXPECT_TRUE(before["alpha"].is_null()) << "alpha is null until stage 2 has begun";
  d.kill9();
  d.start();
  const json after = d.wait_finished(id, 120s);
  ASSERT_EQ(after.value("state", ""), "succeeded") << after.dump().substr(0, 1500);
  EXPECT_EQ(transition_states(after), (std::vector<std::string>{"queued", "running", "queued", "running", "succeeded"}))
      << after["transitions"].dump();
  const json b = d.wait_finished(behind, 60s);
  EXPECT_EQ(b.value("state", ""), "succeeded");
  EXPECT_EQ(transition_states(b), (std::vector<std::string>{"queued", "running", "succeeded"})) << b["transitions"].dump();
  ref.wait_finished(ref_id, 120s);
  expect_same_run(d, id, ref, ref_id);
}

TEST_F(DaemonRestart, KillNineBeforeAnyCheckpointStartsOverToTheSameSeries) {
  Daemon& ref = start_daemon();
  Daemon& d = start_daemon(workers(1, 600));  // no periodic checkpoint within this test
  const auto ref_id = ref.submit(resume_spec());
  const auto id = d.submit(resume_spec());
  // Rows of both stages are stored by now; the run starts over and must not keep them twice.
  wait_deep_in_alignment(d, id, 0.6);
  ASSERT_GT(d.get(id_path(id, "/series")).j.value("total", 0L), 0);
  d.kill9();
  d.start();
  const json after = d.wait_finished(id, 120s);
  ASSERT_EQ(after.value("state", ""), "succeeded") << after.dump().substr(0, 1500);
  ref.wait_finished(ref_id, 120s);
  expect_same_run(d, id, ref, ref_id);
}

TEST_F(DaemonRestart, SigtermMidRunRequeuesThenRestartFinishesWithTheSameSeries) {
  Daemon& ref = start_daemon();
  Daemon& d = start_daemon(workers(1));
  const auto ref_id = ref.submit(resume_spec());
  const auto id = d.submit(resume_spec());

  const json before = wait_deep_in_alignment(d, id, 1.0);
  // An open event stream must not hold the shutdown up; the shutdown closes it.
  SseStream stream;
  std::thread reader([&] { stream = read_events(d, id_path(id, "/events"), 30s); });
  std::this_thread::sleep_for(300ms);
  const auto t0 = Clock::now();
  const int rc = d.terminate(20s);
  const double took = seconds_since(t0);
  reader.join();
  EXPECT_EQ(rc, 0) << "SIGTERM ends the daemon with exit 0";
  EXPECT_LT(took, 10.0) << "the running job stops at its next poll";
  EXPECT_FALSE(stream.deadline_hit) << "the event stream stayed open through the shutdown";
  EXPECT_EQ(stream.head.status, 200);
  for (const auto& e : stream.events) {
    if (e.event == "state") {
      EXPECT_NE(e.j.value("state", ""), "succeeded") << "a job stopped by the shutdown did not succeed";
    }
  }

  d.start();
  std::set<std::string> stages;
  const json after = follow_to_end(d, id, stages);
  ASSERT_EQ(after.value("state", ""), "succeeded") << after.dump().substr(0, 1500);
  EXPECT_EQ(stages.count("packing"), 0u)
      << "the job ran stage 1 again: it did not resume from its shutdown checkpoint";
  EXPECT_EQ(after["started_at"], before["started_at"]) << "started_at is the first start";
  const auto states = transition_states(after);
  ASSERT_EQ(states, (std::vector<std::string>{"queued", "running", "queued", "running", "succeeded"}))
      << after["transitions"].dump();
  EXPECT_FALSE(after["transitions"][2].value("note", "").empty()) << "the requeue says why";
  ref.wait_finished(ref_id, 120s);
  expect_same_run(d, id, ref, ref_id);
}

// Two workers busy and a job waiting when SIGTERM comes: both running jobs are put back
// and resume, the waiting one runs after; the two identical jobs end identical.
TEST_F(DaemonRestart, SigtermWithTwoBusyWorkersRequeuesBothAndResumesThem) {
  Daemon& d = start_daemon(workers(2));
  const auto a = d.submit(resume_spec());
  const auto b = d.submit(resume_spec());
  d.wait_state(a, "running");
  d.wait_state(b, "running");
  json waiting = small_spec("waiting");
  waiting["priority"] = 5;  // after the restart it goes before the two put back
  const auto c = d.submit(waiting);
  wait_deep_in_alignment(d, a, 0.8);
  ASSERT_EQ(d.job(b).value("state", ""), "running");
  ASSERT_EQ(d.job(c).value("state", ""), "queued");
  ASSERT_EQ(d.terminate(20s), 0);
  d.start();
  for (const auto id : {a, b, c}) EXPECT_EQ(d.wait_finished(id, 120s).value("state", ""), "succeeded") << id;
  for (const auto id : {a, b}) {
    EXPECT_EQ(transition_states(d.job(id)),
              (std::vector<std::string>{"queued", "running", "queued", "running", "succeeded"}))
        << id;
  }
  EXPECT_EQ(transition_states(d.job(c)), (std::vector<std::string>{"queued", "running", "succeeded"}));
  expect_same_run(d, a, d, b);
}

TEST_F(DaemonRestart, JobsAndResultsAreAllListedAfterARestart) {
  Daemon& d = start_daemon();
  std::map<std::string, std::int64_t> id;
  id["ok-1"] = d.submit(small_spec("ok-1"));
  id["ok-2"] = d.submit(small_spec("ok-2", 0.2, 4));
  json blowup = small_spec("blows up");
  blowup["alignment"]["dt_s"] = 1e-6;  // far too large a step: the run fails in stage 2
  id["failed"] = d.submit(blowup);
  for (const auto& [name, jid] : id) d.wait_finished(jid);
  id["cancelled"] = d.submit(long_spec("cancelled"));
  d.wait_state(id["cancelled"], "running");
  d.cancel(id["cancelled"]);

  const json failed = d.job(id["failed"]);
  ASSERT_EQ(failed.value("state", ""), "failed") << failed.dump();
  ASSERT_TRUE(failed["error"].is_string());
  EXPECT_NE(failed["error"].get<std::string>().find("alignment"), std::string::npos) << "names the stage";
  EXPECT_NE(failed["error"].get<std::string>().find("step"), std::string::npos) << "names the step";
  EXPECT_TRUE(failed["summary"].is_null());
  EXPECT_EQ(transition_states(failed), (std::vector<std::string>{"queued", "running", "failed"}));
  EXPECT_TRUE(is_time(failed["finished_at"]));

  const Reply list_before = d.get("/jobs");
  ASSERT_EQ(list_before.status, 200);
  std::map<std::string, long> series_before;
  for (const auto& [name, jid] : id) series_before[name] = d.get(id_path(jid, "/series")).j.value("total", -1L);

  ASSERT_EQ(d.terminate(), 0);
  for (int round = 0; round < 2; ++round) {
    SCOPED_TRACE(round == 0 ? "after SIGTERM and a restart" : "after kill -9 and a restart");
    d.start();
    const Reply list = d.get("/jobs");
    ASSERT_EQ(list.status, 200) << describe(list);
    EXPECT_EQ(list.j.value("total", -1), 4);
    EXPECT_EQ(list.j["jobs"], list_before.j["jobs"]) << "every job, with its results, unchanged";
    for (const auto& [name, jid] : id) {
      SCOPED_TRACE(name);
      const json j = d.job(jid);
      const std::string want = name.rfind("ok", 0) == 0 ? "succeeded" : name;
      EXPECT_EQ(j.value("state", ""), want);
      EXPECT_EQ(j["summary"].is_object(), want == "succeeded") << "summary present exactly for succeeded jobs";
      EXPECT_EQ(d.get(id_path(jid, "/series")).j.value("total", -2L), series_before[name]);
    }
    EXPECT_EQ(d.get("/jobs?state=succeeded").j.value("total", -1), 2);
    EXPECT_EQ(d.get("/jobs?state=failed").j.value("total", -1), 1);
    EXPECT_EQ(d.get("/jobs?state=cancelled").j.value("total", -1), 1);
    EXPECT_EQ(d.get("/jobs?state=queued").j.value("total", -1), 0);
    // Newest first, and paging.
    const Reply page = d.get("/jobs?limit=1&offset=1");
    EXPECT_EQ(page.j.value("total", -1), 4);
    ASSERT_EQ(page.j["jobs"].size(), 1u);
    EXPECT_EQ(page.j["jobs"][0].value("id", std::int64_t{0}), id["failed"]);
    EXPECT_EQ(d.get(id_path(id["ok-1"], "/packing")).status, 200);
    const json h = d.health();
    EXPECT_EQ(h.value("queue_depth", -1), 0);
    // The gauges come from the store, not from counters of this process.
    const std::string m = d.raw_get("/metrics").body;
    EXPECT_NE(m.find("magalign_jobs{state=\"succeeded\"} 2"), std::string::npos) << m.substr(0, 600);
    EXPECT_NE(m.find("magalign_jobs{state=\"failed\"} 1"), std::string::npos);
    EXPECT_NE(m.find("magalign_jobs{state=\"cancelled\"} 1"), std::string::npos);
    // The event stream of a finished job: its final state, then the end.
    const SseStream s = read_events(d, id_path(id["failed"], "/events"), 20s);
    EXPECT_TRUE(s.ended_by_server);
    ASSERT_EQ(s.events.size(), 1u);
    EXPECT_EQ(s.events[0].j.value("state", ""), "failed");
    EXPECT_TRUE(s.events[0].j["error"].is_string()) << s.events[0].data;
    if (round == 0) d.kill9();
  }
  // Ids go on after a restart: never reused.
  const auto next = d.submit(small_spec("after"));
  EXPECT_GT(next, id["cancelled"]);
}

}  // namespace
}  // namespace e2e
