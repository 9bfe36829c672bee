// magalignd end to end: a job's life over HTTP (submit, poll, results, workers, cancel,
// priorities, a growing series, the event stream), against docs/api.md.
#include <algorithm>
#include <fstream>
#include <sstream>
#include <map>
#include <set>
#include <thread>

#include "daemon_harness.hpp"

namespace e2e {
namespace {

const std::vector<std::string> kColumns = {
    "t_s",          "step",         "alpha",         "p2",          "ke_trans_J",    "ke_rot_J",
    "e_zeeman_J",   "e_dipolar_J",  "e_elastic_J",   "e_gravity_J", "coordination",  "max_overlap_d",
    "sliding_fraction", "bed_height_d", "packing_fraction", "lid_height_d", "rms_speed_m_s",
    "alpha_moment", "magnetization"};

std::string id_path(std::int64_t id, const std::string& rest = "") { return "/jobs/" + std::to_string(id) + rest; }

std::vector<std::string> lines_of(const std::string& text) {
  std::vector<std::string> out;
  std::istringstream in(text);
  std::string line;
  while (std::getline(in, line)) out.push_back(line);
  return out;
}

std::string joined(const std::vector<std::string>& v, const char* sep = ",") {
  std::string s;
  for (const auto& x : v) s += (s.empty() ? "" : sep) + x;
  return s;
}

// The checks every stored series must pass: docs/api.md's JSON form, t_s from 0 upwards.
void expect_sensible_series(const json& s, std::int64_t id, const std::string& stage) {
  SCOPED_TRACE("series of stage " + stage);
  ASSERT_TRUE(s.is_object()) << s.dump();
  EXPECT_EQ(s.value("job_id", -1), id);
  EXPECT_EQ(s.value("stage", ""), stage);
  EXPECT_EQ(s.value("offset", -1), 0);
  ASSERT_TRUE(s.contains("columns") && s["columns"].is_array());
  EXPECT_EQ(s["columns"].get<std::vector<std::string>>(), kColumns);
  ASSERT_TRUE(s.contains("rows") && s["rows"].is_array());
  const auto& rows = s["rows"];
  EXPECT_EQ(s.value("total", -1), static_cast<long>(rows.size()));
  ASSERT_GT(rows.size(), 1u);
  double last_t = -1;
  long last_step = -1;
  for (size_t i = 0; i < rows.size(); ++i) {
    ASSERT_TRUE(rows[i].is_array() && rows[i].size() == kColumns.size()) << "row " << i << ": " << rows[i].dump();
    for (const auto& v : rows[i]) ASSERT_TRUE(v.is_number()) << "row " << i << ": " << rows[i].dump();
    const double t = rows[i][0].get<double>();
    const long step = rows[i][1].get<long>();
    if (i == 0) {
      EXPECT_EQ(t, 0.0) << "the first sample of a stage is at t_s = 0";
      EXPECT_EQ(step, 0);
    } else {
      EXPECT_GT(t, last_t) << "t_s does not increase at row " << i;
      EXPECT_GT(step, last_step) << "step does not increase at row " << i;
    }
    last_t = t;
    last_step = step;
  }
}

class DaemonJobs : public DaemonTest {};

TEST_F(DaemonJobs, ExportToLammpsRefusesClumpsNamingTheKey) {
  Daemon& d = start_daemon();
  const std::int64_t id = d.submit({{"preset", "quick-rod"}});
  EXPECT_TRUE(is_error(d.get(id_path(id, "/export/lammps")), 400, "", "particles.shape"));
  EXPECT_TRUE(is_error(d.get("/jobs/999/export/lammps"), 404));
}

TEST_F(DaemonJobs, LammpsEngineRefusesWhatTheDeckCannotExpressNamingTheKey) {
  Daemon& d = start_daemon();
  const json lammps = {{"engine", "lammps"}, {"material.contact_lever", "radius"}};
  EXPECT_TRUE(is_error(d.post_json("/jobs", json{{"preset", "quick-rod"}, {"set", lammps}}), 400,
                       "/particles/shape"));
  EXPECT_TRUE(is_error(d.post_json("/jobs", json{{"preset", "quick"}, {"set", {{"engine", "lammps"}}}}), 400,
                       "/material/contact_lever", "radius"));
  json plateau = lammps;
  plateau["alignment.plateau.enabled"] = true;
  EXPECT_TRUE(is_error(d.post_json("/jobs", json{{"preset", "quick"}, {"set", plateau}}), 400,
                       "/alignment/plateau/enabled"));
  EXPECT_TRUE(is_error(d.post_json("/jobs", json{{"preset", "quick"}, {"set", {{"engine", "lmp"}}}}), 400,
                       "/engine"));
}

bool have_lammps() { return std::system("command -v lmp >/dev/null && command -v mpirun >/dev/null") == 0; }

// The quick preset on LAMMPS with 2 MPI ranks, these keys changed.
json quick_on_lammps(json set) {
  set["engine"] = "lammps";
  set["material.contact_lever"] = "radius";
  set["numerics.threads"] = 2;
  return {{"preset", "quick"}, {"set", set}};
}

// The quick bed (smaller and shorter) on LAMMPS with 2 MPI ranks: packed and aligned by lmp,
// stored as any job.
TEST_F(DaemonJobs, LammpsEngineRunsQuickOnTwoRanksIntoTheStore) {
  ASSERT_TRUE(have_lammps()) << "needs LAMMPS and Open MPI: bash scripts/install-deps.sh";
  Daemon& d = start_daemon();
  const std::int64_t id = d.submit(quick_on_lammps({{"particles.count", 200},
                                                    {"container.initial_height_d", 12},
                                                    {"packing.settle_max_us", 1},
                                                    {"alignment.duration_us", 0.3}}));
  const json job = d.wait_finished(id, 400s);
  ASSERT_EQ(job.value("state", ""), "succeeded") << job.dump();
  const json& s = job["summary"];
  EXPECT_EQ(s.value("engine", ""), "lammps");
  EXPECT_EQ(s.value("n_bodies", 0), 200);
  EXPECT_GT(s.value("steps_packing", 0L), 0);
  EXPECT_GT(s.value("packing_fraction_bed", 0.0), 0.3);
  EXPECT_NEAR(s.value("alignment_time_s", 0.0), 0.3e-6, 1e-9);
  EXPECT_GT(s.value("alpha_final", 0.0), s.value("alpha_initial", 1.0));  // 1 T turns the moments
  double hist = 0;
  for (double c : s["cos_histogram"]["counts"]) hist += c;
  EXPECT_EQ(hist, 200);
  const Reply series = d.get(id_path(id, "/series"));
  ASSERT_EQ(series.status, 200) << describe(series);
  const json& rows = series.j["rows"];
  ASSERT_GE(rows.size(), 30u) << series.body;  // every 0.01 us over 0.3 us
  EXPECT_EQ(rows[0][0].get<double>(), 0.0);
  EXPECT_NEAR(rows.back()[2].get<double>(), s.value("alpha_final", 0.0), 1e-12);
  const Reply packing_series = d.get(id_path(id, "/series?stage=packing"));
  ASSERT_EQ(packing_series.status, 200);
  EXPECT_GT(packing_series.j["rows"].size(), 2u);
  EXPECT_EQ(d.get(id_path(id, "/packing")).status, 200);
  // The frames LAMMPS dumped, drawn by the render thread.
  ASSERT_TRUE(poll_until([&] {
    const Reply r = d.get(id_path(id, "/snapshots"));
    if (r.status != 200 || r.j["snapshots"].size() < 2) return false;
    for (const auto& x : r.j["snapshots"])
      if (!x.value("rendered", false)) return false;
    return true;
  }, 60s));
  const Reply png = d.get(id_path(id, "/snapshots/0.png"));
  EXPECT_EQ(png.status, 200);
  EXPECT_EQ(png.header("Content-Type"), "image/png");
}

// The processes whose parent is pid, and theirs (from /proc).
std::vector<pid_t> descendants(pid_t pid) {
  std::vector<pid_t> out, todo = {pid};
  while (!todo.empty()) {
    const pid_t p = todo.back();
    todo.pop_back();
    for (const auto& e : fs::directory_iterator("/proc")) {
      const std::string name = e.path().filename();
      if (name.find_first_not_of("0123456789") != std::string::npos) continue;
      std::ifstream st(e.path() / "stat");
      std::string line;
      if (!std::getline(st, line) || line.rfind(')') == std::string::npos) continue;
      std::istringstream rest(line.substr(line.rfind(')') + 2));
      char state;
      pid_t ppid = 0;
      rest >> state >> ppid;
      if (ppid == p && state != 'Z') out.push_back(std::stoi(name)), todo.push_back(std::stoi(name));
    }
  }
  return out;
}

// Cancelling a LAMMPS job stops mpirun and its ranks: nothing of it keeps running.
TEST_F(DaemonJobs, LammpsEngineJobCancelsAndStopsLammps) {
  ASSERT_TRUE(have_lammps()) << "needs LAMMPS and Open MPI: bash scripts/install-deps.sh";
  Daemon& d = start_daemon();
  const std::int64_t id = d.submit(quick_on_lammps({{"packing.settle_max_us", 1000}}));
  ASSERT_TRUE(poll_until([&] { return d.job(id).value("progress", 0.0) > 0; }, 120s)) << d.job(id).dump();
  std::vector<pid_t> lammps;  // mpirun and its ranks, once they have started
  ASSERT_TRUE(poll_until([&] { return (lammps = descendants(d.pid())).size() >= 3; }, 30s));
  const json job = d.cancel(id, 20s);
  EXPECT_EQ(job.value("state", ""), "cancelled");
  // Gone, the ranks too (they would outlive mpirun as orphans, no longer the daemon's).
  auto alive = [](pid_t p) {
    std::ifstream st("/proc/" + std::to_string(p) + "/stat");
    std::string line;
    return std::getline(st, line) && line.rfind(')') != std::string::npos && line[line.rfind(')') + 2] != 'Z';
  };
  EXPECT_TRUE(poll_until([&] { return std::none_of(lammps.begin(), lammps.end(), alive); }, 10s));
  EXPECT_TRUE(descendants(d.pid()).empty());
}

TEST_F(DaemonJobs, SubmitRunsToSucceededWithSummarySeriesAndPacking) {
  Daemon& d = start_daemon();
  // A charset parameter on the content type is allowed.
  const Reply sub = d.post("/jobs", small_spec().dump(), "application/json; charset=utf-8");
  ASSERT_EQ(sub.status, 201) << describe(sub);
  ASSERT_TRUE(sub.j.is_object());
  const std::int64_t id = sub.j.value("id", std::int64_t{0});
  ASSERT_GT(id, 0);
  EXPECT_EQ(sub.header("Location"), "/api/v1/jobs/" + std::to_string(id));
  EXPECT_EQ(sub.j.value("name", ""), "t");
  EXPECT_EQ(sub.j.value("priority", -99), 0);
  EXPECT_TRUE(sub.j["progress"].is_number());
  EXPECT_TRUE(is_time(sub.j["created_at"])) << sub.j["created_at"];
  EXPECT_TRUE(sub.j["finished_at"].is_null());
  EXPECT_TRUE(sub.j["summary"].is_null());
  EXPECT_TRUE(sub.j["error"].is_null());
  ASSERT_TRUE(sub.j["transitions"].is_array() && !sub.j["transitions"].empty()) << sub.body;
  EXPECT_EQ(sub.j["transitions"][0].value("state", ""), "queued");
  EXPECT_TRUE(is_time(sub.j["transitions"][0]["at"]));
  EXPECT_TRUE(sub.j["transitions"][0]["note"].is_string());
  // The full resolved spec, every section, with the submitted values and the defaults.
  const json& spec = sub.j["spec"];
  for (const char* k : {"name", "seed", "particles", "material", "container", "packing", "alignment", "numerics", "output"})
    EXPECT_TRUE(spec.contains(k)) << "resolved spec lacks " << k << ": " << spec.dump();
  EXPECT_EQ(spec["particles"].value("count", 0), 60);
  EXPECT_EQ(spec["alignment"].value("field_T", 0.0), 1.0);
  EXPECT_EQ(spec["alignment"].value("dt_s", json()).dump(), "\"auto\"");
  EXPECT_EQ(spec["material"].value("friction", 0.0), 0.3);

  const json done = d.wait_finished(id);
  ASSERT_EQ(done.value("state", ""), "succeeded") << done.dump();
  EXPECT_EQ(done.value("stage", ""), "done");
  EXPECT_EQ(done.value("progress", 0.0), 1.0);
  EXPECT_TRUE(done.value("has_packing", false));
  EXPECT_TRUE(done["error"].is_null());
  ASSERT_TRUE(is_time(done["started_at"]) && is_time(done["finished_at"])) << done.dump();
  EXPECT_LE(done["created_at"].get<std::string>(), done["started_at"].get<std::string>());
  EXPECT_LE(done["started_at"].get<std::string>(), done["finished_at"].get<std::string>());
  std::vector<std::string> states;
  for (const auto& t : done["transitions"]) states.push_back(t.value("state", ""));
  EXPECT_EQ(states, (std::vector<std::string>{"queued", "running", "succeeded"}));

  const json& sum = done["summary"];
  ASSERT_TRUE(sum.is_object()) << done.dump();
  EXPECT_EQ(sum.value("status", ""), "completed");
  EXPECT_EQ(sum.value("stage", ""), "done");
  EXPECT_EQ(sum.value("n_bodies", 0), 60);
  EXPECT_EQ(sum.value("seed", 0), 3);
  EXPECT_EQ(sum.value("name", ""), "t");
  for (const char* k : {"alpha_initial", "alpha_final", "alpha_max", "p2_final", "dt_packing_s", "dt_alignment_s",
                        "packing_fraction_bed", "lid_height_d", "bed_height_d", "wall_time_s", "particle_steps_per_s"}) {
    ASSERT_TRUE(sum.contains(k) && sum[k].is_number()) << k << " missing or not a number: " << sum.dump();
    EXPECT_TRUE(std::isfinite(sum[k].get<double>())) << k;
  }
  const double a0 = sum["alpha_initial"].get<double>(), a1 = sum["alpha_final"].get<double>();
  EXPECT_NEAR(a0, 0.5, 0.2) << "random easy axes start near alpha = 1/2";
  EXPECT_GT(a1, a0) << "the field aligns the particles";
  EXPECT_LE(a1, 1.0);
  ASSERT_TRUE(done["alpha"].is_number());
  EXPECT_NEAR(done["alpha"].get<double>(), a1, 1e-9) << "the job's latest alpha is the final one";
  ASSERT_TRUE(sum.contains("time_packing") && sum["time_packing"].is_object());
  ASSERT_TRUE(sum.contains("time_alignment") && sum["time_alignment"].is_object());

  // Series, JSON and CSV, both stages.
  std::map<std::string, std::string> csv;
  for (const std::string stage : {"alignment", "packing"}) {
    const Reply js = d.get(id_path(id, stage == "alignment" ? "/series" : "/series?stage=packing"));
    ASSERT_EQ(js.status, 200) << describe(js);
    EXPECT_EQ(js.content_type().rfind("application/json", 0), 0u) << js.content_type();
    expect_sensible_series(js.j, id, stage);
    const long total = js.j.value("total", 0L);

    const Reply c = d.get(id_path(id, "/series?format=csv&stage=" + stage));
    ASSERT_EQ(c.status, 200) << describe(c);
    EXPECT_EQ(c.content_type().rfind("text/csv", 0), 0u) << c.content_type();
    const auto lines = lines_of(c.body);
    ASSERT_FALSE(lines.empty());
    EXPECT_EQ(lines[0], joined(kColumns)) << "CSV header row";
    EXPECT_EQ(static_cast<long>(lines.size()) - 1, total) << "CSV rows vs JSON total";
    csv[stage] = c.body;
    // The CSV numbers read back to the JSON ones exactly.
    for (size_t i = 1; i < lines.size() && i - 1 < js.j["rows"].size(); ++i) {
      std::istringstream cells(lines[i]);
      std::string cell;
      for (size_t k = 0; std::getline(cells, cell, ','); ++k) {
        ASSERT_LT(k, kColumns.size()) << "CSV line " << i << " has too many cells";
        ASSERT_EQ(std::strtod(cell.c_str(), nullptr), js.j["rows"][i - 1][k].get<double>())
            << stage << " row " << i - 1 << ", column " << kColumns[k];
      }
    }

    // Reading in pieces: offset skips rows.
    const Reply tail = d.get(id_path(id, "/series?stage=" + stage + "&offset=" + std::to_string(total - 1)));
    ASSERT_EQ(tail.status, 200) << describe(tail);
    EXPECT_EQ(tail.j.value("offset", -1L), total - 1);
    EXPECT_EQ(tail.j.value("total", -1L), total);
    ASSERT_EQ(tail.j["rows"].size(), 1u);
    EXPECT_EQ(tail.j["rows"][0], js.j["rows"][total - 1]);
    const Reply past = d.get(id_path(id, "/series?stage=" + stage + "&offset=" + std::to_string(total)));
    ASSERT_EQ(past.status, 200) << describe(past);
    EXPECT_TRUE(past.j["rows"].is_array() && past.j["rows"].empty()) << past.body;
  }
  // The alignment series ends at the summary's final alpha.
  {
    const Reply js = d.get(id_path(id, "/series"));
    EXPECT_EQ(js.j["rows"].back()[2].get<double>(), a1);
    EXPECT_EQ(js.j["rows"][0][2].get<double>(), a0);
  }

  // The summary alone.
  {
    const Reply r = d.get(id_path(id, "/summary"));
    ASSERT_EQ(r.status, 200) << describe(r);
    EXPECT_EQ(r.j, sum);
  }

  const Reply pk = d.get(id_path(id, "/packing"));
  ASSERT_EQ(pk.status, 200) << describe(pk);
  EXPECT_EQ(pk.content_type(), "application/octet-stream");
  EXPECT_EQ(pk.header("Content-Disposition"),
            "attachment; filename=\"job-" + std::to_string(id) + "-packing.bin\"");
  EXPECT_GT(pk.body.size(), 60u * 3 * sizeof(double)) << "the bed has 60 positions at least";

  // The same spec through the command-line tool gives the same files (docs/api.md: the CLI's
  // formats exactly, the same bytes as packing.bin).
  const fs::path cli = d.dir() / "cli";
  {
    std::ofstream(d.dir() / "spec.json") << done["spec"].dump(2);
    const int rc = run_command({MAGALIGN_CLI_PATH, "run", (d.dir() / "spec.json").string(), "--out", cli.string(), "--quiet"},
                               d.dir() / "cli.log");
    ASSERT_EQ(rc, 0) << slurp(d.dir() / "cli.log");
  }
  EXPECT_TRUE(csv["alignment"] == slurp(cli / "series.csv"))
      << "daemon CSV vs the CLI's series.csv differ at " << first_difference(csv["alignment"], slurp(cli / "series.csv"));
  EXPECT_TRUE(csv["packing"] == slurp(cli / "packing_series.csv"))
      << "daemon CSV vs the CLI's packing_series.csv differ at "
      << first_difference(csv["packing"], slurp(cli / "packing_series.csv"));
  EXPECT_TRUE(pk.body == slurp(cli / "packing.bin")) << "GET packing differs from the CLI's packing.bin";
  EXPECT_EQ(physics_of_summary(sum), physics_of_summary(json::parse(slurp(cli / "summary.json"))));

  // The job as a LAMMPS deck: a tar of the folder the CLI's export writes, the bed included.
  const Reply deck = d.get(id_path(id, "/export/lammps"));
  ASSERT_EQ(deck.status, 200) << describe(deck);
  EXPECT_EQ(deck.content_type(), "application/x-tar");
  const std::string folder = "job-" + std::to_string(id) + "-lammps";
  EXPECT_EQ(deck.header("Content-Disposition"), "attachment; filename=\"" + folder + ".tar\"");
  {
    const int rc = run_command({MAGALIGN_CLI_PATH, "export", "lammps", cli.string(), "--out", (d.dir() / "deck").string()},
                               d.dir() / "export.log");
    ASSERT_EQ(rc, 0) << slurp(d.dir() / "export.log");
  }
  for (const char* file : {"in.stage1", "in.stage2", "start.data", "bed.data"}) {
    EXPECT_NE(deck.body.find(folder + "/" + file), std::string::npos) << file;
    EXPECT_NE(deck.body.find(slurp(d.dir() / "deck" / file)), std::string::npos) << file << " differs from the CLI's";
  }

  // The list, then delete.
  const Reply list = d.get("/jobs");
  ASSERT_EQ(list.status, 200) << describe(list);
  EXPECT_EQ(list.j.value("total", -1), 1);
  EXPECT_EQ(list.j.value("limit", -1), 50);
  EXPECT_EQ(list.j.value("offset", -1), 0);
  ASSERT_EQ(list.j["jobs"].size(), 1u);
  EXPECT_EQ(list.j["jobs"][0].value("id", std::int64_t{0}), id);

  const Reply del = d.del(id_path(id));
  ASSERT_EQ(del.status, 200) << describe(del);
  EXPECT_EQ(del.j, (json{{"deleted", id}}));
  EXPECT_TRUE(is_error(d.get(id_path(id)), 404));
  EXPECT_TRUE(is_error(d.get(id_path(id, "/series")), 404));
  EXPECT_TRUE(is_error(d.get(id_path(id, "/packing")), 404));
  EXPECT_TRUE(is_error(d.get(id_path(id, "/summary")), 404));
  EXPECT_EQ(d.get("/jobs").j.value("total", -1), 0);
}

// docs/api.md: 201 with the job object (state queued), also when an idle worker takes the
// job at once. The race with the worker is repeated so that an answer read after the
// start shows up reliably.
TEST_F(DaemonJobs, SubmitAnswersTheJobAsQueuedToAnIdleWorker) {
  Daemon& d = start_daemon();
  int late = 0;
  for (int round = 0; round < 200; ++round) {
    SCOPED_TRACE("round " + std::to_string(round));
    const Reply sub = d.post_json("/jobs", long_spec());
    ASSERT_EQ(sub.status, 201) << describe(sub);
    const bool as_submitted = sub.j.value("state", "") == "queued" && sub.j["started_at"].is_null() &&
                              sub.j["transitions"].size() == 1u;
    if (!as_submitted && late++ == 0) {
      ADD_FAILURE() << "the 201 answer is not the job as submitted (state queued, not started): "
                    << sub.body.substr(0, 400);
    }
    EXPECT_EQ(sub.j.value("stage", ""), "packing");
    EXPECT_TRUE(sub.j["alpha"].is_null());
    EXPECT_EQ(sub.j.value("has_packing", true), false);
    d.cancel(sub.j.value("id", std::int64_t{0}));
  }
  EXPECT_EQ(late, 0) << "of 200 answers, " << late << " showed the job already started";
}

TEST_F(DaemonJobs, PresetFormWithOverridesAndPriority) {
  Daemon& d = start_daemon();
  const json body = {{"preset", "quick"},
                     {"set",
                      {{"particles.count", 60},
                       {"container.side_d", 4},
                       {"container.initial_height_d", 20},
                       {"packing.settle_max_us", 5},
                       {"alignment.duration_us", 0.05},
                       {"alignment.dt_s", "auto"}}},
                     {"priority", 7}};
  const Reply r = d.post_json("/jobs", body);
  ASSERT_EQ(r.status, 201) << describe(r);
  EXPECT_EQ(r.j.value("priority", 0), 7);
  const json& spec = r.j["spec"];
  EXPECT_EQ(spec["particles"].value("count", 0), 60);
  EXPECT_EQ(spec["container"].value("side_d", 0.0), 4.0);
  EXPECT_EQ(spec["alignment"].value("duration_us", 0.0), 0.05);
  EXPECT_EQ(spec["alignment"].value("field_T", 0.0), 1.0) << "the quick preset's field stays";
  const json done = d.wait_finished(r.j["id"].get<std::int64_t>());
  EXPECT_EQ(done.value("state", ""), "succeeded") << done.dump();

  // GET /presets lists them with their full specs.
  const Reply p = d.get("/presets");
  ASSERT_EQ(p.status, 200) << describe(p);
  ASSERT_TRUE(p.j.contains("presets") && p.j["presets"].is_array()) << p.body;
  std::set<std::string> names;
  for (const auto& e : p.j["presets"]) {
    names.insert(e.value("name", ""));
    EXPECT_TRUE(e["description"].is_string());
    EXPECT_TRUE(e["spec"].is_object() && e["spec"].contains("particles") && e["spec"].contains("numerics")) << e.dump();
  }
  for (const char* n : {"quick", "paper-0.1T", "paper-0.5T", "paper-1.4T"}) EXPECT_TRUE(names.count(n)) << n;
}

TEST_F(DaemonJobs, TwoWorkersRunTwoJobsAtOnce) {
  Daemon& d = start_daemon(workers(2));
  const auto a = d.submit(long_spec("a"));
  const auto b = d.submit(long_spec("b"));
  json h;
  long running = 0;
  const bool both = poll_until(
      [&] {
        h = d.health();
        running = d.get("/jobs?state=running").j.value("total", 0L);
        return h.value("busy_workers", 0) == 2 && running == 2;
      },
      30s);
  EXPECT_TRUE(both) << "never saw both jobs running at once; last /health " << h.dump() << ", running " << running;
  EXPECT_EQ(h.value("workers", 0), 2);
  EXPECT_EQ(h.value("queue_depth", -1), 0);
  for (auto id : {a, b}) {
    const Reply c = d.post_empty(id_path(id, "/cancel"));
    EXPECT_EQ(c.status, 202) << "running: asked to stop; " << describe(c);
  }
  for (auto id : {a, b}) EXPECT_EQ(d.wait_finished(id, 10s).value("state", ""), "cancelled");
  EXPECT_TRUE(poll_until([&] { return d.health().value("busy_workers", -1) == 0; }, 10s));
}

TEST_F(DaemonJobs, CancelQueuedAndRunningJobs) {
  Daemon& d = start_daemon();
  const auto run = d.submit(long_spec());
  d.wait_state(run, "running");
  const auto q = d.submit(small_spec("queued"));
  ASSERT_EQ(d.job(q).value("state", ""), "queued");

  // queued: cancelled at once. The body of this POST is ignored (an HTML form's is refused:
  // DaemonTransport.CrossSiteFormsAreRefused).
  const Reply c1 = d.post(id_path(q, "/cancel"), "{\"reason\": \"ignored\"}", "application/json");
  ASSERT_EQ(c1.status, 200) << describe(c1);
  EXPECT_EQ(c1.j.value("state", ""), "cancelled");
  EXPECT_TRUE(c1.j["started_at"].is_null());
  EXPECT_TRUE(is_time(c1.j["finished_at"]));
  EXPECT_TRUE(c1.j["summary"].is_null());
  ASSERT_FALSE(c1.j["transitions"].empty());
  EXPECT_EQ(c1.j["transitions"].back().value("state", ""), "cancelled");
  // Again: nothing changes.
  const Reply c2 = d.post_empty(id_path(q, "/cancel"));
  ASSERT_EQ(c2.status, 200) << describe(c2);
  EXPECT_EQ(c2.j.value("state", ""), "cancelled");
  EXPECT_EQ(c2.j["transitions"], c1.j["transitions"]);
  EXPECT_EQ(c2.j["finished_at"], c1.j["finished_at"]);

  // running: asked to stop, and answered at once with 202, before it has stopped (at its
  // next poll, well within a second). An event stream open on it ends with the cancelled
  // state.
  ASSERT_EQ(d.job(run).value("state", ""), "running");
  SseStream stream;
  std::thread reader([&] { stream = read_events(d, id_path(run, "/events"), 20s); });
  std::this_thread::sleep_for(400ms);
  const auto t0 = Clock::now();
  const Reply c3 = d.post_empty(id_path(run, "/cancel"));
  ASSERT_EQ(c3.status, 202) << describe(c3);
  EXPECT_EQ(c3.j.value("id", std::int64_t{0}), run);
  EXPECT_EQ(c3.j.value("cancel_requested", false), true) << c3.body.substr(0, 300);
  const std::string answered_as = c3.j.value("state", "");
  EXPECT_TRUE(answered_as == "running" || answered_as == "cancelled") << answered_as;
  const json j = d.wait_state(run, "cancelled", 5s);
  const double took = seconds_since(t0);
  reader.join();
  EXPECT_TRUE(stream.ended_by_server) << "the stream of a cancelled job ends";
  ASSERT_FALSE(stream.events.empty());
  EXPECT_EQ(stream.events.back().event, "state");
  EXPECT_EQ(stream.events.back().j.value("state", ""), "cancelled") << stream.events.back().data;
  EXPECT_LT(took, 1.5) << "the running job took " << took << " s to end cancelled";
  EXPECT_TRUE(j["summary"].is_null());
  EXPECT_TRUE(is_error(d.get(id_path(run, "/summary")), 404)) << "a cancelled job has no summary";
  EXPECT_TRUE(j["error"].is_null());
  EXPECT_TRUE(is_time(j["started_at"]));
  EXPECT_TRUE(is_time(j["finished_at"]));
  std::vector<std::string> states;
  for (const auto& t : j["transitions"]) states.push_back(t.value("state", ""));
  EXPECT_EQ(states, (std::vector<std::string>{"queued", "running", "cancelled"}));
  EXPECT_TRUE(poll_until(
      [&] {
        const json h = d.health();
        return h.value("busy_workers", -1) == 0 && h.value("queue_depth", -1) == 0;
      },
      5s));
  // What was stored up to the cancel stays readable, and the job can be deleted.
  EXPECT_EQ(d.get(id_path(run, "/series?stage=packing")).status, 200);
  EXPECT_EQ(d.del(id_path(q)).status, 200);
  EXPECT_EQ(d.del(id_path(run)).status, 200);
}

// Cancels that arrive at every moment of a short job's life, also around its end: each
// answer is 200 (queued), 202 (running) or, once it has succeeded, 409, and the job ends in
// exactly one final state
// that fits its results.
TEST_F(DaemonJobs, CancelsRacingTheEndOfAJobLeaveOneConsistentEnd) {
  Daemon& d = start_daemon();
  json tiny = small_spec("tiny", 0.1);
  tiny["packing"]["settle_max_us"] = 5;
  const auto ref = d.submit(tiny);
  const json ref_job = d.wait_finished(ref);
  ASSERT_EQ(ref_job.value("state", ""), "succeeded");
  const auto ref_rows = d.get(id_path(ref, "/series")).j.value("total", -1L);
  double run_s = 0;
  {
    const auto t0 = Clock::now();
    d.wait_finished(d.submit(tiny));
    run_s = seconds_since(t0);
  }
  int cancelled = 0, succeeded = 0;
  for (int i = 0; i < 16; ++i) {
    SCOPED_TRACE("cancel " + std::to_string(i));
    const auto id = d.submit(tiny);
    std::this_thread::sleep_for(std::chrono::duration<double>(run_s * 1.2 * i / 15));
    const Reply c = d.post_empty(id_path(id, "/cancel"));
    const json j = d.wait_finished(id, 10s);
    const std::string state = j.value("state", "");
    EXPECT_TRUE(c.status == 200 || c.status == 202 || (c.status == 409 && state == "succeeded"))
        << describe(c) << "; ended " << state;
    int finals = 0;
    for (const auto& t : j["transitions"]) {
      const std::string ts = t.value("state", "");
      if (ts == "succeeded" || ts == "failed" || ts == "cancelled") ++finals;
    }
    EXPECT_EQ(finals, 1) << j["transitions"].dump();
    EXPECT_EQ(j["transitions"].back().value("state", ""), state);
    if (state == "succeeded") {
      ++succeeded;
      EXPECT_TRUE(j["summary"].is_object());
      EXPECT_EQ(j.value("progress", 0.0), 1.0);
      EXPECT_EQ(d.get(id_path(id, "/series")).j.value("total", -1L), ref_rows);
      EXPECT_EQ(physics_of_summary(j["summary"]).dump(), physics_of_summary(ref_job["summary"]).dump());
    } else {
      ++cancelled;
      EXPECT_EQ(state, "cancelled");
      EXPECT_TRUE(j["summary"].is_null());
    }
  }
  EXPECT_GT(cancelled, 0);
  RecordProperty("cancelled", cancelled);
  RecordProperty("succeeded", succeeded);
  EXPECT_TRUE(poll_until([&] { return d.health().value("busy_workers", -1) == 0; }, 5s));
  EXPECT_EQ(d.wait_finished(d.submit(tiny)).value("state", ""), "succeeded") << "the worker runs on";
}

// Several clients at once, and event streams open meanwhile: every request is answered.
TEST_F(DaemonJobs, ManyClientsAtOnceAreAllAnswered) {
  Daemon& d = start_daemon();
  const auto blocker = d.submit(long_spec());
  d.wait_state(blocker, "running");
  std::vector<SseStream> streams(3);
  std::vector<std::thread> readers;
  for (auto& st : streams) readers.emplace_back([&] { st = read_events(d, id_path(blocker, "/events"), 60s); });

  constexpr int kClients = 6, kRounds = 15;
  std::vector<std::vector<std::int64_t>> ids(kClients);
  std::vector<std::vector<std::string>> bad(kClients);
  std::vector<std::thread> clients;
  for (int c = 0; c < kClients; ++c) {
    clients.emplace_back([&, c] {
      for (int r = 0; r < kRounds; ++r) {
        std::string name = "client-";
        name += std::to_string(c);
        name += "-";
        name += std::to_string(r);
        const Reply sub = d.post_json("/jobs", small_spec(name));
        if (sub.status != 201 || !sub.j.is_object()) {
          bad[c].push_back("submit: " + describe(sub));
          continue;
        }
        const auto id = sub.j.value("id", std::int64_t{0});
        ids[c].push_back(id);
        for (const std::string& p : {id_path(id), std::string("/jobs?limit=5"), std::string("/health"),
                                     id_path(id, "/series"), std::string("/metrics")}) {
          const Reply r2 = d.get(p);
          if (r2.status != 200) bad[c].push_back("GET " + p + ": " + describe(r2));
        }
      }
    });
  }
  for (auto& t : clients) t.join();
  std::set<std::int64_t> unique;
  for (int c = 0; c < kClients; ++c) {
    for (const auto& b : bad[c]) ADD_FAILURE() << "client " << c << ": " << b;
    unique.insert(ids[c].begin(), ids[c].end());
  }
  EXPECT_EQ(unique.size(), static_cast<size_t>(kClients * kRounds)) << "every submission got its own id";
  EXPECT_EQ(d.get("/jobs").j.value("total", -1), kClients * kRounds + 1);
  EXPECT_EQ(d.health().value("queue_depth", -1), kClients * kRounds);

  // Once the blocker stops, the worker may start one of them before its cancel.
  d.cancel(blocker);
  for (const auto id : unique) d.cancel(id);
  for (auto& t : readers) t.join();
  for (const auto& st : streams) {
    EXPECT_TRUE(st.ended_by_server);
    ASSERT_FALSE(st.events.empty());
    EXPECT_EQ(st.events.back().j.value("state", ""), "cancelled") << st.events.back().data;
  }
  EXPECT_EQ(d.get("/jobs?state=cancelled").j.value("total", -1), kClients * kRounds + 1);
}

TEST_F(DaemonJobs, PrioritiesOrderTheQueue) {
  Daemon& d = start_daemon();
  const auto blocker = d.submit(long_spec());
  d.wait_state(blocker, "running");
  std::map<std::string, std::int64_t> id;
  for (const auto& [name, prio] : std::vector<std::pair<std::string, int>>{
           {"low", -5}, {"high", 10}, {"mid-a", 0}, {"mid-b", 0}}) {
    json body = small_spec(name);
    body["priority"] = prio;
    id[name] = d.submit(body);
  }
  const json h = d.health();
  EXPECT_EQ(h.value("queue_depth", -1), 4) << h.dump();
  EXPECT_EQ(h.value("busy_workers", -1), 1) << h.dump();
  EXPECT_EQ(d.get("/jobs?state=queued").j.value("total", -1), 4);
  d.cancel(blocker);

  std::vector<std::pair<std::string, std::string>> started;  // (started_at, name)
  std::map<std::string, json> jobs;
  for (const auto& [name, jid] : id) {
    jobs[name] = d.wait_finished(jid);
    EXPECT_EQ(jobs[name].value("state", ""), "succeeded") << name;
    ASSERT_TRUE(is_time(jobs[name]["started_at"])) << jobs[name].dump();
    started.emplace_back(jobs[name]["started_at"].get<std::string>(), name);
  }
  std::sort(started.begin(), started.end());
  std::vector<std::string> order;
  for (const auto& s : started) order.push_back(s.second);
  EXPECT_EQ(order, (std::vector<std::string>{"high", "mid-a", "mid-b", "low"}))
      << "higher priority first, equal priorities in submission order";
  // One worker: each starts after the one before has finished.
  for (size_t i = 1; i < order.size(); ++i)
    EXPECT_LE(jobs[order[i - 1]]["finished_at"].get<std::string>(), jobs[order[i]]["started_at"].get<std::string>());
}

TEST_F(DaemonJobs, SeriesGrowsWhileTheJobRuns) {
  Daemon& d = start_daemon();
  const auto id = d.submit(long_spec());
  long first = 0;
  json s1;
  ASSERT_TRUE(poll_until(
      [&] {
        s1 = d.get(id_path(id, "/series")).j;
        first = s1.value("total", 0L);
        return first > 0;
      },
      30s))
      << "no alignment rows while the job runs; last answer " << s1.dump().substr(0, 300);
  std::this_thread::sleep_for(1s);
  const Reply r2 = d.get(id_path(id, "/series?offset=" + std::to_string(first)));
  const json j = d.job(id);
  ASSERT_EQ(j.value("state", ""), "running") << "the job ended before the second read; make it longer";
  ASSERT_EQ(r2.status, 200) << describe(r2);
  const long second = r2.j.value("total", 0L);
  EXPECT_GT(second, first) << "rows are appended at least every half second";
  ASSERT_EQ(static_cast<long>(r2.j["rows"].size()), second - first);
  if (second > first) {
    EXPECT_GT(r2.j["rows"][0][0].get<double>(), s1["rows"].back()[0].get<double>()) << "the new rows come after the old";
  }
  EXPECT_GT(j.value("progress", 0.0), 0.0);
  EXPECT_LT(j.value("progress", 1.0), 1.0);
  EXPECT_EQ(j.value("stage", ""), "alignment");
  EXPECT_TRUE(j["alpha"].is_number()) << "alpha is set once stage 2 has begun";
  EXPECT_TRUE(j.value("has_packing", false));
  EXPECT_TRUE(is_time(j["started_at"]));
  EXPECT_TRUE(j["finished_at"].is_null());
  EXPECT_TRUE(j["summary"].is_null());
  EXPECT_EQ(d.get(id_path(id, "/packing")).status, 200) << "stage 1 has ended: the bed is there";
  d.cancel(id);
}

TEST_F(DaemonJobs, EventStreamSendsProgressAndAFinalStateThenCloses) {
  Daemon& d = start_daemon();
  const auto id = d.submit(small_spec("events", 1.5));
  const SseStream s = read_events(d, id_path(id, "/events"), 60s);
  ASSERT_EQ(s.head.status, 200) << s.head.body;
  EXPECT_EQ(s.head.content_type().rfind("text/event-stream", 0), 0u) << s.head.content_type();
  EXPECT_TRUE(s.ended_by_server) << "the stream did not end by itself (" << s.head.error << ") after "
                                 << s.closed_at_s << " s";
  ASSERT_GE(s.events.size(), 2u);
  EXPECT_TRUE(s.trailing.empty()) << "half an event at the end: " << s.trailing;
  EXPECT_EQ(s.events.front().event, "state") << "the first event is the job as it is";
  int progress = 0;
  double last_progress = -1;
  for (const auto& e : s.events) {
    SCOPED_TRACE(e.event + ": " + e.data);
    ASSERT_TRUE(e.j.is_object()) << "data is one JSON object";
    ASSERT_TRUE(e.event == "state" || e.event == "progress" || e.event == "snapshot");
    if (e.event == "snapshot") {  // a picture stored (test_daemon_snapshots.cpp)
      EXPECT_EQ(e.j.value("job_id", std::int64_t{0}), id);
      continue;
    }
    EXPECT_EQ(e.j.value("id", std::int64_t{0}), id);
    for (const char* k : {"state", "stage", "progress", "alpha"}) EXPECT_TRUE(e.j.contains(k)) << k;
    if (e.event == "progress") {
      ++progress;
      EXPECT_EQ(e.j.value("state", ""), "running");
      EXPECT_TRUE(e.j["t_s"].is_number());
      EXPECT_TRUE(e.j["step"].is_number_integer());
      EXPECT_GE(e.j.value("progress", -1.0), last_progress) << "progress goes forward";
      last_progress = e.j.value("progress", -1.0);
    } else if (&e != &s.events.front()) {
      for (const char* k : {"error", "at", "note"}) EXPECT_TRUE(e.j.contains(k)) << k;
    }
  }
  EXPECT_GE(progress, 1) << "a job of about a second sends progress events";
  EXPECT_LE(progress, 12 * s.closed_at_s + 4) << "about 4 progress events per second, not a flood";
  const auto& last = s.events.back();
  EXPECT_EQ(last.event, "state");
  EXPECT_EQ(last.j.value("state", ""), "succeeded") << last.data;
  EXPECT_LT(s.closed_at_s - last.at_s, 2.0) << "the stream closes after the final state event";
  EXPECT_EQ(d.job(id).value("state", ""), "succeeded");

  // Connecting to a finished job: its state, then the end at once.
  const SseStream again = read_events(d, id_path(id, "/events"), 20s);
  ASSERT_EQ(again.head.status, 200);
  EXPECT_TRUE(again.ended_by_server);
  ASSERT_EQ(again.events.size(), 1u);
  EXPECT_EQ(again.events[0].event, "state");
  EXPECT_EQ(again.events[0].j.value("state", ""), "succeeded");
  EXPECT_LT(again.closed_at_s, 2.0);

  const SseStream none = read_events(d, "/jobs/987654/events", 20s);
  EXPECT_EQ(none.head.status, 404);
  EXPECT_TRUE(none.head.j.is_object() && none.head.j.contains("error")) << none.head.body;
}

}  // namespace
}  // namespace e2e
