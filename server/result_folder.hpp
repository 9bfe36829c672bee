// The result folder of one run (docs/spec.md, "The result folder"): the one place that
// names its files, sets it up for a fresh run, writes a run into it (FolderSink) and reads
// it back, finished or still growing (ResultFolder's readers). The command line writes
// it; an executor that runs jobs elsewhere reads it back.
#pragma once

#include <filesystem>
#include <fstream>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "frame_file.hpp"
#include "run_driver.hpp"

namespace magalign {

class ResultFolder {
 public:
  explicit ResultFolder(std::filesystem::path dir) : dir_(std::move(dir)) {}
  const std::filesystem::path& dir() const { return dir_; }

  std::filesystem::path spec_file() const { return dir_ / "spec.json"; }
  // Written last, when the run has ended (completed, failed or cancelled).
  std::filesystem::path summary_file() const { return dir_ / "summary.json"; }
  std::filesystem::path series_file(Stage stage) const;  // series.csv; packing_series.csv for stage 1
  std::filesystem::path packing_file() const { return dir_ / "packing.bin"; }
  // While a run can be resumed: its state, and checkpoint.json (stage, step, wall_s,
  // packing_source) beside it.
  std::filesystem::path checkpoint_file() const { return dir_ / "checkpoint.bin"; }
  std::filesystem::path checkpoint_info_file() const { return dir_ / "checkpoint.json"; }
  std::filesystem::path progress_file() const { return dir_ / "progress.json"; }
  std::filesystem::path frames_dir() const { return dir_ / "frames"; }

  // Creates the folder, removes what an earlier run left that would contradict a new one
  // (checkpoint, summary, progress, frames) and writes the spec. Throws FileError.
  void start_fresh(const Spec& spec) const;

  // Readers; a file that is missing reads as nothing. Throw FileError for one that cannot
  // be read or parsed.
  std::optional<nlohmann::json> spec_json() const;
  std::optional<nlohmann::json> summary() const;
  // spec.json is this spec and the summary says the run completed.
  bool holds_finished_run_of(const Spec& spec) const;
  std::optional<RunStart::Checkpoint> checkpoint() const;
  // The stage and step of the checkpoint, from checkpoint.json.
  std::optional<std::pair<Stage, long>> checkpoint_at() const;
  std::optional<Progress> progress() const;
  // The rows of a stage's series from row `from` on; a last line still being written is
  // left out.
  std::vector<Sample> series(Stage stage, std::size_t from = 0) const;
  std::vector<FrameInfo> frames() const { return list_frame_files(frames_dir()); }

 private:
  std::filesystem::path dir_;
};

// Writes a run into its folder as it goes: the series grow row by row, progress.json is
// replaced at every report, frames, the packing and checkpoints land as they come, and at
// the end the series are written whole and summary.json last. Throws FileError from any
// hook (the driver then stops the run and ends it with a checkpoint).
class FolderSink : public RunSink {
 public:
  FolderSink(ResultFolder folder, Spec spec) : folder_(std::move(folder)), spec_(std::move(spec)) {}
  const ResultFolder& folder() const { return folder_; }

  void begin(const OpenedRun& run) override;
  void sample(const Sample& sample, long index) override;
  void progress(const Progress& progress) override;
  void packing(const std::string& blob) override;
  void frame(const Frame& frame) override;
  void checkpoint(const RunCheckpoint& checkpoint) override;
  bool stop_requested() override { return false; }
  void end(const RunOutcome& outcome) override;

 private:
  void open_series(const Simulation* sim);
  ResultFolder folder_;
  Spec spec_;
  std::ofstream series_[2];  // packing, alignment
};

}  // namespace magalign
