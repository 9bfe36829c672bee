#include "workers.hpp"

#include <optional>

#include <nlohmann/json.hpp>

#include "frame_file.hpp"
#include "job_json.hpp"
#include "result_files.hpp"
#include "spec_json.hpp"

namespace magalign {

using nlohmann::json;
using Clock = std::chrono::steady_clock;

namespace {

double seconds_since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

std::string where(Stage stage, long step) {
  return std::string(stage_name(stage)) + " step " + std::to_string(step);
}

}  // namespace

// --- RateMeter ------------------------------------------------------------------------

void RateMeter::add(double amount) {
  std::lock_guard lock(mutex_);
  const auto now = Clock::now();
  events_.emplace_back(now, amount);
  prune(now);
}

void RateMeter::prune(Clock::time_point now) const {
  while (!events_.empty() && std::chrono::duration<double>(now - events_.front().first).count() > window_s_)
    events_.pop_front();
}

double RateMeter::per_second() const {
  std::lock_guard lock(mutex_);
  const auto now = Clock::now();
  prune(now);
  double sum = 0;
  for (const auto& e : events_) sum += e.second;
  // A daemon younger than the window divides by its age.
  const double span = std::min(window_s_, std::chrono::duration<double>(now - start_).count());
  return span > 0 ? sum / span : 0.0;
}

// --- WorkerPool -----------------------------------------------------------------------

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

bool WorkerPool::wait_not_running(std::int64_t id, std::chrono::milliseconds timeout) {
  std::unique_lock lock(mutex_);
  return changed_.wait_for(lock, timeout, [&] { return running_.count(id) == 0; });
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
    run_job(*id, stop);
    queue_.done(*id);
  }
}

void WorkerPool::run_job(std::int64_t id, std::stop_token stop) {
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
      {
        std::lock_guard lock(pool.mutex_);
        pool.running_.erase(id);
      }
      pool.changed_.notify_all();
    }
  } unregister{*this, id};

  try {
    const auto job = store_.job(id);
    if (!job || job->state != JobState::queued) return;  // cancelled or deleted meanwhile
    execute(*job, cancel, stop);
  } catch (const std::exception& e) {
    log_("job " + std::to_string(id) + " failed: internal error: " + e.what());
    try {
      if (auto j = store_.job(id); j && j->state == JobState::running)
        store_.finish_failed(id, std::string("internal error: ") + e.what());
    } catch (const std::exception& e2) {
      log_("job " + std::to_string(id) + ": cannot record the failure: " + e2.what());
    }
  }
}

