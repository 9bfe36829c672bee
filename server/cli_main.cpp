// magalign: run, resume and check jobs from the command line. All parsing and checking
// goes through spec_json; this file only handles arguments, files, progress and signals.
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <limits>
#include <map>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include "csv_table.hpp"
#include "frame_export.hpp"
#include "frame_file.hpp"
#include "lammps_deck.hpp"
#include "parse_number.hpp"
#include "plot.hpp"
#include "pole_figure.hpp"
#include "presets.hpp"
#include "renderer.hpp"
#include "result_files.hpp"
#include "result_folder.hpp"
#include "run_driver.hpp"
#include "scene.hpp"
#include "simulation.hpp"
#include "spec_json.hpp"
#include "sweep.hpp"
#include "sweep_folder.hpp"

#ifndef MAGALIGN_VERSION
#define MAGALIGN_VERSION "unknown"
#endif

namespace fs = std::filesystem;
using nlohmann::json;

namespace magalign {
namespace {

constexpr int kExitDone = 0;
constexpr int kExitFailed = 1;
constexpr int kExitUsage = 2;
constexpr int kExitFile = 3;
constexpr int kExitInterrupted = 130;

const char* const kUsage = R"(magalign - DEM simulation of the magnetic alignment of Nd-Fe-B powders

Usage:
  magalign run [SPEC.json] [--preset NAME] [--set key.path=value]... [--packing FILE
               [--packing-source NAME]] --out DIR [--quiet] [--checkpoint-every SECONDS]
      Pack a bed (stage 1), switch the field on and follow the alignment (stage 2).
      The spec comes from SPEC.json or from a preset (one of the two), then each --set
      overrides one key, e.g. --set alignment.field_T=0.5 --set material.friction=0.2.
      --packing FILE starts stage 2 from a packing.bin of an earlier run (same particles,
      container and filling density) instead of packing anew; summary.json names it by
      its path, or by NAME ("job 12", as magalignd does).
      Writes into DIR: spec.json (the full resolved spec), summary.json, series.csv
      (stage 2; t_s = 0 when the field switches on), packing_series.csv (stage 1),
      packing.bin (the packed bed, reusable with --packing) and frames/frame-STEP.bin
      (the bed at the start of stage 2, every output.snapshot_every_us and at the end,
      for 'magalign render').
      Ctrl-C stops the run and writes DIR/checkpoint.bin; --checkpoint-every also writes
      it every SECONDS of wall time while running.
      A spec with "engine": "lammps" runs on LAMMPS instead (docs/lammps.md): the deck,
      its logs and outputs go to DIR/lammps, run by --lammps-command CMD (default
      'mpirun -np {ranks} lmp', {ranks} the cores this run may use); no checkpoint.
  magalign resume DIR [--quiet] [--checkpoint-every SECONDS]
      Continue an interrupted run from DIR/spec.json and DIR/checkpoint.bin.
  magalign render DIR [--frame N | --t T_US] [--view iso|front|top] [--slab THICKNESS_D]
                  [--arrows] [--width W] [--height H] [--pole-figure] --out FILE.png
  magalign render --packing FILE [--view ...] [--slab ...] [--arrows] [--width W]
                  [--height H] --out FILE.png
      Draw a frame of a result folder (default: the last; --frame N: the N-th, 0 the
      first; --t: the one nearest T_US microseconds of stage 2) or the bed of a packing
      file, as a PNG: spheres coloured by cos(phi) between moment and field (viridis,
      -1 dark purple to +1 yellow) with a colour bar, the container and the field.
      --view: iso (default), front (the field in the image plane) or top (down the z
      axis). --slab: only the spheres whose centres lie in a slice THICKNESS_D particle
      diameters thick through the container's centre, square to the view. --arrows: an
      arrow along each moment. Sizes 64 to 4096 pixels a side, default 1024; give one
      of --width and --height for a square picture.
      --pole-figure: instead, the pole figure of the frame's easy axes (equal area about
      the field, density in multiples of a random distribution, alpha and P2) beside the
      density against the polar angle; --height H (320 to 2048, default 600), width 2 H.
  magalign sweep SWEEP.json --out DIR [--jobs N] [--quiet]
      Run a parameter sweep: SWEEP.json is {"name", "base": a spec or {"preset", "set"},
      "axes": [{"path": "alignment.field_T", "values": [0.1, 0.5]}, ...]}, as POST
      /api/v1/sweeps takes it (docs/api.md). Every point of the product of the axes runs
      into DIR/point-NNN (as 'magalign run' writes), N at a time (default 1); points that
      differ only in stage 2 start from the packing.bin of the first such point. Writes
      DIR/sweep.json (the sweep, every point's result and the table) and DIR/sweep.csv
      (alpha_final per point of the non-seed axes: mean and standard deviation over
      seeds), and prints the table. Run the same command again after an interruption:
      finished points are kept, interrupted ones resume.
  magalign plot FILE.csv... --out FIGURE.png --y COLUMN [--x COLUMN] [--err COLUMN]
               [--group COLUMN] [--where COLUMN=VALUE]... [--x-scale F] [--logx]
               [--ymin Y] [--ymax Y] [--title T] [--xlabel T] [--ylabel T]
               [--width W] [--height H]
      Draw curves from CSV files with a header row (series.csv of a run, sweep.csv of a
      sweep, the API's ?format=csv answers) as a PNG line plot. Each FILE gives a curve
      of COLUMN --y against --x (default t_s), labelled by its folder's name, or by
      LABEL when given as LABEL=FILE. --group splits a file into one curve per value of
      a column (e.g. particles.shape); --where keeps only rows whose COLUMN is VALUE;
      --err draws error bars of that half-length (e.g. alpha_final_std); --x-scale
      multiplies x (1e6 for microseconds); --logx a logarithmic x axis. Default size
      1200 x 800.
  magalign validate [SPEC.json] [--preset NAME] [--set key.path=value]...
      Check a spec and print figures that follow from it, or every problem found.
  magalign export lammps (SPEC.json | --preset NAME | RUN_DIR) [--set key.path=value]... --out DIR
      Write a LAMMPS deck of the same model (units si; docs/lammps.md): in.stage1 (the lid
      packing from start.data, magalign's placement from the seed), in.stage2 (the field,
      alpha(t) into alpha.csv) and, from a RUN_DIR with a packing or a checkpoint in stage 2,
      bed.data: that bed with its moments, where in.stage2 then starts.
  magalign export frames RUN_DIR --format extxyz|lammps-dump|vtp --out DIR
      Write every frame of a run for other programs (docs/rendering.md): extended XYZ
      (OVITO, ASE), LAMMPS dump custom (OVITO, read_dump) or VTK PolyData .vtp with
      DIR/frames.pvd, the time series ParaView opens. Lengths in metres; columns radius,
      moment direction, cos(phi) and body. One file per frame, named as the frame file.
  magalign import lammps DATA_FILE [--spec SPEC.json] [--keep-moments] --out PACKING
      Turn a LAMMPS data file (atom_style hybrid sphere dipole) into a packing file for
      'magalign run --packing'; the spec (default: the defaults) must have the same
      spheres and container. --keep-moments keeps the moments' axes (run with
      --set alignment.easy_axes=packing), otherwise stage 2 draws them from the seed.
  magalign presets [NAME]
      List the built-in presets, or print one as a full spec (a start for your own).
  magalign help | --help | --version

Spec keys, units, defaults and ranges: docs/spec.md.

Exit codes:
  0    done
  1    the run failed (numerical blow-up: the reason and step are printed and stored
       in DIR/summary.json), or a picture could not be drawn
  2    bad usage or an invalid spec
  3    a file could not be read or written
  130  interrupted (Ctrl-C or SIGTERM); continue with 'magalign resume DIR'
)";

// Bad command-line use; the message says what to do instead.
struct UsageError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

std::atomic<bool> g_stop_requested{false};
static_assert(std::atomic<bool>::is_always_lock_free);

extern "C" void on_stop_signal(int) { g_stop_requested.store(true); }

// The first SIGINT/SIGTERM asks the run to stop cleanly; SA_RESETHAND makes a second one
// end the process at once, for when the user really means it.
void install_stop_handlers() {
  struct sigaction sa {};
  sa.sa_handler = on_stop_signal;
  sigemptyset(&sa.sa_mask);
  sa.sa_flags = SA_RESETHAND;
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);
}

