// magalignd end to end with several users: tokens and the 401 rules, another user's jobs answering 404, quotas, the
// fair-share order, rate limits, security headers, and a backup taken while jobs run.
#include <algorithm>
#include <cctype>
#include <set>

#include "daemon_harness.hpp"

namespace e2e {
namespace {

// Runs `magalignd ARGS --db DB`; returns the exit code, stdout in out.
int magalignd(const Daemon& d, std::vector<std::string> args, std::string* out = nullptr) {
  static int runs = 0;
  const std::string tag = "admin-" + std::to_string(++runs);
  args.insert(args.begin(), magalignd_path());
  args.insert(args.end(), {"--db", d.db_path().string()});
  const pid_t pid = spawn(args, d.dir() / (tag + ".out"), d.dir() / (tag + ".err"));
  const auto st = wait_exit(pid, 20s);
  if (out) *out = slurp(d.dir() / (tag + ".out"));
  if (!st) {
    ::kill(pid, SIGKILL);
    ::waitpid(pid, nullptr, 0);
    return kStillRunning;
  }
  return WIFEXITED(*st) ? WEXITSTATUS(*st) : -1;
}

// `magalignd user add NAME EXTRA...`: the token it prints.
std::string add_user(const Daemon& d, const std::string& name, std::vector<std::string> extra = {}) {
  std::string out;
  extra.insert(extra.begin(), {"user", "add", name});
  const int rc = magalignd(d, extra, &out);
  if (rc != 0 || out.size() < 10) throw std::runtime_error("user add " + name + " exited " + std::to_string(rc));
  return out.substr(0, out.find('\n'));
}

DaemonOptions with_auth(int n_workers = 1, std::vector<std::string> extra = {}) {
  DaemonOptions o = workers(n_workers);
  o.extra_args = {"--auth", "on"};
  o.extra_args.insert(o.extra_args.end(), extra.begin(), extra.end());
  return o;
}

bool is_401(const Reply& r) {
  return is_error(r, 401) && r.header("WWW-Authenticate").rfind("Bearer", 0) == 0;
}

// One request of the API on one job or sweep: the method and the path, parameters filled in.
struct Operation {
  std::string method, path;
};

// Every operation of the served OpenAPI paths on the job or sweep of these ids ({n}: the
// first snapshot); deletes last, as they end the job.
std::vector<Operation> operations_on(const json& paths, std::int64_t job, std::int64_t sweep) {
  static const std::set<std::string> methods = {"get", "put", "post", "delete", "options", "head", "patch", "trace"};
  const std::vector<std::pair<std::string, std::string>> ids = {{"/jobs/{id}", "/jobs/" + std::to_string(job)},
                                                                {"/sweeps/{id}", "/sweeps/" + std::to_string(sweep)}};
  std::vector<Operation> ops;
  for (const auto& [pattern, item] : paths.items()) {
    if (pattern.find('{') == std::string::npos) continue;
    std::string path = pattern;
    for (const auto& [from, to] : ids)
      if (path.rfind(from, 0) == 0) path.replace(0, from.size(), to);
    if (const auto n = path.find("{n}"); n != std::string::npos) path.replace(n, 3, "0");
    if (path.find('{') != std::string::npos) {
      ADD_FAILURE() << pattern << " has a parameter that names neither a job nor a sweep nor a snapshot";
      continue;
    }
    for (const auto& [method, op] : item.items())
      if (methods.count(method)) {
        std::string m = method;
        std::transform(m.begin(), m.end(), m.begin(), [](unsigned char c) { return std::toupper(c); });
        ops.push_back({m, path});
      }
  }
  std::stable_partition(ops.begin(), ops.end(), [](const Operation& op) { return op.method != "DELETE"; });
  return ops;
}

Reply send(Daemon& d, const std::string& token, const Operation& op) {
  d.token = token;
  httplib::Request req;
  req.method = op.method;
  req.path = kApi + op.path;
  return to_reply(d.client()->send(req));
}

// Past the owner check: answered, or refused only for the job's state (409: it has
// finished, so it cannot be cancelled).
bool answered(const Reply& r) { return r.status / 100 == 2 || r.status == 409; }

class DaemonAuth : public DaemonTest {};

TEST_F(DaemonAuth, TokensOwnersAdminsAndRevoke) {
  Daemon& d = start_daemon(with_auth());
  // Users are added while the daemon runs, on its database.
  const std::string alice = add_user(d, "alice"), bob = add_user(d, "bob"), root = add_user(d, "root", {"--admin"});

  EXPECT_TRUE(is_401(d.get("/jobs"))) << "no token";
  EXPECT_TRUE(is_401(d.post_json("/jobs", small_spec())));
  EXPECT_TRUE(is_401(d.raw_get("/metrics")));
  d.token = "mag_0123456789abcdef_" + std::string(64, 'a');
  EXPECT_TRUE(is_401(d.get("/jobs"))) << "a well-formed token nobody has";
  d.token = alice + "x";
  EXPECT_TRUE(is_401(d.get("/jobs"))) << "a mangled token";
  d.token.clear();
  EXPECT_EQ(d.get("/health").status, 200) << "health stays open";
  EXPECT_EQ(d.get("/openapi.json").status, 200);

  d.token = alice;
  const auto a = d.submit(small_spec("a"));
  EXPECT_EQ(d.job(a).value("owner", ""), "alice");
  EXPECT_EQ(d.get("/me").j.value("user", ""), "alice");
  d.token = bob;
  const auto b = d.submit(long_spec("b"));
  for (const Reply& r : {d.get("/jobs/" + std::to_string(a)), d.get("/jobs/" + std::to_string(a) + "/series"),
                         d.post_empty("/jobs/" + std::to_string(a) + "/cancel"), d.del("/jobs/" + std::to_string(a)),
                         read_events(d, "/jobs/" + std::to_string(a) + "/events", 3s).head})
    EXPECT_TRUE(is_error(r, 404)) << "bob reaches alice's job";
  const Reply bobs = d.get("/jobs");
  ASSERT_EQ(bobs.status, 200) << describe(bobs);
  EXPECT_EQ(bobs.j["total"], 1);
  EXPECT_EQ(bobs.j["jobs"][0]["id"], b);

  // Sweeps: owned, listed and cancelled the same way.
  d.token = alice;
  const Reply sweep = d.post_json("/sweeps", {{"base", small_spec("sw")}, {"axes", {{{"path", "seed"}, {"values", {1}}}}}});
  ASSERT_EQ(sweep.status, 201) << describe(sweep);
  EXPECT_EQ(sweep.j.value("owner", ""), "alice");
  const std::string sweep_path = "/sweeps/" + std::to_string(sweep.j.value("id", 0));
  EXPECT_EQ(d.job(sweep.j["jobs"][0].value("id", 0)).value("owner", ""), "alice");
  d.token = bob;
  EXPECT_TRUE(is_error(d.get(sweep_path), 404)) << "bob reads alice's sweep";
  EXPECT_TRUE(is_error(d.post_empty(sweep_path + "/cancel"), 404)) << "bob cancels alice's sweep";
  EXPECT_EQ(d.get("/sweeps").j["sweeps"].size(), 0u) << "bob lists only his own sweeps";

  d.token = root;
  const Reply all = d.get("/jobs");
  EXPECT_EQ(all.j["total"], 3) << "an admin sees every job";
  EXPECT_EQ(d.get("/sweeps").j["sweeps"].size(), 1u) << "and every sweep";
  EXPECT_EQ(d.get(sweep_path).status, 200);
  EXPECT_EQ(d.cancel(b).value("state", ""), "cancelled") << "an admin cancels anyone's job";
  EXPECT_EQ(d.wait_finished(a).value("state", ""), "succeeded");

  ASSERT_EQ(magalignd(d, {"user", "revoke", "alice"}), 0);
  d.token = alice;
  EXPECT_TRUE(is_401(d.get("/jobs"))) << "a revoked token stops working at once";
  std::string list;
  ASSERT_EQ(magalignd(d, {"user", "list"}, &list), 0);
  EXPECT_NE(list.find("revoked"), std::string::npos) << list;
  EXPECT_NE(list.find("admin"), std::string::npos) << list;
  EXPECT_EQ(list.find(alice.substr(21)), std::string::npos) << "no secret in the list";
  EXPECT_EQ(magalignd(d, {"user", "add", "Not/A/Name"}), 2);
  EXPECT_EQ(magalignd(d, {"user", "add", "bob"}), 1) << "names are unique";
}

// Every route with a job or sweep id, as the daemon's OpenAPI document lists them (held
// equal to the route table by test_http), so a route added later is checked here too.
TEST_F(DaemonAuth, EveryRouteOfAJobOrSweepIsItsOwnersAndAdminsOnly) {
  Daemon& d = start_daemon(with_auth(2));
  const std::string alice = add_user(d, "alice"), bob = add_user(d, "bob"), root = add_user(d, "root", {"--admin"});
  d.token = alice;
  const auto job = d.submit(small_spec("job"));
  const Reply sweep = d.post_json("/sweeps", {{"base", long_spec("sw")}, {"axes", {{{"path", "seed"}, {"values", {1}}}}}});
  ASSERT_EQ(sweep.status, 201) << describe(sweep);
  const std::int64_t sweep_id = sweep.j.value("id", 0);
  ASSERT_EQ(d.wait_finished(job).value("state", ""), "succeeded");
  d.wait_state(sweep.j["jobs"][0].value("id", 0), "running");
  ASSERT_FALSE(d.get("/jobs/" + std::to_string(job) + "/snapshots").j["snapshots"].empty());
  const Reply doc = d.get("/openapi.json");
  ASSERT_EQ(doc.status, 200) << describe(doc);
  const auto ops = operations_on(doc.j["paths"], job, sweep_id);
  ASSERT_GE(ops.size(), 12u) << "docs/api.md has 10 operations on a job and 2 on a sweep";

  // What bob could change: whether alice's job is still there and her sweep still runs.
  const auto alices = [&] {
    d.token = alice;
    const Reply j = d.get("/jobs/" + std::to_string(job)), s = d.get("/sweeps/" + std::to_string(sweep_id));
    return "job " + std::to_string(j.status) + " " + j.j.value("state", "") + ", sweep " + std::to_string(s.status) +
           " " + s.j.value("state", "");
  };
  const std::string untouched = "job 200 succeeded, sweep 200 running";
  ASSERT_EQ(alices(), untouched);
  for (const Operation& op : ops) {
    EXPECT_TRUE(is_error(send(d, bob, op), 404)) << "bob: " << op.method << " " << op.path;
    EXPECT_EQ(alices(), untouched) << "after bob's " << op.method << " " << op.path;
  }
  for (const Operation& op : operations_on(doc.j["paths"], 987654, 987654))
    EXPECT_TRUE(is_error(send(d, bob, op), 404)) << "no such job or sweep: " << op.method << " " << op.path;
  for (const Operation& op : ops) {
    if (op.method != "GET") continue;
    const Reply r = send(d, root, op);
    EXPECT_TRUE(answered(r)) << "an admin: " << op.method << " " << op.path << ": " << describe(r);
  }
  for (const Operation& op : ops) {
    const Reply r = send(d, alice, op);
    EXPECT_TRUE(answered(r)) << "alice: " << op.method << " " << op.path << ": " << describe(r);
  }
  EXPECT_NE(alices(), untouched) << "alice's own cancel and delete do change them";
}

TEST_F(DaemonAuth, JobsFromBeforeAuthHaveNoOwnerAndOnlyAdminsSeeThem) {
  Daemon& d = start_daemon();  // loopback: auth off
  const auto legacy = d.submit(small_spec("legacy"));
  EXPECT_TRUE(d.job(legacy)["owner"].is_null());
  EXPECT_TRUE(d.get("/me").j.value("admin", false)) << "with auth off everyone is an admin";
  d.wait_finished(legacy);
  ASSERT_EQ(d.terminate(), 0);
  d.options().extra_args = {"--auth", "on"};
  const std::string alice = add_user(d, "alice"), root = add_user(d, "root", {"--admin"});
  d.start();
  d.token = alice;
  EXPECT_TRUE(is_error(d.get("/jobs/" + std::to_string(legacy)), 404));
  EXPECT_EQ(d.get("/jobs").j["total"], 0);
  d.token = root;
  EXPECT_EQ(d.job(legacy).value("state", ""), "succeeded");
  EXPECT_EQ(d.get("/jobs").j["total"], 1);
}

TEST_F(DaemonAuth, QuotasPerUserWithOverrides) {
  Daemon& d = start_daemon(with_auth(1, {"--max-jobs", "2"}));
  const std::string alice = add_user(d, "alice", {"--max-particles", "59"});
  const std::string bob = add_user(d, "bob");
  d.token = alice;
  const Reply big = d.post_json("/jobs", small_spec());  // 60 particles
  EXPECT_TRUE(is_error(big, 400, "/particles/count"));
  EXPECT_TRUE(names_limit(big, "max_particles", 59)) << "alice's own quota";
  EXPECT_EQ(d.get("/me").j["quota"].value("max_particles", 0), 59);

  d.token = bob;
  const auto first = d.submit(long_spec("1")), second = d.submit(long_spec("2"));
  const Reply third = d.post_json("/jobs", small_spec());
  EXPECT_TRUE(is_error(third, 429));
  EXPECT_TRUE(names_limit(third, "max_jobs", 2)) << "queued plus running, the daemon's default";
  ASSERT_EQ(magalignd(d, {"user", "set", "bob", "--max-jobs", "4"}), 0);
  const auto third_id = d.submit(long_spec("3"));
  const Reply sweep = d.post_json("/sweeps", {{"base", long_spec("sw")}, {"axes", {{{"path", "seed"}, {"values", {1, 2}}}}}});
  EXPECT_TRUE(is_error(sweep, 429));
  EXPECT_TRUE(names_limit(sweep, "max_jobs", 4)) << "a sweep counts with all its jobs";
  EXPECT_EQ(d.get("/sweeps").j["sweeps"].size(), 0u) << "refused whole";
  for (auto id : {first, second, third_id}) d.post_empty("/jobs/" + std::to_string(id) + "/cancel");

  const std::string carol = add_user(d, "carol", {"--max-simulated-us", "10"});
  d.token = carol;
  const Reply long_one = d.post_json("/jobs", small_spec());
  EXPECT_TRUE(is_error(long_one, 400, "/alignment/duration_us"));
  EXPECT_TRUE(names_limit(long_one, "max_simulated_us", 10)) << "carol's own simulated-time quota";
}

TEST_F(DaemonAuth, OneUsersHundredJobSweepDoesNotStarveAnothersJob) {
  Daemon& d = start_daemon(with_auth(1, {"--max-jobs", "200"}));
  const std::string alice = add_user(d, "alice"), bob = add_user(d, "bob");
  d.token = alice;
  json seeds = json::array();
  for (int i = 1; i <= 100; ++i) seeds.push_back(i);
  const Reply sweep = d.post_json("/sweeps", {{"base", long_spec("sweep")}, {"axes", {{{"path", "seed"}, {"values", seeds}}}}});
  ASSERT_EQ(sweep.status, 201) << describe(sweep);
  const std::int64_t first = sweep.j["jobs"][0].value("id", 0);
  d.wait_state(first, "running");
  d.token = bob;
  const auto single = d.submit(small_spec("single"));
  // The one worker frees up: bob's job is next, not alice's 99 others.
  d.token = alice;
  d.cancel(first);
  d.token = bob;
  const std::string bob_started = d.wait_finished(single).value("started_at", "");
  d.token = alice;
  const Reply mine = d.get("/jobs?limit=1000");
  ASSERT_EQ(mine.j.value("total", 0), 100);
  std::vector<std::int64_t> before_bob;
  for (const json& j : mine.j["jobs"])
    if (j["started_at"].is_string() && j["started_at"].get<std::string>() < bob_started) before_bob.push_back(j["id"]);
  EXPECT_EQ(before_bob, std::vector<std::int64_t>{first}) << "only the sweep job already running started before bob's";
  EXPECT_EQ(d.post_empty("/sweeps/" + std::to_string(sweep.j.value("id", 0)) + "/cancel").status / 100, 2);
}

TEST_F(DaemonAuth, RateLimitAndSecurityHeaders) {
  Daemon& d = make_daemon(workers(1));
  d.options().extra_args = {"--rate-limit", "5"};
  fs::create_directories(d.dir() / "web");
  std::ofstream(d.dir() / "web" / "index.html") << "<!doctype html>";
  d.start();
  for (const Reply& r : {d.get("/health"), d.get("/jobs/999"), d.raw_get("/")}) {
    EXPECT_EQ(r.header("X-Content-Type-Options"), "nosniff") << describe(r);
    EXPECT_EQ(r.header("X-Frame-Options"), "DENY");
    EXPECT_EQ(r.header("Referrer-Policy"), "no-referrer");
    EXPECT_NE(r.header("Content-Security-Policy").find("default-src 'self'"), std::string::npos);
    EXPECT_NE(r.header("Content-Security-Policy").find("frame-ancestors 'none'"), std::string::npos);
  }
  int ok = 0;
  Reply limited;
  for (int i = 0; i < 30 && limited.status != 429; ++i) {
    const Reply r = d.get("/me");
    if (r.status == 200) ++ok;
    else limited = r;
  }
  EXPECT_TRUE(is_error(limited, 429));
  EXPECT_TRUE(names_limit(limited, "rate_limit", 5));
  EXPECT_GE(std::atoi(limited.header("Retry-After").c_str()), 1) << limited.header("Retry-After");
  EXPECT_GE(ok, 5) << "a burst passes";
  EXPECT_LE(ok, 12) << "about two seconds' worth, then 429";
  EXPECT_EQ(d.get("/health").status, 200) << "health is never throttled";
  std::this_thread::sleep_for(1100ms);
  EXPECT_EQ(d.get("/me").status, 200) << "after Retry-After it answers again";
}

TEST_F(DaemonAuth, ABackupTakenWhileJobsRunRestoresToAServedDatabase) {
  Daemon& d = start_daemon(workers(2, 0.2));
  const auto done = d.submit(small_spec("done"));
  ASSERT_EQ(d.wait_finished(done).value("state", ""), "succeeded");
  const std::string done_path = "/jobs/" + std::to_string(done);
  const Reply summary = d.get(done_path + "/summary"), series = d.get(done_path + "/series?format=csv");
  ASSERT_EQ(summary.status, 200) << describe(summary);
  std::vector<std::int64_t> ids;
  for (int i = 0; i < 2; ++i) ids.push_back(d.submit(long_spec("run-" + std::to_string(i), 2)));
  for (int i = 0; i < 2; ++i) ids.push_back(d.submit(small_spec("s-" + std::to_string(i))));
  d.wait_job(ids[0], [](const json& j) { return j.value("progress", 0.0) > 0.05; }, "under way");
  const fs::path copy = d.dir() / "backup.db";
  const auto t0 = Clock::now();
  ASSERT_EQ(magalignd(d, {"backup", copy.string()}), 0) << "the backup checks integrity_check itself";
  std::cerr << "backup of a running daemon's database took " << seconds_since(t0) << " s\n";
  EXPECT_EQ(d.job(ids[0]).value("state", ""), "running") << "the daemon ran on meanwhile";
  d.kill9();

  Daemon& restored = make_daemon(workers(2));
  fs::copy_file(copy, restored.db_path());
  restored.start();
  const Reply list = restored.get("/jobs");
  ASSERT_EQ(list.status, 200) << describe(list);
  EXPECT_EQ(list.j["total"], 5) << "every job is in the copy";
  EXPECT_EQ(restored.get(done_path + "/summary").body, summary.body) << "a finished result reads back";
  EXPECT_EQ(restored.get(done_path + "/series?format=csv").body, series.body);
  for (auto id : ids) EXPECT_EQ(restored.wait_finished(id, 90s).value("state", ""), "succeeded") << id;
  const json resumed = restored.job(ids[0]);
  EXPECT_TRUE(std::any_of(resumed["transitions"].begin(), resumed["transitions"].end(), [](const json& t) {
    return t.value("note", "").rfind("resumed from the checkpoint", 0) == 0;
  })) << "the job running in the copy resumed from its checkpoint there: " << resumed["transitions"].dump();
}

}  // namespace
}  // namespace e2e
