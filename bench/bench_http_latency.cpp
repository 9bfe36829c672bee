// Latency of magalignd's handlers while jobs run (DESIGN §9: handlers only validate, write
// a row, enqueue and answer). Starts the real daemon on a free loopback port with a
// temporary database and two workers: one runs a paper-1.4T bed (its settling cut to 1 us,
// so that stage 2 and its frames begin within seconds; 200 us of stage 2), the other small
// jobs, each cancelled once it runs. Each request is timed from one client over loopback,
// one at a time; prints a Markdown table (docs/PERFORMANCE.md quotes it).
//
//   bench_http_latency [--daemon PATH] [--requests N]     default: the magalignd built here, 300
#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <sstream>
#include <stdexcept>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include <httplib.h>
#include <nlohmann/json.hpp>

extern char** environ;

namespace {

namespace fs = std::filesystem;
using json = nlohmann::json;
using Clock = std::chrono::steady_clock;
using namespace std::chrono_literals;

const std::string kApi = "/api/v1";

// The daemon on 127.0.0.1, a free port, a database in a temporary folder (removed at the end).
class Daemon {
 public:
  explicit Daemon(const std::string& binary) {
    std::string tmpl = (fs::temp_directory_path() / "magalign-bench-XXXXXX").string();
    if (!::mkdtemp(tmpl.data())) throw std::runtime_error("mkdtemp failed");
    dir_ = tmpl;
    const std::vector<std::string> argv = {binary,        "--listen",  "127.0.0.1:0", "--port-file",
                                           port_file(),   "--db",      (dir_ / "t.db").string(),
                                           "--workers",   "2",         "--web-root",  (dir_ / "web").string()};
    posix_spawn_file_actions_t fa;
    posix_spawn_file_actions_init(&fa);
    posix_spawn_file_actions_addopen(&fa, 1, "/dev/null", O_WRONLY, 0);
    posix_spawn_file_actions_addopen(&fa, 2, (dir_ / "stderr.log").c_str(), O_WRONLY | O_CREAT, 0644);
    std::vector<char*> args;
    for (const auto& a : argv) args.push_back(const_cast<char*>(a.c_str()));
    args.push_back(nullptr);
    const int rc = posix_spawn(&pid_, args[0], &fa, nullptr, args.data(), environ);
    posix_spawn_file_actions_destroy(&fa);
    if (rc != 0) throw std::runtime_error("cannot start " + binary + ": " + std::strerror(rc));
    for (auto deadline = Clock::now() + 20s; port_ <= 0; std::this_thread::sleep_for(10ms)) {
      if (Clock::now() > deadline) throw std::runtime_error("magalignd wrote no port file within 20 s");
      std::ifstream in(port_file());
      std::string text((std::istreambuf_iterator<char>(in)), {});
      if (!text.empty() && text.back() == '\n') port_ = std::atoi(text.c_str());
    }
    client_ = std::make_unique<httplib::Client>("127.0.0.1", port_);
    client_->set_read_timeout(120, 0);
  }
  ~Daemon() {
    ::kill(pid_, SIGTERM);
    ::waitpid(pid_, nullptr, 0);
    std::error_code ec;
    fs::remove_all(dir_, ec);
  }
  Daemon(const Daemon&) = delete;
  Daemon& operator=(const Daemon&) = delete;

  httplib::Result get(const std::string& path) { return client_->Get(kApi + path); }
  httplib::Result post(const std::string& path, const json& body) {
    return client_->Post(kApi + path, body.dump(), "application/json");
  }
  httplib::Result post_empty(const std::string& path) { return client_->Post(kApi + path); }

  json get_json(const std::string& path) {
    const auto r = get(path);
    if (!r || r->status != 200) throw std::runtime_error("GET " + path + " failed");
    return json::parse(r->body);
  }
  std::int64_t submit(const json& body) {
    const auto r = post("/jobs", body);
    if (!r || r->status != 201) throw std::runtime_error("POST /jobs failed: " + (r ? r->body : std::string()));
    return json::parse(r->body).at("id").get<std::int64_t>();
  }
  void wait_until(const std::function<bool()>& done, const std::string& what, std::chrono::seconds timeout = 120s) {
    for (auto deadline = Clock::now() + timeout; !done(); std::this_thread::sleep_for(20ms))
      if (Clock::now() > deadline) throw std::runtime_error("timed out waiting for " + what);
  }

 private:
  std::string port_file() const { return (dir_ / "port").string(); }
  fs::path dir_;
  pid_t pid_ = -1;
  int port_ = 0;
  std::unique_ptr<httplib::Client> client_;
};

// The times of one kind of request, and the statuses it was answered with.
struct Row {
  explicit Row(std::string what) : what(std::move(what)) {}
  std::string what;
  std::vector<double> ms;
  std::map<int, int> statuses;

