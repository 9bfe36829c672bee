#include "sweep_folder.hpp"

#include <atomic>
#include <chrono>
#include <cstdio>
#include <mutex>
#include <sstream>
#include <thread>

#include "result_files.hpp"
#include "result_folder.hpp"
#include "run_driver.hpp"
#include "spec_json.hpp"
#include "thread_team.hpp"

namespace magalign {

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

// A point's folder, stopped when the sweep is.
class PointSink : public FolderSink {
 public:
  PointSink(ResultFolder folder, Spec spec, const std::function<bool()>& stop)
      : FolderSink(std::move(folder), std::move(spec)), stop_(stop) {}
  bool stop_requested() override { return stop_ && stop_(); }

 private:
  const std::function<bool()>& stop_;
};

// jobs: how many points run at once; they share the machine's cores.
SweepPointResult run_point(const SweepRequest& sweep, const fs::path& out, std::size_t i,
                           const std::function<bool()>& stop, int jobs) {
  using State = SweepPointResult::State;
  const SweepPoint& p = sweep.points[i];
  const ResultFolder folder(sweep_point_folder(out, i));
  const auto t0 = std::chrono::steady_clock::now();
  SweepPointResult r;
  try {
    if (folder.holds_finished_run_of(p.spec)) {
      r.how = "kept";
      r.alpha_final = folder.summary()->value("alpha_final", 0.0);
    } else {
      // The point's own checkpoint if it is of this spec, else the shared bed if there is
      // one (a point whose packing source failed packs its own).
      RunStart start;
      if (folder.spec_json() == spec_to_json(p.spec)) start.checkpoint = folder.checkpoint();
      std::error_code ec;
      if (!start.checkpoint && p.packing_from) {
        const ResultFolder source(sweep_point_folder(out, *p.packing_from));
        if (fs::exists(source.packing_file(), ec)) {
          start.packing = read_file(source.packing_file());
          start.packing_source = fs::absolute(source.packing_file()).lexically_normal().string();
        }
      }
      OpenedRun run = open_run(p.spec, start);
      r.how = run.kind == StartKind::resumed        ? "resumed"
              : run.kind == StartKind::from_packing ? "from the packing of point " + std::to_string(*p.packing_from)
                                                    : "packed";
      PointSink sink(folder, p.spec, stop);
      RunOptions options;
      options.threads = [jobs] { return std::max(1, machine_threads() / jobs); };
      const RunOutcome o = drive_run(run, sink, options);
      r.state = o.result.status == RunStatus::completed ? State::succeeded
                : o.result.status == RunStatus::failed  ? State::failed
                                                        : State::interrupted;
      r.why = o.result.reason;
      if (r.state == State::succeeded) r.alpha_final = o.summary.alpha_final;
    }
  } catch (const FileError& e) {
    r.state = State::file_error;
    r.why = e.what();
  } catch (const RunSetupError& e) {
    r.state = State::failed;
    r.why = std::string("cannot set up the run: ") + e.what();
  }
  r.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return r;
}

const char* state_name(const SweepPointResult& r) {
  if (r.alpha_final) return "succeeded";
  return r.state == SweepPointResult::State::failed ? "failed" : "queued";
}

}  // namespace

fs::path sweep_point_folder(const fs::path& out, std::size_t index) {
  char name[32];
  std::snprintf(name, sizeof name, "point-%03zu", index);
  return out / name;
}

SweepFolderResult run_sweep_in_folder(const SweepRequest& sweep, const fs::path& out,
                                      const SweepFolderOptions& options) {
  std::error_code ec;
  fs::create_directories(out, ec);
  if (ec) throw FileError(out, "cannot create the output folder: " + ec.message());
  const std::size_t n = sweep.points.size();
  SweepFolderResult result;
  result.points.assign(n, {SweepPointResult::State::interrupted, "not started", "", std::nullopt, 0});
  std::atomic<std::size_t> done{0};
  std::mutex report;
  auto stopped = [&] { return options.stop_requested && options.stop_requested(); };
  for (const bool followers : {false, true}) {
    std::vector<std::size_t> todo;
    for (std::size_t i = 0; i < n; ++i)
      if (sweep.points[i].packing_from.has_value() == followers) todo.push_back(i);
    std::atomic<std::size_t> next{0};
    std::vector<std::jthread> pool;
    for (int t = 0; t < std::min<int>(options.threads, static_cast<int>(todo.size())); ++t)
      pool.emplace_back([&] {
        for (std::size_t k; (k = next++) < todo.size() && !stopped();) {
          const std::size_t i = todo[k];
          result.points[i] = run_point(sweep, out, i, options.stop_requested, options.threads);
          const std::size_t count = ++done;
          std::lock_guard lock(report);
          if (options.on_point) options.on_point(i, count, result.points[i]);
        }
      });
  }

  json points = json::array();
  std::vector<SweepRun> runs;
  for (std::size_t i = 0; i < n; ++i) {
    const SweepPointResult& r = result.points[i];
    const SweepPoint& p = sweep.points[i];
    runs.push_back({p.values, static_cast<std::int64_t>(i), state_name(r), r.alpha_final});
    points.push_back({{"index", i},
                      {"folder", sweep_point_folder(out, i).filename().string()},
                      {"values", p.values},
                      {"packing_from", p.packing_from ? json(*p.packing_from) : json()},
                      {"state", state_name(r)},
                      {"alpha_final", r.alpha_final ? json(*r.alpha_final) : json()}});
  }
  result.table = sweep_table(sweep.axes, runs);
  json doc = sweep.definition;
  doc["packings"] = sweep.packings;
  doc["points"] = points;
  doc["table"] = result.table.to_json();
  write_file_atomic(out / "sweep.json", doc.dump(2) + "\n");
  std::ostringstream csv;
  result.table.write_csv(csv);
  write_file_atomic(out / "sweep.csv", csv.str());
  return result;
}

}  // namespace magalign
