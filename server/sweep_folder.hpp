// A sweep run into one folder (`magalign sweep`): every point through the run driver into
// its own result folder point-NNN, the points that pack their bed first, then those that
// start from one, `threads` at a time; a point whose folder already holds a finished run of
// its spec is kept, an interrupted one resumes. sweep.json and sweep.csv come from the
// points' outcomes.
#pragma once

#include <filesystem>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "sweep.hpp"

namespace magalign {

struct SweepPointResult {
  enum class State { succeeded, failed, interrupted, file_error };
  State state = State::succeeded;
  std::string how;   // kept, packed, resumed, from the packing of point N
  std::string why;   // failed: the reason; file_error: the FileError's text
  std::optional<double> alpha_final;
  double wall_s = 0;
};

struct SweepFolderResult {
  std::vector<SweepPointResult> points;  // in point order
  SweepTable table;
};

struct SweepFolderOptions {
  int threads = 1;
  std::function<bool()> stop_requested;  // polled by every running point
  // After each point, on the thread that ran it (calls are not concurrent).
  std::function<void(std::size_t index, std::size_t done, const SweepPointResult&)> on_point;
};

std::filesystem::path sweep_point_folder(const std::filesystem::path& out, std::size_t index);

// Throws FileError when out cannot be created or sweep.json / sweep.csv not written; a
// point's own file errors are in its result.
SweepFolderResult run_sweep_in_folder(const SweepRequest& sweep, const std::filesystem::path& out,
                                      const SweepFolderOptions& options);

}  // namespace magalign
