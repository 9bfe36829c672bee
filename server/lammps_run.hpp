// A run on LAMMPS (engine "lammps", docs/lammps.md): the spec's deck run by the configured
// command (mpirun -np RANKS lmp) in a folder, its series read as LAMMPS writes them, the
// bed it packs and its frames handed to the sink, so that the run ends in the sink as one of
// this engine's does. No HTTP and no SQLite here.
#pragma once

#include "run_driver.hpp"

namespace magalign {

// Stage 1 (when the run does not start from a packing) and stage 2 on LAMMPS. The bed LAMMPS
// packs becomes a packing (at rest, without contact springs), and stage 2 starts from it with
// the moments this engine draws from the seed, as from any packing. A stop request stops
// LAMMPS: the run is cancelled without a checkpoint and starts again when resumed.
RunOutcome drive_lammps_run(OpenedRun& run, RunSink& sink, const RunOptions& options);

}  // namespace magalign
