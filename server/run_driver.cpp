#include "run_driver.hpp"

#include "lammps_run.hpp"
#include "result_files.hpp"
#include "thread_team.hpp"

namespace magalign {

using nlohmann::json;
using Clock = std::chrono::steady_clock;

OpenedRun open_run(const Spec& spec, const RunStart& start) {
  const auto t0 = Clock::now();
  std::string problem;
  if (start.checkpoint) {
    try {
      OpenedRun run(spec, Simulation::resume(spec, start.checkpoint->blob));
      run.kind = StartKind::resumed;
      run.prior_wall_s = start.checkpoint->wall_s;
      // A run that started from a packing has no stage 1 series of its own.
      if (run.sim.series(Stage::packing).empty()) run.packing_source = start.checkpoint->packing_source;
      run.opened_at = t0;
      return run;
    } catch (const std::exception& e) {
      if (start.checkpoint_must_fit) throw RunSetupError(RunSetupError::From::checkpoint, e.what());
      problem = e.what();
    }
  }
  const RunSetupError::From from = start.packing ? RunSetupError::From::packing : RunSetupError::From::spec;
  try {
    OpenedRun run(spec, start.packing ? Simulation::from_packing(spec, *start.packing) : Simulation(spec));
    if (start.packing) run.kind = StartKind::from_packing, run.packing_source = start.packing_source;
    run.checkpoint_problem = problem;
    run.opened_at = t0;
    return run;
  } catch (const std::exception& e) {
    throw RunSetupError(from, e.what());
  }
}

std::string where_in_run(Stage stage, long step) {
  return std::string(stage_name(stage)) + " step " + std::to_string(step);
}

json outcome_json(const RunOutcome& o, const Spec& spec) {
  json j = summary_to_json(o.summary, spec, o.wall_s);
  j["engine"] = spec.engine;
  j.update(run_result_to_json(o.result));
  if (o.packing_source) j["packing_source"] = *o.packing_source;
  return j;
}

std::vector<std::string> default_lammps_command() { return {"mpirun", "-np", "{ranks}", "lmp"}; }

RunOutcome drive_run(OpenedRun& run, RunSink& sink, const RunOptions& options) {
  if (run.spec.engine == "lammps") return drive_lammps_run(run, sink, options);
  Simulation& sim = run.sim;
  auto wall_s = [&] { return run.prior_wall_s + std::chrono::duration<double>(Clock::now() - run.opened_at).count(); };
  std::exception_ptr sink_error;  // the first hook that threw; the run stops at its next poll
  auto guarded = [&](auto&& call) {
    if (sink_error) return;
    try {
      call();
    } catch (...) {
      sink_error = std::current_exception();
    }
  };
  sink.begin(run);

  long step = 0;  // of the last progress report: where a checkpoint is
  Hooks hooks;
  hooks.progress_every_s = options.progress_every_s;
  hooks.checkpoint_every_s = options.checkpoint_every_s;
  hooks.threads = options.threads ? options.threads : [] { return machine_threads(); };
  sim.set_threads(hooks.threads());
  hooks.stop_requested = [&] {
    bool stop = sink_error != nullptr;
    guarded([&] { stop = stop || sink.stop_requested(); });
    return stop;
  };
  hooks.on_sample = [&](const Sample& s) {
    guarded([&] { sink.sample(s, static_cast<long>(sim.series(s.stage).size()) - 1); });
  };
  hooks.on_progress = [&](const Progress& p) {
    if (p.stage != Stage::done) step = p.step;
    guarded([&] { sink.progress(p); });
  };
  hooks.on_packing = [&](const std::string& blob) { guarded([&] { sink.packing(blob); }); };
  hooks.on_frame = [&](const Frame& f) { guarded([&] { sink.frame(f); }); };
  if (options.checkpoint_every_s > 0)
    hooks.on_checkpoint = [&](const std::string& blob) {
      guarded([&] { sink.checkpoint({blob, sim.stage(), step, wall_s(), run.packing_source}); });
    };

  RunOutcome o;
  o.result = sim.run(hooks);
  o.summary = sim.summary();
  o.wall_s = wall_s();
  o.packing_source = run.packing_source;
  if (o.result.status == RunStatus::cancelled)
    o.checkpoint = RunCheckpoint{sim.checkpoint(), o.result.stage, o.result.step, o.wall_s, run.packing_source};
  o.sink_error = sink_error;
  o.series_packing = sim.series(Stage::packing);
  o.series_alignment = sim.series(Stage::alignment);
  sink.end(o);
  if (sink_error) std::rethrow_exception(sink_error);
  return o;
}

}  // namespace magalign
