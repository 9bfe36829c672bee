// A one-node Slurm cluster on loopback for the tests of the Slurm executor: munged with
// its own key and socket, slurmctld and slurmd with a generated slurm.conf (free ports,
// this machine's CPUs, proctrack/linuxproc, task/none, no accounting), all in a temporary
// folder, started here and stopped (with every job cancelled) when the object goes.
// SLURM_CONF is set for this process, so the daemons started by the tests and the Slurm
// commands they run talk to this cluster. Needs root (SlurmUser=root) and the Debian
// packages slurm-wlm and munge (scripts/install-deps.sh).
#pragma once

#include <netinet/in.h>
#include <sys/socket.h>

#include <random>
#include <thread>

#include "daemon_harness.hpp"

namespace e2e {

// The program on PATH or in /usr/sbin, or "" when missing.
inline std::string find_program(const std::string& name) {
  std::string dirs = std::getenv("PATH") ? std::getenv("PATH") : "";
  dirs += ":/usr/sbin:/sbin";
  std::stringstream ss(dirs);
  for (std::string dir; std::getline(ss, dir, ':');)
    if (!dir.empty() && ::access((fs::path(dir) / name).c_str(), X_OK) == 0) return (fs::path(dir) / name).string();
  return "";
}

// What is missing to run a cluster here, or "" when nothing is.
inline std::string slurm_missing() {
  std::string missing;
  for (const char* p : {"munged", "slurmctld", "slurmd", "sbatch", "squeue", "scancel", "scontrol"})
    if (find_program(p).empty()) missing += std::string(missing.empty() ? "" : ", ") + p;
  return missing;
}

inline int free_port() {
  const int s = ::socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  ::bind(s, reinterpret_cast<sockaddr*>(&a), sizeof a);
  socklen_t len = sizeof a;
  ::getsockname(s, reinterpret_cast<sockaddr*>(&a), &len);
  ::close(s);
  return ntohs(a.sin_port);
}

// A Slurm command's stdout (stderr into the log), and whether it exited 0.
inline std::pair<bool, std::string> slurm_command(const std::vector<std::string>& argv, const fs::path& log) {
  const fs::path out = log.parent_path() / "command.out";
  std::error_code ec;
  fs::remove(out, ec);
  const pid_t pid = spawn(argv, out, log);
  const auto st = wait_exit(pid, 60s);
  return {st && WIFEXITED(*st) && WEXITSTATUS(*st) == 0, slurp(out)};
}

class SlurmCluster {
 public:
  SlurmCluster() {
    char host[256] = {};
    ::gethostname(host, sizeof host - 1);
    node_ = std::string(host).substr(0, std::string(host).find('.'));
    for (const char* d : {"state", "spool", "log"}) fs::create_directories(dir() / d);
    std::mt19937_64 rng(std::random_device{}());
    std::string key(1024, '\0');
    for (auto& c : key) c = static_cast<char>(rng());
    { std::ofstream(dir() / "munge.key", std::ios::binary) << key; }
    fs::permissions(dir() / "munge.key", fs::perms::owner_read);
    munged_ = spawn({find_program("munged"), "-F", "-f", "--socket=" + socket().string(),
                     "--key-file=" + (dir() / "munge.key").string(), "--log-file=" + (dir() / "log/munged.log").string(),
                     "--pid-file=" + (dir() / "munged.pid").string(), "--seed-file=" + (dir() / "munged.seed").string()},
                    dir() / "log/munged.out", dir() / "log/munged.out");
    if (!poll_until([&] { return fs::exists(socket()); }, 10s)) throw std::runtime_error("munged did not start: " + logs());
    write_conf();
    ::setenv("SLURM_CONF", conf().c_str(), 1);
    start_controller(true);
    slurmd_ = spawn({find_program("slurmd"), "-D", "-f", conf().string(), "-N", node_}, dir() / "log/slurmd.out",
                    dir() / "log/slurmd.out");
    if (!wait_node_idle(30s)) throw std::runtime_error("the node did not become idle: " + logs());
  }
  ~SlurmCluster() {
    command({"scancel", "--me"});
    poll_until([&] { return command({"squeue", "--me", "--noheader", "--states=RUNNING,COMPLETING"}).second.empty(); },
               20s, 200ms);
    for (pid_t* p : {&slurmd_, &slurmctld_, &munged_}) stop(*p);
    ::unsetenv("SLURM_CONF");
  }
  SlurmCluster(const SlurmCluster&) = delete;
  SlurmCluster& operator=(const SlurmCluster&) = delete;

