// The worker threads (DESIGN §9): each takes a job id from the queue and runs it with the
// core, streaming samples, progress, packing, frames and checkpoints into the store. A job's
// cancel flag or the pool's stop ends a run at the core's next poll; a stopped (not
// cancelled) job is checkpointed and put back in the queue. Workers never parse HTTP.
#pragma once

#include <atomic>
#include <chrono>
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <stop_token>
#include <string>
#include <thread>
#include <vector>

#include "event_hub.hpp"
#include "executor.hpp"
#include "job_queue.hpp"
#include "job_store.hpp"

namespace magalign {

struct WorkerOptions {
  int threads = 1;
  double checkpoint_every_s = 30;  // wall time between periodic checkpoints
  double flush_every_s = 0.5;      // samples reach the store at least this often...
  std::size_t flush_rows = 200;    // ...or in batches of this many rows
  double progress_every_s = 0.25;
  std::vector<std::string> lammps_command;  // engine "lammps"; empty: the default
};

class WorkerPool : public Executor {
 public:
  using Log = std::function<void(const std::string&)>;
  WorkerPool(JobStore& store, JobQueue& queue, EventHub& hub, WorkerOptions options, Log log = {});
  ~WorkerPool() override;
  WorkerPool(const WorkerPool&) = delete;
  WorkerPool& operator=(const WorkerPool&) = delete;

  // The listeners are called on a worker thread.
  void start() override;
  // Running jobs checkpoint and go back to the queue; returns once every thread ended.
  void stop() override;
  // The job stops at its next poll.
  bool cancel(std::int64_t id) override;

  int busy() const override;
  int size() const override { return options_.threads; }
  nlohmann::json health() const override { return {{"executor", "local"}}; }
  std::string metrics_text() const override { return {}; }
  nlohmann::json job_json(std::int64_t) const override { return nlohmann::json::object(); }

 private:
  void loop(std::stop_token stop);
  // true: the job went back to the queue (after a failed write) and is pushed once done.
  bool run_job(std::int64_t id, std::stop_token stop);
  // A run that threw: the job must not stay "running" with no worker. After a failed write
  // (a full disk, the database locked by another process) it goes back to the queue, to
  // resume from its checkpoint, up to kMaxWriteFailures times in a row, then fails with the
  // reason; cancelled when asked meanwhile. Recording that is itself retried until the
  // database takes it (or the daemon stops: the next start requeues the job). true: requeued.
  bool settle(std::int64_t id, const std::string& reason, bool write_failed, const std::atomic<bool>& cancel,
              std::stop_token stop);
  void execute(const JobRecord& job, const std::shared_ptr<std::atomic<bool>>& cancel, std::stop_token stop);

  JobStore& store_;
  JobQueue& queue_;
  EventHub& hub_;
  WorkerOptions options_;
  Log log_;
  std::vector<std::jthread> threads_;
  mutable std::mutex mutex_;
  std::map<std::int64_t, std::shared_ptr<std::atomic<bool>>> running_;  // job id -> cancel flag
  std::map<std::int64_t, int> write_failures_;  // job id -> failed writes in a row

 public:
  static constexpr int kMaxWriteFailures = 5;
};

}  // namespace magalign
