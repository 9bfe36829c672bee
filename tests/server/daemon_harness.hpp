// Starts the real magalignd binary on a free loopback port with a temporary database and
// drives it over HTTP (DESIGN §12, the fourth test level). No Eigen and no core headers
// here: the daemon is seen only from outside, through docs/api.md.
#pragma once

#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/stat.h>
#include <sys/types.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iostream>
#include <memory>
#include <optional>
#include <regex>
#include <sstream>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>
#include <httplib.h>
#include <nlohmann/json.hpp>

extern char** environ;

namespace e2e {

namespace fs = std::filesystem;
using json = nlohmann::json;
using Clock = std::chrono::steady_clock;
using namespace std::chrono_literals;

inline const std::string kApi = "/api/v1";

// The magalignd under test: this build's, or MAGALIGN_DAEMON's (scripts/sanitize.sh runs
// these tests against a sanitizer build of it).
inline std::string magalignd_path() {
  const char* other = std::getenv("MAGALIGN_DAEMON");
  return other && *other ? other : MAGALIGND_PATH;
}

inline double seconds_since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

inline std::string slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

inline void append_line(const fs::path& p, const std::string& line) {
  std::ofstream out(p, std::ios::app);
  out << line << '\n';
}

// One HTTP answer, with the body parsed as JSON when it is JSON (else a discarded value).
struct Reply {
  int status = 0;  // 0: no answer (connection refused, reset or timed out)
  std::string error;  // httplib's error when status is 0
  std::string body;
  httplib::Headers headers;
  json j = json::value_t::discarded;

  std::string header(const std::string& name) const {
    auto it = headers.find(name);
    return it == headers.end() ? std::string() : it->second;
  }
  std::string content_type() const { return header("Content-Type"); }
  bool is_json() const { return !j.is_discarded(); }
};

inline Reply to_reply(const httplib::Result& r) {
  Reply out;
  if (!r) {
    out.error = httplib::to_string(r.error());
    return out;
  }
  out.status = r->status;
  out.body = r->body;
  out.headers = r->headers;
  out.j = json::parse(out.body, nullptr, false);
  return out;
}

// For failure messages: status and the start of the body.
inline std::string describe(const Reply& r) {
  std::ostringstream s;
  if (r.status == 0) {
    s << "no answer (" << r.error << ")";
  } else {
    s << "status " << r.status << ", body: " << r.body.substr(0, 600);
  }
  return s.str();
}

// docs/api.md times: ISO 8601 UTC with milliseconds.
inline bool is_time(const json& v) {
  static const std::regex iso(R"(^\d{4}-\d{2}-\d{2}T\d{2}:\d{2}:\d{2}\.\d{3}Z$)");
  return v.is_string() && std::regex_match(v.get<std::string>(), iso);
}

// A bounded poll: calls f every interval until it returns true or timeout passes.
inline bool poll_until(const std::function<bool()>& f, std::chrono::milliseconds timeout,
                       std::chrono::milliseconds interval = 25ms) {
  const auto deadline = Clock::now() + timeout;
  for (;;) {
    if (f()) return true;
    if (Clock::now() >= deadline) return false;
    std::this_thread::sleep_for(interval);
  }
}

struct DaemonOptions {
  int workers = 1;
  double checkpoint_every_s = 30;
  std::vector<std::string> extra_args;  // e.g. {"--max-particles", "100"}
};

inline DaemonOptions workers(int n, double checkpoint_every_s = 30) {
  DaemonOptions o;
  o.workers = n;
  o.checkpoint_every_s = checkpoint_every_s;
  return o;
}

// Waits up to timeout for pid to exit. The exit status as waitpid gives it, or nullopt.
inline std::optional<int> wait_exit(pid_t pid, std::chrono::milliseconds timeout) {
  std::optional<int> status;
  poll_until(
      [&] {
        int st = 0;
        const pid_t r = ::waitpid(pid, &st, WNOHANG);
        if (r == pid) {
          status = st;
          return true;
        }
        return r < 0;  // not our child any more
      },
      timeout, 10ms);
  return status;
}

inline std::string describe_wait_status(int st) {
  if (WIFEXITED(st)) return "exit " + std::to_string(WEXITSTATUS(st));
  if (WIFSIGNALED(st)) return "killed by signal " + std::to_string(WTERMSIG(st));
  return "status " + std::to_string(st);
}

// Runs argv with stdout and stderr into files; returns the pid (throws when it cannot).
inline pid_t spawn(const std::vector<std::string>& argv, const fs::path& out_file, const fs::path& err_file) {
  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  posix_spawn_file_actions_addopen(&fa, 0, "/dev/null", O_RDONLY, 0);
  posix_spawn_file_actions_addopen(&fa, 1, out_file.c_str(), O_WRONLY | O_CREAT | O_APPEND, 0644);
  posix_spawn_file_actions_addopen(&fa, 2, err_file.c_str(), O_WRONLY | O_CREAT | O_APPEND, 0644);
  std::vector<char*> args;
  for (const auto& a : argv) args.push_back(const_cast<char*>(a.c_str()));
  args.push_back(nullptr);
  pid_t pid = 0;
  const int rc = posix_spawn(&pid, args[0], &fa, nullptr, args.data(), environ);
  posix_spawn_file_actions_destroy(&fa);
  if (rc != 0) throw std::runtime_error("cannot start " + argv[0] + ": " + std::strerror(rc));
  return pid;
}

// A fresh temporary folder, removed on destruction (kept when MAGALIGN_E2E_KEEP is set).
class TempDir {
 public:
  TempDir() {
    std::string tmpl = (fs::temp_directory_path() / "magalignd-e2e-XXXXXX").string();
    if (!::mkdtemp(tmpl.data())) throw std::runtime_error("mkdtemp failed");
    path_ = tmpl;
  }
  ~TempDir() {
    if (std::getenv("MAGALIGN_E2E_KEEP")) return;
    std::error_code ec;
    fs::remove_all(path_, ec);
  }
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
  const fs::path& path() const { return path_; }