  const fs::path& dir() const { return dir_.path(); }
  fs::path conf() const { return dir() / "slurm.conf"; }
  const std::string& node() const { return node_; }

  std::pair<bool, std::string> command(const std::vector<std::string>& argv) const {
    std::vector<std::string> a = argv;
    a[0] = find_program(a[0]);
    return slurm_command(a, dir() / "log/commands.log");
  }

  // Slurm's controller down and up again (it keeps its jobs in StateSaveLocation).
  void stop_controller() { stop(slurmctld_); }
  void start_controller(bool fresh = false) {
    std::vector<std::string> argv = {find_program("slurmctld"), "-D", "-f", conf().string()};
    if (fresh) argv.push_back("-i");
    slurmctld_ = spawn(argv, dir() / "log/slurmctld.out", dir() / "log/slurmctld.out");
    if (!poll_until([&] { return command({"sinfo", "--noheader"}).first; }, 30s, 200ms))
      throw std::runtime_error("slurmctld did not answer: " + logs());
  }

  // The node as a node failure leaves it: its jobs end NODE_FAIL. Then it is back.
  void fail_node() {
    command({"scontrol", "update", "NodeName=" + node_, "State=DOWN", "Reason=test"});
    command({"scontrol", "update", "NodeName=" + node_, "State=RESUME"});
    wait_node_idle(30s);
  }

  bool wait_node_idle(std::chrono::milliseconds timeout) const {
    return poll_until(
        [&] {
          const std::string s = command({"sinfo", "--noheader", "--format=%T"}).second;
          return s.rfind("idle", 0) == 0 || s.rfind("mixed", 0) == 0;
        },
        timeout, 200ms);
  }

  std::string logs() const {
    std::string s;
    for (const char* f : {"log/munged.out", "log/slurmctld.log", "log/slurmd.log", "log/commands.log"})
      s += std::string("\n---- ") + f + ":\n" + slurp(dir() / f).substr(0, 4000);
    return s;
  }

 private:
  fs::path socket() const { return dir() / "munge.sock"; }
  void write_conf() const {
    const unsigned cpus = std::max(1u, std::thread::hardware_concurrency());
    std::ofstream c(conf());
    c << "ClusterName=magtest\nSlurmctldHost=localhost\n"
      << "SlurmctldPort=" << free_port() << "\nSlurmdPort=" << free_port() << "\n"
      << "SlurmUser=root\nSlurmdUser=root\nAuthType=auth/munge\nCredType=cred/munge\n"
      << "AuthInfo=socket=" << socket().string() << "\n"
      << "StateSaveLocation=" << (dir() / "state").string() << "\nSlurmdSpoolDir=" << (dir() / "spool").string() << "\n"
      << "SlurmctldPidFile=" << (dir() / "slurmctld.pid").string() << "\nSlurmdPidFile=" << (dir() / "slurmd.pid").string()
      << "\nSlurmctldLogFile=" << (dir() / "log/slurmctld.log").string()
      << "\nSlurmdLogFile=" << (dir() / "log/slurmd.log").string() << "\n"
      << "ProctrackType=proctrack/linuxproc\nTaskPlugin=task/none\nSelectType=select/cons_tres\n"
      << "SelectTypeParameters=CR_CPU\nAccountingStorageType=accounting_storage/none\nJobCompType=jobcomp/none\n"
      << "MpiDefault=none\nReturnToService=2\nMinJobAge=600\nKillWait=5\nMessageTimeout=3\n"
      << "SchedulerParameters=sched_interval=1\n"
      << "NodeName=" << node_ << " NodeAddr=127.0.0.1 CPUs=" << cpus << " State=UNKNOWN\n"
      << "PartitionName=test Nodes=" << node_ << " Default=YES MaxTime=INFINITE State=UP\n";
  }
  static void stop(pid_t& pid) {
    if (pid <= 0) return;
    ::kill(pid, SIGTERM);
    if (!wait_exit(pid, 15s)) {
      ::kill(pid, SIGKILL);
      ::waitpid(pid, nullptr, 0);
    }
    pid = -1;
  }
  TempDir dir_;
  std::string node_;
  pid_t munged_ = -1, slurmctld_ = -1, slurmd_ = -1;
};

}  // namespace e2e