void WorkerPool::execute(const JobRecord& job, const std::shared_ptr<std::atomic<bool>>& cancel,
                         std::stop_token stop) {
  const std::int64_t id = job.id;
  const auto setup_start = Clock::now();
  const auto checkpoint = store_.checkpoint(id);

  // The spec was checked when the job was submitted; it is parsed again here because the
  // store holds JSON.
  Spec spec;
  std::optional<std::string> spec_problem;
  try {
    spec = parse_spec(json::parse(job.spec_json));
  } catch (const std::exception& e) {
    spec_problem = e.what();
  }

  std::optional<Simulation> sim;
  double prior_wall_s = 0;
  std::string note = job.started_ms ? "started over (no checkpoint)" : "started";
  bool resumed = false;
  if (!spec_problem && checkpoint) {
    try {
      sim.emplace(Simulation::resume(spec, checkpoint->blob));
      resumed = true;
      prior_wall_s = checkpoint->wall_s;
      note = "resumed from the checkpoint of " + iso8601_utc(checkpoint->at_ms) + " (" +
             where(checkpoint->stage, checkpoint->step) + ")";
    } catch (const std::exception& e) {
      note = std::string("started over: the checkpoint could not be used (") + e.what() + ")";
    }
  }
  // A job of a sweep may start from the packing of another with the same stage 1; if that
  // packing is gone it packs its own.
  std::optional<std::string> shared_packing;
  if (!spec_problem && !resumed && job.packing_from) {
    shared_packing = store_.packing(*job.packing_from);
    if (shared_packing) note = "started from the packing of job " + std::to_string(*job.packing_from);
  }
  if (!store_.start_job(id, note)) return;
  log_("job " + std::to_string(id) + " (" + job.name + "): " + note);

  if (spec_problem) {
    store_.finish_failed(id, "the stored spec is not valid any more: " + *spec_problem);
    return;
  }
  if (sim) {
    // The checkpoint holds every sample up to it: the stored series becomes exactly that,
    // dropping rows written after the checkpoint by a run that then died.
    store_.replace_series(id, sim->series(Stage::packing), sim->series(Stage::alignment));
  } else {
    store_.reset_run(id);
    try {
      if (shared_packing) {
        sim.emplace(Simulation::from_packing(spec, *shared_packing));
        store_.save_packing(id, *shared_packing);  // every job keeps the bed it aligned
      } else {
        sim.emplace(spec);
      }
    } catch (const std::exception& e) {
      store_.finish_failed(id, std::string("cannot set up the run: ") + e.what());
      log_("job " + std::to_string(id) + " failed: cannot set up the run: " + e.what());
      return;
    }
  }

  // Samples already in the store (from the checkpoint) are not written again; a fresh
  // run's first sample, recorded at construction, still is.
  const long stored_packing = resumed ? static_cast<long>(sim->series(Stage::packing).size()) : 0;
  const long stored_alignment = resumed ? static_cast<long>(sim->series(Stage::alignment).size()) : 0;
  std::vector<SeriesRow> buffer;
  auto last_flush = Clock::now();
  auto flush = [&] {
    store_.append_series(id, buffer);
    buffer.clear();
    last_flush = Clock::now();
  };

  Stage last_stage = sim->stage();
  long last_step = resumed ? checkpoint->step : 0;  // progress counts steps from here
  const double bodies = spec.particles.count;

  Hooks hooks;
  hooks.progress_every_s = options_.progress_every_s;
  hooks.checkpoint_every_s = options_.checkpoint_every_s;
  hooks.stop_requested = [&] { return cancel->load() || stop.stop_requested(); };
  hooks.on_sample = [&](const Sample& s) {
    const long index = static_cast<long>(sim->series(s.stage).size()) - 1;
    if (index >= (s.stage == Stage::packing ? stored_packing : stored_alignment)) buffer.push_back({index, s});
    if (buffer.size() >= options_.flush_rows || seconds_since(last_flush) >= options_.flush_every_s) flush();
  };
  hooks.on_progress = [&](const Progress& p) {
    if (seconds_since(last_flush) >= options_.flush_every_s) flush();
    const Stage stage = p.stage == Stage::done ? Stage::alignment : p.stage;
    const long steps = stage == last_stage ? p.step - last_step : p.step;
    last_stage = stage;
    last_step = p.step;
    if (steps > 0) {
      particle_steps_.add(bodies * static_cast<double>(steps));
      steps_total_ += steps;
    }
    store_.update_progress(id, p.stage, p.fraction, p.stage == Stage::packing ? std::nullopt : std::optional(p.alpha));
    hub_.publish(id, {"progress", progress_event_json(id, p).dump(), false});
  };
  hooks.on_packing = [&](const std::string& blob) {
    flush();
    store_.save_packing(id, blob);
    if (on_packing_) on_packing_(id);
  };
  hooks.on_frame = [&](const Frame& f) {
    store_.save_frame(id, {f.step, f.t_s, f.alpha, false}, encode_frame(f));
    if (on_frame_) on_frame_(id, f.step);
  };
  hooks.on_checkpoint = [&](const std::string& blob) {
    flush();
    store_.save_checkpoint(id, {blob, sim->stage(), last_step, prior_wall_s + seconds_since(setup_start), 0});
  };

  const RunResult result = sim->run(hooks);
  flush();
  const double wall_s = prior_wall_s + seconds_since(setup_start);

  switch (result.status) {
    case RunStatus::completed: {
      json summary = summary_to_json(sim->summary(), spec, wall_s);
      summary.update(run_result_to_json(result));
      store_.finish_succeeded(id, summary.dump());
      log_("job " + std::to_string(id) + " succeeded: alpha_final " + std::to_string(sim->summary().alpha_final));
      break;
    }
    case RunStatus::failed:
      store_.finish_failed(id, result.reason);
      log_("job " + std::to_string(id) + " failed: " + result.reason);
      break;
    case RunStatus::cancelled:
      if (cancel->load()) {
        store_.finish_cancelled(id, "cancelled while running (" + where(result.stage, result.step) + ")");
        log_("job " + std::to_string(id) + " cancelled");
      } else {
        store_.requeue(id, "daemon shutdown: checkpointed at " + where(result.stage, result.step),
                       StoredCheckpoint{sim->checkpoint(), result.stage, result.step, wall_s, 0});
        log_("job " + std::to_string(id) + " checkpointed at " + where(result.stage, result.step) +
             " and put back in the queue");
      }
      break;
  }
}

}  // namespace magalign