 private:
  fs::path path_;
};

// One magalignd process (and its restarts) on one database in its own temporary folder.
class Daemon {
 public:
  explicit Daemon(DaemonOptions options = {}) : options_(std::move(options)) {}
  ~Daemon() {
    if (pid_ > 0) kill9();
  }
  Daemon(const Daemon&) = delete;
  Daemon& operator=(const Daemon&) = delete;

  const fs::path& dir() const { return dir_.path(); }
  fs::path db_path() const { return dir() / "t.db"; }
  fs::path port_file() const { return dir() / "port"; }
  fs::path stdout_path() const { return dir() / "stdout.log"; }
  fs::path stderr_path() const { return dir() / "stderr.log"; }
  std::string stdout_log() const { return slurp(stdout_path()); }
  std::string stderr_log() const { return slurp(stderr_path()); }
  int port() const { return port_; }
  pid_t pid() const { return pid_; }
  bool running() const { return pid_ > 0; }
  DaemonOptions& options() { return options_; }

  std::vector<std::string> argv() const {
    std::ostringstream ck;
    ck << options_.checkpoint_every_s;
    std::vector<std::string> a = {magalignd_path(),
                                  "--listen", "127.0.0.1:0",
                                  "--port-file", port_file().string(),
                                  "--db", db_path().string(),
                                  "--workers", std::to_string(options_.workers),
                                  "--checkpoint-every", ck.str(),
                                  "--web-root", (dir() / "web").string()};
    a.insert(a.end(), options_.extra_args.begin(), options_.extra_args.end());
    return a;
  }

  // Starts the daemon (again, on the same database) and waits up to 20 s for its port file.
  void start() {
    if (pid_ > 0) throw std::runtime_error("the daemon is already running");
    std::error_code ec;
    fs::remove(port_file(), ec);
    const auto args = argv();
    std::string line = "---- harness: start " + std::to_string(++starts_) + ":";
    for (const auto& a : args) line += " " + a;
    append_line(stderr_path(), line);
    pid_ = spawn(args, stdout_path(), stderr_path());
    std::string reason;
    const bool up = poll_until(
        [&] {
          int st = 0;
          if (::waitpid(pid_, &st, WNOHANG) == pid_) {
            pid_ = -1;
            reason = "the daemon ended before writing its port file (" + describe_wait_status(st) + ")";
            return true;
          }
          const std::string text = slurp(port_file());
          if (text.empty() || text.back() != '\n') return false;
          port_ = std::atoi(text.c_str());
          return port_ > 0;
        },
        20s, 10ms);
    if (pid_ <= 0 || !up) {
      if (pid_ > 0) {
        kill9();
        reason = "no port file after 20 s";
      }
      throw std::runtime_error(reason + "; stderr:\n" + stderr_log());
    }
  }

