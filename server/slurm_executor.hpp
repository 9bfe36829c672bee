// Jobs run as Slurm batch jobs (DESIGN §13, docs/deploy.md "Running on a Slurm cluster").
// A submit thread takes job ids from the same fair queue as the local pool, writes the
// job's folder under the shared workdir and submits it with sbatch; the batch job runs
// `magalign run` (or `magalign resume` when the folder holds a checkpoint) into that folder.
// A poll thread follows every submitted job with squeue and reads its folder back through
// ResultFolder into the store with a StoreSink, as it grows and when it ends, so a job
// run on the cluster is stored as a local run stores it. The Slurm id of each job is in
// the store: a restarted daemon finds its jobs again. No accounting (sacct) is needed:
// squeue lists a finished job for MinJobAge seconds, and a job that Slurm no longer lists
// is judged by its folder.
#pragma once

#include <condition_variable>
#include <cstdint>
#include <filesystem>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <string_view>
#include <thread>
#include <vector>

#include "command.hpp"
#include "event_hub.hpp"
#include "executor.hpp"
#include "job_queue.hpp"
#include "job_store.hpp"

namespace magalign {

struct SlurmOptions {
  std::filesystem::path workdir;         // shared by the daemon and the nodes; one folder per job
  std::string partition, account;        // empty: Slurm's default
  int time_limit_min = 60;               // a job's resources.time_limit_min wins
  int cpus = 1;                          // a job's resources.cpus wins
  std::vector<std::string> sbatch_options;  // added to every sbatch call
  std::string magalign = "magalign";     // the command-line tool as the nodes find it
  double poll_every_s = 2;
  int max_submissions = 4;               // per job: the first, then resubmissions after a lost run
  int max_jobs = 100;                    // submitted at once (pending or running)
  double checkpoint_every_s = 30;        // magalign run --checkpoint-every
  std::vector<std::string> lammps_command;  // magalign run --lammps-command (engine "lammps"); empty: its default
  double command_timeout_s = 60;         // for one sbatch, squeue or scancel
};

// What a Slurm job state (squeue %T) means for its job.
enum class SlurmFate {
  waiting,    // PENDING, REQUEUED, ...: queued
  running,    // RUNNING, COMPLETING, ...: running; its folder is read as it grows
  ended,      // COMPLETED, FAILED, OUT_OF_MEMORY, ...: the folder's summary says how
  cancelled,  // CANCELLED: through the API, or scancel from outside
  lost,       // TIMEOUT, NODE_FAIL, PREEMPTED, BOOT_FAIL: resubmitted from the checkpoint
};
SlurmFate slurm_fate(std::string_view state);

struct SlurmJobState {
  std::string state, reason;
  bool operator==(const SlurmJobState&) const = default;
};
// squeue --format=%i|%T|%r output -> Slurm id -> state. Lines that do not parse are skipped.
std::map<std::int64_t, SlurmJobState> parse_squeue(const std::string& text);

// The Slurm job name: magalign-<id>-<owner>, or magalign-<id> for a job without an owner.
std::string slurm_job_name(std::int64_t job, const std::optional<std::string>& owner);

class SlurmExecutor : public Executor {
 public:
  using Log = std::function<void(const std::string&)>;
  // Reads the Slurm jobs of an earlier run of the daemon from the store.
  SlurmExecutor(JobStore& store, JobQueue& queue, EventHub& hub, SlurmOptions options, Log log);
  ~SlurmExecutor() override;

  void start() override;
  // The Slurm jobs go on; the next start follows them again.
  void stop() override;
  // scancel at the next poll; the job ends cancelled when Slurm says so.
  bool cancel(std::int64_t id) override;
  int busy() const override;
  int size() const override { return options_.max_jobs; }
  nlohmann::json health() const override;
  std::string metrics_text() const override;
  // {"slurm": {"job_id", "state", "reason", "submissions"}} while it is in Slurm, or
  // {"slurm": {"job_id": null, "waiting": WHY}} while Slurm does not take it.
  nlohmann::json job_json(std::int64_t id) const override;

  struct Tracked;

 private:
  void submit_loop(std::stop_token stop);
  void poll_loop(std::stop_token stop);
  // false: Slurm did not take it (the error is kept); the job stays queued.
  bool submit(const JobRecord& job, Tracked& tracked, const std::string& why);
  void poll();
  void follow(Tracked& t, const std::optional<SlurmJobState>& slurm);
  void forget(std::int64_t id);
  CommandResult slurm(const std::vector<std::string>& argv);
  std::filesystem::path folder_of(std::int64_t id) const;

  JobStore& store_;
  JobQueue& queue_;
  EventHub& hub_;
  SlurmOptions options_;
  Log log_;
  mutable std::mutex mutex_;
  std::condition_variable_any room_;  // a tracked job was forgotten
  std::map<std::int64_t, std::unique_ptr<Tracked>> tracked_;  // job id ->
  bool reachable_ = true;
  std::string last_error_;
  std::int64_t last_error_ms_ = 0, errors_total_ = 0;
  std::optional<std::int64_t> waiting_to_submit_;  // a job Slurm has not taken yet
  std::jthread submitter_, poller_;
};

}  // namespace magalign
