// What a run leaves on disk: the summary as JSON, the time series as CSV, and the file
// helpers that write them safely (temp name, then rename: DESIGN §11).
#pragma once

#include <filesystem>
#include <ostream>
#include <stdexcept>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "simulation.hpp"

namespace magalign {

// Summary figures with units in the key names (alpha_final, t90_s, dt_packing_s, ...),
// per-stage timings as objects, the overall particle_steps_per_s and wall_time_s.
// t90_s is null when alpha never reached 90 % of its rise.
nlohmann::json summary_to_json(const Summary& summary, const Spec& spec, double wall_s);

// {"status", "reason", "stage", "step"} of a run's end, to merge into a summary.
nlohmann::json run_result_to_json(const RunResult& result);

// bodies x steps / stepping time over both stages.
double overall_particle_steps_per_s(const Summary& summary);

// One header row ("t_s,step", then kSeriesValueColumns), then one row per sample, numbers
// as the shortest text that reads back to the same double.
void write_series_csv(std::ostream& out, const std::vector<Sample>& samples);
std::string series_csv_header();
// Appends one row, with its newline.
void append_series_csv_row(std::string& line, const Sample& sample);

// A file could not be read or written; path() names it.
class FileError : public std::runtime_error {
 public:
  FileError(const std::filesystem::path& path, const std::string& what);
  const std::filesystem::path& path() const noexcept { return path_; }

 private:
  std::filesystem::path path_;
};

// Writes to "<path>.tmp", then renames over path, so readers never see half a file.
void write_file_atomic(const std::filesystem::path& path, const std::string& content);
std::string read_file(const std::filesystem::path& path);

}  // namespace magalign