  // SIGTERM (or sig), then waits up to timeout; returns the exit code (-1: did not exit
  // normally). Kills it when it does not end in time, and throws.
  int terminate(std::chrono::milliseconds timeout = 30s, int sig = SIGTERM) {
    if (pid_ <= 0) throw std::runtime_error("the daemon is not running");
    ::kill(pid_, sig);
    const auto st = wait_exit(pid_, timeout);
    if (!st) {
      kill9();
      throw std::runtime_error("the daemon did not exit within " + std::to_string(timeout.count()) +
                               " ms of SIGTERM");
    }
    pid_ = -1;
    append_line(stderr_path(), "---- harness: signal " + std::to_string(sig) + ", " + describe_wait_status(*st));
    return WIFEXITED(*st) ? WEXITSTATUS(*st) : -1;
  }

  // When the process has ended on its own (a crash), how; nullopt while it runs. The
  // daemon then counts as stopped.
  std::optional<std::string> ended_by_itself() {
    if (pid_ <= 0) return std::nullopt;
    int st = 0;
    if (::waitpid(pid_, &st, WNOHANG) != pid_) return std::nullopt;
    pid_ = -1;
    append_line(stderr_path(), "---- harness: the daemon ended by itself, " + describe_wait_status(st));
    return describe_wait_status(st);
  }

  void kill9() {
    if (pid_ <= 0) return;
    ::kill(pid_, SIGKILL);
    ::waitpid(pid_, nullptr, 0);
    pid_ = -1;
    append_line(stderr_path(), "---- harness: SIGKILL");
  }

  void restart() {
    if (pid_ > 0) {
      const int rc = terminate();
      if (rc != 0) throw std::runtime_error("the daemon exited " + std::to_string(rc) + " on SIGTERM");
    }
    start();
  }

  // Sent as Authorization: Bearer TOKEN by every request below when not empty.
  std::string token;

  std::unique_ptr<httplib::Client> client(int read_timeout_s = 30) const {
    auto c = std::make_unique<httplib::Client>("127.0.0.1", port_);
    if (!token.empty()) c->set_bearer_token_auth(token.c_str());
    c->set_connection_timeout(5, 0);
    c->set_read_timeout(read_timeout_s, 0);
    c->set_write_timeout(10, 0);
    return c;
  }

  // Paths below are under /api/v1 unless the raw_ form is used.
  Reply raw_get(const std::string& path) const { return to_reply(client()->Get(path)); }
  Reply get(const std::string& path) const { return raw_get(kApi + path); }
  Reply post(const std::string& path, const std::string& body, const std::string& content_type) const {
    return to_reply(client()->Post(kApi + path, body, content_type));
  }
  Reply post_json(const std::string& path, const json& body) const {
    return post(path, body.dump(), "application/json");
  }
  Reply post_empty(const std::string& path) const { return to_reply(client()->Post(kApi + path)); }
  Reply del(const std::string& path) const { return to_reply(client()->Delete(kApi + path)); }

  // POST /jobs that must answer 201; returns the new id.
  std::int64_t submit(const json& body) const {
    const Reply r = post_json("/jobs", body);
    if (r.status != 201 || !r.is_json() || !r.j.contains("id") || !r.j["id"].is_number_integer())
      throw std::runtime_error("POST /jobs did not answer 201 with a job: " + describe(r) +
                               "\nrequest: " + body.dump());
    return r.j["id"].get<std::int64_t>();
  }

  json job(std::int64_t id) const {
    const Reply r = get("/jobs/" + std::to_string(id));
    if (r.status != 200 || !r.j.is_object())
      throw std::runtime_error("GET /jobs/" + std::to_string(id) + ": " + describe(r));
    return r.j;
  }

  // Polls the job until pred holds; returns it then. Throws after timeout with the last state.
  json wait_job(std::int64_t id, const std::function<bool(const json&)>& pred, const std::string& what,
                std::chrono::milliseconds timeout = 60s) const {
    json last;
    if (!poll_until([&] { last = job(id); return pred(last); }, timeout))
      throw std::runtime_error("job " + std::to_string(id) + " not " + what + " within " +
                               std::to_string(timeout.count()) + " ms; last seen: " +
                               last.dump().substr(0, 800));
    return last;
  }
  json wait_state(std::int64_t id, const std::string& state, std::chrono::milliseconds timeout = 60s) const {
    return wait_job(id, [&](const json& j) { return j.value("state", "") == state; }, state, timeout);
  }
  json wait_finished(std::int64_t id, std::chrono::milliseconds timeout = 60s) const {
    return wait_job(
        id,
        [](const json& j) {
          const std::string s = j.value("state", "");
          return s == "succeeded" || s == "failed" || s == "cancelled";
        },
        "finished", timeout);
  }

