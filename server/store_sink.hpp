// The daemon's sink for a run (DESIGN §13): samples in batches, progress with its event,
// the packing, frames and checkpoints into the store as they come, and the run's ending as
// the job's final state. A stopped run that was not cancelled goes back to the queue with
// its checkpoint (daemon shutdown).
#pragma once

#include <atomic>
#include <chrono>
#include <functional>
#include <memory>
#include <stop_token>
#include <vector>

#include "event_hub.hpp"
#include "job_store.hpp"
#include "run_driver.hpp"

namespace magalign {

struct StoreSinkOptions {
  double flush_every_s = 0.5;    // samples reach the store at least this often...
  std::size_t flush_rows = 200;  // ...or in batches of this many rows
};

class StoreSink : public RunSink {
 public:
  struct Listeners {
    std::function<void(long steps)> on_steps;            // steps done since the last report
    std::function<void(std::int64_t job)> on_packing;     // after the packing is stored
    std::function<void(std::int64_t job, long step)> on_frame;  // after a frame is stored
    std::function<void(const std::string&)> log;
  };
  StoreSink(JobStore& store, EventHub& hub, std::int64_t job, const Spec& spec, StoreSinkOptions options,
            std::shared_ptr<std::atomic<bool>> cancel, std::stop_token stop, Listeners listeners);

  void begin(const OpenedRun& run) override;
  void sample(const Sample& sample, long index) override;
  void progress(const Progress& progress) override;
  void packing(const std::string& blob) override;
  void frame(const Frame& frame) override;
  void checkpoint(const RunCheckpoint& checkpoint) override;
  bool stop_requested() override { return cancel_->load() || stop_.stop_requested(); }
  void end(const RunOutcome& outcome) override;
  // The job's final state from the run's outcome_json (completed, failed, or cancelled
  // where it stopped): what end() stores, and what a run read back from its result folder
  // stores.
  void finish(const nlohmann::json& outcome);

 private:
  void flush();
  JobStore& store_;
  EventHub& hub_;
  std::int64_t id_;
  const Spec& spec_;
  StoreSinkOptions options_;
  std::shared_ptr<std::atomic<bool>> cancel_;
  std::stop_token stop_;
  Listeners on_;
  std::vector<SeriesRow> buffer_;
  std::chrono::steady_clock::time_point last_flush_ = std::chrono::steady_clock::now();
  Stage last_stage_ = Stage::packing;
  long last_step_ = 0;  // progress counts steps from here
};

}  // namespace magalign
