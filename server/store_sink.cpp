#include "store_sink.hpp"

#include "frame_file.hpp"
#include "job_json.hpp"

namespace magalign {

using Clock = std::chrono::steady_clock;

namespace {

double seconds_since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

}  // namespace

StoreSink::StoreSink(JobStore& store, EventHub& hub, std::int64_t job, const Spec& spec, StoreSinkOptions options,
                     std::shared_ptr<std::atomic<bool>> cancel, std::stop_token stop, Listeners listeners)
    : store_(store), hub_(hub), id_(job), spec_(spec), options_(options), cancel_(std::move(cancel)),
      stop_(std::move(stop)), on_(std::move(listeners)) {}

void StoreSink::begin(const OpenedRun& run) {
  last_stage_ = run.sim.stage();
  if (run.kind == StartKind::resumed) {
    // The checkpoint holds every sample up to it: the stored series becomes exactly that,
    // dropping rows written after the checkpoint by a run that then died.
    store_.replace_series(id_, run.sim.series(Stage::packing), run.sim.series(Stage::alignment));
    const auto& s = run.sim.series(run.sim.stage() == Stage::packing ? Stage::packing : Stage::alignment);
    last_step_ = s.empty() ? 0 : s.back().step;
    return;
  }
  store_.reset_run(id_);
  if (run.kind == StartKind::from_packing) store_.save_packing(id_, run.sim.packing());  // every job keeps its bed
}

void StoreSink::flush() {
  store_.append_series(id_, buffer_);
  buffer_.clear();
  last_flush_ = Clock::now();
}

void StoreSink::sample(const Sample& s, long index) {
  buffer_.push_back({index, s});
  if (buffer_.size() >= options_.flush_rows || seconds_since(last_flush_) >= options_.flush_every_s) flush();
}

void StoreSink::progress(const Progress& p) {
  if (seconds_since(last_flush_) >= options_.flush_every_s) flush();
  const Stage stage = p.stage == Stage::done ? Stage::alignment : p.stage;
  const long steps = stage == last_stage_ ? p.step - last_step_ : p.step;
  last_stage_ = stage;
  last_step_ = p.step;
  if (steps > 0 && on_.on_steps) on_.on_steps(steps);
  store_.update_progress(id_, p.stage, p.fraction, p.stage == Stage::packing ? std::nullopt : std::optional(p.alpha));
  hub_.publish(id_, {"progress", progress_event_json(id_, p).dump(), false});
}

void StoreSink::packing(const std::string& blob) {
  flush();
  store_.save_packing(id_, blob);
  if (on_.on_packing) on_.on_packing(id_);
}

void StoreSink::frame(const Frame& f) {
  store_.save_frame(id_, {f.step, f.t_s, f.alpha, false}, encode_frame(f));
  if (on_.on_frame) on_.on_frame(id_, f.step);
}

void StoreSink::checkpoint(const RunCheckpoint& c) {
  flush();
  store_.save_checkpoint(id_, {c.blob, c.stage, c.step, c.wall_s, 0});
}

void StoreSink::end(const RunOutcome& o) {
  if (o.sink_error) return flush();  // rethrown by the driver: the worker records the failure
  const RunResult& r = o.result;
  if (r.status == RunStatus::cancelled && !cancel_->load()) {
    flush();
    store_.requeue(id_,
                   o.checkpoint ? "daemon shutdown: checkpointed at " + where_in_run(r.stage, r.step)
                                : "daemon shutdown: starts again (a LAMMPS run keeps no checkpoint)",
                   o.checkpoint ? std::optional(StoredCheckpoint{o.checkpoint->blob, r.stage, r.step, o.wall_s, 0})
                                : std::nullopt);
    on_.log("job " + std::to_string(id_) + (o.checkpoint ? " checkpointed at " + where_in_run(r.stage, r.step) : " stopped") +
            " and put back in the queue");
    return;
  }
  finish(outcome_json(o, spec_));
}

void StoreSink::finish(const nlohmann::json& outcome) {
  flush();
  const std::string job = "job " + std::to_string(id_);
  const std::string status = outcome.value("status", "");
  if (status == status_name(RunStatus::completed)) {
    store_.finish_succeeded(id_, outcome.dump());
    on_.log(job + " succeeded: alpha_final " + std::to_string(outcome.value("alpha_final", 0.0)));
  } else if (status == status_name(RunStatus::failed)) {
    store_.finish_failed(id_, outcome.value("reason", ""));
    on_.log(job + " failed: " + outcome.value("reason", ""));
  } else {
    const Stage stage = outcome.value("stage", "") == stage_name(Stage::packing) ? Stage::packing : Stage::alignment;
    store_.finish_cancelled(id_, "cancelled while running (" + where_in_run(stage, outcome.value("step", 0L)) + ")");
    on_.log(job + " cancelled");
  }
}

}  // namespace magalign
