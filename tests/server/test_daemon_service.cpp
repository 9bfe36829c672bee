// magalignd end to end: health, metrics, the OpenAPI document, static files and the
// command line (flags, exit codes, the listening line), against docs/api.md.
#include <thread>

#include "daemon_harness.hpp"

namespace e2e {
namespace {

class DaemonService : public DaemonTest {};

TEST_F(DaemonService, HealthAndMetricsAnswer) {
  Daemon& d = start_daemon(workers(2));
  const Reply h = d.get("/health");
  ASSERT_EQ(h.status, 200) << describe(h);
  EXPECT_EQ(h.j.value("status", ""), "ok");
  EXPECT_TRUE(h.j["version"].is_string() && !h.j["version"].get<std::string>().empty()) << h.body;
  EXPECT_TRUE(h.j["uptime_s"].is_number() && h.j["uptime_s"].get<double>() >= 0) << h.body;
  EXPECT_EQ(h.j.value("queue_depth", -1), 0);
  EXPECT_EQ(h.j.value("busy_workers", -1), 0);
  EXPECT_EQ(h.j.value("workers", -1), 2);

  const auto id = d.submit(small_spec());
  ASSERT_EQ(d.wait_finished(id).value("state", ""), "succeeded");
  d.get("/jobs/987654");  // one 404 to count

  for (const std::string path : {"/api/v1/metrics", "/metrics"}) {
    SCOPED_TRACE(path);
    // A request is counted once answered, so the count of the one just before may lag a little.
    Reply m;
    poll_until(
        [&] {
          m = d.raw_get(path);
          // The worker lets go of a job just after the store has it succeeded.
          return metric(m.body, "magalign_http_requests_total", {"route=\"/api/v1/jobs/{id}\"", "status=\"404\""})
                     .has_value() &&
                 metric(m.body, "magalign_busy_workers") == 0.0;
        },
        3s);
    ASSERT_EQ(m.status, 200) << describe(m);
    EXPECT_EQ(m.content_type().rfind("text/plain", 0), 0u) << m.content_type();
    EXPECT_NE(m.content_type().find("version=0.0.4"), std::string::npos) << m.content_type();
    const std::string& t = m.body;
    EXPECT_NE(t.find("magalign_jobs{state=\"succeeded\"}"), std::string::npos) << t;
    EXPECT_EQ(metric(t, "magalign_jobs", {"state=\"succeeded\""}), 1.0);
    for (const char* s : {"queued", "running", "failed", "cancelled"})
      EXPECT_EQ(metric(t, "magalign_jobs", {std::string("state=\"") + s + "\""}), 0.0) << s;
    EXPECT_NE(t.find("magalign_http_requests_total"), std::string::npos);
    EXPECT_GE(metric(t, "magalign_http_requests_total",
                     {"method=\"POST\"", "route=\"/api/v1/jobs\"", "status=\"201\""}).value_or(0), 1.0)
        << "the submit is counted under its route pattern";
    EXPECT_GE(metric(t, "magalign_http_requests_total",
                     {"method=\"GET\"", "route=\"/api/v1/jobs/{id}\"", "status=\"200\""}).value_or(0), 1.0)
        << "polls are counted under /api/v1/jobs/{id}";
    EXPECT_GE(metric(t, "magalign_http_requests_total", {"route=\"/api/v1/jobs/{id}\"", "status=\"404\""}).value_or(0),
              1.0);
    EXPECT_EQ(metric(t, "magalign_queue_depth"), 0.0);
    EXPECT_EQ(metric(t, "magalign_busy_workers"), 0.0);
    EXPECT_EQ(metric(t, "magalign_workers"), 2.0);
    EXPECT_GT(metric(t, "magalign_steps_total").value_or(0), 1000.0) << "the job's steps are counted";
    EXPECT_TRUE(metric(t, "magalign_particle_steps_per_second").has_value());
    EXPECT_TRUE(metric(t, "magalign_uptime_seconds").has_value());
    EXPECT_TRUE(metric(t, "magalign_http_request_duration_seconds_bucket", {"le=\"+Inf\""}).has_value());
    EXPECT_TRUE(metric(t, "magalign_http_request_duration_seconds_sum").has_value());
    EXPECT_TRUE(metric(t, "magalign_http_request_duration_seconds_count").has_value());
    for (const char* type : {"# TYPE magalign_jobs gauge", "# TYPE magalign_steps_total counter",
                             "# TYPE magalign_http_requests_total counter",
                             "# TYPE magalign_http_request_duration_seconds histogram"})
      EXPECT_NE(t.find(type), std::string::npos) << type;
  }
  {
    SCOPED_TRACE("an unknown path is counted as route other");
    d.raw_get("/no/such/thing");
    std::string t;
    poll_until(
        [&] {
          t = d.raw_get("/metrics").body;
          return metric(t, "magalign_http_requests_total", {"route=\"other\""}).has_value();
        },
        3s);
    EXPECT_GE(metric(t, "magalign_http_requests_total", {"route=\"other\"", "status=\"404\""}).value_or(0), 1.0) << t;
  }
}

// --http-threads 2: an open event stream holds one thread, the other keeps answering; the
// gauges show the running job.
TEST_F(DaemonService, AnEventStreamHoldsOneHttpThreadTheRestAnswer) {
  DaemonOptions o;
  o.extra_args = {"--http-threads", "2"};
  Daemon& d = start_daemon(o);
  const auto id = d.submit(long_spec());
  d.wait_state(id, "running");
  SseStream stream;
  std::thread reader([&] { stream = read_events(d, "/jobs/" + std::to_string(id) + "/events", 60s); });
  std::this_thread::sleep_for(300ms);
  const auto t0 = Clock::now();
  for (int i = 0; i < 20; ++i) EXPECT_EQ(d.get("/health").status, 200) << i;
  EXPECT_LT(seconds_since(t0), 10.0);
  std::string m;
  poll_until(
      [&] {
        m = d.raw_get("/metrics").body;
        return metric(m, "magalign_particle_steps_per_second").value_or(0) > 0;
      },
      5s);
  EXPECT_GT(metric(m, "magalign_particle_steps_per_second").value_or(0), 0.0) << "a job runs: steps per second > 0";
  EXPECT_EQ(metric(m, "magalign_busy_workers"), 1.0);
  EXPECT_EQ(metric(m, "magalign_jobs", {"state=\"running\""}), 1.0);
  d.cancel(id);
  reader.join();
  EXPECT_TRUE(stream.ended_by_server);
  EXPECT_GE(stream.events.size(), 2u);
}

// Served as OpenAPI 3; that its paths are the route table, test_http checks.
TEST_F(DaemonService, ServesTheOpenApiDocument) {
  Daemon& d = start_daemon();
  const Reply r = d.get("/openapi.json");
  ASSERT_EQ(r.status, 200) << describe(r);
  ASSERT_TRUE(r.j.is_object()) << "not valid JSON: " << r.body.substr(0, 300);
  ASSERT_TRUE(r.j["openapi"].is_string());
  EXPECT_EQ(r.j["openapi"].get<std::string>().rfind("3.", 0), 0u) << r.j["openapi"];
  EXPECT_TRUE(r.j["info"].is_object());
  EXPECT_TRUE(r.j["paths"].is_object());
}

TEST_F(DaemonService, ServesStaticFilesFromTheWebRootOnly) {
  Daemon& d = make_daemon();
  fs::create_directories(d.dir() / "web" / "css");
  std::ofstream(d.dir() / "web" / "index.html") << "<!doctype html><title>magalign</title>";
  std::ofstream(d.dir() / "web" / "css" / "site.css") << "body { margin: 0 }";
  std::ofstream(d.dir() / "secret.txt") << "outside the web root";
  fs::create_symlink(d.dir() / "secret.txt", d.dir() / "web" / "link.txt");
  d.start();

  const Reply root = d.raw_get("/");
  ASSERT_EQ(root.status, 200) << describe(root);
  EXPECT_EQ(root.body, "<!doctype html><title>magalign</title>");
  EXPECT_EQ(root.content_type().rfind("text/html", 0), 0u) << root.content_type();
  EXPECT_EQ(d.raw_get("/index.html").body, root.body);
  const Reply css = d.raw_get("/css/site.css");
  EXPECT_EQ(css.status, 200);
  EXPECT_EQ(css.body, "body { margin: 0 }");
  for (const std::string p : {"/missing.html", "/../secret.txt", "/css/../../secret.txt", "/%2e%2e/secret.txt",
                              "/css/%2e%2e/%2e%2e/secret.txt", "/..%2fsecret.txt", "/%2fsecret.txt", "/link.txt"}) {
    SCOPED_TRACE(p);
    const Reply r = d.raw_get(p);
    EXPECT_TRUE(is_error(r, 404));
    EXPECT_EQ(r.body.find("outside the web root"), std::string::npos) << "served a file outside the web root";
  }
  EXPECT_EQ(d.get("/health").status, 200) << "the API is still under /api/v1";
}

TEST_F(DaemonService, CommandLineFlagsAndExitCodes) {
  Daemon& d = start_daemon();
  // Exactly one line on stdout, naming the address.
  std::string out;
  poll_until([&] { out = d.stdout_log(); return !out.empty() && out.back() == '\n'; }, 10s);
  EXPECT_EQ(out, "magalignd listening on http://127.0.0.1:" + std::to_string(d.port()) + "\n");

  const fs::path dir = d.dir();
  auto run = [&](std::vector<std::string> args, const std::string& log) {
    args.insert(args.begin(), magalignd_path());
    return run_command(args, dir / log, 5s);
  };
  const std::vector<std::string> base = {"--listen", "127.0.0.1:0", "--db", (dir / "other.db").string()};
  auto with = [&](std::vector<std::string> extra) {
    std::vector<std::string> a = base;
    a.insert(a.end(), extra.begin(), extra.end());
    return a;
  };

  EXPECT_EQ(run({"--version"}, "version.log"), 0);
  EXPECT_NE(slurp(dir / "version.log").find("0.1.0"), std::string::npos) << slurp(dir / "version.log");
  EXPECT_EQ(run({"--help"}, "help.log"), 0);
  EXPECT_NE(slurp(dir / "help.log").find("--max-queued-jobs"), std::string::npos) << "help lists the flags";

  int bad_runs = 0;
  for (const auto& bad : std::vector<std::vector<std::string>>{{"--bogus"},
                                                               {"--workers", "0"},
                                                               {"--workers", "two"},
                                                               {"--checkpoint-every", "0"},
                                                               {"--max-particles", "-5"},
                                                               {"--listen", "nonsense"},
                                                               {"--config", (dir / "missing.json").string()},
                                                               {"--workers"}}) {
    std::string what;
    for (const auto& a : bad) what += a + " ";
    SCOPED_TRACE(what);
    const std::string log = "bad-" + std::to_string(++bad_runs) + ".log";
    EXPECT_EQ(run(with(bad), log), 2) << slurp(dir / log);
    EXPECT_FALSE(slurp(dir / log).empty()) << "an error message on stderr";
  }
  {
    SCOPED_TRACE("a config that is not a JSON object, or has an unknown key");
    std::ofstream(dir / "broken.json") << "{\"workers\": ";
    EXPECT_EQ(run(with({"--config", (dir / "broken.json").string()}), "broken.log"), 2) << slurp(dir / "broken.log");
    std::ofstream(dir / "unknown.json") << "{\"wrokers\": 2}";
    EXPECT_EQ(run(with({"--config", (dir / "unknown.json").string()}), "unknown.log"), 2) << slurp(dir / "unknown.log");
  }
  {
    SCOPED_TRACE("a database that cannot be opened");
    fs::create_directories(dir / "a-folder.db");
    EXPECT_EQ(run({"--listen", "127.0.0.1:0", "--db", (dir / "a-folder.db").string()}, "db.log"), 1)
        << slurp(dir / "db.log");
  }
  {
    SCOPED_TRACE("an address already in use");
    EXPECT_EQ(run(with({"--listen", "127.0.0.1:" + std::to_string(d.port())}), "bind.log"), 1)
        << "a second daemon on the port of a running one (-2: it kept running):\n" << slurp(dir / "bind.log");
  }
  {
    SCOPED_TRACE("a config file; flags on the command line win");
    Daemon& c = make_daemon();
    std::ofstream(c.dir() / "conf.json") << R"({"workers": 3, "max_particles": 77})";
    c.options().extra_args = {"--config", (c.dir() / "conf.json").string()};
    c.options().workers = 2;
    c.start();
    EXPECT_EQ(c.health().value("workers", 0), 2);
    json s = small_spec();
    s["particles"]["count"] = 78;
    const Reply r = c.post_json("/jobs", s);
    EXPECT_TRUE(is_error(r, 400, "/particles/count"));
    EXPECT_TRUE(names_limit(r, "max_particles", 77)) << "the config's limit applies";
    EXPECT_EQ(c.terminate(), 0);
  }
  {
    SCOPED_TRACE("the database folder is created");
    Daemon& n = make_daemon();
    n.options().extra_args = {"--db", (n.dir() / "deeper" / "still" / "jobs.db").string()};
    n.start();
    EXPECT_TRUE(fs::exists(n.dir() / "deeper" / "still" / "jobs.db"));
    EXPECT_EQ(n.terminate(30s, SIGINT), 0) << "SIGINT ends the daemon like SIGTERM";
  }
  EXPECT_EQ(d.terminate(), 0) << "SIGTERM of an idle daemon exits 0";
}

}  // namespace
}  // namespace e2e
