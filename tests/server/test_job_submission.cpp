// POST /jobs bodies and magalignd's flags, without HTTP.
#include "job_submission.hpp"

#include <unistd.h>

#include <filesystem>
#include <fstream>

#include <gtest/gtest.h>

#include "daemon_config.hpp"
#include "presets.hpp"
#include "spec_json.hpp"

namespace magalign {
namespace {

using nlohmann::json;

std::vector<std::string> paths_of(const RequestError& e) {
  std::vector<std::string> out;
  for (const auto& d : e.details) out.push_back(d["path"]);
  return out;
}

RequestError error_of(const json& body, const ApiLimits& limits = {}) {
  try {
    parse_submission(body, limits);
  } catch (const RequestError& e) {
    return e;
  }
  ADD_FAILURE() << "accepted " << body.dump();
  return RequestError("");
}

TEST(Submission, ASpecWithPriority) {
  const Submission s = parse_submission({{"name", "mine"}, {"alignment", {{"field_T", 0.5}}}, {"priority", 7}}, {});
  EXPECT_EQ(s.spec.name, "mine");
  EXPECT_EQ(s.spec.alignment.field_T, 0.5);
  EXPECT_EQ(s.priority, 7);
  EXPECT_EQ(parse_submission(json::object(), {}).priority, 0);
}

TEST(Submission, APresetWithOverrides) {
  const Submission s = parse_submission(
      {{"preset", "paper-0.5T"}, {"set", {{"material.friction", 0.2}, {"alignment.dt_s", "auto"}}}, {"priority", -3}}, {});
  EXPECT_EQ(s.spec.name, "paper-0.5T");
  EXPECT_EQ(s.spec.alignment.field_T, 0.5);
  EXPECT_EQ(s.spec.material.friction, 0.2);
  EXPECT_FALSE(s.spec.alignment.dt_s);
  EXPECT_EQ(s.priority, -3);
  EXPECT_EQ(spec_to_json(parse_submission({{"preset", "quick"}}, {}).spec),
            spec_to_json(parse_spec(find_preset("quick").overlay)));
}

// The spec's checks and the limits both need the clump's volume: it is computed once.
TEST(Submission, TheClumpShapeIsComputedOnce) {
  ShapeVolumes volumes;
  const Submission s = parse_submission({{"preset", "quick-rod"}}, {}, &volumes);
  EXPECT_EQ(s.spec.particles.shape, "rod");
  EXPECT_EQ(volumes.computed(), 1);
}

TEST(Submission, EveryProblemIsReportedWithItsPath) {
  const RequestError e = error_of({{"preset", "quick"},
                               {"set", {{"alignment.field_T", -1}, {"a..b", 1}}},
                               {"priority", 2.5},
                               {"extra", true}});
  EXPECT_STREQ(e.what(), "invalid spec");
  const auto paths = paths_of(e);
  for (const char* p : {"/priority", "/extra", "/set/a..b", "/alignment/field_T"})
    EXPECT_NE(std::find(paths.begin(), paths.end(), p), paths.end()) << p;
  EXPECT_EQ(paths_of(error_of({{"preset", "nope"}})), std::vector<std::string>{"/preset"});
  EXPECT_EQ(paths_of(error_of({{"preset", 3}})), std::vector<std::string>{"/preset"});
  EXPECT_EQ(paths_of(error_of({{"preset", "quick"}, {"set", 1}})), std::vector<std::string>{"/set"});
  EXPECT_EQ(paths_of(error_of({{"priority", 5000}})), std::vector<std::string>{"/priority"});
  EXPECT_EQ(paths_of(error_of({{"alignment", {{"feild_T", 1}}}})), std::vector<std::string>{"/alignment/feild_T"});
  // A typo in a set key is shown where it was written; a bad value where it lands.
  EXPECT_EQ(paths_of(error_of({{"preset", "quick"}, {"set", {{"alignment.feild_T", 1}}}})),
            std::vector<std::string>{"/set/alignment.feild_T"});
  EXPECT_EQ(paths_of(error_of({{"preset", "quick"}, {"set", {{"alignment.field_T", -1}}}})),
            std::vector<std::string>{"/alignment/field_T"});
}

TEST(Submission, LimitsAreNamedWithTheirValues) {
  ApiLimits limits;
  limits.max_particles = 500;
  const RequestError many = error_of({{"preset", "paper-1.4T"}}, limits);
  EXPECT_EQ(many.limit, "max_particles");
  EXPECT_EQ(many.limit_value, 500);
  EXPECT_EQ(paths_of(many), std::vector<std::string>{"/particles/count"});
  EXPECT_EQ(many.body()["limit"], "max_particles");

  limits = {};
  limits.max_simulated_us = 50;
  const RequestError longer = error_of({{"preset", "quick"}}, limits);  // 100 us of settling
  EXPECT_EQ(longer.limit, "max_simulated_us");
  EXPECT_EQ(paths_of(longer), std::vector<std::string>{"/alignment/duration_us"});
  EXPECT_NE(std::string(longer.what()).find("max_simulated_us = 50"), std::string::npos) << longer.what();
}

TEST(Submission, ResourcesAreReadAndCapped) {
  ApiLimits limits;
  limits.max_cpus = 8;
  limits.max_time_limit_min = 120;
  const Submission s = parse_submission({{"preset", "quick"}, {"resources", {{"cpus", 4}, {"time_limit_min", 90}}}}, limits);
  EXPECT_EQ(s.resources, (JobResources{90, 4}));
  const Submission spec = parse_submission({{"name", "r"}, {"resources", {{"cpus", 2}}}}, limits);
  EXPECT_EQ(spec.resources, (JobResources{std::nullopt, 2})) << "not a spec key";
  EXPECT_EQ(parse_submission(json::object(), limits).resources, JobResources{});
  const RequestError over = error_of({{"preset", "quick"}, {"resources", {{"cpus", 9}}}}, limits);
  EXPECT_EQ(paths_of(over), std::vector<std::string>{"/resources/cpus"});
  EXPECT_NE(over.details[0]["message"].get<std::string>().find("[1, 8]"), std::string::npos);
  EXPECT_EQ(paths_of(error_of({{"resources", {{"time_limit_min", 1.5}}}}, limits)),
            std::vector<std::string>{"/resources/time_limit_min"});
  EXPECT_EQ(paths_of(error_of({{"resources", {{"memory", 1}}}}, limits)), std::vector<std::string>{"/resources/memory"});
  EXPECT_EQ(paths_of(error_of({{"resources", 4}}, limits)), std::vector<std::string>{"/resources"});
}

TEST(DaemonConfig, TheSlurmExecutor) {
  EXPECT_EQ(parse_daemon_args({}).executor, "local");
  const DaemonConfig c = parse_daemon_args({"--executor", "slurm", "--slurm-workdir", "/shared/mag", "--slurm-cpus", "4",
                                            "--slurm-sbatch-options", "--qos=lab  --mem=2G", "--slurm-partition", "p",
                                            "--max-cpus", "16", "--checkpoint-every", "10"});
  EXPECT_EQ(c.executor, "slurm");
  EXPECT_EQ(c.slurm.workdir, "/shared/mag");
  EXPECT_EQ(c.slurm.cpus, 4);
  EXPECT_EQ(c.slurm.partition, "p");
  EXPECT_EQ(c.slurm.sbatch_options, (std::vector<std::string>{"--qos=lab", "--mem=2G"}));
  EXPECT_EQ(c.slurm.checkpoint_every_s, 10);
  EXPECT_EQ(c.limits.max_cpus, 16);
  EXPECT_THROW(parse_daemon_args({"--executor", "slurm"}), ConfigError) << "no workdir";
  EXPECT_THROW(parse_daemon_args({"--executor", "cloud"}), ConfigError);
}

TEST(DaemonConfig, DefaultsFlagsAndConfigFile) {
  const DaemonConfig d = parse_daemon_args({});
  EXPECT_EQ(d.host, "127.0.0.1");
  EXPECT_EQ(d.port, 8080);
  EXPECT_EQ(d.db, "./var/magalign.db");
  EXPECT_EQ(d.web_root, "./web");
  EXPECT_EQ(d.checkpoint_every_s, 30);
  EXPECT_GE(d.workers, 1);

  const auto file = std::filesystem::temp_directory_path() / ("magalignd-" + std::to_string(getpid()) + ".json");
  std::ofstream(file) << R"({"listen": "0.0.0.0:9000", "workers": 3, "max_particles": 5000, "db": "/tmp/x.db"})";
  const DaemonConfig c = parse_daemon_args({"--workers=2", "--config", file.string(), "--listen", "127.0.0.1:0",
                                            "--max-body-bytes", "4096", "--port-file", "/tmp/p"});
  std::filesystem::remove(file);
  EXPECT_EQ(c.host, "127.0.0.1");  // the command line wins over the file
  EXPECT_EQ(c.port, 0);
  EXPECT_EQ(c.workers, 2);
  EXPECT_EQ(c.limits.max_particles, 5000);
  EXPECT_EQ(c.limits.max_body_bytes, 4096u);
  EXPECT_EQ(c.db, "/tmp/x.db");
  EXPECT_EQ(c.port_file, std::filesystem::path("/tmp/p"));
  EXPECT_TRUE(parse_daemon_args({"--help"}).help);
}

TEST(DaemonConfig, BadInputNamesTheOption) {
  auto message = [](std::vector<std::string> args) {
    try {
      parse_daemon_args(args);
    } catch (const ConfigError& e) {
      return std::string(e.what());
    }
    return std::string("accepted");
  };
  EXPECT_NE(message({"--listen", "8080"}).find("--listen"), std::string::npos);
  EXPECT_NE(message({"--workers", "0"}).find("--workers"), std::string::npos);
  EXPECT_NE(message({"--checkpoint-every", "-1"}).find("--checkpoint-every"), std::string::npos);
  EXPECT_NE(message({"--bogus"}).find("unknown option --bogus"), std::string::npos);
  EXPECT_NE(message({"--db"}).find("needs a value"), std::string::npos);
  EXPECT_NE(message({"--config", "/nonexistent/magalignd.json"}).find("--config"), std::string::npos);
}

TEST(DaemonConfig, AuthIsOnOffLoopbackUnlessTheFlagSays) {
  EXPECT_FALSE(auth_enabled(parse_daemon_args({})));
  EXPECT_FALSE(auth_enabled(parse_daemon_args({"--listen", "localhost:80"})));
  EXPECT_FALSE(auth_enabled(parse_daemon_args({"--listen", "[::1]:80"})));
  EXPECT_FALSE(auth_enabled(parse_daemon_args({"--listen", "127.0.0.2:80"})));
  EXPECT_TRUE(auth_enabled(parse_daemon_args({"--listen", "0.0.0.0:80"})));
  EXPECT_TRUE(auth_enabled(parse_daemon_args({"--listen", "192.168.1.5:80"})));
  EXPECT_TRUE(auth_enabled(parse_daemon_args({"--auth", "on"})));
  EXPECT_FALSE(auth_enabled(parse_daemon_args({"--listen", "0.0.0.0:80", "--auth", "off"})));
  EXPECT_THROW(parse_daemon_args({"--auth", "yes"}), ConfigError);
  const DaemonConfig c = parse_daemon_args({"--max-jobs", "7", "--rate-limit", "0"});
  EXPECT_EQ(c.limits.max_jobs, 7u);
  EXPECT_EQ(rate_limit(c), 0);
  EXPECT_EQ(rate_limit(parse_daemon_args({})), 0) << "no limit with auth off";
  EXPECT_EQ(rate_limit(parse_daemon_args({"--auth", "on"})), 100);
}

}  // namespace
}  // namespace magalign
