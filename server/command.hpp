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

// A program that runs beside the caller (argv[0] looked up on PATH, no shell), in the folder
// dir, what it prints going to log_file, in a process group of its own so that stopping it
// stops what it started (the ranks of an mpirun). extra_env: NAME=VALUE added to the
// environment. Throws std::runtime_error if it cannot start. The destructor stops it.
class ChildProcess {
 public:
  ChildProcess(const std::vector<std::string>& argv, const std::string& dir, const std::string& log_file,
               const std::vector<std::string>& extra_env = {});
  ChildProcess(const ChildProcess&) = delete;
  ChildProcess& operator=(const ChildProcess&) = delete;
  ~ChildProcess();
  // Its exit code once it has ended (-1: killed by a signal), or -2 while it runs.
  int poll();
  // SIGTERM to its group, SIGKILL after grace_s, and waits for it.
  void stop(double grace_s = 2);

 private:
  int pid_ = -1;
  int exit_code_ = -2;
};

}  // namespace magalign
