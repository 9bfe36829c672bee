// magalignd: the job service. Wires the store, queue, workers, event hub and HTTP routes
// together, handles SIGTERM/SIGINT (checkpoint running jobs, exit 0), and recovers the
// jobs a crash left running. `magalignd user ...` and `magalignd backup` are admin_cli.
#include <httplib.h>
#include <pthread.h>
#include <signal.h>
#include <sys/socket.h>

#include <atomic>
#include <chrono>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <iostream>
#include <memory>
#include <mutex>
#include <thread>

#include "admin_cli.hpp"
#include "daemon_config.hpp"
#include "event_hub.hpp"
#include "http_api.hpp"
#include "http_transport.hpp"
#include "job_json.hpp"
#include "job_queue.hpp"
#include "job_store.hpp"
#include "render_service.hpp"
#include "result_files.hpp"
#include "slurm_executor.hpp"
#include "workers.hpp"

#ifndef MAGALIGN_VERSION
#define MAGALIGN_VERSION "unknown"
#endif

namespace magalign {
namespace {

// Connections waiting for accept(); as many as the transport keeps open by default.
constexpr int kListenBacklog = 1024;

std::mutex g_log_mutex;

void log_line(const std::string& line) {
  std::lock_guard lock(g_log_mutex);
  std::cerr << iso8601_utc(now_ms()) << " magalignd: " << line << std::endl;
}

int run_daemon(const DaemonConfig& cfg) {
  // Every thread started from here on inherits the blocked signals; this thread takes
  // them with sigwait, so no handler runs in the middle of a job.
  sigset_t stop_signals;
  sigemptyset(&stop_signals);
  sigaddset(&stop_signals, SIGTERM);
  sigaddset(&stop_signals, SIGINT);
  pthread_sigmask(SIG_BLOCK, &stop_signals, nullptr);
  signal(SIGPIPE, SIG_IGN);

  JobStore store(cfg.db);
  JobQueue queue;
  EventHub hub;
  // A job that ended without a packing releases the jobs waiting for it (they pack their own).
  store.set_transition_listener([&hub, &store, &queue](const JobRecord& job, const Transition& t) {
    hub.publish(job.id, {"state", state_event_json(job, t).dump(), is_finished(t.state)});
    if (is_finished(t.state))
      for (const QueuedJob& j : store.release_followers(job.id)) queue.push(j.id, j.priority, j.owner);
  });
  const auto recovered = store.recover_running("recovered after an unclean shutdown", cfg.max_crash_retries);
  for (auto id : recovered.requeued) log_line("job " + std::to_string(id) + " was running when the daemon died; queued again");
  for (auto id : recovered.failed)
    log_line("job " + std::to_string(id) + " was running when the daemon died, more than max_crash_retries = " +
             std::to_string(cfg.max_crash_retries) + " times; failed");
  store.release_followers(std::nullopt);
  const auto queued = store.queued_jobs();
  for (const QueuedJob& j : queued) queue.push(j.id, j.priority, j.owner);
  const bool auth = auth_enabled(cfg);
  if (auth && store.users().empty())
    log_line("auth is on and there are no users yet: every API call answers 401 until an admin adds one with "
             "magalignd user add NAME --admin --db " + cfg.db.string());

  std::unique_ptr<Executor> executor;
  if (cfg.executor == "slurm") {
    executor = std::make_unique<SlurmExecutor>(store, queue, hub, cfg.slurm, log_line);
  } else {
    WorkerOptions wopts;
    wopts.threads = cfg.workers;
    wopts.checkpoint_every_s = cfg.checkpoint_every_s;
    wopts.lammps_command = cfg.lammps_command;
    executor = std::make_unique<WorkerPool>(store, queue, hub, wopts, log_line);
  }
  Executor& workers = *executor;

  // Snapshot pictures are drawn on the render thread as frames arrive (and, after a crash,
  // for the frames stored without one); each stored picture is announced on the job's
  // event stream.
  RenderService render(store, 16, log_line);
  render.set_snapshot_listener([&store, &hub](std::int64_t job, long step) {
    const auto frames = store.frames(job);
    for (std::size_t i = 0; i < frames.size(); ++i)
      if (frames[i].step == step) hub.publish(job, {"snapshot", snapshot_json(job, i, frames[i]).dump(), false});
  });
  workers.set_packing_listener([&store, &queue](std::int64_t job) {
    for (const QueuedJob& j : store.followers_ready(job)) queue.push(j.id, j.priority, j.owner);
  });
  workers.set_frame_listener([&render](std::int64_t job, long step) { render.enqueue_snapshot(job, step); });
  for (const auto& [job, step] : store.frames_without_png()) render.enqueue_snapshot(job, step);

  ApiOptions aopts;
  aopts.limits = cfg.limits;
  aopts.auth = auth;
  aopts.rate_limit = rate_limit(cfg);
  aopts.web_root = cfg.web_root;
  aopts.version = MAGALIGN_VERSION;
  aopts.max_event_streams = max_event_streams(cfg);
  aopts.max_event_streams_per_user = cfg.max_event_streams_per_user;
  aopts.trusted_proxies = cfg.trusted_proxies;
  aopts.allowed_hosts = cfg.allowed_hosts;
  HttpApi api(store, queue, workers, hub, render, aopts);

  TransportOptions topts;
  topts.threads = cfg.http_threads;
  topts.header_timeout = std::chrono::milliseconds(static_cast<long>(cfg.http_header_timeout_s * 1000));
  topts.body_timeout = std::chrono::milliseconds(static_cast<long>(cfg.http_body_timeout_s * 1000));
  topts.max_body_bytes = cfg.limits.max_body_bytes;
  HttpServer server(topts);  // an idle keep-alive connection is closed after topts.keep_alive
  // httplib's default adds SO_REUSEPORT, which would let a second daemon share a port
  // that is in use; SO_REUSEADDR alone only allows a quick restart.
  int listen_fd = -1;  // the last socket httplib made is the one it listens on
  server.set_socket_options([&listen_fd](int sock) {
    int yes = 1;
    setsockopt(sock, SOL_SOCKET, SO_REUSEADDR, &yes, sizeof yes);
    listen_fd = sock;
  });
  api.install(server);

  int port = cfg.port;
  if (port == 0) port = server.bind_to_any_port(cfg.host);
  else if (!server.bind_to_port(cfg.host, port)) port = -1;
  if (port <= 0) {
    log_line("cannot listen on " + cfg.host + ":" + std::to_string(cfg.port) +
             " (in use, or not an address of this machine); choose another with --listen HOST:PORT");
    return 1;
  }
  // httplib listens with a backlog of 5 (built into Debian's library): a burst of new
  // connections (monitors, clients without keep-alive) overflowed it, and every connection
  // dropped waited 1 s, then 3 s, for its SYN to be sent again. listen() again sets the
  // backlog (the kernel caps it at net.core.somaxconn).
  if (::listen(listen_fd, kListenBacklog) != 0)
    log_line(std::string("cannot widen the listen backlog: ") + std::strerror(errno));

  render.start();
  workers.start();
  std::atomic<bool> listen_failed{false};
  std::thread http([&] {
    if (!server.listen_after_bind()) {
      listen_failed = true;
      kill(getpid(), SIGTERM);  // wakes the sigwait below
    }
  });
  while (!server.is_running() && !listen_failed) std::this_thread::sleep_for(std::chrono::milliseconds(1));

  if (cfg.port_file) {
    try {
      write_file_atomic(*cfg.port_file, std::to_string(port) + "\n");
    } catch (const FileError& e) {
      log_line(std::string("cannot write the port file: ") + e.what());
    }
  }
  std::printf("magalignd listening on http://%s:%d\n", cfg.host.find(':') != std::string::npos
                                                            ? ("[" + cfg.host + "]").c_str()
                                                            : cfg.host.c_str(),
              port);
  std::fflush(stdout);
  log_line(std::string("version ") + MAGALIGN_VERSION + ", database " + cfg.db.string() + ", " +
           (cfg.executor == "slurm" ? "Slurm executor in " + cfg.slurm.workdir.string()
                                    : std::to_string(cfg.workers) + " workers") + ", " + std::to_string(queued.size()) + " jobs queued, auth " +
           (auth ? "on" : "off"));

  int sig = 0;
  sigwait(&stop_signals, &sig);
  if (!listen_failed) log_line(std::string("received ") + (sig == SIGINT ? "SIGINT" : "SIGTERM") +
                               ": checkpointing running jobs and stopping");
  api.set_shutting_down();
  workers.stop();   // local jobs checkpoint and go back to the queue; Slurm jobs go on
  render.stop();    // frames without a picture get one at the next start
  hub.close_all();  // ends the event streams
  server.stop();
  http.join();
  if (cfg.port_file) {
    std::error_code ec;
    std::filesystem::remove(*cfg.port_file, ec);
  }
  log_line("stopped");
  return listen_failed ? 1 : 0;
}

}  // namespace
}  // namespace magalign

int main(int argc, char** argv) {
  using namespace magalign;
  const std::vector<std::string> args(argv + 1, argv + argc);
  if (is_admin_command(args)) return run_admin_command(args, std::cout, std::cerr);
  DaemonConfig cfg;
  try {
    cfg = parse_daemon_args(args);
  } catch (const ConfigError& e) {
    std::cerr << "magalignd: error: " << e.what() << "\n";
    return 2;
  }
  if (cfg.help) {
    std::cout << kDaemonUsage;
    return 0;
  }
  if (cfg.version) {
    std::cout << "magalignd " << MAGALIGN_VERSION << "\n";
    return 0;
  }
  try {
    return run_daemon(cfg);
  } catch (const StoreError& e) {
    log_line(std::string("cannot use the database: ") + e.what());
    return 1;
  } catch (const std::exception& e) {
    log_line(std::string("internal error: ") + e.what());
    return 1;
  }
}
