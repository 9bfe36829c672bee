// The worker threads (DESIGN §9): each takes a job id from the queue and runs it with the
// core, streaming samples, progress, packing, frames and checkpoints into the store. A job's
// cancel flag or the pool's stop ends a run at the core's next poll; a stopped (not
// cancelled) job is checkpointed and put back in the queue. Workers never parse HTTP.
#pragma once

#include <atomic>
#include <chrono>
#include <cstdint>
#include <deque>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <stop_token>
#include <string>
#include <thread>
#include <vector>

#include "event_hub.hpp"
#include "job_queue.hpp"
#include "job_store.hpp"

namespace magalign {

struct WorkerOptions {
  int threads = 1;
  double checkpoint_every_s = 30;  // wall time between periodic checkpoints
  double flush_every_s = 0.5;      // samples reach the store at least this often...
  std::size_t flush_rows = 200;    // ...or in batches of this many rows
  double progress_every_s = 0.25;
};

// Amounts added over the last window_s seconds, per second.
class RateMeter {
 public:
  explicit RateMeter(double window_s = 10) : window_s_(window_s) {}
  void add(double amount);
  double per_second() const;

 private:
  using Clock = std::chrono::steady_clock;
  void prune(Clock::time_point now) const;
  double window_s_;
  Clock::time_point start_ = Clock::now();
  mutable std::mutex mutex_;
  mutable std::deque<std::pair<Clock::time_point, double>> events_;
};

class WorkerPool {
 public:
  using Log = std::function<void(const std::string&)>;
  WorkerPool(JobStore& store, JobQueue& queue, EventHub& hub, WorkerOptions options, Log log = {});
  ~WorkerPool();
  WorkerPool(const WorkerPool&) = delete;
  WorkerPool& operator=(const WorkerPool&) = delete;

  // Called on a worker thread after a frame of stage 2 is stored.
  using FrameListener = std::function<void(std::int64_t job, long step)>;
  void set_frame_listener(FrameListener listener) { on_frame_ = std::move(listener); }
  // Called on a worker thread after a job's packing is stored (its stage 1 ended).
  using PackingListener = std::function<void(std::int64_t job)>;
  void set_packing_listener(PackingListener listener) { on_packing_ = std::move(listener); }

  void start();
  // Running jobs checkpoint and go back to the queue; returns once every thread ended.
  void stop();

  // Asks the running job to stop and end cancelled (at its next poll); false if no worker
  // runs it. Does not wait.
  bool cancel(std::int64_t id);

  int busy() const;
  int size() const { return options_.threads; }
  double particle_steps_per_s() const { return particle_steps_.per_second(); }
  std::int64_t steps_total() const { return steps_total_.load(); }

 private:
  void loop(std::stop_token stop);
  void run_job(std::int64_t id, std::stop_token stop);
  void execute(const JobRecord& job, const std::shared_ptr<std::atomic<bool>>& cancel, std::stop_token stop);

  JobStore& store_;
  JobQueue& queue_;
  EventHub& hub_;
  WorkerOptions options_;
  Log log_;
  FrameListener on_frame_;
  PackingListener on_packing_;
  std::vector<std::jthread> threads_;
  mutable std::mutex mutex_;
  std::map<std::int64_t, std::shared_ptr<std::atomic<bool>>> running_;  // job id -> cancel flag
  RateMeter particle_steps_;
  std::atomic<std::int64_t> steps_total_{0};
};

}  // namespace magalign
