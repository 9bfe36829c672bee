// magalignd end to end: every kind of bad input answers the status of docs/api.md and a
// JSON body naming the problem, and the daemon keeps answering afterwards.
#include <thread>

#include "daemon_harness.hpp"

namespace e2e {
namespace {

std::string id_path(std::int64_t id, const std::string& rest = "") { return "/jobs/" + std::to_string(id) + rest; }

// Limits small enough to reach with small bodies and jobs.
DaemonOptions limited() {
  DaemonOptions o;
  o.workers = 1;
  o.extra_args = {"--max-body-bytes", "4096", "--max-particles", "100", "--max-simulated-us", "100",
                  "--max-queued-jobs", "1"};
  return o;
}

void expect_still_healthy(const Daemon& d) {
  const Reply h = d.get("/health");
  EXPECT_EQ(h.status, 200) << describe(h);
  EXPECT_EQ(h.j.value("status", ""), "ok") << h.body;
}

class DaemonErrors : public DaemonTest {};

TEST_F(DaemonErrors, BadSpecsAndBodiesAreRefusedWithTheirPaths) {
  Daemon& d = start_daemon(limited());

  {
    SCOPED_TRACE("a value out of range");
    json s = small_spec();
    s["alignment"]["field_T"] = -1;
    const Reply r = d.post_json("/jobs", s);
    EXPECT_TRUE(is_error(r, 400, "/alignment/field_T", "[0, 100]"));
    EXPECT_EQ(r.j.value("error", ""), "invalid spec");
  }
  {
    SCOPED_TRACE("an unknown key");
    json s = small_spec();
    s["alignment"]["feild_T"] = 1;
    EXPECT_TRUE(is_error(d.post_json("/jobs", s), 400, "/alignment/feild_T", "unknown key"));
  }
  {
    SCOPED_TRACE("several problems at once");
    json s = small_spec();
    s["alignment"]["feild_T"] = 1;
    s["material"] = {{"friction", 1.5}};
    s["particles"]["count"] = "many";
    const Reply r = d.post_json("/jobs", s);
    EXPECT_TRUE(is_error(r, 400, "/alignment/feild_T"));
    EXPECT_TRUE(is_error(r, 400, "/material/friction", "[0, 1]"));
    EXPECT_TRUE(is_error(r, 400, "/particles/count", "integer"));
  }
  {
    SCOPED_TRACE("an unknown preset");
    EXPECT_TRUE(is_error(d.post_json("/jobs", {{"preset", "nope"}}), 400, "/preset", "quick"));
  }
  {
    SCOPED_TRACE("a set key that is not a spec key");
    const Reply r = d.post_json("/jobs", {{"preset", "quick"}, {"set", {{"alignment.feild_T", 1}}}});
    EXPECT_TRUE(is_error(r, 400, "/set/alignment.feild_T"));
  }
  {
    SCOPED_TRACE("a set value out of range: the path points into the resolved spec");
    const Reply r = d.post_json("/jobs", {{"preset", "quick"}, {"set", {{"alignment.field_T", -1}}}});
    EXPECT_TRUE(is_error(r, 400, "/alignment/field_T"));
  }
  {
    SCOPED_TRACE("set is not an object");
    EXPECT_TRUE(is_error(d.post_json("/jobs", {{"preset", "quick"}, {"set", 5}}), 400, "", "set"));
  }
  {
    SCOPED_TRACE("the preset form with a spec key beside it");
    const Reply r = d.post_json("/jobs", {{"preset", "quick"}, {"particles", {{"count", 10}}}});
    EXPECT_TRUE(is_error(r, 400, "", "particles"));
  }
  for (const json& p : {json(5000), json("high"), json(1.5), json(-1001)}) {
    SCOPED_TRACE("priority " + p.dump());
    json s = small_spec();
    s["priority"] = p;
    EXPECT_TRUE(is_error(d.post_json("/jobs", s), 400, "/priority"));
  }
  {
    SCOPED_TRACE("a body nested deeper than 32 levels");
    std::string deep;
    for (int i = 0; i < 40; ++i) deep += "{\"x\":";
    deep += "1";
    deep.append(40, '}');
    const Reply r = d.post("/jobs", "{\"alignment\": " + deep + "}", "application/json");
    EXPECT_TRUE(is_error(r, 400, "/alignment"));
  }
  {
    SCOPED_TRACE("a body over --max-body-bytes");
    json s = small_spec();
    s["name"] = std::string(5000, 'x');
    const Reply r = d.post_json("/jobs", s);
    EXPECT_TRUE(is_error(r, 400));
    EXPECT_TRUE(names_limit(r, "max_body_bytes", 4096));
  }
  {
    SCOPED_TRACE("another content type");
    const Reply r = d.post("/jobs", small_spec().dump(), "text/plain");
    EXPECT_TRUE(is_error(r, 400, "", "Content-Type"));
    EXPECT_NE(r.j.value("error", "").find("text/plain"), std::string::npos) << "names what came: " << r.body;
  }
  {
    SCOPED_TRACE("broken JSON");
    EXPECT_TRUE(is_error(d.post("/jobs", "{\"alignment\": ", "application/json"), 400, "", "not valid JSON"));
  }
  for (const char* body : {"[1, 2]", "42", "\"spec\"", "null"}) {
    SCOPED_TRACE(std::string("not an object: ") + body);
    EXPECT_TRUE(is_error(d.post("/jobs", body, "application/json"), 400));
  }
  {
    SCOPED_TRACE("particles.count over --max-particles");
    json s = small_spec();
    s["particles"]["count"] = 101;
    const Reply r = d.post_json("/jobs", s);
    EXPECT_TRUE(is_error(r, 400, "/particles/count", "100"));
    EXPECT_TRUE(names_limit(r, "max_particles", 100));
  }
  {
    SCOPED_TRACE("simulated time over --max-simulated-us");
    // Stage 1 is estimated at about 32 us here; 80 us of stage 2 passes 100 us.
    const Reply r = d.post_json("/jobs", small_spec("t", 80));
    EXPECT_TRUE(is_error(r, 400, "/alignment/duration_us"));
    EXPECT_TRUE(names_limit(r, "max_simulated_us", 100));
  }
  {
    SCOPED_TRACE("the same limits through the preset form");
    const Reply r = d.post_json("/jobs", {{"preset", "quick"}, {"set", {{"particles.count", 101}}}});
    EXPECT_TRUE(is_error(r, 400, "/particles/count"));
    EXPECT_TRUE(names_limit(r, "max_particles", 100));
  }
  // None of them made a job.
  EXPECT_EQ(d.get("/jobs").j.value("total", -1), 0);
  expect_still_healthy(d);
}

// Bodies within the default size limit that are valid JSON in shape but hostile: bad
// bytes, deep nesting, very many keys. Each is a 400, never a crash or a 500.
TEST_F(DaemonErrors, HostileBodiesAreRefusedAndTheDaemonRunsOn) {
  Daemon& d = start_daemon();
  // Each body on its own: a crash is reported, and the daemon started again for the next.
  auto probe = [&](const std::string& what, const std::string& body, const std::string& path) {
    SCOPED_TRACE(what);
    ASSERT_LT(body.size(), 1048576u) << "the probe must stay under the default max_body_bytes";
    EXPECT_TRUE(is_error(d.post("/jobs", body, "application/json"), 400, path));
    std::this_thread::sleep_for(50ms);
    if (const auto how = d.ended_by_itself()) {
      ADD_FAILURE() << "magalignd died on this body: " << how.value();
      d.start();
    }
  };
  probe("a string that is not UTF-8", "{\"name\": \"\xff\xfe\"}", "");
  {
    std::string body;
    for (int i = 0; i < 100000; ++i) body += "{\"a\":";
    body += "1";
    body.append(100000, '}');
    probe("an object nested 100000 deep (600 kB)", body, "/a");
  }
  {
    std::string body = "{\"particles\": ";
    body.append(450000, '[');
    body.append(450000, ']');
    body += "}";
    probe("an array nested 450000 deep as a spec value (900 kB)", body, "/particles");
  }
  {
    json s = json::object();
    for (int i = 0; i < 20000; ++i) {
      std::string key = "k";
      key += std::to_string(i);
      s[key] = i;
    }
    probe("20000 unknown keys", s.dump(), "");
  }
  EXPECT_EQ(d.get("/jobs").j.value("total", -1), 0);
  expect_still_healthy(d);
}

TEST_F(DaemonErrors, StateConflictsAndTheQueueLimit) {
  Daemon& d = start_daemon(limited());
  const auto done = d.submit(small_spec("done"));
  ASSERT_EQ(d.wait_finished(done).value("state", ""), "succeeded");
  {
    SCOPED_TRACE("cancel of a succeeded job");
    EXPECT_TRUE(is_error(d.post_empty(id_path(done, "/cancel")), 409));
    EXPECT_EQ(d.job(done).value("state", ""), "succeeded");
  }

  const auto run = d.submit(long_spec());
  d.wait_state(run, "running");
  const auto queued = d.submit(small_spec("queued"));
  {
    SCOPED_TRACE("one job queued with --max-queued-jobs 1");
    const Reply r = d.post_json("/jobs", small_spec("one too many"));
    EXPECT_TRUE(is_error(r, 429));
    EXPECT_TRUE(names_limit(r, "max_queued_jobs", 1));
  }
  {
    SCOPED_TRACE("DELETE of a running job");
    EXPECT_TRUE(is_error(d.del(id_path(run)), 409));
  }
  {
    SCOPED_TRACE("DELETE of a queued job");
    EXPECT_TRUE(is_error(d.del(id_path(queued)), 409));
  }
  {
    SCOPED_TRACE("packing before stage 1 has ended, summary before the end");
    EXPECT_TRUE(is_error(d.get(id_path(queued, "/packing")), 404));
    EXPECT_TRUE(is_error(d.get(id_path(queued, "/summary")), 404));
    EXPECT_TRUE(is_error(d.get(id_path(run, "/summary")), 404));
  }
  {
    SCOPED_TRACE("the series of a queued job: there, but empty");
    const Reply r = d.get(id_path(queued, "/series"));
    EXPECT_EQ(r.status, 200) << describe(r);
    EXPECT_EQ(r.j.value("total", -1), 0);
    EXPECT_TRUE(r.j["rows"].is_array() && r.j["rows"].empty()) << r.body;
  }
  EXPECT_EQ(d.job(run).value("state", ""), "running");
  EXPECT_EQ(d.job(queued).value("state", ""), "queued");

  ASSERT_EQ(d.post_empty(id_path(queued, "/cancel")).status, 200);
  d.cancel(run);
  // The queue has room again.
  const Reply again = d.post_json("/jobs", small_spec("room again"));
  EXPECT_EQ(again.status, 201) << describe(again);
  EXPECT_EQ(d.get("/jobs").j.value("total", -1), 4);
  expect_still_healthy(d);
}

TEST_F(DaemonErrors, UnknownIdsRoutesMethodsAndBadQueries) {
  Daemon& d = start_daemon(limited());
  const auto id = d.submit(small_spec());
  d.wait_finished(id);

  for (const std::string p : {"/jobs/987654", "/jobs/abc", "/jobs/0", "/jobs/-1", "/jobs/1.5", "/jobs/987654/series",
                              "/jobs/987654/packing", "/jobs/987654/events", "/jobs/abc/series"}) {
    SCOPED_TRACE("GET " + p);
    EXPECT_TRUE(is_error(d.get(p), 404));
  }
  EXPECT_TRUE(is_error(d.get("/jobs/987654/summary"), 404));
  {
    SCOPED_TRACE("cancel and delete of an unknown id");
    EXPECT_TRUE(is_error(d.post_empty("/jobs/987654/cancel"), 404));
    EXPECT_TRUE(is_error(d.del("/jobs/987654"), 404));
  }
  for (const std::string p : {"/api/v1/nope", "/api/v1/jobs/1/nope", "/api/v2/jobs", "/nope", "/"}) {
    SCOPED_TRACE("GET " + p + " (no web root)");
    EXPECT_TRUE(is_error(d.raw_get(p), 404));
  }
  {
    SCOPED_TRACE("POST to an unknown route");
    EXPECT_TRUE(is_error(d.post_json("/nope", json::object()), 404));
  }

  auto c = d.client();
  struct MethodCase {
    std::string what;
    httplib::Result result;
    std::vector<std::string> allow;
  };
  std::vector<MethodCase> cases;
  cases.push_back({"PUT /jobs", c->Put(kApi + "/jobs", "{}", "application/json"), {"GET", "POST"}});
  cases.push_back({"DELETE /jobs", c->Delete(kApi + "/jobs"), {"GET", "POST"}});
  cases.push_back({"POST /jobs/{id}", c->Post(kApi + id_path(id), "{}", "application/json"), {"GET", "DELETE"}});
  cases.push_back({"GET /jobs/{id}/cancel", c->Get(kApi + id_path(id, "/cancel")), {"POST"}});
  cases.push_back({"DELETE /health", c->Delete(kApi + "/health"), {"GET"}});
  cases.push_back({"PATCH /jobs/{id}/series", c->Patch(kApi + id_path(id, "/series"), "{}", "application/json"), {"GET"}});
  for (auto& m : cases) {
    SCOPED_TRACE(m.what);
    const Reply r = to_reply(m.result);
    EXPECT_TRUE(is_error(r, 405));
    const std::string allow = r.header("Allow");
    EXPECT_FALSE(allow.empty()) << "405 without an Allow header";
    for (const auto& meth : m.allow) EXPECT_NE(allow.find(meth), std::string::npos) << "Allow: " << allow;
  }

  for (const auto& [q, name] : std::vector<std::pair<std::string, std::string>>{{"state=bogus", "state"},
                                                                               {"limit=0", "limit"},
                                                                               {"limit=1001", "limit"},
                                                                               {"limit=ten", "limit"},
                                                                               {"limit=2.5", "limit"},
                                                                               {"offset=-1", "offset"},
                                                                               {"offset=x", "offset"}}) {
    SCOPED_TRACE("GET /jobs?" + q);
    EXPECT_TRUE(is_error(d.get("/jobs?" + q), 400, "/query/" + name));
  }
  for (const auto& [q, name] : std::vector<std::pair<std::string, std::string>>{
           {"stage=bogus", "stage"}, {"format=xml", "format"}, {"offset=-1", "offset"}, {"offset=abc", "offset"}}) {
    SCOPED_TRACE("GET /jobs/{id}/series?" + q);
    EXPECT_TRUE(is_error(d.get(id_path(id, "/series?" + q)), 400, "", name));
  }
  // The good forms of the same parameters.
  EXPECT_EQ(d.get("/jobs?state=succeeded&limit=1000&offset=0").status, 200);
  EXPECT_EQ(d.get("/jobs?limit=1").j["jobs"].size(), 1u);
  EXPECT_EQ(d.get("/jobs?offset=5").j["jobs"].size(), 0u);
  expect_still_healthy(d);
}

}  // namespace
}  // namespace e2e
