#include "workers.hpp"

#include <optional>
#include <thread>

#include <nlohmann/json.hpp>

#include "job_json.hpp"
#include "result_files.hpp"
#include "run_driver.hpp"
#include "spec_json.hpp"
#include "store_sink.hpp"
#include "thread_team.hpp"

namespace magalign {

using nlohmann::json;

WorkerPool::WorkerPool(JobStore& store, JobQueue& queue, EventHub& hub, WorkerOptions options, Log log)
    : store_(store), queue_(queue), hub_(hub), options_(options), log_(std::move(log)) {
  if (!log_) log_ = [](const std::string&) {};
}

WorkerPool::~WorkerPool() { stop(); }

void WorkerPool::start() {
  for (int i = 0; i < options_.threads; ++i)
    threads_.emplace_back([this](std::stop_token st) { loop(st); });
}

void WorkerPool::stop() {
  for (auto& t : threads_) t.request_stop();
  queue_.stop();
  threads_.clear();  // jthread joins
}

bool WorkerPool::cancel(std::int64_t id) {
  std::lock_guard lock(mutex_);
  auto it = running_.find(id);
  if (it == running_.end()) return false;
  it->second->store(true);
  return true;
}

int WorkerPool::busy() const {
  std::lock_guard lock(mutex_);
  return static_cast<int>(running_.size());
}

void WorkerPool::loop(std::stop_token stop) {
  while (!stop.stop_requested()) {
    const auto id = queue_.pop(stop);
    if (!id) break;
    // Popped during shutdown: it is still queued in the store and starts next time.
    if (stop.stop_requested()) break;
    const bool again = run_job(*id, stop);
    queue_.done(*id);
    if (!again) continue;
    try {
      if (const auto j = store_.job(*id); j && j->state == JobState::queued)
        queue_.push(*id, j->priority, j->owner.value_or(""));
    } catch (const std::exception& e) {  // the next start queues it
      log_("job " + std::to_string(*id) + ": cannot read it back to queue it again: " + e.what());
    }
  }
}

bool WorkerPool::run_job(std::int64_t id, std::stop_token stop) {
  // The flag is registered before the job shows as running, so a cancel that sees
  // "running" in the store always finds it here.
  auto cancel = std::make_shared<std::atomic<bool>>(false);
  {
    std::lock_guard lock(mutex_);
    running_[id] = cancel;
  }
  struct Unregister {
    WorkerPool& pool;
    std::int64_t id;
    ~Unregister() {
      std::lock_guard lock(pool.mutex_);
      pool.running_.erase(id);
    }
  } unregister{*this, id};

  try {
    const auto job = store_.job(id);
    if (!job || job->state != JobState::queued) return false;  // cancelled or deleted meanwhile
    execute(*job, cancel, stop);
    std::lock_guard lock(mutex_);
    write_failures_.erase(id);
    return false;
  } catch (const StoreError& e) {
    return settle(id, std::string("cannot write to the database: ") + e.what(), true, *cancel, stop);
  } catch (const std::exception& e) {
    return settle(id, std::string("internal error: ") + e.what(), false, *cancel, stop);
  }
}

bool WorkerPool::settle(std::int64_t id, const std::string& reason, bool write_failed, const std::atomic<bool>& cancel,
                        std::stop_token stop) {
  const std::string name = "job " + std::to_string(id);
  int failures = 0;
  {
    std::lock_guard lock(mutex_);
    failures = write_failed ? ++write_failures_[id] : 0;
    if (!write_failed || failures >= kMaxWriteFailures) write_failures_.erase(id);
  }
  const bool retry = write_failed && failures < kMaxWriteFailures;
  log_(name + ": " + reason + (retry ? "; it goes back to the queue" : ""));
  // A second between tries, doubling to 16 s: a full disk or a lock is not gone at once.
  auto wait = std::chrono::milliseconds(retry ? 1000 : 0);
  for (bool told = false;; wait = std::min<std::chrono::milliseconds>(std::max(wait * 2, std::chrono::milliseconds(1000)),
                                                                       std::chrono::seconds(16))) {
    for (auto slept = std::chrono::milliseconds(0); slept < wait && !stop.stop_requested() && !cancel;
         slept += std::chrono::milliseconds(50))
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    if (stop.stop_requested()) return false;  // still running in the store: the next start requeues it
    try {
      const auto j = store_.job(id);
      if (!j || j->state != JobState::running) return false;
      if (cancel) {
        store_.finish_cancelled(id, "cancelled while running (after: " + reason + ")");
        log_(name + " cancelled");
      } else if (retry) {
        store_.requeue(id, "queued again after a failed write (" + std::to_string(failures) + " of " +
                               std::to_string(kMaxWriteFailures) + "): " + reason,
                       std::nullopt);
        return true;
      } else {
        store_.finish_failed(id, failures ? reason + " (" + std::to_string(failures) + " failed writes in a row)" : reason);
        log_(name + " failed");
      }
      return false;
    } catch (const std::exception& e) {
      if (!told) log_(name + ": cannot record what became of it yet (" + e.what() + "); trying again until it can");
      told = true;
    }
  }
}

void WorkerPool::execute(const JobRecord& job, const std::shared_ptr<std::atomic<bool>>& cancel,
                         std::stop_token stop) {
  const std::int64_t id = job.id;
  const std::string name = "job " + std::to_string(id);
  // The spec was checked when the job was submitted; it is parsed again here because the
  // store holds JSON.
  Spec spec;
  try {
    spec = parse_spec(json::parse(job.spec_json));
  } catch (const std::exception& e) {
    if (store_.start_job(id, "started")) store_.finish_failed(id, std::string("the stored spec is not valid any more: ") + e.what());
    return;
  }
  // Its checkpoint if it fits, else (a job of a sweep) the packing of another job with the
  // same stage 1 if that is still there, else from the spec.
  RunStart start;
  start.checkpoint_must_fit = false;
  if (job.packing_from) {
    start.packing = store_.packing(*job.packing_from);
    start.packing_source = "job " + std::to_string(*job.packing_from);
  }
  const auto checkpoint = store_.checkpoint(id);
  if (checkpoint) {
    start.checkpoint = RunStart::Checkpoint{checkpoint->blob, checkpoint->wall_s, std::nullopt};
    if (job.packing_from) start.checkpoint->packing_source = start.packing_source;
  }
  std::optional<OpenedRun> run;
  std::string setup_error;
  try {
    run.emplace(open_run(spec, start));
  } catch (const RunSetupError& e) {
    setup_error = e.what();
  }
  std::string note = job.started_ms ? "started over (no checkpoint)" : "started";
  if (run && run->kind == StartKind::resumed)
    note = "resumed from the checkpoint of " + iso8601_utc(checkpoint->at_ms) + " (" +
           where_in_run(checkpoint->stage, checkpoint->step) + ")";
  else if (run && run->kind == StartKind::from_packing)
    note = "started from the packing of " + start.packing_source;
  if (run && !run->checkpoint_problem.empty())
    note = "started over: the checkpoint could not be used (" + run->checkpoint_problem + ")" +
           (run->kind == StartKind::from_packing ? ", from the packing of " + start.packing_source : "");
  if (!store_.start_job(id, note)) return;
  log_(name + " (" + job.name + "): " + note);
  if (!run) {
    store_.finish_failed(id, "cannot set up the run: " + setup_error);
    log_(name + " failed: cannot set up the run: " + setup_error);
    return;
  }

  StoreSink sink(store_, hub_, id, spec, {options_.flush_every_s, options_.flush_rows}, cancel, stop,
                 sink_listeners(spec.particles.count, log_));
  RunOptions options;
  options.progress_every_s = options_.progress_every_s;
  options.checkpoint_every_s = options_.checkpoint_every_s;
  options.threads = [this] { return std::max(1, machine_threads() / std::max(1, busy())); };
  if (!options_.lammps_command.empty()) options.lammps_command = options_.lammps_command;
  drive_run(*run, sink, options);
}

}  // namespace magalign