struct Args {
  std::vector<std::string> positional;
  std::optional<std::string> preset, packing, packing_source, out;
  std::vector<std::string> sets;
  bool quiet = false;
  double checkpoint_every_s = 0;
  // render: checked by cmd_render
  std::optional<std::string> frame, t_us, view, slab, width, height;
  std::optional<std::string> jobs;  // sweep
  std::optional<std::string> lammps_command;  // run, resume: engine "lammps"
  // plot: checked by cmd_plot
  std::optional<std::string> x, y, err, group, x_scale, title, x_label, y_label, y_min, y_max;
  std::vector<std::string> where;
  bool arrows = false, log_x = false, pole_figure = false;
  std::optional<std::string> format;  // export frames
  std::optional<std::string> spec_file;  // import
  bool keep_moments = false;
};

// Accepts "--opt value" and "--opt=value". allowed: the options this command takes.
Args parse_args(const std::vector<std::string>& argv, const std::string& command,
                const std::vector<std::string>& allowed) {
  Args a;
  auto is_allowed = [&](const std::string& o) { return std::find(allowed.begin(), allowed.end(), o) != allowed.end(); };
  for (std::size_t i = 0; i < argv.size(); ++i) {
    std::string arg = argv[i];
    if (arg.size() < 2 || arg.rfind("--", 0) != 0) {
      if (arg.size() > 1 && arg[0] == '-')
        throw UsageError("unknown option " + arg + " for 'magalign " + command + "'; see 'magalign help'");
      a.positional.push_back(arg);
      continue;
    }
    std::string name = arg, value;
    bool has_value = false;
    if (auto eq = arg.find('='); eq != std::string::npos) {
      name = arg.substr(0, eq);
      value = arg.substr(eq + 1);
      has_value = true;
    }
    if (!is_allowed(name))
      throw UsageError("unknown option " + name + " for 'magalign " + command + "'; see 'magalign help'");
    if (name == "--quiet" || name == "--arrows" || name == "--logx" || name == "--keep-moments" ||
        name == "--pole-figure") {
      if (has_value) throw UsageError(name + " takes no value");
      (name == "--quiet"         ? a.quiet
       : name == "--arrows"      ? a.arrows
       : name == "--logx"        ? a.log_x
       : name == "--pole-figure" ? a.pole_figure
                                 : a.keep_moments) = true;
      continue;
    }
    if (!has_value) {
      if (i + 1 >= argv.size()) throw UsageError(name + " needs a value; see 'magalign help'");
      value = argv[++i];
    }
    if (name == "--preset") {
      if (a.preset) throw UsageError("--preset given twice; choose one preset and change keys with --set");
      a.preset = value;
    } else if (name == "--set") {
      a.sets.push_back(value);
    } else if (name == "--packing") {
      a.packing = value;
    } else if (name == "--packing-source") {
      a.packing_source = value;
    } else if (name == "--out") {
      a.out = value;
    } else if (name == "--frame") {
      a.frame = value;
    } else if (name == "--t") {
      a.t_us = value;
    } else if (name == "--view") {
      a.view = value;
    } else if (name == "--slab") {
      a.slab = value;
    } else if (name == "--width") {
      a.width = value;
    } else if (name == "--height") {
      a.height = value;
    } else if (name == "--spec") {
      a.spec_file = value;
    } else if (name == "--format") {
      a.format = value;
    } else if (name == "--jobs") {
      a.jobs = value;
    } else if (name == "--lammps-command") {
      a.lammps_command = value;
    } else if (name == "--where") {
      a.where.push_back(value);
    } else if (auto* field = name == "--x" ? &a.x : name == "--y" ? &a.y : name == "--err" ? &a.err
                             : name == "--group" ? &a.group : name == "--x-scale" ? &a.x_scale
                             : name == "--title" ? &a.title : name == "--xlabel" ? &a.x_label
                             : name == "--ylabel" ? &a.y_label : name == "--ymin" ? &a.y_min
                             : name == "--ymax" ? &a.y_max : nullptr) {
      *field = value;
    } else if (name == "--checkpoint-every") {
      const auto s = number_in(value, 0, std::numeric_limits<double>::max());
      if (!s || *s == 0)
        throw UsageError("--checkpoint-every needs a positive number of seconds, got \"" + value + "\"");
      a.checkpoint_every_s = *s;
    }
  }
  return a;
}

