// magalignd with --executor slurm against a real one-node Slurm on loopback (slurm_cluster.hpp,
// one cluster for the whole suite): jobs run as batch jobs of `magalign run`, are followed
// with squeue and read back from their folders into the store as a local run stores them.
// Skipped, saying why, only where the Slurm programs are not installed.
#include "slurm_cluster.hpp"

namespace e2e {
namespace {

SlurmCluster* g_cluster = nullptr;
std::string g_cluster_error;  // why it did not start

class DaemonSlurm : public DaemonTest {
 protected:
  static void SetUpTestSuite() {
    if (!slurm_missing().empty()) return;
    try {
      g_cluster = new SlurmCluster();
    } catch (const std::exception& e) {
      g_cluster_error = e.what();
    }
  }
  static void TearDownTestSuite() {
    delete g_cluster;
    g_cluster = nullptr;
  }
  void SetUp() override {
    if (const std::string missing = slurm_missing(); !missing.empty())
      GTEST_SKIP() << "Slurm is not installed here (" << missing << " missing); scripts/install-deps.sh installs it";
    if (!g_cluster) GTEST_FAIL() << "the test cluster did not start (it needs root): " << g_cluster_error;
  }
  void TearDown() override {
    DaemonTest::TearDown();
    if (HasFailure() && g_cluster) std::cerr << g_cluster->logs() << "\n";
  }

  SlurmCluster& cluster() { return *g_cluster; }

  Daemon& slurm_daemon(std::vector<std::string> extra = {}) {
    DaemonOptions o = workers(1, 1);
    Daemon& d = make_daemon(o);
    d.options().extra_args = {"--executor", "slurm", "--slurm-workdir", (d.dir() / "work").string(),
                              "--slurm-magalign", MAGALIGN_CLI_PATH, "--slurm-poll-s", "0.3"};
    d.options().extra_args.insert(d.options().extra_args.end(), extra.begin(), extra.end());
    d.start();
    return d;
  }

