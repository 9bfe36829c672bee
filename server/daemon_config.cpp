#include "daemon_config.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <functional>
#include <limits>
#include <sstream>
#include <thread>

#include <nlohmann/json.hpp>

#include "parse_number.hpp"
#include "result_files.hpp"

namespace magalign {

using nlohmann::json;

const char* const kDaemonUsage = R"(magalignd - the magalign job service (REST API, queue, workers, SQLite store)

Usage: magalignd [options]

Options (each also a key of the --config file, without the dashes and with _ for -):
  --listen HOST:PORT         address to listen on (default 127.0.0.1:8080); port 0 picks
                             a free port
  --port-file PATH           write the port number to PATH once listening
  --db PATH                  SQLite database, created with its folder (default
                             ./var/magalign.db)
  --workers N                worker threads, one job each (default: the number of cores)
  --web-root DIR             static files served at / when DIR exists (default ./web)
  --checkpoint-every SECONDS wall time between checkpoints of a running job (default 30)
  --max-particles N          largest particles.count accepted (default 100000)
  --max-simulated-us US      largest simulated time accepted, stage 1 estimate plus
                             alignment.duration_us, in microseconds (default 20000)
  --max-body-bytes N         largest request body (default 1048576)
  --max-queued-jobs N        most jobs waiting, all users together; more answers 429
                             (default 1000)
  --max-jobs N               most queued plus running jobs per user (auth on); more
                             answers 429 (default 100). --max-particles, --max-simulated-us
                             and --max-jobs are the defaults of every user's quota (see
                             magalignd user)
  --auth on|off              require an API token (Authorization: Bearer TOKEN) on every
                             route but /api/v1/health and /api/v1/openapi.json (default:
                             on, except on a loopback address: off)
  --rate-limit N             requests per second per user (or per address without a
                             token), bursts up to 2 s of it; more answers 429 with
                             Retry-After; 0 turns it off (default: 100 with auth on,
                             0 with auth off)
  --http-threads N           threads answering HTTP; an open event stream holds one
                             (default 32). A thread only takes a request once all of it
                             has arrived, so slow clients hold none
  --http-header-timeout S    seconds from a request's first byte to the end of its
                             headers; later answers 408 and closes (default 10)
  --http-body-timeout S      seconds from the end of the headers to the end of the body
                             (default 30)
  --max-event-streams N      open event streams, all users together; more answer 503
                             with Retry-After (default: half of --http-threads)
  --max-event-streams-per-user N
                             open event streams per user, or per address with auth off
                             (default 8)
  --trusted-proxy ADDRS      comma-separated addresses of reverse proxies whose
                             X-Forwarded-For names the client (default none: the
                             header is ignored)
  --allowed-hosts NAMES      comma-separated host names the daemon is reached by (a
                             proxy's public name); IP addresses and localhost are always
                             accepted, any other Host header answers 421 (against DNS
                             rebinding)
  --lammps-command CMD       how a job with engine "lammps" runs its deck, split at
                             spaces, {ranks} the MPI ranks (default: mpirun -np {ranks} lmp)
  --max-spheres N            a job's largest estimated cost (docs/deploy.md, "Limits"),
  --max-steps N              each refused with 400 naming it: spheres (bodies x spheres
  --max-pairs N              per body; default 300000), time steps of both stages from
  --max-frames N             the resolved dt (1e9), neighbour-list pairs (5e7), stage 2
  --max-samples N            frames (2000), series rows (2e6), grid cells (2e7), MB of
  --max-grid-cells N         memory while it runs (4000) and MB kept in the store (2000)
  --max-memory-mb MB
  --max-stored-mb MB
  --max-user-sphere-steps N  the estimated sphere-steps (spheres x steps) of a user's
                             queued and running jobs together; a job over it alone is a
                             400, one that takes the user's jobs over it a 429 (1e14)
  --max-crash-retries N      unclean restarts a running job is queued again after; at the
                             next it fails with the reason (default 3)
  --max-time-limit-min N     largest resources.time_limit_min a job may ask for (default
                             10080, a week)
  --max-cpus N               largest resources.cpus a job may ask for (default 64)
  --executor local|slurm     where jobs run: this machine's worker threads (default), or
                             a Slurm cluster, each job a batch job running 'magalign run'
                             (docs/deploy.md, "Running on a Slurm cluster")
  --slurm-workdir DIR        a folder the daemon and the nodes share; one job-ID folder
                             per job (needed with --executor slurm)
  --slurm-partition NAME     sbatch --partition (default: Slurm's)
  --slurm-account NAME       sbatch --account (default: Slurm's)
  --slurm-time-limit-min N   sbatch --time of a job without resources.time_limit_min
                             (default 60)
  --slurm-cpus N             sbatch --cpus-per-task of a job without resources.cpus
                             (default 1)
  --slurm-sbatch-options S   more sbatch options, split at spaces (default none)
  --slurm-magalign PATH      the magalign command on the nodes (default magalign)
  --slurm-poll-s SECONDS     how often squeue is asked and the job folders read (default 2)
  --slurm-max-submissions N  submissions of one job, counting resubmissions after
                             TIMEOUT, NODE_FAIL or PREEMPTED (default 4)
  --slurm-max-jobs N         jobs submitted to Slurm at once; more wait in the daemon's
                             fair queue (default 100)
  --config FILE              a JSON object of the settings above, e.g.
                             {"listen": "0.0.0.0:8080", "workers": 4, "max_particles": 50000};
                             options given on the command line win
  --help                     print this and exit
  --version                  print the version and exit

Users and backups (on the same --db, also while a daemon runs on it; --config is read
for its "db" key):
  magalignd user add NAME [--admin] [--max-jobs N] [--max-particles N] [--max-simulated-us US]
                             add a user; prints its API token, shown only this once
  magalignd user set NAME [--admin | --no-admin] [--max-jobs N|default] ...
                             change a user's role or quota (default: the daemon's)
  magalignd user token NAME  a new token for NAME (the old one stops working)
  magalignd user revoke NAME the user's token stops working; its jobs stay
  magalignd user list        name, role, quota, state
  magalignd backup DEST      a consistent copy of the database at DEST (SQLite's online
                             backup)

Once listening it prints "magalignd listening on http://HOST:PORT" to stdout.
SIGTERM or SIGINT: running jobs are checkpointed and put back in the queue, then it exits 0;
the next start resumes them. The API is described in docs/api.md and served as an OpenAPI
document at /api/v1/openapi.json.

Exit codes: 0 stopped by a signal (or --help/--version), 1 cannot open the database or
listen, 2 bad options or config file.
)";

DaemonConfig default_daemon_config() {
  DaemonConfig c;
  c.workers = std::max(1u, std::thread::hardware_concurrency());
  return c;
}

bool auth_enabled(const DaemonConfig& c) {
  if (c.auth) return *c.auth;
  const bool loopback = c.host == "localhost" || c.host == "::1" || c.host.rfind("127.", 0) == 0;
  return !loopback;
}

long rate_limit(const DaemonConfig& c) { return c.rate_limit.value_or(auth_enabled(c) ? 100 : 0); }

int max_event_streams(const DaemonConfig& c) { return c.max_event_streams.value_or(c.http_threads / 2); }

long parse_long(const std::string& flag, const std::string& v, long lo, long hi) {
  const auto x = whole_number_in<long>(v, lo, hi);
  if (!x)
    throw ConfigError(flag + " needs an integer in [" + std::to_string(lo) + ", " + std::to_string(hi) + "], got \"" +
                      v + "\"");
  return *x;
}

double parse_positive(const std::string& flag, const std::string& v) {
  const auto x = number_in(v, 0, std::numeric_limits<double>::max());
  if (!x || *x == 0) throw ConfigError(flag + " needs a positive number, got \"" + v + "\"");
  return *x;
}

namespace {

std::vector<std::string> split_list(const std::string& v) {
  std::vector<std::string> out;
  std::string item;
  std::istringstream in(v);
  while (std::getline(in, item, ',')) {
    item.erase(0, item.find_first_not_of(" \t"));
    item.erase(item.find_last_not_of(" \t") + 1);
    if (!item.empty()) out.push_back(item);
  }
  return out;
}

void parse_listen(DaemonConfig& c, const std::string& flag, const std::string& v) {
  const auto colon = v.rfind(':');
  if (colon == std::string::npos || colon == 0)
    throw ConfigError(flag + " needs HOST:PORT, e.g. 127.0.0.1:8080 (port 0 picks a free one), got \"" + v + "\"");
  c.host = v.substr(0, colon);
  if (c.host.size() > 2 && c.host.front() == '[' && c.host.back() == ']') c.host = c.host.substr(1, c.host.size() - 2);
  c.port = static_cast<int>(parse_long(flag + " port", v.substr(colon + 1), 0, 65535));
}

struct Option {
  const char* flag;  // "--listen"; the config key is the same without dashes, '-' -> '_'
  const char* key;
  std::function<void(DaemonConfig&, const std::string& flag, const std::string& value)> set;
};

constexpr long kMinutesPerYear = 525600, kMaxCpus = 4096;

// An integer option in [1, hi] at c.*part.*field.
template <class Part>
Option int_option(const char* flag, const char* key, Part DaemonConfig::*part, int Part::*field, long hi) {
  return {flag, key, [=](DaemonConfig& c, const std::string& f, const std::string& v) {
            (c.*part).*field = static_cast<int>(parse_long(f, v, 1, hi));
          }};
}

std::vector<std::string> split_words(const std::string& v) {
  std::vector<std::string> out;
  std::istringstream words(v);
  for (std::string w; words >> w;) out.push_back(w);
  return out;
}

// A limit of a job's estimated cost: a positive number (1e6 is fine).
Option cost_option(const char* flag, const char* key, double ApiLimits::*field) {
  return {flag, key, [=](DaemonConfig& c, const std::string& f, const std::string& v) {
            c.limits.*field = parse_positive(f, v);
          }};
}

// A text option of the Slurm executor.
template <class T>
Option text_option(const char* flag, const char* key, T SlurmOptions::*field) {
  return {flag, key, [=](DaemonConfig& c, const std::string&, const std::string& v) { c.slurm.*field = T(v); }};
}

const std::vector<Option>& options() {
  static const std::vector<Option> all = {
      {"--listen", "listen", parse_listen},
      {"--port-file", "port_file", [](DaemonConfig& c, const std::string&, const std::string& v) { c.port_file = v; }},
      {"--db", "db", [](DaemonConfig& c, const std::string&, const std::string& v) { c.db = v; }},
      {"--workers", "workers",
       [](DaemonConfig& c, const std::string& f, const std::string& v) { c.workers = int(parse_long(f, v, 1, 1024)); }},
      {"--web-root", "web_root", [](DaemonConfig& c, const std::string&, const std::string& v) { c.web_root = v; }},
      {"--checkpoint-every", "checkpoint_every_s",
       [](DaemonConfig& c, const std::string& f, const std::string& v) { c.checkpoint_every_s = parse_positive(f, v); }},
      {"--max-particles", "max_particles",
       [](DaemonConfig& c, const std::string& f, const std::string& v) {
         c.limits.max_particles = int(parse_long(f, v, 1, 2000000));
       }},
      {"--max-simulated-us", "max_simulated_us",
       [](DaemonConfig& c, const std::string& f, const std::string& v) {
         c.limits.max_simulated_us = parse_positive(f, v);
       }},
      {"--max-body-bytes", "max_body_bytes",
       [](DaemonConfig& c, const std::string& f, const std::string& v) {
         c.limits.max_body_bytes = std::size_t(parse_long(f, v, 64, 1L << 30));
       }},
      {"--max-queued-jobs", "max_queued_jobs",
       [](DaemonConfig& c, const std::string& f, const std::string& v) {
         c.limits.max_queued_jobs = std::size_t(parse_long(f, v, 1, 10000000));
       }},
      {"--max-jobs", "max_jobs",
       [](DaemonConfig& c, const std::string& f, const std::string& v) {
         c.limits.max_jobs = std::size_t(parse_long(f, v, 1, 10000000));
       }},
      {"--auth", "auth",
       [](DaemonConfig& c, const std::string& f, const std::string& v) {
         if (v != "on" && v != "off") throw ConfigError(f + " needs on or off, got \"" + v + "\"");
         c.auth = v == "on";
       }},
      {"--rate-limit", "rate_limit",
       [](DaemonConfig& c, const std::string& f, const std::string& v) { c.rate_limit = parse_long(f, v, 0, 1000000); }},
      int_option("--max-time-limit-min", "max_time_limit_min", &DaemonConfig::limits, &ApiLimits::max_time_limit_min,
                 kMinutesPerYear),
      int_option("--max-cpus", "max_cpus", &DaemonConfig::limits, &ApiLimits::max_cpus, kMaxCpus),
      cost_option("--max-spheres", "max_spheres", &ApiLimits::max_spheres),
      cost_option("--max-steps", "max_steps", &ApiLimits::max_steps),
      cost_option("--max-pairs", "max_pairs", &ApiLimits::max_pairs),
      cost_option("--max-frames", "max_frames", &ApiLimits::max_frames),
      cost_option("--max-samples", "max_samples", &ApiLimits::max_samples),
      cost_option("--max-grid-cells", "max_grid_cells", &ApiLimits::max_grid_cells),
      cost_option("--max-memory-mb", "max_memory_mb", &ApiLimits::max_memory_mb),
      cost_option("--max-stored-mb", "max_stored_mb", &ApiLimits::max_stored_mb),
      cost_option("--max-user-sphere-steps", "max_user_sphere_steps", &ApiLimits::max_user_sphere_steps),
      {"--max-crash-retries", "max_crash_retries",
       [](DaemonConfig& c, const std::string& f, const std::string& v) {
         c.max_crash_retries = int(parse_long(f, v, 0, 100));
       }},
      {"--executor", "executor",
       [](DaemonConfig& c, const std::string& f, const std::string& v) {
         if (v != "local" && v != "slurm") throw ConfigError(f + " needs local or slurm, got \"" + v + "\"");
         c.executor = v;
       }},
      text_option("--slurm-workdir", "slurm_workdir", &SlurmOptions::workdir),
      text_option("--slurm-partition", "slurm_partition", &SlurmOptions::partition),
      text_option("--slurm-account", "slurm_account", &SlurmOptions::account),
      int_option("--slurm-time-limit-min", "slurm_time_limit_min", &DaemonConfig::slurm, &SlurmOptions::time_limit_min,
                 kMinutesPerYear),
      int_option("--slurm-cpus", "slurm_cpus", &DaemonConfig::slurm, &SlurmOptions::cpus, kMaxCpus),
      {"--slurm-sbatch-options", "slurm_sbatch_options",
       [](DaemonConfig& c, const std::string&, const std::string& v) { c.slurm.sbatch_options = split_words(v); }},
      text_option("--slurm-magalign", "slurm_magalign", &SlurmOptions::magalign),
      {"--slurm-poll-s", "slurm_poll_s",
       [](DaemonConfig& c, const std::string& f, const std::string& v) { c.slurm.poll_every_s = parse_positive(f, v); }},
      int_option("--slurm-max-submissions", "slurm_max_submissions", &DaemonConfig::slurm, &SlurmOptions::max_submissions,
                 100),
      int_option("--slurm-max-jobs", "slurm_max_jobs", &DaemonConfig::slurm, &SlurmOptions::max_jobs, 100000),
      {"--lammps-command", "lammps_command",
       [](DaemonConfig& c, const std::string& f, const std::string& v) {
         c.lammps_command = split_words(v);
         if (c.lammps_command.empty()) throw ConfigError(f + " needs a command, e.g. \"mpirun -np {ranks} lmp\"");
         c.slurm.lammps_command = c.lammps_command;
       }},
      {"--http-threads", "http_threads",
       [](DaemonConfig& c, const std::string& f, const std::string& v) {
         c.http_threads = int(parse_long(f, v, 2, 1024));
       }},
      {"--http-header-timeout", "http_header_timeout_s",
       [](DaemonConfig& c, const std::string& f, const std::string& v) { c.http_header_timeout_s = parse_positive(f, v); }},
      {"--http-body-timeout", "http_body_timeout_s",
       [](DaemonConfig& c, const std::string& f, const std::string& v) { c.http_body_timeout_s = parse_positive(f, v); }},
      {"--max-event-streams", "max_event_streams",
       [](DaemonConfig& c, const std::string& f, const std::string& v) {
         c.max_event_streams = int(parse_long(f, v, 0, 1023));
       }},
      {"--max-event-streams-per-user", "max_event_streams_per_user",
       [](DaemonConfig& c, const std::string& f, const std::string& v) {
         c.max_event_streams_per_user = int(parse_long(f, v, 1, 1023));
       }},
      {"--trusted-proxy", "trusted_proxy",
       [](DaemonConfig& c, const std::string&, const std::string& v) { c.trusted_proxies = split_list(v); }},
      {"--allowed-hosts", "allowed_hosts",
       [](DaemonConfig& c, const std::string&, const std::string& v) { c.allowed_hosts = split_list(v); }},
  };
  return all;
}

const Option* find_flag(const std::string& flag) {
  for (const auto& o : options())
    if (flag == o.flag) return &o;
  return nullptr;
}

std::string known_keys() {
  std::string s;
  for (const auto& o : options()) s += (s.empty() ? "" : ", ") + std::string(o.key);
  return s;
}

void apply_config_file(DaemonConfig& c, const std::filesystem::path& path) {
  std::string text;
  try {
    text = read_file(path);
  } catch (const FileError& e) {
    throw ConfigError(std::string("--config: ") + e.what());
  }
  const json j = json::parse(text, nullptr, false);
  if (j.is_discarded() || !j.is_object())
    throw ConfigError("--config " + path.string() + ": expected a JSON object of settings, e.g. {\"workers\": 4}");
  for (const auto& [key, value] : j.items()) {
    const Option* opt = nullptr;
    for (const auto& o : options())
      if (key == o.key) opt = &o;
    if (!opt) throw ConfigError("--config " + path.string() + ": unknown key \"" + key + "\"; the keys are " + known_keys());
    if (!value.is_string() && !value.is_number())
      throw ConfigError("--config " + path.string() + ": \"" + key + "\" must be a string or a number");
    std::string v = value.is_string() ? value.get<std::string>() : value.dump();
    if (value.is_number_float() && std::floor(value.get<double>()) == value.get<double>() &&
        std::abs(value.get<double>()) < 1e15)
      v = std::to_string(static_cast<long long>(value.get<double>()));  // 4.0 counts as 4
    opt->set(c, "\"" + key + "\" in " + path.string(), v);
  }
}

}  // namespace

DaemonConfig parse_daemon_args(const std::vector<std::string>& args) {
  DaemonConfig c = default_daemon_config();
  // flag, value pairs in order; --config is applied first so the command line wins.
  std::vector<std::pair<std::string, std::string>> given;
  std::optional<std::string> config;
  for (std::size_t i = 0; i < args.size(); ++i) {
    std::string flag = args[i], value;
    bool has_value = false;
    if (auto eq = flag.find('='); flag.rfind("--", 0) == 0 && eq != std::string::npos) {
      value = flag.substr(eq + 1);
      flag = flag.substr(0, eq);
      has_value = true;
    }
    if (flag == "--help" || flag == "-h") {
      c.help = true;
      continue;
    }
    if (flag == "--version") {
      c.version = true;
      continue;
    }
    if (flag != "--config" && !find_flag(flag))
      throw ConfigError((flag.rfind("-", 0) == 0 ? "unknown option " : "unexpected argument ") + flag +
                        "; see magalignd --help");
    if (!has_value) {
      if (i + 1 >= args.size()) throw ConfigError(flag + " needs a value; see magalignd --help");
      value = args[++i];
    }
    if (flag == "--config") config = value;
    else given.emplace_back(flag, value);
  }
  if (config) apply_config_file(c, *config);
  for (const auto& [flag, value] : given) find_flag(flag)->set(c, flag, value);
  if (max_event_streams(c) >= c.http_threads)
    throw ConfigError("--max-event-streams (" + std::to_string(max_event_streams(c)) +
                      ") must be below --http-threads (" + std::to_string(c.http_threads) +
                      "): the threads left answer every other request");
  if (c.executor == "slurm" && c.slurm.workdir.empty())
    throw ConfigError("--executor slurm needs --slurm-workdir DIR, a folder the daemon and the nodes share");
  c.slurm.checkpoint_every_s = c.checkpoint_every_s;
  return c;
}

}  // namespace magalign