std::string strip_json_prefix(const std::string& what) {
  // nlohmann messages start with "[json.exception.parse_error.101] ".
  if (!what.empty() && what[0] == '[')
    if (auto close = what.find("] "); close != std::string::npos) return what.substr(close + 2);
  return what;
}

json read_json_file(const fs::path& path) {
  const std::string text = read_file(path);
  try {
    return json::parse(text);
  } catch (const json::parse_error& e) {
    throw UsageError(path.string() + " is not valid JSON: " + strip_json_prefix(e.what()) +
                     "; fix the file (see docs/spec.md for an example)");
  }
}

// Where the spec came from, for messages.
struct SpecSource {
  json j;
  std::string origin;
};

// SPEC.json or --preset (exactly one), then the --set overrides.
// Each --set changes one key of the spec's JSON.
void apply_sets(const Args& a, SpecSource& src) {
  for (const std::string& kv : a.sets) {
    auto eq = kv.find('=');
    if (eq == std::string::npos)
      throw UsageError("--set expects key.path=value, e.g. --set alignment.field_T=0.5; got \"" + kv + "\"");
    set_path(src.j, kv.substr(0, eq), kv.substr(eq + 1));
  }
  if (!a.sets.empty()) src.origin += " with --set";
}

SpecSource load_spec_json(const Args& a, const std::string& command) {
  if (a.positional.size() > 1)
    throw UsageError("'magalign " + command + "' takes one spec file, got " + std::to_string(a.positional.size()) +
                     "; merge them or change keys with --set");
  const bool has_file = !a.positional.empty();
  if (has_file && a.preset)
    throw UsageError("give either SPEC.json or --preset, not both; to start from a preset and change keys, use "
                     "--preset " + *a.preset + " --set key.path=value");
  if (!has_file && !a.preset)
    throw UsageError("no spec: give SPEC.json or --preset NAME (try --preset quick; 'magalign presets' lists them)");
  SpecSource src;
  if (has_file) {
    src.j = read_json_file(a.positional[0]);
    src.origin = a.positional[0];
  } else {
    src.j = find_preset(*a.preset).overlay;
    src.origin = "preset " + *a.preset;
  }
  apply_sets(a, src);
  return src;
}

void print_issues(std::ostream& os, const std::vector<SpecIssue>& issues) {
  for (const auto& i : issues) os << "  " << (i.path.empty() ? "(top level)" : i.path) << ": " << i.message << "\n";
}

// parse_spec with the origin in the error.
struct InvalidSpec : std::runtime_error {
  InvalidSpec(std::string origin, std::vector<SpecIssue> issues)
      : std::runtime_error("invalid spec"), origin(std::move(origin)), issues(std::move(issues)) {}
  std::string origin;
  std::vector<SpecIssue> issues;
};

Spec parse_from(const SpecSource& src) {
  try {
    return parse_spec(src.j);
  } catch (const SpecError& e) {
    throw InvalidSpec(src.origin, e.issues());
  }
}

std::string clock_text(double s) {
  if (!(s >= 0) || !std::isfinite(s)) return "--";
  long t = static_cast<long>(s + 0.5);
  char buf[32];
  if (t >= 3600) std::snprintf(buf, sizeof buf, "%ldh%02ldm", t / 3600, t / 60 % 60);
  else if (t >= 60) std::snprintf(buf, sizeof buf, "%ldm%02lds", t / 60, t % 60);
  else std::snprintf(buf, sizeof buf, "%lds", t);
  return buf;
}

// A bar redrawn in place on a terminal; plain lines every few seconds otherwise (logs).
class ProgressReport {
 public:
  explicit ProgressReport(bool quiet) : quiet_(quiet), tty_(isatty(STDERR_FILENO) == 1) {}

  static constexpr double kIntervalS = 0.25;  // Hooks::progress_every_s

  void update(const Progress& p) {
    if (quiet_) return;
    const auto now = Clock::now();
    const double elapsed = std::chrono::duration<double>(now - start_).count();
    if (!first_fraction_) first_fraction_ = p.fraction;
    if (!tty_ && p.stage != Stage::done && std::chrono::duration<double>(now - last_line_).count() < kLineEveryS)
      return;
    last_line_ = now;
    const double done = p.fraction - *first_fraction_;  // a resumed run starts part way
    const double eta = p.stage == Stage::done ? 0 : done > 1e-3 ? elapsed * (1 - p.fraction) / done : -1;
    const int percent = static_cast<int>(p.fraction * 100);
    // alpha means nothing before the field is on.
    char alpha[32] = "";
    if (p.stage != Stage::packing) std::snprintf(alpha, sizeof alpha, "alpha %.4f, ", p.alpha);
    char line[200];
    if (tty_) {
      const int width = 24, filled = std::clamp(static_cast<int>(p.fraction * width), 0, width);
      std::snprintf(line, sizeof line, "\r[%s%s] %3d%% %-9s %st %.4g us, ETA %-8s", std::string(filled, '#').c_str(),
                    std::string(width - filled, '.').c_str(), percent, stage_name(p.stage), alpha, p.t_s * 1e6,
                    clock_text(eta).c_str());
      drawn_ = true;
    } else {
      std::snprintf(line, sizeof line, "%s %d%%: step %ld, t %.4g us, %selapsed %s, ETA %s\n", stage_name(p.stage),
                    percent, p.step, p.t_s * 1e6, alpha, clock_text(elapsed).c_str(), clock_text(eta).c_str());
    }
    std::fputs(line, stderr);
    std::fflush(stderr);
  }

  void finish() {
    if (drawn_) std::fputs("\n", stderr);
    drawn_ = false;
  }

 private:
  using Clock = std::chrono::steady_clock;
  static constexpr double kLineEveryS = 5.0;
  bool quiet_, tty_, drawn_ = false;
  Clock::time_point start_ = Clock::now(), last_line_ = start_;
  std::optional<double> first_fraction_;
};

// The result folder, with the progress bar and Ctrl-C.
class CliSink : public FolderSink {
 public:
  CliSink(const fs::path& dir, const Spec& spec, bool quiet) : FolderSink(ResultFolder(dir), spec), bar_(quiet) {}
  void progress(const Progress& p) override {
    FolderSink::progress(p);
    bar_.update(p);
  }
  bool stop_requested() override { return g_stop_requested.load(); }
  void end(const RunOutcome& o) override {
    bar_.finish();
    FolderSink::end(o);
  }

 private:
  ProgressReport bar_;
};

