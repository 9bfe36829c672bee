// Throughput of the DEM core: particle-steps per second and per-phase wall times, for the
// packing stage and the alignment stage, on beds of the paper's density with a wider base
// as N grows. Prints a Markdown table (docs/PERFORMANCE.md quotes it).
//
//   bench_dem [--shape sphere|dimer|rod] [N ...]        default: sphere, 1000 8000 64000
//
// N counts spheres: with --shape dimer (touching pairs) or rod (touching rods of 3) the bed
// holds N / 2 or N / 3 bodies of the same spheres, and particle-steps count spheres.
//
// Stage 1 here is a short compression (sparse start at 25 % volume fraction, 10 % for
// clumps, lid to the
// paper's final height, no settling); stage 2 runs a fixed number of steps from that bed
// with the 2.5 d dipole cutoff and a 1.4 T field.
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <numbers>
#include <string>
#include <vector>

#include "engine.hpp"
#include "simulation.hpp"

using namespace magalign;

namespace {

void print_row(const char* stage, int n, const StageTimes& t, double pairs) {
  const double per = t.total_s > 0 ? t.total_s / (double(t.steps) * n) * 1e9 : 0;
  std::printf("| %6d | %-9s | %8ld | %10.3g | %7.1f | %5.1f | %6.2f | %6.2f | %6.2f | %6.2f | %6.2f | %6.2f | %6.2f |\n",
              n, stage, t.steps, t.particle_steps_per_s(n), per, pairs, t.total_s, t.neighbours_s,
              t.contacts_s, t.dipoles_s, t.walls_s, t.field_s, t.integrate_s);
  std::fflush(stdout);
}

}  // namespace

int main(int argc, char** argv) {
  std::vector<int> sizes;
  std::string shape = "sphere";
  for (int a = 1; a < argc; ++a) {
    if (std::string(argv[a]) == "--shape" && a + 1 < argc) shape = argv[++a];
    else sizes.push_back(std::atoi(argv[a]));
  }
  const int per_body = shape == "sphere" ? 1 : shape == "dimer" ? 2 : shape == "rod" ? 3 : 0;
  if (per_body == 0) {
    std::fprintf(stderr, "--shape must be sphere, dimer or rod, got %s\n", shape.c_str());
    return 2;
  }
  if (sizes.empty()) sizes = {1000, 8000, 64000};
  const long steps2 = 2000;

  std::printf("| N | stage | steps | particle-steps/s | ns per particle-step | list pairs per sphere | total s | neighbours s | contacts s | dipoles s | walls s | field+gravity s | integrate s |\n");
  std::printf("|---|---|---|---|---|---|---|---|---|---|---|---|---|\n");
  for (int n : sizes) {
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
    s.alignment.field_T = 1.4;
    s.output.sample_every_us = 1e3;
    s.output.packing_sample_every_us = 1e3;
    Simulation probe(s);
    s.alignment.duration_us = steps2 * probe.summary().dt_alignment_s * 1e6;
    Simulation sim(s);
    const RunResult r = sim.run();
    if (r.status != RunStatus::completed) {
      std::fprintf(stderr, "N=%d: %s\n", n, r.reason.c_str());
      return 1;
    }
    // List sizes at the end: contact list in stage 1, dipole list in stage 2.
    const State& st = sim.engine().state();
    n = s.particles.count * per_body;
    print_row("packing", n, sim.summary().time_packing, double(st.neighbours.j.size()) / n);
    print_row("alignment", n, sim.summary().time_alignment, double(st.dipole_neighbours.j.size()) / n);
  }
  return 0;
}
