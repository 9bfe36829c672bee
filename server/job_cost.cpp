#include "job_cost.hpp"

#include "clump.hpp"  // core: no HTTP headers in this file, so Eigen is safe here
#include "model.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

#include "spec_json.hpp"
#include "step_count.hpp"

namespace magalign {

namespace {

// Bytes of the core's arrays (core/model.hpp, core/engine.hpp, core/neighbour_grid.hpp),
// rounded up: per body the state's position, orientation, velocities, forces, torques,
// slow impulses, angular momentum, mass, inertia and volume; per sphere the model's
// offset, radius, moment and body, the walls' springs, the lists' reference positions,
// the sorted copies and the engine's scratch.
constexpr double kBodyBytes = 400, kSphereBytes = 480;
// A contact list entry: partner, tangential spring, touching flag; the old list is alive
// while the new one is built, and each block collects its rows first.
constexpr double kContactPairBytes = 2 * (4 + 24 + 1) + 4;
constexpr double kDipolePairBytes = 2 * 4 + 4;
constexpr double kGridCellBytes = 32;        // a placement cell is a vector; a list cell two offsets
constexpr double kSampleBytes = 200;         // core/records.hpp Sample, in the run and in the sink
constexpr double kFrameSphereBytes = 60;     // server/frame_file.cpp: centre, moment, radius, body
constexpr double kStoredSampleBytes = 260;   // a series row in SQLite: 19 values, its key and page overhead
// A checkpoint or packing blob per body and sphere (core/serialize.cpp): the state without
// the scratch, the walls' springs, the contact list.
constexpr double kBlobBodyBytes = 300, kBlobSphereBytes = 180, kBlobPairBytes = 29;

// Contact list pairs per sphere of a packed bed: 3.3 to 3.6 measured (docs/PERFORMANCE.md).
constexpr double kContactPairsPerSphere = 4;

double neighbours_within(double radius, double density, double spheres) {
  return std::min(std::max(spheres - 1, 0.0), density * 4.0 / 3.0 * std::numbers::pi * radius * radius * radius);
}

}  // namespace

double capped_grid_cells(double ex, double ey, double ez, double cell, double spheres) {
  const double max_cells = std::max(2.0 * spheres, 27.0);
  cell = std::max(cell, std::cbrt(ex * ey * ez / max_cells));
  double cells = 1;
  for (double e : {ex, ey, ez}) cells *= std::max(1.0, std::floor(std::max(e, cell) / cell));
  return cells;
}

JobCost estimate_cost(const Spec& s, ShapeVolumes* volumes) {
  ShapeVolumes own;
  if (!volumes) volumes = &own;
  const ClumpShape* shape = s.particles.shape != "sphere" ? &volumes->shape(s.particles) : nullptr;
  const Model m = build_model(s, /*figures_only=*/true, shape);
  JobCost c;
  c.bodies = s.particles.count;
  c.spheres = c.bodies * m.spheres_per_body;

  c.steps_packing = steps_in(m.packing_time_estimate, m.dt_packing);
  c.steps_alignment = cycle_steps_in(m.duration, m.dt_alignment, m.dipole_every);
  c.steps = c.steps_packing + c.steps_alignment;
  c.sphere_steps = c.spheres * c.steps;

  // The packed bed: every sphere under the lid at its final height.
  const double bed = m.side * m.side * std::max(m.final_height, m.diameter);
  const double density = c.spheres / bed;
  const double contact_cutoff = 2 * m.max_radius + m.skin;
  // A bed's spheres touch: at least kContactPairsPerSphere, more than its mean density gives.
  c.contact_pairs = c.spheres * std::min(std::max(c.spheres - 1, 0.0),
                                         std::max(2 * kContactPairsPerSphere,
                                                  neighbours_within(contact_cutoff, density, c.spheres))) / 2;
  const double dipole_cutoff = m.dipole_cutoff ? *m.dipole_cutoff + m.skin : INFINITY;
  c.dipole_pairs = c.spheres * neighbours_within(dipole_cutoff, density, c.spheres) / 2;

  if (s.output.snapshot_every_us) {
    const double a = c.steps_alignment;
    const double every = cycle_steps_in(*s.output.snapshot_every_us * 1e-6, m.dt_alignment, m.dipole_every);
    c.frames = std::floor(a / every) + 1 + (std::fmod(a, every) != 0 ? 1 : 0);  // t = 0, the multiples, the end
  } else {
    c.frames = s.output.snapshot_count + 1;
  }
  c.samples = std::ceil(m.packing_time_estimate / m.packing_sample_every) +
              std::ceil(m.duration / m.sample_every) + 3;

  const double gap = 0.05 * m.diameter, margin = 2 * (m.max_radius + gap);
  c.grid_cells = capped_grid_cells(m.side - margin, m.side - margin, m.initial_height - margin,
                                   2 * m.max_radius + gap, c.spheres) +
                 capped_grid_cells(m.side, m.side, m.initial_height, contact_cutoff, c.spheres) +
                 (std::isfinite(dipole_cutoff)
                      ? capped_grid_cells(m.side, m.side, m.final_height, dipole_cutoff, c.spheres)
                      : capped_grid_cells(m.side, m.side, m.final_height, 2 * std::hypot(m.side, m.side, m.final_height),
                                          c.spheres));

  const double blob = c.bodies * kBlobBodyBytes + c.spheres * kBlobSphereBytes + c.contact_pairs * kBlobPairBytes;
  c.memory_bytes = c.bodies * kBodyBytes + c.spheres * kSphereBytes + c.contact_pairs * kContactPairBytes +
                   (s.alignment.field_T > 0 ? c.dipole_pairs * kDipolePairBytes : 0) +
                   c.grid_cells * kGridCellBytes + c.samples * kSampleBytes + c.spheres * kFrameSphereBytes +
                   2 * (blob + c.samples * kSampleBytes);  // a checkpoint and the packing, as blobs
  c.stored_bytes = c.samples * kStoredSampleBytes + c.frames * c.spheres * kFrameSphereBytes +
                   2 * blob + c.samples * kSampleBytes;  // the packing; a checkpoint while it runs
  return c;
}

nlohmann::json cost_to_json(const JobCost& c) {
  return {{"bodies", c.bodies},
          {"spheres", c.spheres},
          {"steps", c.steps},
          {"sphere_steps", c.sphere_steps},
          {"steps_packing", c.steps_packing},
          {"steps_alignment", c.steps_alignment},
          {"contact_pairs", c.contact_pairs},
          {"dipole_pairs", c.dipole_pairs},
          {"frames", c.frames},
          {"samples", c.samples},
          {"grid_cells", c.grid_cells},
          {"memory_mb", c.memory_bytes / 1e6},
          {"stored_mb", c.stored_bytes / 1e6}};
}

}  // namespace magalign