std::string g3(double x) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.3g", x);
  return buf;
}

// A set-up error with what to do about it.
UsageError setup_error(const RunSetupError& e, const std::string& from) {
  switch (e.from) {
    case RunSetupError::From::spec:
      return UsageError(std::string("cannot set up the run: ") + e.what() + "; check the spec");
    case RunSetupError::From::packing:
      return UsageError("cannot start from the packing " + from + ": " + e.what() +
                        "; use the spec the packing was made with (spec.json beside it) or drop --packing");
    case RunSetupError::From::checkpoint:
      break;
  }
  return UsageError("cannot resume from " + from + ": " + e.what() +
                    "; spec.json and checkpoint.bin must come from the same run (start it again with 'magalign run')");
}

// Runs into the folder and says how it ended; the exit code.
int drive(OpenedRun& run, const fs::path& dir, const Spec& spec, const Args& a) {
  install_stop_handlers();
  CliSink sink(dir, spec, a.quiet);
  RunOptions options;
  options.progress_every_s = ProgressReport::kIntervalS;
  options.checkpoint_every_s = a.checkpoint_every_s;
  if (a.lammps_command) {
    std::istringstream words(*a.lammps_command);
    options.lammps_command.clear();
    for (std::string w; words >> w;) options.lammps_command.push_back(w);
    if (options.lammps_command.empty()) throw UsageError("--lammps-command needs a command, e.g. 'mpirun -np {ranks} lmp'");
  }
  options.lammps_dir = dir / "lammps";  // engine "lammps": the deck, its logs and outputs stay with the results
  const RunOutcome o = drive_run(run, sink, options);  // a FileError goes to main (exit 3)
  const RunResult& r = o.result;
  const ResultFolder& f = sink.folder();
  if (r.status == RunStatus::cancelled && !o.checkpoint) {
    std::cerr << "interrupted in stage " << stage_name(r.stage) << " at step " << r.step
              << "; a LAMMPS run keeps no checkpoint: run it again with 'magalign run'\n";
    return kExitInterrupted;
  }
  if (r.status == RunStatus::cancelled) {
    std::cerr << "interrupted in stage " << stage_name(r.stage) << " at step " << r.step << "; the state is saved in "
              << f.checkpoint_file().string() << "\n"
              << "continue with: magalign resume " << dir.string() << "\n";
    return kExitInterrupted;
  }
  if (r.status == RunStatus::failed) {
    std::cerr << "error: the run failed in stage " << stage_name(r.stage) << " at step " << r.step << ": " << r.reason
              << "\n"
              << "  the series so far and summary.json (status \"failed\") are in " << dir.string() << "\n";
    const bool packing = r.stage == Stage::packing;
    const auto& dt = packing ? spec.packing.dt_s : spec.alignment.dt_s;
    const char* key = packing ? "packing.dt_s" : "alignment.dt_s";
    if (dt)
      std::cerr << "  " << key << " is set to " << *dt << " s: try a smaller value, or \"auto\"\n";
    else
      std::cerr << "  a smaller time step usually helps: raise numerics.contact_steps (now "
                << spec.numerics.contact_steps << "), or set " << key << " below the auto value in summary.json\n";
    return kExitFailed;
  }
  if (!a.quiet) {
    const Summary& s = o.summary;
    std::cout << "done: alpha " << g3(s.alpha_initial) << " -> " << g3(s.alpha_final) << " (max " << g3(s.alpha_max)
              << ") after " << g3(s.alignment_time_s * 1e6) << " us at " << g3(spec.alignment.field_T) << " T";
    if (s.t90_s >= 0) std::cout << ", t90 " << g3(s.t90_s * 1e6) << " us";
    std::cout << "; bed packing fraction " << g3(s.packing_fraction_bed) << "; wall time " << clock_text(o.wall_s)
              << "\nresults in " << dir.string() << "\n";
  }
  return kExitDone;
}

int cmd_run(const std::vector<std::string>& argv) {
  const Args a = parse_args(argv, "run",
                            {"--preset", "--set", "--packing", "--packing-source", "--out", "--quiet", "--checkpoint-every",
                             "--lammps-command"});
  if (!a.out) throw UsageError("'magalign run' needs --out DIR, the folder for the results");
  if (a.packing_source && !a.packing) throw UsageError("--packing-source names a --packing FILE; give both");
  const Spec spec = parse_from(load_spec_json(a, "run"));
  RunStart start;
  if (a.packing) {
    start.packing = read_file(*a.packing);
    start.packing_source = a.packing_source.value_or(fs::absolute(*a.packing).lexically_normal().string());
  }
  std::optional<OpenedRun> run;
  try {
    run.emplace(open_run(spec, start));
  } catch (const RunSetupError& e) {
    throw setup_error(e, a.packing.value_or(""));
  }
  std::error_code ec;
  if (fs::exists(ResultFolder(*a.out).checkpoint_file(), ec) && !a.quiet)
    std::cerr << "note: " << *a.out << " held an unfinished run; starting afresh (use 'magalign resume " << *a.out
              << "' to continue one instead)\n";
  return drive(*run, *a.out, spec, a);
}

int cmd_resume(const std::vector<std::string>& argv) {
  const Args a = parse_args(argv, "resume", {"--quiet", "--checkpoint-every", "--lammps-command"});
  if (a.positional.size() != 1) throw UsageError("'magalign resume' needs exactly one DIR, the --out of the run");
  const ResultFolder folder(a.positional[0]);
  const auto spec_json = folder.spec_json();
  if (!spec_json)
    throw FileError(folder.spec_file(), "not found; is " + folder.dir().string() + " the --out folder of a run?");
  RunStart start;
  start.checkpoint = folder.checkpoint();
  if (!start.checkpoint)
    throw FileError(folder.checkpoint_file(),
                    "not found: nothing to resume (a checkpoint is written when a run is interrupted, or with "
                    "--checkpoint-every; a finished run removes it)");
  const Spec spec = parse_from({*spec_json, folder.spec_file().string()});
  std::optional<OpenedRun> run;
  try {
    run.emplace(open_run(spec, start));
  } catch (const RunSetupError& e) {
    throw setup_error(e, folder.checkpoint_file().string());
  }
  return drive(*run, folder.dir(), spec, a);
}