  // POST /jobs/{id}/cancel, which must answer 200 (queued: cancelled at once) or 202 (running:
  // asked to stop); then waits for the job to be cancelled, and returns it.
  json cancel(std::int64_t id, std::chrono::milliseconds timeout = 10s) const {
    const Reply r = post_empty("/jobs/" + std::to_string(id) + "/cancel");
    if (r.status != 200 && r.status != 202)
      throw std::runtime_error("POST /jobs/" + std::to_string(id) + "/cancel: " + describe(r));
    return wait_state(id, "cancelled", timeout);
  }

  // GET of a picture (the whole path, /api/v1/..., as a snapshot's url gives it): while the
  // answer is 202 (being drawn), asks again after its Retry-After seconds, for up to
  // timeout. The last answer.
  Reply picture(const std::string& raw_path, std::chrono::milliseconds timeout = 60s) const {
    const auto deadline = Clock::now() + timeout;
    for (;;) {
      Reply r = raw_get(raw_path);
      if (r.status != 202 || Clock::now() >= deadline) return r;
      std::this_thread::sleep_for(std::chrono::seconds(std::max(1, std::atoi(r.header("Retry-After").c_str()))));
    }
  }

  json health() const {
    const Reply r = get("/health");
    if (r.status != 200 || !r.j.is_object()) throw std::runtime_error("GET /health: " + describe(r));
    return r.j;
  }

 private:
  DaemonOptions options_;
  TempDir dir_;
  pid_t pid_ = -1;
  int port_ = 0;
  int starts_ = 0;
};

// Owns the daemons of one test; prints their stderr when the test failed.
class DaemonTest : public ::testing::Test {
 protected:
  Daemon& start_daemon(DaemonOptions options = {}) {
    daemons_.push_back(std::make_unique<Daemon>(std::move(options)));
    daemons_.back()->start();
    return *daemons_.back();
  }
  // A daemon that is set up but not started (for tests of the start itself).
  Daemon& make_daemon(DaemonOptions options = {}) {
    daemons_.push_back(std::make_unique<Daemon>(std::move(options)));
    return *daemons_.back();
  }

  void TearDown() override {
    for (auto& d : daemons_) {
      if (const auto how = d->ended_by_itself()) ADD_FAILURE() << "magalignd died during the test: " << *how;
    }
    for (auto& d : daemons_) {
      if (HasFailure()) {
        std::cerr << "==== magalignd stderr (" << d->dir() << "):\n" << d->stderr_log() << "==== end\n";
      }
      d->kill9();
    }
    daemons_.clear();
  }

