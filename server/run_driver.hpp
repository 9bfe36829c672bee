// Running one job, written once for the command line and the daemon (DESIGN §13): how a
// run starts (a spec, a shared packing or a checkpoint), how its products reach a sink
// (a result folder, the store), how the wall time counts the time before an interruption,
// and its three endings: completed, failed, or cancelled with a checkpoint. No HTTP and no
// SQLite here.
#pragma once

#include <chrono>
#include <exception>
#include <filesystem>
#include <functional>
#include <vector>
#include <optional>
#include <stdexcept>
#include <string>

#include <nlohmann/json.hpp>

#include "simulation.hpp"

namespace magalign {

// Where a run may start from, tried in this order: a checkpoint, a packed bed, the spec.
struct RunStart {
  struct Checkpoint {
    std::string blob;                           // Simulation::checkpoint()
    double wall_s = 0;                          // wall time the run had when it was taken
    std::optional<std::string> packing_source;  // of the run that wrote it
  };
  std::optional<Checkpoint> checkpoint;
  // false: a checkpoint that does not fit the spec is set aside (the run starts over and
  // says why); true: it is an error (RunSetupError).
  bool checkpoint_must_fit = true;
  std::optional<std::string> packing;  // stage 2 from this bed
  std::string packing_source;          // the summary's name for it: a path, "job 12"
};

// A run could not be set up from what it was given; from says which.
class RunSetupError : public std::runtime_error {
 public:
  enum class From { spec, packing, checkpoint };
  RunSetupError(From from, const std::string& what) : std::runtime_error(what), from(from) {}
  From from;
};

enum class StartKind { fresh, from_packing, resumed };

// A run set up and ready to go.
struct OpenedRun {
  OpenedRun(Spec sp, Simulation s) : spec(std::move(sp)), sim(std::move(s)) {}
  Spec spec;
  Simulation sim;  // engine "lammps": where stage 2 starts from, and the bed's figures
  StartKind kind = StartKind::fresh;
  std::optional<std::string> packing_source;  // set: stage 1 was not run here
  double prior_wall_s = 0;                    // wall time before the checkpoint
  std::string checkpoint_problem;             // why a given checkpoint was set aside
  std::chrono::steady_clock::time_point opened_at;  // the wall time counts from here
};

// Throws RunSetupError.
OpenedRun open_run(const Spec& spec, const RunStart& start);

// A checkpoint as a sink keeps it.
struct RunCheckpoint {
  std::string blob;
  Stage stage = Stage::packing;
  long step = 0;
  double wall_s = 0;
  std::optional<std::string> packing_source;
};

// How a run ended, typed to the edge.
struct RunOutcome {
  RunResult result;
  Summary summary;
  double wall_s = 0;                          // including the time before a checkpoint
  std::optional<std::string> packing_source;
  std::optional<RunCheckpoint> checkpoint;    // cancelled: where to resume (none for engine "lammps")
  std::vector<Sample> series_packing, series_alignment;  // every sample of the run
  // A sink's hook threw: the run was stopped (cancelled, with its checkpoint), and this is
  // rethrown once the sink has ended it.
  std::exception_ptr sink_error;
};

// summary.json and the store's summary: the figures (summary_to_json), the ending
// (status, reason, stage, step) and, when stage 1 was not run here, packing_source.
nlohmann::json outcome_json(const RunOutcome& outcome, const Spec& spec);

// Where a run's products go. Hooks run on the run's thread; one that throws stops the run.
class RunSink {
 public:
  virtual ~RunSink() = default;
  // Before the first step. sim.series() holds what the run starts with (a resumed run:
  // every sample up to its checkpoint).
  virtual void begin(const OpenedRun& run) = 0;
  virtual void sample(const Sample& sample, long index) = 0;  // index in its stage's series
  virtual void progress(const Progress& progress) = 0;
  virtual void packing(const std::string& blob) = 0;  // the bed, once stage 1 ends here
  virtual void frame(const Frame& frame) = 0;
  virtual void checkpoint(const RunCheckpoint& checkpoint) = 0;
  virtual bool stop_requested() = 0;
  virtual void end(const RunOutcome& outcome) = 0;
};

// mpirun -np {ranks} lmp
std::vector<std::string> default_lammps_command();

struct RunOptions {
  double progress_every_s = 0.25;
  double checkpoint_every_s = 0;  // 0: only when cancelled
  // How many threads the run may use now, asked again as it runs (the daemon shares its cores
  // among the running jobs); unset: one per core. numerics.threads, if set, takes fewer.
  std::function<int()> threads;
  // engine "lammps": the command that runs a deck's input, "{ranks}" standing for the number
  // of MPI ranks (the threads the run may use), followed by -in FILE; and the folder the deck
  // runs in (empty: a new one in the system's temporary folder, removed at the end).
  std::vector<std::string> lammps_command = default_lammps_command();
  std::filesystem::path lammps_dir;
};

// "alignment step 1234", for notes and messages.
std::string where_in_run(Stage stage, long step);

// Runs to its end through the sink; rethrows a hook's exception after sink.end().
RunOutcome drive_run(OpenedRun& run, RunSink& sink, const RunOptions& options = {});

}  // namespace magalign
