// magalignd under load (issue 15): one worker runs a paper-1.4T bed while 200 jobs wait
// behind it, 30 clients hold the bed's event stream open, and 50 clients poll GET /jobs
// and GET /jobs/{id} as fast as they are answered; one more client asks /health every
// 50 ms on a new connection. Prints the p50/p99/max latency of GET /jobs and /health, how
// many /health answers took over 100 ms, and the daemon's resident memory (largest seen).
//
//   bench_load [--daemon PATH] [--seconds S]     default: the magalignd built here, 30
#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include <httplib.h>
#include <nlohmann/json.hpp>

extern char** environ;

namespace {

namespace fs = std::filesystem;
using json = nlohmann::json;
using Clock = std::chrono::steady_clock;
using namespace std::chrono_literals;

double ms_since(Clock::time_point t0) { return std::chrono::duration<double, std::milli>(Clock::now() - t0).count(); }

long rss_kib(pid_t pid) {
  std::ifstream in("/proc/" + std::to_string(pid) + "/status");
  for (std::string line; std::getline(in, line);)
    if (line.rfind("VmRSS:", 0) == 0) return std::atol(line.c_str() + 6);
  return -1;
}

struct Times {
  std::mutex mutex;
  std::vector<double> ms;
  long failed = 0;
  void add(double t, bool ok) {
    std::lock_guard lock(mutex);
    if (ok) ms.push_back(t);
    else ++failed;
  }
  void print(const char* what) {
    std::sort(ms.begin(), ms.end());
    const auto at = [&](double q) { return ms.empty() ? 0.0 : ms[static_cast<std::size_t>(q * double(ms.size() - 1) + 0.5)]; };
    const long over = std::count_if(ms.begin(), ms.end(), [](double t) { return t > 100; });
    std::printf("| %s | %zu | %ld | %.2f | %.2f | %.2f | %ld |\n", what, ms.size(), failed, at(0.5), at(0.99),
                ms.empty() ? 0.0 : ms.back(), over);
  }
};

}  // namespace

