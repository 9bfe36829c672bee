// Throughput of the DEM core: particle-steps per second and per-phase wall times, for the
// packing stage and the alignment stage, on beds of the paper's density with a wider base
// as N grows, on 1 or more threads. Prints a Markdown table (docs/PERFORMANCE.md quotes it).
//
//   bench_dem [--shape sphere|dimer|rod] [--threads 1,2] [--dipole-every K] [--steps S]
//             [--lognormal GSD] [--hamaker J] [--rolling MU] [N ...]
//
// --lognormal: spheres of a log-normal size distribution of median d (particles.size_distribution);
// --hamaker: van der Waals adhesion of this Hamaker constant (material.hamaker_J);
// --rolling: rolling resistance of this coefficient (material.rolling_friction).
//
// Defaults: sphere, 1 thread, the spec's numerics.dipole_every, 2000 stage 2 steps,
// N = 1000 8000 64000. N counts spheres: with --shape dimer (touching pairs) or rod
// (touching rods of 3) the bed holds N / 2 or N / 3 bodies of the same spheres, and
// particle-steps count spheres. "peak MiB" is the process's peak resident memory after the
// row's run (sizes in ascending order make it that run's), "B/sphere" that over N.
//
// Stage 1 here is a short compression (sparse start at 25 % volume fraction, 10 % for
// clumps, lid to the paper's final height, no settling); stage 2 runs a fixed number of
// steps from that bed with the 2.5 d dipole cutoff and a 1.4 T field.
#include <chrono>
#include <fstream>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <numbers>
#include <string>
#include <vector>

#include "engine.hpp"
#include "model.hpp"
#include "simulation.hpp"

using namespace magalign;

namespace {

// The process's peak resident memory, MiB (VmHWM of /proc/self/status).
double peak_mib() {
  std::ifstream in("/proc/self/status");
  for (std::string key; in >> key;) {
    if (key == "VmHWM:") {
      double kib = 0;
      in >> kib;
      return kib / 1024;
    }
    in.ignore(1 << 10, '\n');
  }
  return 0;
}

void print_row(const char* stage, int n, int threads, const StageTimes& t, double pairs, double mib) {
  const double per = t.total_s > 0 ? t.total_s / (double(t.steps) * n) * 1e9 : 0;
  std::printf("| %7d | %d | %-9s | %8ld | %10.3g | %7.1f | %5.1f | %7.2f | %6.2f | %6.2f | %6.2f | %6.2f | %6.2f | %6.2f | %7.0f | %5.0f |\n",
              n, threads, stage, t.steps, t.particle_steps_per_s(n), per, pairs, t.total_s, t.neighbours_s,
              t.contacts_s, t.dipoles_s, t.walls_s, t.field_s, t.integrate_s, mib, mib * 1048576 / n);
  std::fflush(stdout);
}

std::vector<int> numbers(const std::string& list) {
  std::vector<int> out;
  for (size_t at = 0; at <= list.size();) {
    const size_t comma = std::min(list.find(',', at), list.size());
    out.push_back(std::atoi(list.substr(at, comma - at).c_str()));
    at = comma + 1;
  }
  return out;
}

}  // namespace