int cmd_validate(const std::vector<std::string>& argv) {
  const Args a = parse_args(argv, "validate", {"--preset", "--set"});
  const Spec spec = parse_from(load_spec_json(a, "validate"));
  const SpecFigures f = spec_figures(spec);
  char buf[512];
  std::snprintf(buf, sizeof buf,
                "ok\n"
                "  final lid height    %.4g d = %.4g um\n"
                "  body                %s, %.4g d^3\n"
                "  body mass           %.4g kg\n"
                "  moment |m|          %.4g A m^2\n"
                "  filling fraction    %.1f %% (packing.filling_density_g_cm3 / particles.density_g_cm3)\n"
                "  sparse start        %.1f %% of the container volume\n"
                "  stage 1 at most     about %.4g us (lid travel and settle_max_us)\n",
                f.lid_height_d, f.lid_height_um, spec.particles.shape.c_str(), f.body_volume_d3, f.body_mass_kg, f.moment_Am2, f.filling_fraction * 100,
                f.start_volume_fraction * 100, f.packing_time_estimate_us);
  std::cout << buf;
  return kExitDone;
}

// The LAMMPS bridge (docs/lammps.md): "lammps" is the one format so far.
void expect_lammps(const std::vector<std::string>& argv, const char* command) {
  if (argv.empty() || argv[0] != "lammps")
    throw UsageError(std::string("'magalign ") + command + "' needs the format first: 'magalign " + command +
                     " lammps ...'");
}

// export frames RUN_DIR --format F --out DIR: one file per frame (named as the frame files),
// and frames.pvd beside .vtp files.
int cmd_export_frames(const std::vector<std::string>& argv) {
  const Args a = parse_args(argv, "export frames", {"--format", "--out"});
  if (a.positional.size() != 1) throw UsageError("'magalign export frames' needs one RUN_DIR (the --out of a run)");
  if (!a.out) throw UsageError("'magalign export frames' needs --out DIR, the folder for the files");
  if (!a.format) throw UsageError("'magalign export frames' needs --format extxyz, lammps-dump or vtp");
  const auto format = parse_frame_format(*a.format);
  if (!format || *format == FrameFormat::viewer)
    throw UsageError("--format must be one of extxyz, lammps-dump, vtp, got \"" + *a.format + "\"");
  const fs::path dir = a.positional[0];
  if (!fs::is_directory(dir)) throw FileError(dir, "not found; give the --out folder of a run");
  const std::vector<FrameInfo> frames = list_frame_files(dir / "frames");
  if (frames.empty())
    throw FileError(dir / "frames", "holds no frames; 'magalign run' writes them from the start of stage 2 on");
  const fs::path out(*a.out);
  std::error_code ec;
  fs::create_directories(out, ec);
  if (ec) throw FileError(out, "cannot create the folder: " + ec.message());
  std::vector<std::pair<double, std::string>> written;
  for (const FrameInfo& info : frames) {
    const std::string name =
        fs::path(info.path.filename()).replace_extension(frame_format_extension(*format)).string();
    write_file_atomic(out / name, export_frame(read_frame_file(info.path), *format));
    written.push_back({info.t_s, name});
  }
  if (*format == FrameFormat::vtp) write_file_atomic(out / "frames.pvd", pvd_collection(written));
  std::cout << "wrote " << written.size() << " " << frame_format_name(*format) << " files into " << out.string()
            << (*format == FrameFormat::vtp ? " and frames.pvd (open it in ParaView)" : "") << "\n";
  return kExitDone;
}

int cmd_export(const std::vector<std::string>& argv) {
  if (!argv.empty() && argv[0] == "frames") return cmd_export_frames({argv.begin() + 1, argv.end()});
  if (argv.empty() || argv[0] != "lammps")
    throw UsageError("'magalign export' needs what to export first: 'magalign export lammps ...' (a deck) or "
                     "'magalign export frames RUN_DIR ...' (the frames for other programs)");
  const Args a = parse_args({argv.begin() + 1, argv.end()}, "export lammps", {"--preset", "--set", "--out"});
  if (!a.out) throw UsageError("'magalign export lammps' needs --out DIR, the folder for the deck");
  std::string packing, checkpoint;
  SpecSource src;
  if (a.positional.size() == 1 && fs::is_directory(a.positional[0])) {
    if (a.preset) throw UsageError("give either RUN_DIR or --preset, not both");
    const ResultFolder run(a.positional[0]);
    const auto j = run.spec_json();
    if (!j) throw FileError(run.spec_file(), "not found; is " + run.dir().string() + " the --out folder of a run?");
    src = {*j, run.spec_file().string()};
    apply_sets(a, src);
    std::error_code ec;
    if (fs::exists(run.checkpoint_file(), ec)) checkpoint = read_file(run.checkpoint_file());
    if (fs::exists(run.packing_file(), ec)) packing = read_file(run.packing_file());
  } else {
    src = load_spec_json(a, "export lammps");
  }
  const Spec spec = parse_from(src);
  std::string bed_from;
  DeckFiles files;
  try {
    files = lammps_deck_of_run(spec, packing, checkpoint, &bed_from);
  } catch (const std::exception& e) {  // a spec the deck cannot express, a placement that failed
    throw UsageError(std::string("cannot export to LAMMPS: ") + e.what());
  }
  const fs::path out(*a.out);
  std::error_code ec;
  fs::create_directories(out, ec);
  if (ec) throw FileError(out, "cannot create the folder: " + ec.message());
  for (const auto& [name, text] : files) write_file_atomic(out / name, text);
  std::cout << "wrote " << out.string() << ": in.stage1, in.stage2 and the data files"
            << (bed_from.empty() ? " (stage 2 starts from the bed in.stage1 packs)"
                                 : " (stage 2 starts from bed.data, the " + bed_from + " of the run, with its moments)")
            << "\nrun: cd " << out.string() << " && lmp -in in.stage" << (bed_from.empty() ? "1 && lmp -in in.stage2" : "2")
            << "   (or mpirun -np N lmp ...)\n";
  return kExitDone;
}