 private:
  std::vector<std::unique_ptr<Daemon>> daemons_;
};

// The small job of these tests: 60 spheres, about 0.3 s of wall time on one core, most of
// it in stage 1. duration_us scales stage 2 at about 0.65 s per µs.
inline json small_spec(const std::string& name = "t", double duration_us = 0.2, std::uint64_t seed = 3) {
  return json{{"name", name},
              {"seed", seed},
              {"particles", {{"count", 60}}},
              {"container", {{"side_d", 4}, {"initial_height_d", 20}}},
              {"packing", {{"settle_max_us", 20}}},
              {"alignment", {{"field_T", 1.0}, {"duration_us", duration_us}}}};
}
// A small job whose moments end almost all along the field (alpha 0.99 from about 0.5 at
// t = 0), for the tests of what pictures show: a bed of two or three layers, which turns
// more freely than small_spec's six, and a field far above the paper's so that it turns
// within 0.1 us. Frames at t = 0, 0.025, 0.05, 0.075 and 0.1 us; about 2 s of wall time.
inline json aligned_spec(const std::string& name = "aligned") {
  return json{{"name", name},
              {"seed", 3},
              {"particles", {{"count", 60}}},
              {"container", {{"side_d", 6}, {"initial_height_d", 10}}},
              {"packing", {{"settle_max_us", 5}}},
              {"alignment", {{"field_T", 100.0}, {"duration_us", 0.1}}},
              {"output", {{"snapshot_count", 4}}}};
}
// A job that runs for a long while (about 20 s here with the default), to be caught while
// running and then cancelled: a slow or loaded machine only gives more room.
inline json long_spec(const std::string& name = "long", double duration_us = 30) {
  return small_spec(name, duration_us);
}

// The error body of docs/api.md: status, JSON with a non-empty "error" sentence and a
// "details" list of {path, message}; when path is given, one detail has that path; when
// text is given, the error or one detail (path or message) contains it.
inline ::testing::AssertionResult is_error(const Reply& r, int status, const std::string& path = "",
                                           const std::string& text = "") {
  if (r.status != status)
    return ::testing::AssertionFailure() << "expected status " << status << ", got " << describe(r);
  if (!r.j.is_object()) return ::testing::AssertionFailure() << "the error body is not a JSON object: " << describe(r);
  if (r.content_type().rfind("application/json", 0) != 0)
    return ::testing::AssertionFailure() << "error Content-Type is \"" << r.content_type() << "\"";
  if (!r.j.contains("error") || !r.j["error"].is_string() || r.j["error"].get<std::string>().empty())
    return ::testing::AssertionFailure() << "no \"error\" sentence: " << r.body;
  if (!r.j.contains("details") || !r.j["details"].is_array())
    return ::testing::AssertionFailure() << "no \"details\" list: " << r.body;
  bool path_found = path.empty();
  bool text_found = text.empty() || r.j["error"].get<std::string>().find(text) != std::string::npos;
  for (const auto& d : r.j["details"]) {
    if (!d.is_object() || !d.contains("path") || !d["path"].is_string() || !d.contains("message") ||
        !d["message"].is_string())
      return ::testing::AssertionFailure() << "a detail is not {path, message}: " << d.dump();
    if (d["path"] == path) path_found = true;
    if (!text.empty() && (d["message"].get<std::string>().find(text) != std::string::npos ||
                          d["path"].get<std::string>().find(text) != std::string::npos))
      text_found = true;
  }
  if (!path_found) return ::testing::AssertionFailure() << "no detail with path " << path << ": " << r.body;
  if (!text_found) return ::testing::AssertionFailure() << "neither error nor details say \"" << text << "\": " << r.body;
  return ::testing::AssertionSuccess();
}

// The over-a-limit part of an error body: "limit": NAME, "limit_value": VALUE.
inline ::testing::AssertionResult names_limit(const Reply& r, const std::string& name, double value) {
  if (!r.j.is_object() || r.j.value("limit", "") != name)
    return ::testing::AssertionFailure() << "expected \"limit\": \"" << name << "\": " << r.body;
  if (!r.j.contains("limit_value") || !r.j["limit_value"].is_number() || r.j["limit_value"].get<double>() != value)
    return ::testing::AssertionFailure() << "expected \"limit_value\": " << value << ": " << r.body;
  return ::testing::AssertionSuccess();
}

// The value of the first sample line of metric whose labels contain every one of labels
// (each written as name="value"); nullopt when there is none.
inline std::optional<double> metric(const std::string& text, const std::string& name,
                             const std::vector<std::string>& labels = {}) {
  std::istringstream in(text);
  std::string line;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    const auto sp = line.rfind(' ');
    if (sp == std::string::npos) continue;
    const std::string key = line.substr(0, sp);
    const auto brace = key.find('{');
    if (key.substr(0, brace) != name) continue;
    bool all = true;
    for (const auto& l : labels) all = all && brace != std::string::npos && key.find(l, brace) != std::string::npos;
    if (!all) continue;
    try {
      return std::stod(line.substr(sp + 1));
    } catch (...) {
      return std::nullopt;
    }
  }
  return std::nullopt;
}

// Where two texts first differ, line by line, for readable failures of long bodies.
inline std::string first_difference(const std::string& a, const std::string& b) {
  std::istringstream sa(a), sb(b);
  std::string la, lb;
  for (int line = 1;; ++line) {
    const bool ga = static_cast<bool>(std::getline(sa, la));
    const bool gb = static_cast<bool>(std::getline(sb, lb));
    if (!ga && !gb) return "no difference";
    if (!ga || !gb || la != lb) {
      return "line " + std::to_string(line) + ":\n  " + (ga ? la : "<end>") + "\n  " + (gb ? lb : "<end>");
    }
  }
}

