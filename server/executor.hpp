// Where the daemon runs its jobs (DESIGN §13): the local worker pool or a Slurm cluster,
// behind one interface. Both take job ids from the same fair queue, store a run the same
// way (StoreSink) and answer the same questions for cancel, health and /metrics.
#pragma once

#include <atomic>
#include <chrono>
#include <cstdint>
#include <deque>
#include <functional>
#include <mutex>
#include <string>

#include <nlohmann/json.hpp>

#include "store_sink.hpp"

namespace magalign {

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

class Executor {
 public:
  virtual ~Executor() = default;

  // Called after a frame of stage 2 is stored.
  using FrameListener = std::function<void(std::int64_t job, long step)>;
  void set_frame_listener(FrameListener listener) { on_frame_ = std::move(listener); }
  // Called after a job's packing is stored (its stage 1 ended).
  using PackingListener = std::function<void(std::int64_t job)>;
  void set_packing_listener(PackingListener listener) { on_packing_ = std::move(listener); }

  virtual void start() = 0;
  // Returns once no thread of the executor runs; no job is lost (a local run checkpoints
  // and goes back to the queue, a Slurm job goes on and is found again at the next start).
  virtual void stop() = 0;
  // Asks a running job to stop and end cancelled; false if it does not run here. Does not
  // wait.
  virtual bool cancel(std::int64_t id) = 0;

  virtual int busy() const = 0;  // jobs running
  virtual int size() const = 0;  // jobs that can run at once
  double particle_steps_per_s() const { return particle_steps_.per_second(); }
  std::int64_t steps_total() const { return steps_total_.load(); }
  // What GET /health adds: at least {"executor": NAME}.
  virtual nlohmann::json health() const = 0;
  // Lines /metrics adds, in the Prometheus text format.
  virtual std::string metrics_text() const = 0;
  // What GET /jobs/{id} adds about where the job runs (an object, maybe empty).
  virtual nlohmann::json job_json(std::int64_t id) const = 0;

 protected:
  // A StoreSink's listeners: steps counted for the figures above, the listeners set here.
  StoreSink::Listeners sink_listeners(int bodies, std::function<void(const std::string&)> log);
  FrameListener on_frame_;
  PackingListener on_packing_;

 private:
  RateMeter particle_steps_;
  std::atomic<std::int64_t> steps_total_{0};
};

}  // namespace magalign
