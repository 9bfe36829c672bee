// magalignd's settings: built-in defaults, then an optional JSON config file, then the
// command line (which wins). Parsing only; nothing here opens sockets or files other
// than the config file.
#pragma once

#include <filesystem>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "job_submission.hpp"
#include "slurm_executor.hpp"

namespace magalign {

struct DaemonConfig {
  std::string host = "127.0.0.1";
  int port = 8080;  // 0: pick a free port
  std::optional<std::filesystem::path> port_file;
  std::filesystem::path db = "./var/magalign.db";
  int workers = 1;  // set to the number of cores by default_daemon_config()
  std::filesystem::path web_root = "./web";
  double checkpoint_every_s = 30;
  ApiLimits limits;
  std::optional<bool> auth;  // unset: on unless host is a loopback address
  std::optional<long> rate_limit;  // requests per second per client, 0: none; unset: 100 with auth on, else 0
  int http_threads = 32;
  double http_header_timeout_s = 10;  // from a request's first byte to the end of its head
  double http_body_timeout_s = 30;    // from the end of the head to the end of the body
  std::optional<int> max_event_streams;  // all users together; unset: half of http_threads
  int max_event_streams_per_user = 8;    // per user (auth on) or per address
  std::vector<std::string> trusted_proxies;  // addresses whose X-Forwarded-For is believed
  std::vector<std::string> allowed_hosts;    // names the daemon answers to besides IP literals and localhost
  // Unclean restarts (kill -9, a crash, power loss) a job may be running at and still be
  // queued again; at the next it fails with the reason (docs/deploy.md).
  int max_crash_retries = 3;
  std::string executor = "local";  // or "slurm"
  SlurmOptions slurm;              // with executor "slurm"
  // How a job with engine "lammps" runs its deck ("{ranks}": the MPI ranks); empty: mpirun -np {ranks} lmp.
  std::vector<std::string> lammps_command;
  bool help = false, version = false;
};

DaemonConfig default_daemon_config();

// Whether the daemon asks for tokens: --auth when given, else on for any address but
// loopback (127.0.0.0/8, ::1, localhost).
bool auth_enabled(const DaemonConfig& c);
// --rate-limit when given, else 100 with auth on and none with auth off (one user).
long rate_limit(const DaemonConfig& c);
// --max-event-streams when given, else half of --http-threads: the other half always
// answers ordinary requests.
int max_event_streams(const DaemonConfig& c);

// A bad flag, value or config file; the message names it and says what is allowed.
class ConfigError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// A flag's value: an integer in [lo, hi], or a positive finite number; ConfigError
// naming flag otherwise.
long parse_long(const std::string& flag, const std::string& value, long lo, long hi);
double parse_positive(const std::string& flag, const std::string& value);

// args: argv without the program name.
DaemonConfig parse_daemon_args(const std::vector<std::string>& args);

extern const char* const kDaemonUsage;

}  // namespace magalign
