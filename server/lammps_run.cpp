#include "lammps_run.hpp"

#include <unistd.h>

#include <charconv>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <map>
#include <sstream>
#include <thread>

#include "command.hpp"
#include "lammps_deck.hpp"
#include "model.hpp"
#include "observables.hpp"
#include "result_files.hpp"
#include "step_count.hpp"
#include "thread_team.hpp"

namespace magalign {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

namespace {

double seconds_since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

// The folder a deck runs in; a temporary one goes when the run ends.
struct DeckDir {
  fs::path path;
  bool temporary = false;
  explicit DeckDir(const fs::path& given) {
    if (!given.empty()) {
      fs::create_directories(given);
      path = fs::absolute(given);  // the program's log is opened after it has moved there
      return;
    }
    std::string name = (fs::temp_directory_path() / "magalign-lammps-XXXXXX").string();
    if (!::mkdtemp(name.data()))
      throw std::runtime_error("cannot make a folder for LAMMPS in " + fs::temp_directory_path().string() + ": " +
                               std::strerror(errno));
    path = name, temporary = true;
  }
  DeckDir(const DeckDir&) = delete;
  ~DeckDir() {
    std::error_code ec;
    if (temporary) fs::remove_all(path, ec);
  }
};

void write_files(const fs::path& dir, const DeckFiles& files) {
  for (const auto& [name, text] : files) write_file_atomic(dir / name, text);
}

// The rows a program has appended to a CSV file since the last call: whole lines only,
// the title line skipped, each a row of numbers.
class RowReader {
 public:
  explicit RowReader(fs::path path) : path_(std::move(path)) {}
  std::vector<std::vector<double>> read() {
    std::vector<std::vector<double>> rows;
    std::ifstream in(path_, std::ios::binary);
    if (!in) return rows;
    in.seekg(static_cast<std::streamoff>(offset_));
    std::string chunk((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    offset_ += chunk.size();
    partial_ += chunk;
    std::size_t start = 0;
    for (std::size_t end; (end = partial_.find('\n', start)) != std::string::npos; start = end + 1) {
      const std::string line = partial_.substr(start, end - start);
      ++line_;
      if (line_ == 1 || line.empty()) continue;  // the title
      std::vector<double> row;
      const char *p = line.data(), *stop = line.data() + line.size();
      while (p < stop) {
        double v = 0;
        const auto r = std::from_chars(p, stop, v);
        if (r.ec != std::errc() || (r.ptr != stop && *r.ptr != ','))
          throw std::runtime_error(path_.filename().string() + " line " + std::to_string(line_) +
                                   " is not a row of numbers: " + line);
        row.push_back(v);
        p = r.ptr == stop ? stop : r.ptr + 1;
      }
      rows.push_back(std::move(row));
    }
    partial_.erase(0, start);
    return rows;
  }

 private:
  fs::path path_;
  std::uintmax_t offset_ = 0;
  std::string partial_;
  long line_ = 0;
};

// One snapshot of a LAMMPS dump (dump custom / write_dump), columns by name.
struct DumpBlock {
  long step = 0;
  std::map<std::string, std::vector<double>> column;  // per atom, in the file's order (sorted by id)
};

// Every snapshot of a dump file, in order. Throws std::runtime_error naming the line.
void read_dump(const fs::path& path, const std::function<void(const DumpBlock&)>& each) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error("LAMMPS wrote no " + path.filename().string());
  std::string line;
  long lineno = 0;
  auto next = [&](const char* what) {
    if (!std::getline(in, line)) throw std::runtime_error(path.filename().string() + " ends before " + what);
    ++lineno;
    return line;
  };
  auto bad = [&](const std::string& why) {
    return std::runtime_error(path.filename().string() + " line " + std::to_string(lineno) + ": " + why);
  };
  while (std::getline(in, line)) {
    ++lineno;
    if (line.rfind("ITEM: TIMESTEP", 0) != 0) throw bad("expected ITEM: TIMESTEP");
    DumpBlock b;
    b.step = std::stol(next("the timestep"));
    if (next("the atom count").rfind("ITEM: NUMBER OF ATOMS", 0) != 0) throw bad("expected ITEM: NUMBER OF ATOMS");
    const long n = std::stol(next("the atom count"));
    if (next("the box").rfind("ITEM: BOX BOUNDS", 0) != 0) throw bad("expected ITEM: BOX BOUNDS");
    for (int k = 0; k < 3; ++k) next("the box");
    if (next("the atoms").rfind("ITEM: ATOMS", 0) != 0) throw bad("expected ITEM: ATOMS");
    std::vector<std::string> names;
    std::istringstream head(line.substr(11));
    for (std::string w; head >> w;) names.push_back(w);
    std::vector<std::vector<double>*> cols;
    for (const auto& nm : names) cols.push_back(&b.column[nm]), cols.back()->reserve(n);
    for (long i = 0; i < n; ++i) {
      std::istringstream row(next("the last atom"));
      for (auto* c : cols) {
        double v;
        if (!(row >> v)) throw bad("expected " + std::to_string(names.size()) + " numbers");
        c->push_back(v);
      }
    }
    each(b);
  }
}

const std::vector<double>& col(const DumpBlock& b, const std::string& name) {
  auto it = b.column.find(name);
  if (it == b.column.end()) throw std::runtime_error("the dump has no column " + name);
  return it->second;
}

// The bed of a dump snapshot as a frame: centres, the moments' directions, alpha.
Frame frame_of(const Model& m, const DumpBlock& b) {
  const auto &x = col(b, "x"), &y = col(b, "y"), &z = col(b, "z");
  const auto &mx = col(b, "mux"), &my = col(b, "muy"), &mz = col(b, "muz");
  if (static_cast<int>(x.size()) != m.n_spheres)
    throw std::runtime_error("the dump has " + std::to_string(x.size()) + " atoms, the spec " +
                             std::to_string(m.n_spheres));
  Frame f;
  f.stage = Stage::alignment;
  f.step = b.step;
  f.t_s = b.step * m.dt_alignment;
  f.side_m = m.side;
  f.lid_m = m.final_height;
  const Vec3 bhat = field_axis(m);
  f.field_dir = {bhat.x(), bhat.y(), bhat.z()};
  double along = 0, total = 0;
  for (int i = 0; i < m.n_spheres; ++i) {
    const Vec3 mu(mx[i], my[i], mz[i]);
    const double n = mu.norm();
    const Vec3 d = n > 0 ? Vec3(mu / n) : bhat;
    along += mu.dot(bhat), total += n;
    f.centre_m.push_back({x[i], y[i], z[i]});
    f.moment_dir.push_back({d.x(), d.y(), d.z()});
    f.radius_m.push_back(m.sphere_radius[i]);
    f.body.push_back(i);
  }
  f.alpha = total > 0 ? along / total : 0;
  return f;
}

// The first line of a LAMMPS log that says ERROR, else the first line of text that the
// launcher printed (mpirun frames its messages in lines of dashes).
std::string lammps_error(const fs::path& log, const fs::path& out) {
  std::string first;
  for (const fs::path& p : {log, out}) {
    std::ifstream in(p);
    for (std::string line; std::getline(in, line);) {
      if (line.find("ERROR") != std::string::npos) return line;
      if (first.empty() && line.find_first_not_of("-=* \t\r") != std::string::npos && p == out) first = line;
    }
  }
  return first.empty() ? "(it printed nothing)" : first;
}

enum class DeckEnd { completed, stopped, failed };

}  // namespace

RunOutcome drive_lammps_run(OpenedRun& run, RunSink& sink, const RunOptions& options) {
  const Spec& spec = run.spec;
  const Model m = build_model(spec);
  auto wall_s = [&] { return run.prior_wall_s + seconds_since(run.opened_at); };
  std::exception_ptr sink_error;
  auto guarded = [&](auto&& call) {
    if (sink_error) return;
    try {
      call();
    } catch (...) {
      sink_error = std::current_exception();
    }
  };
  RunOutcome o;
  o.packing_source = run.packing_source;
  bool ended = false;
  auto end = [&](RunStatus status, const std::string& reason, Stage stage, long step) {
    ended = true;
    o.result = {status, reason, stage, step};
    o.wall_s = wall_s();
    o.sink_error = sink_error;
    sink.end(o);
    if (sink_error) std::rethrow_exception(sink_error);
    return o;
  };
  sink.begin(run);
  if (run.kind == StartKind::resumed)
    return end(RunStatus::failed, "engine \"lammps\" cannot continue a checkpoint of this engine", run.sim.stage(), 0);

  // In a Slurm allocation, its tasks (the Slurm executor asks for resources.cpus of them);
  // elsewhere the cores this run may use.
  const char* tasks = std::getenv("SLURM_NTASKS");
  int ranks = tasks && std::atoi(tasks) > 0 ? std::atoi(tasks) : options.threads ? options.threads() : machine_threads();
  if (spec.numerics.threads > 0) ranks = std::min(ranks, spec.numerics.threads);
  ranks = std::max(1, ranks);
  std::vector<std::string> env;
  if (::geteuid() == 0) env = {"OMPI_ALLOW_RUN_AS_ROOT=1", "OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1"};  // Open MPI

  // The weights of the two stages in the progress fraction, in steps, as this engine's.
  const bool packs = run.kind == StartKind::fresh;
  const double steps1 = packs ? m.packing_time_estimate / m.dt_packing : 0;
  const double steps2 = steps_in(m.duration, m.dt_alignment);
  auto fraction = [&](Stage stage, double done) {
    const double w = stage == Stage::packing ? steps1 * std::min(done / m.packing_time_estimate, 1.0)
                                             : steps1 + std::min(done, steps2);
    return std::clamp(w / (steps1 + steps2), 0.0, 1.0);
  };
  auto last_progress = Clock::now();
  auto report = [&](const Sample& s, bool now) {
    if (!now && seconds_since(last_progress) < options.progress_every_s) return;
    last_progress = Clock::now();
    const double done = s.stage == Stage::packing ? s.t_s : double(s.step);
    guarded([&] { sink.progress({s.stage, fraction(s.stage, done), s.alpha, s.t_s, s.step}); });
  };

  // Runs one input of the deck until it ends, each new row of its series to on_row.
  auto run_input = [&](const DeckDir& dir, const std::string& input, const std::vector<std::string>& vars,
                       RowReader& rows, const std::function<void(const std::vector<double>&)>& on_row,
                       std::string* why) {
    std::vector<std::string> argv;
    for (const auto& a : options.lammps_command) argv.push_back(a == "{ranks}" ? std::to_string(ranks) : a);
    const std::string stem = input.substr(input.find('.') + 1);
    for (const std::string& a : {std::string("-in"), input, std::string("-log"), "log." + stem, std::string("-screen"),
                                 std::string("none")})
      argv.push_back(a);
    for (const auto& v : vars) argv.push_back(v);
    ChildProcess lmp(argv, dir.path.string(), (dir.path / ("out." + stem)).string(), env);
    int rc;
    for (;;) {
      rc = lmp.poll();
      for (const auto& r : rows.read()) on_row(r);
      if (rc != -2) break;
      bool stop = sink_error != nullptr;
      guarded([&] { stop = stop || sink.stop_requested(); });
      if (stop) {
        lmp.stop();
        return DeckEnd::stopped;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
    if (rc == 0) return DeckEnd::completed;
    *why = "LAMMPS (" + input + ") " + (rc < 0 ? std::string("was killed") : "exited with code " + std::to_string(rc)) +
           ": " + lammps_error(dir.path / ("log." + stem), dir.path / ("out." + stem));
    return DeckEnd::failed;
  };

  try {
    const DeckDir dir(options.lammps_dir);
    std::optional<Simulation> packed;
    const Simulation* bed = &run.sim;
    const double sphere_volume = m.n_spheres ? M_PI / 6 * m.diameter * m.diameter * m.diameter : 0;
    Summary stage1;
    std::string why;

    if (packs) {
      write_files(dir.path, lammps_stage1_files(spec));
      RowReader rows(dir.path / "packing.csv");
      Sample last;
      const auto t0 = Clock::now();
      const DeckEnd e = run_input(dir, "in.stage1", {}, rows, [&](const std::vector<double>& r) {
        if (r.size() < 6) throw std::runtime_error("packing.csv: a row of " + std::to_string(r.size()) + " numbers");
        Sample s;
        s.stage = Stage::packing;
        s.t_s = r[0], s.step = std::lround(r[1]), s.lid_height_d = r[2], s.bed_height_d = r[3];
        s.rms_speed_m_s = r[4], s.coordination = r[5];
        s.packing_fraction = s.bed_height_d > 0 ? m.n_spheres * sphere_volume /
                                                      (m.side * m.side * s.bed_height_d * m.diameter)
                                                : 0;
        o.series_packing.push_back(s);
        guarded([&] { sink.sample(s, static_cast<long>(o.series_packing.size()) - 1); });
        report(s, false);
        last = s;
      }, &why);
      stage1.time_packing.total_s = seconds_since(t0);
      stage1.time_packing.steps = last.step;
      if (e == DeckEnd::stopped) return end(RunStatus::cancelled, "cancelled", Stage::packing, last.step);
      if (e == DeckEnd::failed) return end(RunStatus::failed, why, Stage::packing, last.step);
      const std::string data = read_file(dir.path / "packed.data");
      const std::string blob = packing_from_atoms(spec, read_lammps_data(data), false, nullptr);
      guarded([&] { sink.packing(blob); });
      packed.emplace(Simulation::from_packing(spec, blob));
      bed = &*packed;
      // write_data's title holds the step it ended on; fix halt says when the bed settled.
      const auto at = data.find("timestep = ");
      stage1.steps_packing = at == std::string::npos ? last.step : std::atol(data.c_str() + at + 11);
      stage1.dt_packing_s = stage1.dt_packing_min_s = last.step > 0 ? last.t_s / last.step : 0;
      stage1.packing_time_s = stage1.steps_packing * stage1.dt_packing_s;
      stage1.rms_speed_packed_m_s = last.rms_speed_m_s;
      stage1.settled = read_file(dir.path / "log.stage1").find("Fix halt condition") != std::string::npos;
      stage1.time_packing.steps = stage1.steps_packing;
    }

    // Stage 2 from the bed with this engine's moments (at rest, the field on).
    const std::vector<LammpsAtom> atoms = lammps_atoms(spec, *bed);
    write_files(dir.path, lammps_stage2_files(spec, &atoms, 0));
    const long steps = clamped_steps(steps2);
    const long every = spec.output.snapshot_every_us
                           ? clamped_steps(steps_in(std::min(*spec.output.snapshot_every_us * 1e-6, m.duration),
                                                    m.dt_alignment))
                           : std::max(1L, steps / std::max(1, spec.output.snapshot_count));
    RowReader rows(dir.path / "alpha.csv");
    Sample last;
    const auto t0 = Clock::now();
    const DeckEnd e = run_input(dir, "in.stage2", {"-var", "dump_every", std::to_string(every)}, rows,
                                [&](const std::vector<double>& r) {
      if (r.size() < 9) throw std::runtime_error("alpha.csv: a row of " + std::to_string(r.size()) + " numbers");
      Sample s;
      s.stage = Stage::alignment;
      s.t_s = r[0], s.step = std::lround(r[1]), s.alpha = r[2], s.ke_trans_J = r[3], s.ke_rot_J = r[4];
      s.e_zeeman_J = r[5], s.e_dipolar_J = r[6], s.p2 = r[7], s.coordination = r[8];
      s.alpha_moment = s.magnetization = s.alpha;  // rigid moments (the deck refuses the others)
      s.lid_height_d = m.final_height / m.diameter;
      o.series_alignment.push_back(s);
      guarded([&] { sink.sample(s, static_cast<long>(o.series_alignment.size()) - 1); });
      report(s, false);
      last = s;
    }, &why);
    if (e == DeckEnd::stopped) return end(RunStatus::cancelled, "cancelled", Stage::alignment, last.step);
    if (e == DeckEnd::failed) return end(RunStatus::failed, why, Stage::alignment, last.step);

    // Frames every `every` steps; the final state for the histogram.
    read_dump(dir.path / "dump.bed", [&](const DumpBlock& b) {
      const Frame f = frame_of(m, b);
      guarded([&] { sink.frame(f); });
    });
    Summary& s = o.summary;
    s = bed->summary();  // n_bodies, the bed's figures, stage 2's step and contact figures
    if (packs) {
      s.steps_packing = stage1.steps_packing, s.packing_time_s = stage1.packing_time_s;
      s.dt_packing_s = stage1.dt_packing_s, s.dt_packing_min_s = stage1.dt_packing_min_s;
      s.settled = stage1.settled, s.rms_speed_packed_m_s = stage1.rms_speed_packed_m_s;
    }
    if (packs) s.time_packing = stage1.time_packing;
    s.time_alignment = StageTimes{};  // LAMMPS's wall time and steps, not this engine's phases
    s.time_alignment.total_s = seconds_since(t0);
    s.time_alignment.steps = last.step;
    s.steps_alignment = last.step;
    s.alignment_time_s = last.t_s;
    s.plateaued = false;
    s.alpha_final = last.alpha;
    s.p2_final = last.p2;
    alignment_series_figures(o.series_alignment, s);
    s.alpha_moment_final = s.magnetization_final = last.alpha;
    s.remanence_T = predicted_remanence(spec.particles, s);
    s.coordination_final = last.coordination;
    s.sliding_fraction_final = 0;  // not in LAMMPS's output
    s.cos_histogram.assign(std::max(1, spec.output.histogram_bins), 0.0);
    read_dump(dir.path / "final.bed", [&](const DumpBlock& b) {
      const Frame f = frame_of(m, b);
      for (const auto& d : f.moment_dir)
        add_to_cos_histogram(s.cos_histogram, d[0] * f.field_dir[0] + d[1] * f.field_dir[1] + d[2] * f.field_dir[2]);
    });
    return end(RunStatus::completed, "", Stage::done, last.step);
  } catch (const std::exception& ex) {
    if (ended) throw;
    const Stage at = o.series_alignment.empty() && run.kind == StartKind::fresh ? Stage::packing : Stage::alignment;
    const auto& series = at == Stage::packing ? o.series_packing : o.series_alignment;
    return end(RunStatus::failed, std::string("engine \"lammps\": ") + ex.what(), at,
               series.empty() ? 0 : series.back().step);
  }
}

}  // namespace magalign
