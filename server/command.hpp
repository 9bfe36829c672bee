// Runs a program (found on PATH, no shell) and collects what it prints: how the daemon
// talks to Slurm's command-line tools.
#pragma once

#include <string>
#include <vector>

namespace magalign {

struct CommandResult {
  int exit_code = -1;  // -1: could not start, killed by a signal, or timed out
  std::string out, err;
  bool ok() const { return exit_code == 0; }
  // "sbatch: exit 1: <the first line of stderr>", for errors.
  std::string describe(const std::string& program) const;
};

// argv[0] is looked up on PATH. Killed after timeout_s.
CommandResult run_command(const std::vector<std::string>& argv, double timeout_s);

}  // namespace magalign