int cmd_import(const std::vector<std::string>& argv) {
  expect_lammps(argv, "import");
  const Args a = parse_args({argv.begin() + 1, argv.end()}, "import lammps", {"--spec", "--out", "--keep-moments"});
  if (a.positional.size() != 1) throw UsageError("'magalign import lammps' needs exactly one DATA_FILE");
  if (!a.out) throw UsageError("'magalign import lammps' needs --out PACKING, the packing file to write");
  const Spec spec = a.spec_file ? parse_from({read_json_file(*a.spec_file), *a.spec_file}) : Spec{};
  int reversed = 0;
  std::string blob;
  try {
    blob = packing_from_atoms(spec, read_lammps_data(read_file(a.positional[0])), a.keep_moments, &reversed);
  } catch (const LammpsDataError& e) {
    throw UsageError(a.positional[0] + ": " + e.what());
  } catch (const std::invalid_argument& e) {
    throw UsageError(a.positional[0] + ": " + e.what() + (a.spec_file ? "" : " (no --spec: the defaults)"));
  }
  write_file_atomic(*a.out, blob);
  std::cout << "wrote " << *a.out << "; start stage 2 from it with 'magalign run SPEC.json --packing " << *a.out << "'";
  if (a.keep_moments)
    std::cout << " --set alignment.easy_axes=packing (the moments as in the file"
              << (reversed ? ", but " + std::to_string(reversed) + " pointing against the field reversed" : "") << ")";
  std::cout << "\n";
  return kExitDone;
}

int image_side(const char* flag, const std::string& value, int lo = kMinImageSide, int hi = kMaxImageSide) {
  auto v = whole_number_in<long>(value, lo, hi);
  if (!v)
    throw UsageError(std::string(flag) + " must be a whole number of pixels from " + std::to_string(lo) + " to " +
                     std::to_string(hi) + ", got \"" + value + "\"");
  return static_cast<int>(*v);
}

int cmd_render(const std::vector<std::string>& argv) {
  const Args a = parse_args(argv, "render",
                            {"--packing", "--frame", "--t", "--view", "--slab", "--arrows", "--width", "--height", "--out",
                             "--pole-figure"});
  if (a.packing && !a.positional.empty())
    throw UsageError("give either a result folder DIR or --packing FILE, not both");
  if (!a.packing && a.positional.size() != 1)
    throw UsageError("'magalign render' needs one result folder DIR (the --out of a run) or --packing FILE");
  if (!a.out) throw UsageError("'magalign render' needs --out FILE.png, the picture to write");
  if (a.frame && a.t_us) throw UsageError("give --frame N or --t T_US, not both");
  if (a.packing && (a.frame || a.t_us))
    throw UsageError(std::string(a.frame ? "--frame" : "--t") +
                     " picks a frame of a result folder; a packing file holds one bed");
  if (a.pole_figure && (a.view || a.slab || a.arrows || a.width))
    throw UsageError(std::string(a.view ? "--view" : a.slab ? "--slab" : a.arrows ? "--arrows" : "--width") +
                     " is for the picture of the bed; a --pole-figure takes only --height (its width is twice that)");
  RenderOptions o;
  if (a.view) {
    const auto v = parse_view(*a.view);
    if (!v) throw UsageError("--view must be one of " + std::string(kViewNames) + ", got \"" + *a.view + "\"");
    o.view = *v;
  }
  if (a.width) o.width = o.height = image_side("--width", *a.width);
  if (a.height) {
    o.height = image_side("--height", *a.height);
    if (!a.width) o.width = o.height;
  }
  if (a.slab) {
    const auto d = number_in(*a.slab, 0, std::numeric_limits<double>::infinity());
    if (!d || *d <= 0)
      throw UsageError("--slab must be a positive thickness in particle diameters, e.g. --slab 3, got \"" + *a.slab +
                       "\"");
    o.slab_d = *d;
  }
  o.arrows = a.arrows;
  std::optional<long> frame_index;
  if (a.frame && !(frame_index = whole_number_in<long>(*a.frame, 0, std::numeric_limits<long>::max())))
    throw UsageError("--frame must be a whole number, 0 for the first frame, got \"" + *a.frame + "\"");
  std::optional<double> t_us;
  if (a.t_us && !(t_us = number_in(*a.t_us, 0, std::numeric_limits<double>::infinity())))
    throw UsageError("--t must be a stage 2 time in microseconds, 0 or more, got \"" + *a.t_us + "\"");

  Frame frame;
  std::string which;
  if (a.packing) {
    const std::string blob = read_file(*a.packing);
    try {
      frame = Simulation::packing_frame(blob);
    } catch (const std::invalid_argument& e) {
      throw FileError(*a.packing, std::string("cannot use it as a packing: ") + e.what());
    }
    which = "the bed of " + *a.packing;
  } else {
    const fs::path dir = a.positional[0];
    if (!fs::is_directory(dir)) throw FileError(dir, "not found; give the --out folder of a run");
    const std::vector<FrameInfo> frames = list_frame_files(dir / "frames");
    if (frames.empty())
      throw FileError(dir / "frames", "holds no frames; 'magalign run' writes them from the start of stage 2 on");
    std::size_t pick = frames.size() - 1;
    if (frame_index) {
      if (*frame_index >= static_cast<long>(frames.size()))
        throw UsageError("--frame must be from 0 to " + std::to_string(frames.size() - 1) + " (" + dir.string() +
                         " holds " + std::to_string(frames.size()) + " frames), got " + *a.frame);
      pick = static_cast<std::size_t>(*frame_index);
    }
    if (t_us) {
      for (std::size_t i = 0; i < frames.size(); ++i)
        if (std::abs(frames[i].t_s * 1e6 - *t_us) < std::abs(frames[pick].t_s * 1e6 - *t_us)) pick = i;
    }
    frame = read_frame_file(frames[pick].path);
    which = "frame " + std::to_string(pick) + " of " + std::to_string(frames.size()) + " (t = " +
            g3(frame.t_s * 1e6) + " us)";
  }
  const fs::path out = *a.out;
  if (out.has_parent_path()) {
    std::error_code ec;
    fs::create_directories(out.parent_path(), ec);
  }
  if (a.pole_figure) {
    const int height = a.height ? image_side("--height", *a.height, kMinPoleFigureHeight, kMaxPoleFigureHeight) : 600;
    const PoleFigure pf = pole_figure(frame);
    write_file_atomic(out, encode_png(draw_pole_figure(pf, height)));
    std::cout << "wrote " << out.string() << " (" << 2 * height << " x " << height << ", pole figure of " << pf.n_axes
              << " easy axes, peak " << g3(pf.max_mrd) << " m.r.d., alpha " << g3(pf.alpha) << ", P2 " << g3(pf.p2)
              << "): " << which << "\n";
    return kExitDone;
  }
  const Scene scene = build_scene(frame, o);
  std::string png;
  try {
    Renderer renderer;
    png = renderer.png(scene);
  } catch (const RenderError& e) {
    std::cerr << "error: cannot draw the picture: " << e.what() << "\n";
    return kExitFailed;
  }
  write_file_atomic(out, png);
  std::cout << "wrote " << out.string() << " (" << o.width << " x " << o.height << ", " << view_name(o.view)
            << " view, " << scene.spheres.size() << " spheres drawn): " << which << ", alpha " << g3(frame.alpha)
            << "\n";
  return kExitDone;
}