int main(int argc, char** argv) {
  std::string binary = MAGALIGND_PATH;
  int seconds = 30;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--daemon" && i + 1 < argc) binary = argv[++i];
    else if (a == "--seconds" && i + 1 < argc) seconds = std::max(1, std::atoi(argv[++i]));
    else {
      std::fprintf(stderr, "usage: bench_load [--daemon PATH] [--seconds S]\n");
      return 2;
    }
  }
  std::string tmpl = (fs::temp_directory_path() / "magalign-load-XXXXXX").string();
  if (!::mkdtemp(tmpl.data())) return 1;
  const fs::path dir = tmpl;
  const std::string port_file = (dir / "port").string();
  // 64 HTTP threads: up to 32 event streams; 30 of them from one address.
  const std::vector<std::string> args = {binary, "--listen", "127.0.0.1:0", "--port-file", port_file, "--db",
                                         (dir / "t.db").string(), "--workers", "1", "--http-threads", "64",
                                         "--max-event-streams-per-user", "30", "--web-root", (dir / "web").string()};
  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  posix_spawn_file_actions_addopen(&fa, 1, "/dev/null", O_WRONLY, 0);
  posix_spawn_file_actions_addopen(&fa, 2, (dir / "stderr.log").c_str(), O_WRONLY | O_CREAT, 0644);
  std::vector<char*> cargs;
  for (const auto& a : args) cargs.push_back(const_cast<char*>(a.c_str()));
  cargs.push_back(nullptr);
  pid_t pid = 0;
  if (posix_spawn(&pid, cargs[0], &fa, nullptr, cargs.data(), environ) != 0) return 1;
  posix_spawn_file_actions_destroy(&fa);
  int port = 0;
  for (auto deadline = Clock::now() + 20s; port <= 0 && Clock::now() < deadline; std::this_thread::sleep_for(10ms)) {
    std::ifstream in(port_file);
    std::string text((std::istreambuf_iterator<char>(in)), {});
    if (!text.empty() && text.back() == '\n') port = std::atoi(text.c_str());
  }
  int rc = 0;
  try {
    if (port <= 0) throw std::runtime_error("no port file");
    httplib::Client c("127.0.0.1", port);
    c.set_read_timeout(30, 0);
    auto submit = [&](const json& body) {
      const auto r = c.Post("/api/v1/jobs", body.dump(), "application/json");
      if (!r || r->status != 201) throw std::runtime_error("POST /jobs: " + (r ? r->body : std::string("no answer")));
      return json::parse(r->body).at("id").get<long>();
    };
    const long bed = submit({{"preset", "paper-1.4T"}});
    for (int i = 0; i < 200; ++i) submit({{"preset", "quick"}});
    const std::string bed_path = "/api/v1/jobs/" + std::to_string(bed);
    for (auto deadline = Clock::now() + 60s;; std::this_thread::sleep_for(50ms)) {
      const auto r = c.Get(bed_path);
      if (r && json::parse(r->body).value("state", "") == "running") break;
      if (Clock::now() > deadline) throw std::runtime_error("the bed did not start");
    }
    const long rss_before = rss_kib(pid);
    std::atomic<bool> stop{false};
    std::atomic<long> events{0};
    std::atomic<int> streams_open{0};
    Times jobs_list, job_get, health;
    std::vector<std::thread> threads;
    for (int i = 0; i < 30; ++i)
      threads.emplace_back([&] {
        httplib::Client s("127.0.0.1", port);
        s.set_read_timeout(seconds + 30, 0);
        s.Get(bed_path + "/events",
              [&](const httplib::Response& r) {
                if (r.status == 200) ++streams_open;
                return r.status == 200;
              },
              [&](const char* data, std::size_t n) {
                events += std::count(data, data + n, '\n') / 3;
                return !stop;
              });
      });
    for (int i = 0; i < 50; ++i)
      threads.emplace_back([&, i] {
        httplib::Client p("127.0.0.1", port);
        p.set_read_timeout(30, 0);
        const std::string one = "/api/v1/jobs/" + std::to_string(2 + (i * 4) % 200);
        while (!stop) {
          auto t0 = Clock::now();
          auto r = p.Get("/api/v1/jobs");
          jobs_list.add(ms_since(t0), r && r->status == 200);
          t0 = Clock::now();
          r = p.Get(one);
          job_get.add(ms_since(t0), r && r->status == 200);
        }
      });
    long rss_max = 0;
    const auto end = Clock::now() + std::chrono::seconds(seconds);
    while (Clock::now() < end) {
      httplib::Client h("127.0.0.1", port);  // a new connection each time, as a monitor would
      h.set_read_timeout(5, 0);
      const auto t0 = Clock::now();
      const auto r = h.Get("/api/v1/health");
      health.add(ms_since(t0), r && r->status == 200);
      rss_max = std::max(rss_max, rss_kib(pid));
      std::this_thread::sleep_for(50ms);
    }
    stop = true;
    for (auto& t : threads) t.join();
    const auto r = c.Get(bed_path);
    const json job = r ? json::parse(r->body) : json::object();
    std::printf("%d s; 30 event streams asked, %d open, %ld events read; bed %s at progress %.3f; daemon RSS "
                "%.0f MB before the clients, %.0f MB at most\n\n",
                seconds, streams_open.load(), events.load(), job.value("state", "?").c_str(), job.value("progress", 0.0),
                rss_before / 1024.0, rss_max / 1024.0);
    std::printf("| request | answered | failed | p50 ms | p99 ms | max ms | over 100 ms |\n|---|---|---|---|---|---|---|\n");
    jobs_list.print("GET /jobs (50 clients)");
    job_get.print("GET /jobs/{id} (50 clients)");
    health.print("GET /health (every 50 ms, new connection)");
  } catch (const std::exception& e) {
    std::fprintf(stderr, "bench_load: %s\n", e.what());
    rc = 1;
  }
  ::kill(pid, SIGTERM);
  ::waitpid(pid, nullptr, 0);
  std::error_code ec;
  fs::remove_all(dir, ec);
  return rc;
}
