#include "result_folder.hpp"

#include <charconv>
#include <sstream>

#include "result_files.hpp"
#include "series_columns.hpp"
#include "spec_json.hpp"

namespace magalign {

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

int slot(Stage s) { return s == Stage::packing ? 0 : 1; }

std::optional<json> read_json(const fs::path& path) {
  std::error_code ec;
  if (!fs::exists(path, ec)) return std::nullopt;
  json j = json::parse(read_file(path), nullptr, false);
  if (j.is_discarded()) throw FileError(path, "is not valid JSON");
  return j;
}

std::optional<Stage> stage_named(const std::string& name) {
  for (Stage s : {Stage::packing, Stage::alignment, Stage::done})
    if (name == stage_name(s)) return s;
  return std::nullopt;
}

void remove_file(const fs::path& path) {
  std::error_code ec;
  fs::remove(path, ec);
}

}  // namespace

fs::path ResultFolder::series_file(Stage stage) const {
  return dir_ / (stage == Stage::packing ? "packing_series.csv" : "series.csv");
}

void ResultFolder::start_fresh(const Spec& spec) const {
  std::error_code ec;
  fs::create_directories(dir_, ec);
  if (ec) throw FileError(dir_, "cannot create the output folder: " + ec.message());
  for (const fs::path& p : {checkpoint_file(), checkpoint_info_file(), summary_file(), progress_file()}) remove_file(p);
  remove_frame_files(frames_dir());
  write_file_atomic(spec_file(), spec_to_json(spec).dump(2) + "\n");
}

std::optional<json> ResultFolder::spec_json() const { return read_json(spec_file()); }
std::optional<json> ResultFolder::summary() const { return read_json(summary_file()); }

bool ResultFolder::holds_finished_run_of(const Spec& spec) const {
  const auto s = summary();
  if (!s || !s->is_object() || s->value("status", "") != status_name(RunStatus::completed)) return false;
  return spec_json() == spec_to_json(spec);
}

std::optional<RunStart::Checkpoint> ResultFolder::checkpoint() const {
  std::error_code ec;
  if (!fs::exists(checkpoint_file(), ec)) return std::nullopt;
  RunStart::Checkpoint c;
  c.blob = read_file(checkpoint_file());
  if (const auto info = read_json(checkpoint_info_file()); info && info->is_object()) {
    c.wall_s = info->value("wall_s", 0.0);
    if (auto it = info->find("packing_source"); it != info->end() && it->is_string()) c.packing_source = it->get<std::string>();
  }
  return c;
}

std::optional<std::pair<Stage, long>> ResultFolder::checkpoint_at() const {
  const auto j = read_json(checkpoint_info_file());
  const auto stage = j && j->is_object() ? stage_named(j->value("stage", "")) : std::nullopt;
  if (!stage) return std::nullopt;
  return std::pair{*stage, j->value("step", 0L)};
}

std::optional<Progress> ResultFolder::progress() const {
  const auto j = read_json(progress_file());
  if (!j) return std::nullopt;
  const auto stage = j->is_object() ? stage_named(j->value("stage", "")) : std::nullopt;
  if (!stage) throw FileError(progress_file(), "has no valid \"stage\"");
  return Progress{*stage, j->value("fraction", 0.0), j->value("alpha", 0.0), j->value("t_s", 0.0), j->value("step", 0L)};
}

std::vector<Sample> ResultFolder::series(Stage stage, std::size_t from) const {
  const fs::path path = series_file(stage);
  std::error_code ec;
  if (!fs::exists(path, ec)) return {};
  const std::string text = read_file(path);
  std::vector<Sample> out;
  std::size_t pos = text.find('\n'), row = 0;
  if (pos == std::string::npos) return out;  // the header is still being written
  if (text.compare(0, pos, series_csv_header()) != 0) throw FileError(path, "has another header than " + series_csv_header());
  for (std::size_t line = 2;; ++line, ++row) {
    const std::size_t start = pos + 1, end = text.find('\n', start);
    if (end == std::string::npos) break;  // no row, or one still being written
    pos = end;
    if (row < from) continue;
    Sample s;
    s.stage = stage;
    const char* p = text.data() + start;
    const char* const stop = text.data() + end;
    auto cell = [&](auto& value) {
      const auto r = std::from_chars(p, stop, value);
      if (r.ec != std::errc() || (r.ptr != stop && *r.ptr != ',')) throw FileError(path, "line " + std::to_string(line) + " is not a row of numbers");
      p = r.ptr == stop ? stop : r.ptr + 1;
    };
    cell(s.t_s);
    cell(s.step);
    for (const auto& c : kSeriesValueColumns) cell(s.*c.member);
    out.push_back(s);
  }
  return out;
}

void FolderSink::open_series(const Simulation* sim) {
  for (Stage s : {Stage::packing, Stage::alignment}) {
    std::ostringstream all;
    write_series_csv(all, sim ? sim->series(s) : std::vector<Sample>{});
    write_file_atomic(folder_.series_file(s), all.str());
    auto& f = series_[slot(s)];
    f.open(folder_.series_file(s), std::ios::binary | std::ios::app);
    if (!f) throw FileError(folder_.series_file(s), "cannot open for appending");
  }
}

void FolderSink::begin(const OpenedRun& run) {
  if (run.kind == StartKind::resumed) {
    remove_file(folder_.summary_file());  // of the interrupted run: this one is going on
  } else {
    folder_.start_fresh(spec_);
    if (run.kind == StartKind::from_packing) write_file_atomic(folder_.packing_file(), run.sim.packing());
  }
  // A resumed run's rows up to its checkpoint; a fresh run hands out even its first sample.
  open_series(run.kind == StartKind::resumed ? &run.sim : nullptr);
}

void FolderSink::sample(const Sample& s, long) {
  std::string line;
  append_series_csv_row(line, s);
  series_[slot(s.stage)] << line;
}

void FolderSink::progress(const Progress& p) {
  for (auto& f : series_) f.flush();
  const json j = {{"stage", stage_name(p.stage)}, {"fraction", p.fraction}, {"alpha", p.alpha}, {"t_s", p.t_s}, {"step", p.step}};
  write_file_atomic(folder_.progress_file(), j.dump() + "\n");
}

void FolderSink::packing(const std::string& blob) { write_file_atomic(folder_.packing_file(), blob); }

void FolderSink::frame(const Frame& f) { write_frame_file(folder_.frames_dir(), f); }

void FolderSink::checkpoint(const RunCheckpoint& c) {
  write_file_atomic(folder_.checkpoint_file(), c.blob);
  json info = {{"stage", stage_name(c.stage)}, {"step", c.step}, {"wall_s", c.wall_s}};
  if (c.packing_source) info["packing_source"] = *c.packing_source;
  write_file_atomic(folder_.checkpoint_info_file(), info.dump(2) + "\n");
}

void FolderSink::end(const RunOutcome& o) {
  for (auto& f : series_) f.close();
  for (Stage s : {Stage::packing, Stage::alignment}) {
    std::ostringstream all;
    write_series_csv(all, s == Stage::packing ? o.series_packing : o.series_alignment);
    write_file_atomic(folder_.series_file(s), all.str());
  }
  if (o.checkpoint) checkpoint(*o.checkpoint);
  if (o.result.status == RunStatus::completed) {  // nothing left to resume
    remove_file(folder_.checkpoint_file());
    remove_file(folder_.checkpoint_info_file());
  }
  write_file_atomic(folder_.summary_file(), outcome_json(o, spec_).dump(2) + "\n");
}

}  // namespace magalign