int cmd_sweep(const std::vector<std::string>& argv) {
  const Args a = parse_args(argv, "sweep", {"--out", "--jobs", "--quiet"});
  if (a.positional.size() != 1) throw UsageError("'magalign sweep' takes one SWEEP.json");
  if (!a.out) throw UsageError("'magalign sweep' needs --out DIR, the folder for the results");
  const auto threads = a.jobs ? whole_number_in<long>(*a.jobs, 1, 256) : std::optional<long>(1);
  if (!threads) throw UsageError("--jobs needs a whole number from 1 to 256, got \"" + *a.jobs + "\"");
  SweepRequest sweep;
  try {
    ApiLimits none;  // the command line runs what it is given
    none.max_particles = std::numeric_limits<int>::max();
    none.max_simulated_us = std::numeric_limits<double>::infinity();
    for (double ApiLimits::*cost : kCostLimits) none.*cost = std::numeric_limits<double>::infinity();
    sweep = parse_sweep(read_json_file(a.positional[0]), none);
  } catch (const RequestError& e) {
    std::vector<SpecIssue> issues;
    for (const auto& d : e.details) issues.push_back({d.value("path", ""), d.value("message", "")});
    if (issues.empty()) issues.push_back({"", e.what()});
    throw InvalidSpec(a.positional[0], issues);
  }
  const fs::path out = *a.out;
  if (!a.quiet)
    std::cerr << "sweep \"" << sweep.name << "\": " << sweep.points.size() << " points, " << sweep.packings
              << " packings, " << *threads << " at a time, into " << out.string() << "\n";
  install_stop_handlers();
  SweepFolderOptions options;
  options.threads = static_cast<int>(*threads);
  options.stop_requested = [] { return g_stop_requested.load(); };
  options.on_point = [&](std::size_t i, std::size_t done, const SweepPointResult& r) {
    if (a.quiet) return;
    std::cerr << "[" << done << "/" << sweep.points.size() << "] point " << i << " (" << sweep.points[i].spec.name
              << "): ";
    using State = SweepPointResult::State;
    switch (r.state) {
      case State::succeeded:
        std::cerr << "alpha_final " << g3(*r.alpha_final) << ", " << r.how << ", " << clock_text(r.wall_s) << "\n";
        break;
      case State::failed: std::cerr << "failed: " << r.why << "\n"; break;
      case State::interrupted: std::cerr << "interrupted\n"; break;
      case State::file_error: std::cerr << "file error: " << r.why << "\n"; break;
    }
  };
  const SweepFolderResult result = run_sweep_in_folder(sweep, out, options);
  std::ostringstream csv;
  result.table.write_csv(csv);
  if (!a.quiet) std::cout << csv.str();
  auto any = [&](SweepPointResult::State s) {
    return std::any_of(result.points.begin(), result.points.end(), [&](const auto& r) { return r.state == s; });
  };
  if (any(SweepPointResult::State::interrupted)) {
    std::cerr << "interrupted; run the same command again to finish the sweep\n";
    return kExitInterrupted;
  }
  for (const auto& r : result.points)
    if (r.state == SweepPointResult::State::file_error) {
      std::cerr << "error: " << r.why << "\n";
      return kExitFile;
    }
  return any(SweepPointResult::State::failed) ? kExitFailed : kExitDone;
}

// A cell as a number; an empty cell is a gap.
double cell_number(const std::string& cell, const fs::path& file, const std::string& column) {
  if (cell.empty()) return std::numeric_limits<double>::quiet_NaN();
  char* end = nullptr;
  const double v = std::strtod(cell.c_str(), &end);
  if (end != cell.c_str() + cell.size())
    throw UsageError(file.string() + ": column \"" + column + "\" holds \"" + cell + "\", not a number");
  return v;
}

std::optional<double> plot_number(const char* flag, const std::optional<std::string>& text) {
  if (!text) return std::nullopt;
  const auto v = number_in(*text, -std::numeric_limits<double>::infinity(), std::numeric_limits<double>::infinity());
  if (!v) throw UsageError(std::string(flag) + " needs a number, got \"" + *text + "\"");
  return v;
}

