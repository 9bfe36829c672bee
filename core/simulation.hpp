// The two-stage protocol of SPEC §5 as one resumable run: stage 1 packs the bed under a
// moving lid, stage 2 switches the field on and follows the alignment. This is the whole
// interface the CLI and the daemon use: run with hooks, checkpoint, resume, summary.
#pragma once

#include <array>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "records.hpp"
#include "spec.hpp"

namespace magalign {

struct Hooks {
  std::function<void(const Sample&)> on_sample;          // every sample, both stages
  std::function<void(const Progress&)> on_progress;      // every progress_every_s of wall time
  std::function<bool()> stop_requested;                  // polled every few steps
  std::function<void(const std::string&)> on_packing;    // packing blob, once stage 1 ends
  std::function<void(const std::string&)> on_checkpoint; // every checkpoint_every_s of wall time
  std::function<void(const Frame&)> on_frame;            // stage 2 start, every snapshot interval, end
  std::function<int()> threads;                          // polled: how many threads the run may use now
  double progress_every_s = 0.25;
  double checkpoint_every_s = 0;  // 0: never
};

class Engine;  // core/engine.hpp

class Simulation {
 public:
  // threads: how many threads the engine's loops may share (numerics.threads may take fewer);
  // the result does not depend on it.
  // Stage 1 from a random sparse placement (seeded).
  explicit Simulation(const Spec& spec, int threads = 1);
  // Stage 2 from a packing blob; throws std::invalid_argument naming the spec key that
  // does not match the packing (particles.*, container.*, packing.filling_density_g_cm3).
  static Simulation from_packing(const Spec& spec, const std::string& packing_blob, int threads = 1);
  // The exact state of a checkpoint; the continued run equals an uninterrupted one.
  static Simulation resume(const Spec& spec, const std::string& checkpoint_blob, int threads = 1);

  Simulation(Simulation&&) noexcept;
  Simulation& operator=(Simulation&&) noexcept;
  ~Simulation();

  // Runs until done, cancelled (stop_requested) or failed. A cancelled run can be
  // checkpointed and resumed; calling run() again continues it.
  RunResult run(const Hooks& hooks = {});

  std::string checkpoint() const;
  void set_threads(int threads);  // as the constructors' threads; between steps
  int threads() const;            // in use
  std::string packing() const;  // only valid once stage 1 has ended
  Frame frame() const;          // the bed as it is now
  // The bed of a packing blob, without a spec: easy axes as packed (no moments yet: their
  // direction is +easy axis, alpha its mean z component). Throws std::invalid_argument.
  static Frame packing_frame(const std::string& packing_blob);
  // A packing of a bed of spheres made elsewhere (a LAMMPS data file, docs/lammps.md): the
  // bodies at centre_m, at rest, the lid at the spec's final height, no contact springs
  // (their history is not in the file), the easy axes along axis_dir (unit) or, if it is
  // empty, along +z. The stage 1 figures are those of the bed as given. Throws
  // std::invalid_argument naming the spec key that does not fit.
  static std::string packing_of_bed(const Spec& spec, const std::vector<std::array<double, 3>>& centre_m,
                                    const std::vector<std::array<double, 3>>& axis_dir);
  Stage stage() const;
  const Summary& summary() const;
  const std::vector<Sample>& series(Stage s) const;
  const Engine& engine() const;

 private:
  Simulation();
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace magalign