// The summary without its wall-clock fields (docs/api.md: equal except timings,
// wall_time_s, particle_steps_per_s).
inline json physics_of_summary(json s) {
  if (!s.is_object()) return s;
  for (const char* k : {"time_packing", "time_alignment", "wall_time_s", "particle_steps_per_s"}) s.erase(k);
  return s;
}

// Runs a command to its end; returns its exit code, -1 when a signal ended it, or
// kStillRunning when it had not ended after timeout (it is killed then).
inline constexpr int kStillRunning = -2;
inline int run_command(const std::vector<std::string>& argv, const fs::path& log,
                       std::chrono::milliseconds timeout = 60s) {
  const pid_t pid = spawn(argv, log, log);
  const auto st = wait_exit(pid, timeout);
  if (!st) {
    ::kill(pid, SIGKILL);
    ::waitpid(pid, nullptr, 0);
    append_line(log, "---- harness: still running after " + std::to_string(timeout.count()) + " ms, killed");
    return kStillRunning;
  }
  return WIFEXITED(*st) ? WEXITSTATUS(*st) : -1;
}

// One server-sent event.
struct SseEvent {
  std::string event;  // "message" when the block has no event: line
  std::string data;
  json j = json::value_t::discarded;
  double at_s = 0;  // seconds after the request was sent
};

struct SseStream {
  Reply head;  // status and headers; body empty
  std::vector<SseEvent> events;
  int comments = 0;
  bool ended_by_server = false;  // the server ended the stream (not our deadline or a read error)
  bool deadline_hit = false;     // we stopped reading at the deadline
  double closed_at_s = 0;
  std::string trailing;  // bytes after the last complete event
};

// Reads GET path (under /api/v1) as an event stream until the server closes it or
// deadline passes.
inline SseStream read_events(const Daemon& d, const std::string& path, std::chrono::milliseconds deadline) {
  SseStream out;
  const auto t0 = Clock::now();
  auto c = d.client(static_cast<int>(std::chrono::duration_cast<std::chrono::seconds>(deadline).count()) + 1);
  std::string buf;
  bool gave_up = false;
  auto parse_blocks = [&] {
    for (;;) {
      std::string::size_type cut = buf.find("\n\n");
      if (cut == std::string::npos) return;
      std::string block = buf.substr(0, cut);
      buf.erase(0, cut + 2);
      SseEvent ev;
      ev.at_s = seconds_since(t0);
      bool any = false;
      std::istringstream lines(block);
      std::string line;
      while (std::getline(lines, line)) {
        if (line.empty()) continue;
        if (line[0] == ':') {
          ++out.comments;
          continue;
        }
        const auto colon = line.find(':');
        std::string field = line.substr(0, colon);
        std::string value = colon == std::string::npos ? "" : line.substr(colon + 1);
        if (!value.empty() && value[0] == ' ') value.erase(0, 1);
        if (field == "event") ev.event = value, any = true;
        if (field == "data") ev.data += (ev.data.empty() ? "" : "\n") + value, any = true;
      }
      if (!any) continue;
      if (ev.event.empty()) ev.event = "message";
      ev.j = json::parse(ev.data, nullptr, false);
      out.events.push_back(std::move(ev));
    }
  };
  auto res = c->Get(
      kApi + path,
      [&](const httplib::Response& r) {
        out.head.status = r.status;
        out.head.headers = r.headers;
        return true;
      },
      [&](const char* data, size_t n) {
        for (size_t i = 0; i < n; ++i)
          if (data[i] != '\r') buf += data[i];
        parse_blocks();
        if (Clock::now() - t0 > deadline) {
          gave_up = true;
          return false;
        }
        return true;
      });
  out.closed_at_s = seconds_since(t0);
  out.trailing = buf;
  out.ended_by_server = res && !gave_up;
  out.deadline_hit = gave_up || out.closed_at_s >= std::chrono::duration<double>(deadline).count();
  if (res) {
    out.head.status = res->status;
    out.head.headers = res->headers;
    if (out.head.status >= 400) {  // the content receiver got the error body
      out.head.body = res->body.empty() ? buf : res->body;
      out.head.j = json::parse(out.head.body, nullptr, false);
    }
  } else {
    out.head.error = httplib::to_string(res.error());
  }
  return out;
}

}  // namespace e2e