int cmd_plot(const std::vector<std::string>& argv) {
  const Args a = parse_args(argv, "plot",
                            {"--out", "--x", "--y", "--err", "--group", "--where", "--x-scale", "--logx", "--ymin",
                             "--ymax", "--title", "--xlabel", "--ylabel", "--width", "--height"});
  if (a.positional.empty()) throw UsageError("'magalign plot' needs at least one FILE.csv");
  if (!a.out) throw UsageError("'magalign plot' needs --out FIGURE.png, the picture to write");
  if (!a.y) throw UsageError("'magalign plot' needs --y COLUMN, e.g. --y alpha or --y alpha_final_mean");
  const std::string x_col = a.x.value_or("t_s");
  const double x_scale = plot_number("--x-scale", a.x_scale).value_or(1);
  if (!(x_scale != 0)) throw UsageError("--x-scale must not be 0");
  std::vector<std::pair<std::string, std::string>> where;
  for (const std::string& w : a.where) {
    const auto eq = w.find('=');
    if (eq == std::string::npos || eq == 0) throw UsageError("--where needs COLUMN=VALUE, got \"" + w + "\"");
    where.emplace_back(w.substr(0, eq), w.substr(eq + 1));
  }
  PlotOptions o;
  o.log_x = a.log_x;
  o.y_min = plot_number("--ymin", a.y_min);
  o.y_max = plot_number("--ymax", a.y_max);
  o.title = a.title.value_or("");
  o.x_label = a.x_label.value_or(x_col);
  o.y_label = a.y_label.value_or(*a.y);
  if (a.width) o.width = image_side("--width", *a.width, kMinPlotSide, kMaxPlotSide);
  if (a.height) o.height = image_side("--height", *a.height, kMinPlotSide, kMaxPlotSide);

  std::vector<PlotSeries> curves;
  for (const std::string& arg : a.positional) {
    std::error_code ec;
    const auto eq = arg.find('=');
    const bool labelled = !fs::exists(arg, ec) && eq != std::string::npos;
    const fs::path file = labelled ? arg.substr(eq + 1) : arg;
    const std::string label = labelled ? arg.substr(0, eq)
                              : file.has_parent_path() ? file.parent_path().filename().string()
                                                       : file.stem().string();
    const CsvTable t = read_csv(file);
    auto column = [&](const std::string& name) {
      try {
        return t.column(name, file);
      } catch (const std::invalid_argument& e) {
        throw UsageError(e.what());
      }
    };
    const std::size_t xi = column(x_col), yi = column(*a.y);
    constexpr std::size_t none = std::string::npos;
    const std::size_t ei = a.err ? column(*a.err) : none, gi = a.group ? column(*a.group) : none;
    std::vector<std::pair<std::size_t, std::string>> filters;
    for (const auto& [col, value] : where) filters.emplace_back(column(col), value);
    std::map<std::string, std::size_t> curve_of;  // group value -> index in curves
    for (const auto& row : t.rows) {
      if (std::any_of(filters.begin(), filters.end(), [&](const auto& f) { return row[f.first] != f.second; })) continue;
      const std::string group = gi != none ? row[gi] : "";
      auto [it, fresh] = curve_of.emplace(group, curves.size());
      if (fresh) {
        const std::string name = gi == none ? label : a.positional.size() > 1 ? label + " " + group : group;
        curves.push_back({name, {}, {}, {}});
      }
      PlotSeries& c = curves[it->second];
      c.x.push_back(cell_number(row[xi], file, x_col) * x_scale);
      c.y.push_back(cell_number(row[yi], file, *a.y));
      if (ei != none) c.err.push_back(cell_number(row[ei], file, *a.err));
    }
  }
  if (curves.size() == 1 && !a.group) curves[0].label.clear();  // one curve needs no legend
  Plot plot;
  try {
    plot = draw_plot(curves, o);
  } catch (const std::invalid_argument& e) {
    throw UsageError(e.what());
  }
  const fs::path out = *a.out;
  if (out.has_parent_path()) {
    std::error_code ec;
    fs::create_directories(out.parent_path(), ec);
  }
  write_file_atomic(out, encode_png(plot.image));
  std::size_t points = 0;
  for (const auto& c : curves) points += c.x.size();
  std::cout << "wrote " << out.string() << " (" << o.width << " x " << o.height << ", " << curves.size()
            << (curves.size() == 1 ? " curve, " : " curves, ") << points << " points)\n";
  return kExitDone;
}

int cmd_presets(const std::vector<std::string>& argv) {
  const Args a = parse_args(argv, "presets", {});
  if (a.positional.size() > 1) throw UsageError("'magalign presets' takes at most one NAME");
  if (a.positional.empty()) {
    std::size_t width = 0;
    for (const auto& p : presets()) width = std::max(width, p.name.size());
    for (const auto& p : presets())
      std::cout << p.name << std::string(width + 2 - p.name.size(), ' ') << p.description << "\n";
    return kExitDone;
  }
  const Preset& p = find_preset(a.positional[0]);
  std::cout << spec_to_json(parse_from({p.overlay, "preset " + p.name})).dump(2) << "\n";
  return kExitDone;
}

int dispatch(const std::vector<std::string>& args) {
  if (args.empty()) {
    std::cerr << kUsage;
    return kExitUsage;
  }
  const std::string& cmd = args[0];
  const std::vector<std::string> rest(args.begin() + 1, args.end());
  if (cmd == "help" || cmd == "--help" || cmd == "-h") {
    std::cout << kUsage;
    return kExitDone;
  }
  if (cmd == "--version" || cmd == "version") {
    std::cout << "magalign " << MAGALIGN_VERSION << "\n";
    return kExitDone;
  }
  if (cmd == "run") return cmd_run(rest);
  if (cmd == "resume") return cmd_resume(rest);
  if (cmd == "validate") return cmd_validate(rest);
  if (cmd == "render") return cmd_render(rest);
  if (cmd == "presets") return cmd_presets(rest);
  if (cmd == "sweep") return cmd_sweep(rest);
  if (cmd == "plot") return cmd_plot(rest);
  if (cmd == "export") return cmd_export(rest);
  if (cmd == "import") return cmd_import(rest);
  throw UsageError("unknown command \"" + cmd +
                   "\"; the commands are run, resume, sweep, render, plot, validate, presets, export, import, help");
}

}  // namespace
}  // namespace magalign

int main(int argc, char** argv) {
  using namespace magalign;
  try {
    return dispatch(std::vector<std::string>(argv + 1, argv + argc));
  } catch (const UsageError& e) {
    std::cerr << "error: " << e.what() << "\n";
    return kExitUsage;
  } catch (const InvalidSpec& e) {
    std::cerr << "error: invalid spec (" << e.origin << "), " << e.issues.size()
              << (e.issues.size() == 1 ? " problem:\n" : " problems:\n");
    print_issues(std::cerr, e.issues);
    std::cerr << "fix these keys and try again; docs/spec.md lists every key with its unit and range\n";
    return kExitUsage;
  } catch (const SpecError& e) {  // from set_path
    std::cerr << "error: bad --set:\n";
    print_issues(std::cerr, e.issues());
    std::cerr << "write --set key.path=value with a dotted path of spec keys, e.g. --set alignment.field_T=0.5\n";
    return kExitUsage;
  } catch (const UnknownPreset& e) {
    std::cerr << "error: " << e.what() << "; 'magalign presets' describes them\n";
    return kExitUsage;
  } catch (const FileError& e) {
    std::cerr << "error: " << e.what() << "\n";
    return kExitFile;
  } catch (const fs::filesystem_error& e) {
    std::cerr << "error: " << e.what() << "; check the path and its permissions\n";
    return kExitFile;
  } catch (const std::bad_alloc&) {
    std::cerr << "error: out of memory; try fewer particles (particles.count)\n";
    return kExitFailed;
  } catch (const std::exception& e) {
    std::cerr << "error: internal error: " << e.what() << "\nplease report it together with the spec you ran\n";
    return kExitFailed;
  } catch (...) {
    std::cerr << "error: internal error of unknown kind; please report it together with the spec you ran\n";
    return kExitFailed;
  }
}
