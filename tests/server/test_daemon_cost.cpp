// magalignd end to end: a job's cost is held at the door, numbers the parser cannot hold
// are a 400 at their path, large offsets are not truncated, and a long series is read in
// pages (JSON) or streamed whole (CSV).
#include "daemon_harness.hpp"

namespace e2e {
namespace {

class DaemonCost : public DaemonTest {};

TEST_F(DaemonCost, OverflowingNumbersAndOffsetsAreNotInternalErrors) {
  Daemon& d = start_daemon();
  // 1e999 does not fit a double: 400 at its path, not 500 with the parser's text.
  const Reply r = d.post("/jobs", R"({"name": "x", "alignment": {"field_T": 1, "duration_us": 1e999}})",
                         "application/json");
  EXPECT_TRUE(is_error(r, 400, "/alignment/duration_us", "too large")) << describe(r);
  const Reply in_array = d.post("/jobs", R"({"alignment": {"field_direction": [0, -1e999, 1]}})", "application/json");
  EXPECT_TRUE(is_error(in_array, 400, "/alignment/field_direction/1")) << describe(in_array);
  const Reply in_set = d.post("/jobs", R"({"preset": "quick", "set": {"alignment.field_T": 2e400}})", "application/json");
  EXPECT_TRUE(is_error(in_set, 400, "/set/alignment.field_T")) << describe(in_set);

  // offset 2^32 was truncated to 0 and listed the first page again.
  d.submit(small_spec("a"));
  const Reply far = d.get("/jobs?offset=4294967296");
  ASSERT_EQ(far.status, 200) << describe(far);
  EXPECT_EQ(far.j["total"], 1);
  EXPECT_TRUE(far.j["jobs"].empty()) << far.body;
  EXPECT_EQ(far.j["offset"], 4294967296LL);
  const Reply sweeps = d.get("/sweeps?offset=4294967296");
  ASSERT_EQ(sweeps.status, 200) << describe(sweeps);
  EXPECT_EQ(sweeps.j["offset"], 4294967296LL);
}

TEST_F(DaemonCost, TheDaemonsCostLimitsAreNamedInThe400) {
  DaemonOptions o;
  o.extra_args = {"--max-steps", "1000", "--max-frames", "20"};
  Daemon& d = start_daemon(o);
  Reply r = d.post_json("/jobs", small_spec("steps"));
  EXPECT_TRUE(is_error(r, 400, "", "max_steps")) << describe(r);
  EXPECT_EQ(r.j.value("limit", ""), "max_steps") << r.body;
  EXPECT_EQ(r.j.value("limit_value", 0.0), 1000) << r.body;
  EXPECT_TRUE(r.j.contains("cost")) << r.body;
}

TEST_F(DaemonCost, ALongSeriesIsReadInPagesAndStreamedAsCsv) {
  Daemon& d = start_daemon();
  json spec = small_spec("paged");
  spec["output"] = {{"sample_every_us", 0.002}};  // about 100 stage 2 samples
  const std::int64_t id = d.submit(spec);
  ASSERT_EQ(d.wait_finished(id)["state"], "succeeded");
  const std::string base = "/jobs/" + std::to_string(id) + "/series";
  const Reply all = d.get(base);
  ASSERT_EQ(all.status, 200) << describe(all);
  const long total = all.j["total"];
  ASSERT_GE(total, 90);  // samples fall on whole dipole cycles
  EXPECT_EQ(all.j["rows"].size(), static_cast<std::size_t>(total));  // under one page: all of it, as before
  EXPECT_TRUE(all.j["next_offset"].is_null()) << all.body.substr(0, 200);

  json rows = json::array();
  long offset = 0;
  int pages = 0;
  for (; pages < 100; ++pages) {
    const Reply p = d.get(base + "?limit=30&offset=" + std::to_string(offset));
    ASSERT_EQ(p.status, 200) << describe(p);
    EXPECT_LE(p.j["rows"].size(), 30u);
    EXPECT_EQ(p.j["limit"], 30);
    for (const auto& row : p.j["rows"]) rows.push_back(row);
    if (p.j["next_offset"].is_null()) break;
    offset = p.j["next_offset"];
  }
  EXPECT_EQ(pages + 1, (total + 29) / 30);
  EXPECT_EQ(rows, all.j["rows"]);
  EXPECT_TRUE(is_error(d.get(base + "?limit=0"), 400, "/query/limit"));
  EXPECT_TRUE(is_error(d.get(base + "?limit=1000001"), 400, "/query/limit"));

  const Reply csv = d.get(base + "?format=csv");
  ASSERT_EQ(csv.status, 200) << describe(csv);
  EXPECT_EQ(std::count(csv.body.begin(), csv.body.end(), '\n'), total + 1);  // the header and every row
}

// The work a user may have queued and running at once, summed over the jobs' estimates:
// with the limit at 2.5 jobs' worth, two jobs are in, the third is 429 naming the limit,
// and once one is cancelled there is room again. One job over it alone is a 400.
TEST_F(DaemonCost, AUsersQueuedWorkIsBoundedInAll) {
  DaemonOptions tiny;
  tiny.extra_args = {"--max-user-sphere-steps", "1"};
  Daemon& probe = start_daemon(tiny);
  const Reply alone = probe.post_json("/jobs", long_spec("a"));
  ASSERT_TRUE(is_error(alone, 400, "", "max_user_sphere_steps")) << describe(alone);
  EXPECT_EQ(alone.j.value("limit", ""), "max_user_sphere_steps") << alone.body;
  const double work = alone.j["cost"].value("sphere_steps", 0.0);
  ASSERT_GT(work, 1) << alone.body;

  DaemonOptions o;
  std::ostringstream limit;
  limit.precision(17);
  limit << 2.5 * work;
  o.extra_args = {"--max-user-sphere-steps", limit.str()};
  Daemon& d = start_daemon(o);
  d.submit(long_spec("a"));
  const std::int64_t second = d.submit(long_spec("b"));
  const Reply third = d.post_json("/jobs", long_spec("c"));
  ASSERT_TRUE(is_error(third, 429, "", "max_user_sphere_steps")) << describe(third);
  EXPECT_EQ(third.j.value("limit", ""), "max_user_sphere_steps") << third.body;
  EXPECT_DOUBLE_EQ(third.j.value("limit_value", 0.0), 2.5 * work) << third.body;
  // A sweep of two such points does not fit beside them either.
  const json sweep = {{"name", "s"}, {"base", long_spec("s")}, {"axes", {{{"path", "seed"}, {"values", {1, 2}}}}}};
  const Reply s = d.post_json("/sweeps", sweep);
  EXPECT_TRUE(is_error(s, 429, "", "max_user_sphere_steps")) << describe(s);

  ASSERT_EQ(d.post_empty("/jobs/" + std::to_string(second) + "/cancel").status, 200);
  EXPECT_EQ(d.post_json("/jobs", long_spec("c")).status, 201);
}

}  // namespace
}  // namespace e2e