  void add(Clock::time_point t0, const httplib::Result& r) {
    ms.push_back(std::chrono::duration<double, std::milli>(Clock::now() - t0).count());
    ++statuses[r ? r->status : 0];
  }
  void print() {
    std::sort(ms.begin(), ms.end());
    const auto at = [&](double q) { return ms[static_cast<std::size_t>(q * static_cast<double>(ms.size() - 1) + 0.5)]; };
    std::string answers;
    for (const auto& [status, n] : statuses) answers += (answers.empty() ? "" : ", ") + std::to_string(n) + " × " + std::to_string(status);
    std::printf("| %s | %zu | %s | %.2f | %.2f | %.2f |\n", what.c_str(), ms.size(), answers.c_str(), at(0.5), at(0.99),
                ms.back());
    std::fflush(stdout);
  }
};

}  // namespace

int main(int argc, char** argv) {
  std::string binary = MAGALIGND_PATH;
  int n = 300;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--daemon" && i + 1 < argc) binary = argv[++i];
    else if (a == "--requests" && i + 1 < argc) n = std::atoi(argv[++i]);
    else {
      std::fprintf(stderr, "usage: bench_http_latency [--daemon PATH] [--requests N]\n");
      return 2;
    }
  }
  if (n < 2) n = 2;
  try {
    Daemon d(binary);
    const std::int64_t bed = d.submit({{"preset", "paper-1.4T"},
                                       {"set", {{"packing.settle_max_us", 1}, {"alignment.duration_us", 200}}}});
    d.wait_until([&] { return !d.get_json("/jobs/" + std::to_string(bed) + "/snapshots")["snapshots"].empty(); },
                 "the paper bed's first frame");
    const std::string bed_path = "/jobs/" + std::to_string(bed);
    const double frame_t = d.get_json(bed_path + "/snapshots")["snapshots"][0].value("t_s", 0.0);
    std::printf("| request | n | answers | median ms | p99 ms | max ms |\n|---|---|---|---|---|---|\n");

    // Small jobs for the second worker, each cancelled once it runs; submitting them is timed too.
    Row submit{"POST /jobs (a small job)"};
    std::vector<std::int64_t> small;
    const json small_job = {{"preset", "quick"}, {"set", {{"particles.count", 100}, {"alignment.duration_us", 1000}}}};
    for (int i = 0; i < n; ++i) {
      const auto t0 = Clock::now();
      const auto r = d.post("/jobs", small_job);
      submit.add(t0, r);
      if (r && r->status == 201) small.push_back(json::parse(r->body).at("id").get<std::int64_t>());
    }
    submit.print();

    for (const auto& [what, path] : std::vector<std::pair<std::string, std::string>>{
             {"GET /health", "/health"}, {"GET /jobs/{id}", bed_path}, {"GET /jobs (50 of them)", "/jobs"}}) {
      Row row{what};
      for (int i = 0; i < n; ++i) {
        const auto t0 = Clock::now();
        row.add(t0, d.get(path));
      }
      row.print();
    }

    Row cancel{"POST /jobs/{id}/cancel (a running job)"};
    for (const std::int64_t id : small) {
      const std::string path = "/jobs/" + std::to_string(id);
      d.wait_until([&] { return d.get_json(path).value("state", "") == "running"; }, "job " + std::to_string(id) + " to run");
      const auto t0 = Clock::now();
      cancel.add(t0, d.post_empty(path + "/cancel"));
    }
    cancel.print();

    // The same picture again and again: drawn once, then kept (or, before, drawn every time).
    const std::string kept = bed_path + "/render.png?t=" + std::to_string(frame_t);
    d.wait_until([&] { const auto r = d.get(kept); return r && r->status == 200; }, "the first picture");
    Row again{"GET /jobs/{id}/render.png (the same picture, 1024 × 1024)"};
    for (int i = 0; i < n; ++i) {
      const auto t0 = Clock::now();
      again.add(t0, d.get(kept));
    }
    again.print();

    // A new picture each time (another slab); once answered, asked again untimed until it
    // is there, so that the render queue does not fill.
    Row fresh{"GET /jobs/{id}/render.png (a new picture, 1024 × 1024)"};
    for (int i = 0; i < std::max(2, n / 3); ++i) {
      const std::string path = kept + "&slab=" + std::to_string(20 + i);
      const auto t0 = Clock::now();
      fresh.add(t0, d.get(path));
      d.wait_until([&] { const auto r = d.get(path); return r && r->status == 200; }, "a picture");
    }
    fresh.print();
  } catch (const std::exception& e) {
    std::fprintf(stderr, "bench_http_latency: %s\n", e.what());
    return 1;
  }
  return 0;
}
