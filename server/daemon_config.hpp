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
  int http_threads = 32;
  bool help = false, version = false;
};

DaemonConfig default_daemon_config();

// A bad flag, value or config file; the message names it and says what is allowed.
class ConfigError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// args: argv without the program name.
DaemonConfig parse_daemon_args(const std::vector<std::string>& args);

extern const char* const kDaemonUsage;

}  // namespace magalign