int main(int argc, char** argv) {
  std::vector<int> sizes, thread_counts = {1};
  std::string shape = "sphere";
  int dipole_every = Spec{}.numerics.dipole_every;
  long steps2 = 2000;
  double gsd = 0, hamaker = 0, rolling = 0;
  for (int a = 1; a < argc; ++a) {
    const std::string arg = argv[a];
    if (arg == "--shape" && a + 1 < argc) shape = argv[++a];
    else if (arg == "--threads" && a + 1 < argc) thread_counts = numbers(argv[++a]);
    else if (arg == "--dipole-every" && a + 1 < argc) dipole_every = std::atoi(argv[++a]);
    else if (arg == "--steps" && a + 1 < argc) steps2 = std::atol(argv[++a]);
    else if (arg == "--lognormal" && a + 1 < argc) gsd = std::atof(argv[++a]);
    else if (arg == "--hamaker" && a + 1 < argc) hamaker = std::atof(argv[++a]);
    else if (arg == "--rolling" && a + 1 < argc) rolling = std::atof(argv[++a]);
    else if (const int n = std::atoi(arg.c_str()); n > 0 && arg.find_first_not_of("0123456789") == std::string::npos)
      sizes.push_back(n);
    else {
      std::fprintf(stderr,
                   "usage: bench_dem [N ...] [--shape sphere|dimer|rod] [--threads LIST] [--dipole-every K] "
                   "[--steps S] [--lognormal GSD] [--hamaker J] [--rolling MU]\n(N: bodies, default 1000 8000 64000); not understood: %s\n",
                   arg.c_str());
      return 2;
    }
  }
  for (int t : thread_counts)
    if (t < 1 || t > kMaxThreads || dipole_every < 1 || steps2 < 1 || !(hamaker >= 0 && hamaker <= 1e-17) || !(rolling >= 0 && rolling <= 1) ||
        (gsd != 0 && !(gsd > 1 && gsd <= 10)) || (gsd != 0 && shape != "sphere")) {
      std::fprintf(stderr, "--threads, --dipole-every and --steps take positive numbers, --hamaker [0, 1e-17], "
                           "--lognormal (1, 10] with spheres, --rolling [0, 1]\n");
      return 2;
    }
  const int per_body = shape == "sphere" ? 1 : shape == "dimer" ? 2 : shape == "rod" ? 3 : 0;
  if (per_body == 0) {
    std::fprintf(stderr, "--shape must be sphere, dimer or rod, got %s\n", shape.c_str());
    return 2;
  }
  if (sizes.empty()) sizes = {1000, 8000, 64000};

  std::printf("dipoles every %d steps in stage 2\n\n", dipole_every);
  std::printf("| N | threads | stage | steps | particle-steps/s | ns per particle-step | list pairs per sphere | total s | neighbours s | contacts s | dipoles s | walls s | field+gravity s | integrate s | peak MiB | B/sphere |\n");
  std::printf("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n");
  for (int n : sizes)
    for (int threads : thread_counts) {
    Spec s;
    s.particles.count = n / per_body;
    s.particles.shape = shape;
    s.particles.rod_spheres = 3;
    s.container.side_d = 10.0 * std::sqrt(n / 1000.0);  // same height, wider base
    const double sphere = std::numbers::pi / 6.0;
    // Clumps in random orientations need a sparser start to be placed without overlap.
    const double start_fraction = per_body == 1 ? 0.25 : 0.1;
    s.container.initial_height_d = n * sphere / (start_fraction * s.container.side_d * s.container.side_d);
    s.packing.settle_max_us = 0.0;
    s.packing.slow_zone_d = 0.5;
    // The compression at the paper's 1 g and Table 1 damping, the same steps as in the older
    // tables of docs/PERFORMANCE.md (the fast protocol's settling gravity shortens the step).
    s.packing.protocol = "paper";
    s.alignment.field_T = 1.4;
    s.output.sample_every_us = 1e3;
    s.output.packing_sample_every_us = 1e3;
    s.numerics.dipole_every = dipole_every;
    s.material.hamaker_J = hamaker;
    s.material.rolling_friction = rolling;
    if (gsd > 0) {  // the same start fraction: the start box grows with the mean sphere volume
      s.particles.size_distribution.kind = "lognormal", s.particles.size_distribution.gsd = gsd;
      s.container.initial_height_d *= build_model(s, true).volume / (sphere * 1e-18);
    }
    s.alignment.duration_us = steps2 * build_model(s, true).dt_alignment * 1e6;
    Simulation sim(s, threads);
    const RunResult r = sim.run();
    if (r.status != RunStatus::completed) {
      std::fprintf(stderr, "N=%d: %s\n", n, r.reason.c_str());
      return 1;
    }
    // List sizes at the end: contact list in stage 1, dipole list in stage 2.
    const State& st = sim.engine().state();
    const int spheres = s.particles.count * per_body;
    const double mib = peak_mib();
    print_row("packing", spheres, threads, sim.summary().time_packing, double(st.neighbours.j.size()) / spheres, mib);
    print_row("alignment", spheres, threads, sim.summary().time_alignment, double(st.dipole_neighbours.j.size()) / spheres, mib);
  }
  return 0;
}