  // "SLURM_ID|NAME|STATE|REASON|WORKDIR" of each Slurm job of a daemon's job, oldest first
  // (each test's daemon counts its jobs from 1: the folder tells them apart).
  std::vector<std::string> slurm_lines(const Daemon& d, std::int64_t job) {
    const std::string out =
        cluster().command({"squeue", "--me", "--noheader", "--states=all", "--format=%i|%j|%T|%r|%Z"}).second;
    const std::string folder = std::string("|").append((d.dir() / "work" / ("job-" + std::to_string(job))).string());
    std::stringstream ss(out);
    std::vector<std::string> lines;
    for (std::string line; std::getline(ss, line);)
      if (line.size() > folder.size() && line.compare(line.size() - folder.size(), folder.size(), folder) == 0 &&
          line.find("|magalign-" + std::to_string(job) + "|") != std::string::npos)
        lines.push_back(line);
    std::sort(lines.begin(), lines.end(), [](const auto& a, const auto& b) { return std::stol(a) < std::stol(b); });
    return lines;
  }
  std::string slurm_line(const Daemon& d, std::int64_t job) {
    const auto lines = slurm_lines(d, job);
    return lines.empty() ? "" : lines.back();
  }
};

std::string csv(const Daemon& d, std::int64_t id, const std::string& stage) {
  const Reply r = d.get("/jobs/" + std::to_string(id) + "/series?format=csv&stage=" + stage);
  EXPECT_EQ(r.status, 200) << describe(r);
  return r.body;
}

// The summary without what depends on the machine and the moment (wall and stage times).
json figures(const Daemon& d, std::int64_t id) {
  json s = d.job(id)["summary"];
  for (const char* k : {"wall_time_s", "particle_steps_per_s", "time_packing", "time_alignment"}) s.erase(k);
  return s;
}

std::vector<std::string> notes(const json& job) {
  std::vector<std::string> out;
  for (const auto& t : job["transitions"]) out.push_back(t.value("state", "") + ": " + t.value("note", ""));
  return out;
}

bool any_note(const json& job, const std::string& text) {
  for (const auto& n : notes(job))
    if (n.find(text) != std::string::npos) return true;
  return false;
}

TEST_F(DaemonSlurm, TheQuickPresetRunsThereAsItRunsHere) {
  Daemon& local = start_daemon(workers(1));
  Daemon& d = slurm_daemon();
  const json h = d.health();
  EXPECT_EQ(h.value("executor", ""), "slurm");
  EXPECT_TRUE(h["slurm"].value("reachable", false)) << h.dump();
  const json body = {{"preset", "quick"}};
  const auto here = local.submit(body);
  const auto there = d.submit(body);
  bool seen_running = false, seen_progress = false;
  d.wait_job(
      there,
      [&](const json& j) {
        seen_running = seen_running || j.value("state", "") == "running";
        seen_progress = seen_progress || (j.value("state", "") == "running" && j.value("progress", 0.0) > 0);
        return j.value("state", "") == "succeeded" || j.value("state", "") == "failed";
      },
      "finished", 120s);
  local.wait_finished(here, 120s);
  EXPECT_FALSE(local.job(here).contains("slurm"));
  const json job = d.job(there);
  ASSERT_EQ(job.value("state", ""), "succeeded") << job.dump().substr(0, 2000);
  EXPECT_TRUE(seen_running);
  EXPECT_TRUE(seen_progress) << "progress flows from the growing folder";
  EXPECT_TRUE(any_note(job, "running as Slurm job")) << ::testing::PrintToString(notes(job));
  EXPECT_FALSE(job.contains("slurm")) << "finished: nothing to follow";
  EXPECT_NE(slurm_line(d, there).find("|COMPLETED"), std::string::npos) << "named magalign-ID: " << slurm_line(d, there);
  for (const char* stage : {"packing", "alignment"}) {
    const std::string a = csv(local, here, stage), b = csv(d, there, stage);
    EXPECT_GT(std::count(a.begin(), a.end(), '\n'), 2) << stage;
    EXPECT_EQ(a, b) << stage << " series differ";
  }
  EXPECT_EQ(figures(local, here), figures(d, there));
  EXPECT_EQ(local.get("/jobs/" + std::to_string(here) + "/snapshots").j["snapshots"].size(),
            d.get("/jobs/" + std::to_string(there) + "/snapshots").j["snapshots"].size());
  EXPECT_TRUE(d.job(there).value("has_packing", false));
  const std::string metrics = d.raw_get("/metrics").body;
  EXPECT_NE(metrics.find("magalign_slurm_up 1"), std::string::npos) << metrics;
}

// A job with engine "lammps" goes out as any other: the batch job's magalign run starts
// mpirun inside the allocation.
TEST_F(DaemonSlurm, ALammpsJobRunsInTheBatchJobOnTwoRanks) {
  ASSERT_EQ(std::system("command -v lmp >/dev/null && command -v mpirun >/dev/null"), 0)
      << "needs LAMMPS and Open MPI: bash scripts/install-deps.sh";
  Daemon& d = slurm_daemon();
  const auto id = d.submit({{"preset", "quick"},
                            {"resources", {{"cpus", 2}}},
                            {"set",
                             {{"engine", "lammps"},
                              {"material.contact_lever", "radius"},
                              {"particles.count", 200},
                              {"container.initial_height_d", 12},
                              {"packing.settle_max_us", 1},
                              {"alignment.duration_us", 0.1}}}});
  const json job = d.wait_finished(id, 300s);
  ASSERT_EQ(job.value("state", ""), "succeeded") << job.dump().substr(0, 2000);
  EXPECT_EQ(job["summary"].value("engine", ""), "lammps");
  const std::string series = csv(d, id, "alignment");
  EXPECT_GT(std::count(series.begin(), series.end(), '\n'), 5);
  const std::string log = slurp(d.dir() / "work" / ("job-" + std::to_string(id)) / "lammps" / "log.stage2");
  EXPECT_NE(log.find("on 2 procs"), std::string::npos) << log.substr(0, 2000);
}

TEST_F(DaemonSlurm, CancelThroughTheApiAndScancelFromOutside) {
  Daemon& d = slurm_daemon();
  const auto a = d.submit(long_spec("a"));
  const auto b = d.submit(long_spec("b"));
  for (auto id : {a, b}) d.wait_job(id, [](const json& j) { return j.value("progress", 0.0) > 0; }, "under way", 60s);
  const json cancelled = d.cancel(a, 30s);
  EXPECT_NE(cancelled["transitions"].back().value("note", "").find("cancelled while running"), std::string::npos)
      << ::testing::PrintToString(notes(cancelled));
  const std::string line = slurm_line(d, b);
  ASSERT_FALSE(line.empty());
  cluster().command({"scancel", line.substr(0, line.find('|'))});
  const json outside = d.wait_state(b, "cancelled", 30s);
  EXPECT_TRUE(any_note(outside, "cancelled outside magalignd")) << ::testing::PrintToString(notes(outside));
  EXPECT_NE(slurm_line(d, a).find("|CANCELLED"), std::string::npos) << slurm_line(d, a);
}

TEST_F(DaemonSlurm, ANodeFailureResumesFromTheCheckpointWithTheSameResult) {
  Daemon& local = start_daemon(workers(1));
  Daemon& d = slurm_daemon();
  json spec = small_spec("nf", 20);  // long enough on one thread to fail half way, after a checkpoint
  spec["numerics"] = {{"threads", 1}};
  const auto reference = local.submit(spec);
  const auto id = d.submit(spec);
  d.wait_job(id, [](const json& j) { return j.value("stage", "") == "alignment" && j.value("progress", 0.0) > 0.2; },
             "half way", 90s);
  std::this_thread::sleep_for(1500ms);  // a checkpoint of stage 2 (every second)
  cluster().fail_node();
  const json job = d.wait_finished(id, 120s);
  ASSERT_EQ(job.value("state", ""), "succeeded") << ::testing::PrintToString(notes(job));
  EXPECT_TRUE(any_note(job, "NODE_FAIL")) << ::testing::PrintToString(notes(job));
  EXPECT_TRUE(any_note(job, "resubmission 1, resumed from the checkpoint in its folder (alignment step"))
      << ::testing::PrintToString(notes(job));
  local.wait_finished(reference, 120s);
  for (const char* stage : {"packing", "alignment"}) EXPECT_EQ(csv(local, reference, stage), csv(d, id, stage)) << stage;
  EXPECT_EQ(figures(local, reference), figures(d, id));
}

TEST_F(DaemonSlurm, KilledWithJobsPendingAndRunningItFindsThemAllAgain) {
  Daemon& d = slurm_daemon();
  std::vector<std::int64_t> ids;
  const unsigned cpus = std::max(1u, std::thread::hardware_concurrency());
  for (unsigned i = 0; i <= cpus; ++i)  // one more than the node runs at once
    ids.push_back(d.submit(small_spec(std::string("k").append(std::to_string(i)), 1.5, 3 + i)));
  d.wait_job(ids[0], [](const json& j) { return j.value("state", "") == "running"; }, "running", 60s);
  ASSERT_TRUE(poll_until([&] { return slurm_line(d, ids.back()).find("|PENDING") != std::string::npos; }, 30s))
      << slurm_line(d, ids.back());
  d.kill9();
  std::this_thread::sleep_for(3s);  // jobs go on, and some may finish meanwhile
  d.start();
  for (auto id : ids) {
    const json job = d.wait_finished(id, 120s);
    EXPECT_EQ(job.value("state", ""), "succeeded") << ::testing::PrintToString(notes(job));
    EXPECT_EQ(slurm_lines(d, id).size(), 1u) << "the same Slurm job, followed again";
    EXPECT_GT(csv(d, id, "alignment").size(), 100u);
  }
  EXPECT_EQ(d.health()["slurm"]["jobs"], json::object()) << "nothing left to follow";
}

TEST_F(DaemonSlurm, ASixPointSweepSharesOnePackingThroughADependency) {
  Daemon& d = slurm_daemon();
  const json body = {{"name", "fields"},
                     {"base", small_spec("sw", 0.2)},
                     {"axes", {{{"path", "alignment.field_T"}, {"values", {0.2, 0.4, 0.6, 0.8, 1.0, 1.2}}}}}};
  const Reply r = d.post_json("/sweeps", body);
  ASSERT_EQ(r.status, 201) << describe(r);
  const auto sweep = r.j.value("id", 0);
  std::vector<std::int64_t> ids;
  for (const auto& j : r.j["jobs"]) ids.push_back(j.value("id", 0));
  ASSERT_EQ(ids.size(), 6u);
  bool waited_on_dependency = false, said_so = false;
  poll_until(
      [&] {
        for (std::size_t i = 1; i < ids.size(); ++i) {
          waited_on_dependency |= slurm_line(d, ids[i]).find("|PENDING|Dependency|") != std::string::npos;
          const json slurm = d.job(ids[i]).value("slurm", json::object());
          said_so |= slurm.contains("reason") && slurm["reason"] == "Dependency";
        }
        return (waited_on_dependency && said_so) || d.job(ids[0]).value("state", "") == "succeeded";
      },
      60s, 100ms);
  EXPECT_TRUE(waited_on_dependency) << "followers wait in Slurm for the packing";
  EXPECT_TRUE(said_so) << "GET /jobs/{id} says what Slurm says";
  json last;
  ASSERT_TRUE(poll_until([&] { last = d.get("/sweeps/" + std::to_string(sweep)).j; return last.value("state", "") == "finished"; },
                         180s, 200ms))
      << last.dump();
  const std::string packer = std::string("job ").append(std::to_string(ids[0]));
  for (std::size_t i = 0; i < ids.size(); ++i) {
    const json job = d.job(ids[i]);
    ASSERT_EQ(job.value("state", ""), "succeeded") << ::testing::PrintToString(notes(job));
    if (i == 0) continue;
    EXPECT_EQ(job["summary"].value("packing_source", ""), packer);
    EXPECT_EQ(csv(d, ids[i], "packing").find('\n'), csv(d, ids[i], "packing").size() - 1) << "no stage 1 of its own";
  }
}

TEST_F(DaemonSlurm, ASlurmThatDoesNotAnswerMakesJobsWait) {
  Daemon& d = slurm_daemon();
  cluster().stop_controller();
  const auto id = d.submit(small_spec("down", 0.2));
  json h;
  const bool said = poll_until([&] { h = d.health(); return !h["slurm"].value("reachable", true); }, 40s, 200ms);
  const json waiting = d.job(id);
  const std::string metrics = d.raw_get("/metrics").body;
  cluster().start_controller();
  ASSERT_TRUE(said) << h.dump();
  EXPECT_TRUE(h["slurm"]["last_error"].is_string()) << h.dump();
  EXPECT_EQ(h["slurm"]["waiting_to_submit"], id) << h.dump();
  EXPECT_EQ(waiting.value("state", ""), "queued");
  EXPECT_NE(waiting["slurm"].value("waiting", "").find("Unable to contact slurm controller"), std::string::npos)
      << waiting.dump().substr(0, 600);
  EXPECT_NE(metrics.find("magalign_slurm_up 0"), std::string::npos) << metrics;
  const json job = d.wait_finished(id, 120s);
  EXPECT_EQ(job.value("state", ""), "succeeded") << ::testing::PrintToString(notes(job));
}

TEST_F(DaemonSlurm, ResourcesAreCappedAndPassedToSbatch) {
  Daemon& d = slurm_daemon({"--max-cpus", "2", "--max-time-limit-min", "30"});
  EXPECT_TRUE(is_error(d.post_json("/jobs", {{"preset", "quick"}, {"resources", {{"cpus", 3}}}}), 400,
                       "/resources/cpus", "max_cpus"));
  EXPECT_TRUE(is_error(d.post_json("/jobs", {{"preset", "quick"}, {"resources", {{"time_limit_min", 0}}}}), 400,
                       "/resources/time_limit_min"));
  EXPECT_TRUE(is_error(d.post_json("/jobs", {{"preset", "quick"}, {"resources", {{"gpus", 1}}}}), 400, "/resources/gpus"));
  const auto id = d.submit({{"preset", "quick"}, {"resources", {{"time_limit_min", 7}, {"cpus", 2}}}});
  EXPECT_EQ(d.job(id)["resources"], (json{{"time_limit_min", 7}, {"cpus", 2}}));
  ASSERT_TRUE(poll_until([&] { return !slurm_line(d, id).empty(); }, 30s));
  const std::string sid = slurm_line(d, id).substr(0, slurm_line(d, id).find('|'));
  const std::string shown = cluster().command({"scontrol", "show", "job", sid}).second;
  EXPECT_NE(shown.find("TimeLimit=00:07:00"), std::string::npos) << shown;
  EXPECT_NE(shown.find("NumCPUs=2"), std::string::npos) << shown;
  EXPECT_EQ(d.wait_finished(id, 120s).value("state", ""), "succeeded");
}

}  // namespace
}  // namespace e2e
