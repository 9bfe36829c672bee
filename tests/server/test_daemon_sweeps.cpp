// magalignd end to end: sweeps (docs/api.md, "Sweeps"). The product of the axes runs as
// jobs; points that differ only in stage 2 start from one stored packing, with the result
// a job packing its own bed would have; the table averages alpha_final over seeds.
#include "daemon_harness.hpp"

namespace e2e {
namespace {

json sweep_base(const std::string& name = "sw") { return small_spec(name, 0.2); }

json field_seed_sweep() {
  return {{"name", "field study"},
          {"base", sweep_base()},
          {"axes", {{{"path", "alignment.field_T"}, {"values", {0.2, 1.0}}}, {{"path", "seed"}, {"values", {1, 2}}}}}};
}

json submit_sweep(const Daemon& d, const json& body) {
  const Reply r = d.post_json("/sweeps", body);
  EXPECT_EQ(r.status, 201) << describe(r);
  EXPECT_EQ(r.header("Location"), "/api/v1/sweeps/" + std::to_string(r.j.value("id", 0)));
  return r.j;
}

json wait_sweep(const Daemon& d, std::int64_t id, std::chrono::milliseconds timeout = 120s) {
  json last;
  poll_until(
      [&] {
        last = d.get("/sweeps/" + std::to_string(id)).j;
        return last.value("state", "") == "finished";
      },
      timeout);
  return last;
}

class DaemonSweeps : public DaemonTest {};

TEST_F(DaemonSweeps, EveryPointRunsPackingsAreSharedAndTheTableAveragesOverSeeds) {
  Daemon& d = start_daemon(workers(2));
  const json created = submit_sweep(d, field_seed_sweep());
  const auto id = created.value("id", 0);
  EXPECT_EQ(created.value("name", ""), "field study");
  ASSERT_EQ(created["jobs"].size(), 4u) << created.dump();
  EXPECT_EQ(created["packings"]["planned"], 2);

  const json s = wait_sweep(d, id);
  ASSERT_EQ(s.value("state", ""), "finished") << s.dump().substr(0, 2000);
  EXPECT_EQ(s["counts"]["succeeded"], 4) << s["counts"].dump();
  EXPECT_EQ(s["packings"]["run"], 2) << "two seeds, two packings; the second field reuses them";
  const json& jobs = s["jobs"];
  EXPECT_EQ(jobs[0]["values"], json({0.2, 1}));
  EXPECT_EQ(jobs[2]["values"], json({1.0, 1}));
  EXPECT_EQ(jobs[2]["packing_from"], jobs[0]["id"]);
  EXPECT_EQ(jobs[3]["packing_from"], jobs[1]["id"]);

  // A job that starts from a shared packing keeps that bed and notes where it came from.
  const std::int64_t follower = jobs[2].value("id", 0), leader = jobs[0].value("id", 0);
  const json fj = d.job(follower);
  EXPECT_EQ(fj.value("sweep_id", 0), id);
  EXPECT_TRUE(fj.value("has_packing", false));
  EXPECT_EQ(d.get("/jobs/" + std::to_string(follower) + "/packing").body,
            d.get("/jobs/" + std::to_string(leader) + "/packing").body);
  bool noted = false;
  for (const auto& t : fj["transitions"])
    noted = noted || t.value("note", "") == "started from the packing of job " + std::to_string(leader);
  EXPECT_TRUE(noted) << fj["transitions"].dump();

  // The same result as a job that packs its own bed.
  json alone = sweep_base("alone");
  alone["alignment"]["field_T"] = 1.0;
  alone["seed"] = 1;
  const auto alone_id = d.submit(alone);
  const json aj = d.wait_finished(alone_id);
  ASSERT_EQ(aj.value("state", ""), "succeeded");
  EXPECT_EQ(aj["summary"]["alpha_final"], fj["summary"]["alpha_final"]);
  EXPECT_EQ(d.get("/jobs/" + std::to_string(alone_id) + "/series?format=csv").body,
            d.get("/jobs/" + std::to_string(follower) + "/series?format=csv").body);

  // The table: one row per field, mean and sample standard deviation over the two seeds.
  const json& table = s["table"];
  ASSERT_EQ(table.size(), 2u) << table.dump();
  for (int row = 0; row < 2; ++row) {
    SCOPED_TRACE("row " + std::to_string(row));
    const double a = jobs[2 * row]["alpha_final"], b = jobs[2 * row + 1]["alpha_final"];
    EXPECT_EQ(table[row]["values"]["alignment.field_T"], row == 0 ? 0.2 : 1.0);
    EXPECT_EQ(table[row]["n_succeeded"], 2);
    EXPECT_NEAR(table[row].value("alpha_final_mean", 0.0), (a + b) / 2, 1e-15);
    EXPECT_NEAR(table[row].value("alpha_final_std", 0.0), std::abs(a - b) / std::sqrt(2.0), 1e-15);
  }
  const Reply csv = d.get("/sweeps/" + std::to_string(id) + "?format=csv");
  ASSERT_EQ(csv.status, 200) << describe(csv);
  EXPECT_EQ(csv.content_type().rfind("text/csv", 0), 0u);
  EXPECT_EQ(csv.body.substr(0, csv.body.find('\n')), "alignment.field_T,n_jobs,n_succeeded,alpha_final_mean,alpha_final_std");
  EXPECT_EQ(std::count(csv.body.begin(), csv.body.end(), '\n'), 3);

  const Reply list = d.get("/sweeps");
  ASSERT_EQ(list.status, 200);
  ASSERT_EQ(list.j["sweeps"].size(), 1u);
  EXPECT_EQ(list.j["sweeps"][0].value("id", 0), id);
}

TEST_F(DaemonSweeps, ABadSweepIsA400NamingWhereItIsWrong) {
  Daemon& d = start_daemon();
  json bad = field_seed_sweep();
  bad["axes"][0]["values"] = {0.5, -2};
  EXPECT_TRUE(is_error(d.post_json("/sweeps", bad), 400, "/axes/0/values/1"));
  bad = field_seed_sweep();
  bad["axes"][1]["path"] = "sed";
  EXPECT_TRUE(is_error(d.post_json("/sweeps", bad), 400, "/axes/1/path", "unknown key"));
  bad = field_seed_sweep();
  bad["base"]["particles"]["count"] = -1;
  EXPECT_TRUE(is_error(d.post_json("/sweeps", bad), 400, "/base/particles/count"));
  bad = field_seed_sweep();
  bad.erase("axes");
  EXPECT_TRUE(is_error(d.post_json("/sweeps", bad), 400, "/axes"));
  EXPECT_TRUE(is_error(d.post("/sweeps", "{", "application/json"), 400));
  EXPECT_TRUE(is_error(d.post("/sweeps", field_seed_sweep().dump(), "text/plain"), 400, "", "Content-Type"));
  EXPECT_TRUE(is_error(d.get("/sweeps/99"), 404));
  EXPECT_TRUE(is_error(d.get("/sweeps/x"), 404));
  EXPECT_TRUE(is_error(d.get("/sweeps/1?format=xml"), 400, "/query/format"));
  EXPECT_EQ(d.get("/jobs").j["total"], 0) << "a refused sweep creates no job";
}

TEST_F(DaemonSweeps, CancellingASweepCancelsItsRunningQueuedAndWaitingJobs) {
  Daemon& d = start_daemon(workers(1));
  json body = field_seed_sweep();
  body["base"] = long_spec("long sweep");
  const json created = submit_sweep(d, body);
  const auto id = created.value("id", 0);
  const std::int64_t first = created["jobs"][0].value("id", 0);
  d.wait_state(first, "running");
  // Answered at once: the running job is asked to stop, the others are cancelled.
  const Reply r = d.post_empty("/sweeps/" + std::to_string(id) + "/cancel");
  ASSERT_EQ(r.status, 202) << describe(r);
  EXPECT_EQ(r.j.value("id", 0), id);
  EXPECT_EQ(r.j.value("cancel_requested", false), true) << r.body.substr(0, 300);
  const json s = wait_sweep(d, id, 20s);
  EXPECT_EQ(s["counts"]["cancelled"], 4) << s["counts"].dump();
  EXPECT_EQ(d.health().value("queue_depth", -1), 0);
  // The queued and waiting ones never started: the worker freed by the first took none.
  for (std::size_t i = 1; i < created["jobs"].size(); ++i) {
    const json j = d.job(created["jobs"][i].value("id", 0));
    EXPECT_EQ(j["transitions"].size(), 2u) << j["transitions"].dump();
  }
  const Reply again = d.post_empty("/sweeps/" + std::to_string(id) + "/cancel");
  EXPECT_EQ(again.status, 200) << "nothing left to stop: " << describe(again);
  EXPECT_FALSE(again.j.contains("cancel_requested"));
}

TEST_F(DaemonSweeps, AfterARestartWaitingJobsStillStartFromTheirSharedPacking) {
  Daemon& d = start_daemon(workers(1));
  json body = field_seed_sweep();
  body["base"]["packing"]["settle_max_us"] = 1000;  // a stage 1 of seconds, to stop it in
  body["axes"][1]["values"] = {1};
  const json created = submit_sweep(d, body);
  const auto id = created.value("id", 0);
  const std::int64_t leader = created["jobs"][0].value("id", 0);
  d.wait_state(leader, "running");
  std::this_thread::sleep_for(500ms);
  ASSERT_EQ(d.terminate(), 0);
  d.start();
  const json s = wait_sweep(d, id);
  EXPECT_EQ(s["counts"]["succeeded"], 2) << s.dump().substr(0, 1500);
  EXPECT_EQ(s["packings"]["run"], 1);
  EXPECT_EQ(s["jobs"][1]["packing_from"], leader);
}

}  // namespace
}  // namespace e2e
