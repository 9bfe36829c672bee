// The daemon's one SQLite store (DESIGN §9): jobs, their state transitions, the sampled
// series, summaries, packings, checkpoints, frames with their pictures, and the users
// with their token hashes and quotas. Every write goes through this class, each in one
// transaction, behind one mutex; reads share the connection and the mutex.
#pragma once

#include <cstdint>
#include <filesystem>
#include <functional>
#include <map>
#include <mutex>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include "auth.hpp"
#include "job_resources.hpp"
#include "simulation.hpp"

struct sqlite3;

namespace magalign {

enum class JobState { queued, running, succeeded, failed, cancelled };
inline constexpr JobState kAllJobStates[] = {JobState::queued, JobState::running, JobState::succeeded,
                                             JobState::failed, JobState::cancelled};
const char* job_state_name(JobState s);
std::optional<JobState> parse_job_state(std::string_view name);
inline bool is_finished(JobState s) {
  return s == JobState::succeeded || s == JobState::failed || s == JobState::cancelled;
}

struct Transition {
  JobState state = JobState::queued;
  std::int64_t at_ms = 0;  // Unix time, milliseconds
  std::string note;        // why: "submitted", "started", "daemon shutdown", ...
};

struct JobRecord {
  std::int64_t id = 0;
  std::string name;
  std::optional<std::string> owner;  // the user who submitted it; unset: submitted with auth off
  std::string spec_json;  // the full resolved spec (spec_to_json)
  int priority = 0;
  JobState state = JobState::queued;
  Stage stage = Stage::packing;
  double progress = 0;          // 0..1
  std::optional<double> alpha;  // unset until stage 2 has begun
  std::optional<std::string> error;
  std::int64_t created_ms = 0;
  std::optional<std::int64_t> started_ms, finished_ms;
  bool has_packing = false;
  std::optional<std::string> summary_json;  // only once succeeded
  std::optional<std::int64_t> sweep_id;
  std::optional<std::int64_t> packing_from;  // stage 2 starts from this job's packing
  JobResources resources;
  std::vector<Transition> transitions;      // oldest first
};

struct StoredCheckpoint {
  std::string blob;  // Simulation::checkpoint()
  Stage stage = Stage::packing;
  long step = 0;
  double wall_s = 0;  // wall time the job had run when the checkpoint was taken
  std::int64_t at_ms = 0;
};

// The Slurm job that runs a job of the store: the latest of its submissions.
struct SlurmJobRecord {
  std::int64_t job = 0;
  std::int64_t slurm_id = 0;
  int submissions = 1;            // the first and every resubmission after a node failure
  bool cancel_requested = false;  // through the API: scancel it, and it ends cancelled
  bool operator==(const SlurmJobRecord&) const = default;
};

// Per-user overrides of the daemon's quotas; unset: the daemon's default.
struct UserQuota {
  std::optional<long> max_jobs;       // queued plus running
  std::optional<long> max_particles;  // per job
  std::optional<double> max_simulated_us;
};

struct UserRecord {
  std::string name;
  bool admin = false;
  UserQuota quota;
  std::int64_t created_ms = 0;
  std::optional<std::int64_t> revoked_ms;  // set: the user has no valid token
};

// A queued job as the queue needs it at start.
struct QueuedJob {
  std::int64_t id = 0;
  int priority = 0;
  std::string owner;  // "" for jobs without an owner
  bool operator==(const QueuedJob&) const = default;
};

// One sample with its index in the job's series of that stage (0, 1, ...).
struct SeriesRow {
  long index = 0;
  Sample sample;
};

// A stored frame of stage 2, without its arrays.
struct StoredFrame {
  long step = 0;  // stage 2 step
  double t_s = 0, alpha = 0;
  bool has_png = false;  // its snapshot picture is stored
};

// A sweep's jobs as create_sweep takes them: one per point, in order.
struct NewSweepJob {
  std::string name, spec_json;
  std::string values_json;                   // the point's axis values, a JSON array
  std::optional<std::size_t> packing_from;   // index of an earlier job of the sweep
  double work = 0;                           // its estimated sphere-steps
};
struct NewSweep {
  std::string name, definition_json;
  std::size_t packings = 0;  // jobs that pack their own bed
  int priority = 0;
  std::vector<NewSweepJob> jobs;
};
struct CreatedSweep {
  std::int64_t id = 0;
  std::vector<std::int64_t> job_ids;  // in the order of NewSweep::jobs
};
struct SweepJob {
  std::int64_t id = 0;
  JobState state = JobState::queued;
  double progress = 0;
  std::string values_json;
  std::optional<std::int64_t> packing_from;
  bool has_packing = false;
  std::optional<double> alpha_final;  // once succeeded
};
struct SweepRecord {
  std::int64_t id = 0;
  std::string name, definition_json;
  std::size_t packings_planned = 0;
  std::int64_t created_ms = 0;
  std::optional<std::string> owner;  // as JobRecord::owner
  std::vector<SweepJob> jobs;  // by id
};

// The database could not be opened, migrated or written; the message says which.
class StoreError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// create_job found a limit reached: max_queued_jobs (all users), max_jobs (the owner's
// queued plus running jobs) or max_user_sphere_steps (their estimated work together).
// name is the limit's config key.
class QueueFull : public std::runtime_error {
 public:
  QueueFull(std::string name, double limit, const std::string& message);
  std::string name;
  double limit;
};

class JobStore {
 public:
  // The schema this build writes; migrations 1..kSchemaVersion are applied on open.
  static const int kSchemaVersion;

  // exclusive: the daemon's store, the only one on its file. shared: a short-lived store
  // (magalignd user, backup) that may open the file of a running daemon; SQLite's locks
  // keep the two apart, and it migrates only when no daemon holds the file.
  enum class Open { exclusive, shared };

  // Creates the folder of path and the file when missing, locks it against a second
  // store (another daemon), sets WAL mode and a busy timeout, and migrates. Throws
  // StoreError (also for a database in use, or newer than this build; shared: also for a
  // running daemon's database that needs a migration).
  explicit JobStore(const std::filesystem::path& path, Open mode = Open::exclusive);
  ~JobStore();
  JobStore(const JobStore&) = delete;
  JobStore& operator=(const JobStore&) = delete;

  int schema_version();

  // Called after every committed state change, outside the store's lock, with the job
  // as it is after the change (without its transitions list).
  using TransitionListener = std::function<void(const JobRecord&, const Transition&)>;
  void set_transition_listener(TransitionListener listener);

  // Inserts a queued job; max_queued > 0 refuses (QueueFull) when that many are queued,
  // max_owner_active > 0 when the owner has that many queued or running, max_owner_work > 0
  // when the work of the owner's queued and running jobs (no owner: of all jobs without
  // one) and this job's would be more than that.
  std::int64_t create_job(const std::string& name, const std::string& spec_json, int priority,
                          std::size_t max_queued = 0, const std::optional<std::string>& owner = std::nullopt,
                          std::size_t max_owner_active = 0, const JobResources& resources = {}, double work = 0,
                          double max_owner_work = 0);

  // A sweep's jobs, all queued in one transaction (all or none; QueueFull as create_job).
  // A job with packing_from waits (queued_jobs leaves it out) until that job's packing is
  // stored.
  CreatedSweep create_sweep(const NewSweep& sweep, std::size_t max_queued = 0,
                            const std::optional<std::string>& owner = std::nullopt, std::size_t max_owner_active = 0,
                            double max_owner_work = 0);
  std::optional<SweepRecord> sweep(std::int64_t id);
  // Newest first; owner set: only that user's sweeps.
  std::vector<SweepRecord> list_sweeps(int limit, std::int64_t offset, const std::optional<std::string>& owner = std::nullopt);
  // Queued jobs that start from source's packing, to be queued once it is stored.
  std::vector<QueuedJob> followers_ready(std::int64_t source);
  // Queued jobs waiting for the packing of a job (source; none: any job) that ended without
  // one: they now pack their own bed. Returns them. (A deleted source sets packing_from
  // to NULL; its followers had been queued when its packing was stored.)
  std::vector<QueuedJob> release_followers(std::optional<std::int64_t> source);

  std::optional<JobRecord> job(std::int64_t id);
  struct JobPage {
    std::vector<JobRecord> jobs;  // newest first
    std::int64_t total = 0;       // all jobs matching the filter
  };
  // owner set: only that user's jobs.
  JobPage list_jobs(std::optional<JobState> state, int limit, std::int64_t offset,
                    const std::optional<std::string>& owner = std::nullopt);
  std::map<JobState, std::int64_t> count_by_state();
  // Queued jobs ready to run, highest priority first, then oldest first; not those
  // waiting for another job's packing.
  std::vector<QueuedJob> queued_jobs();

  // queued -> running; false (and no change) when the job is not queued any more.
  bool start_job(std::int64_t id, const std::string& note);
  void update_progress(std::int64_t id, Stage stage, double progress, std::optional<double> alpha);

  // Rows with an index already stored are replaced, so a repeated batch is harmless.
  void append_series(std::int64_t id, const std::vector<SeriesRow>& rows);
  // The job's whole series, both stages, becomes exactly these samples.
  void replace_series(std::int64_t id, const std::vector<Sample>& packing, const std::vector<Sample>& alignment);
  // From row offset on, at most limit rows (0: all).
  std::vector<Sample> series(std::int64_t id, Stage stage, std::int64_t offset = 0, std::int64_t limit = 0);
  long series_count(std::int64_t id, Stage stage);

  // A fresh start: drops the job's series, packing, checkpoint and frames, resets its stage,
  // progress and alpha.
  void reset_run(std::int64_t id);

  // Stores the packed bed and moves the job's stage to alignment.
  void save_packing(std::int64_t id, const std::string& blob);
  std::optional<std::string> packing(std::int64_t id);

  // Frames (encode_frame blobs) by stage 2 step. A frame already stored at that step is
  // kept, with its picture: a resumed run emits the same frames again.
  void save_frame(std::int64_t id, const StoredFrame& frame, const std::string& blob);
  std::vector<StoredFrame> frames(std::int64_t id);  // by step
  std::optional<std::string> frame_blob(std::int64_t id, long step);
  std::optional<std::string> frame_png(std::int64_t id, long step);
  // Nothing happens when the frame is gone (its job deleted or started over).
  void save_frame_png(std::int64_t id, long step, const std::string& png);
  // (job, step) of every frame still without a picture, e.g. after a crash.
  std::vector<std::pair<std::int64_t, long>> frames_without_png();

  // One checkpoint per job: the latest replaces the one before.
  void save_checkpoint(std::int64_t id, const StoredCheckpoint& checkpoint);
  std::optional<StoredCheckpoint> checkpoint(std::int64_t id);

  // Final transitions of a running job. The checkpoint is dropped: nothing to resume.
  // summary_json is what GET /summary answers (outcome_json); the table's columns
  // (alpha_final, t90_s, wall_time_s, particle_steps_per_s) are read from it, so a run
  // read back from its result folder is stored as the run itself would store it.
  void finish_succeeded(std::int64_t id, const std::string& summary_json);
  void finish_failed(std::int64_t id, const std::string& reason);
  void finish_cancelled(std::int64_t id, const std::string& note);
  // running -> queued, storing the checkpoint in the same transaction when given.
  void requeue(std::int64_t id, const std::string& note, const std::optional<StoredCheckpoint>& checkpoint);

  enum class CancelResult { not_found, cancelled, running, already_cancelled, finished };
  // A queued job becomes cancelled here; a running one is reported as running (its worker
  // stops it); finished ones are left alone.
  CancelResult cancel_if_queued(std::int64_t id);

  enum class DeleteResult { not_found, deleted, not_finished };
  // Removes a finished job and everything stored with it.
  DeleteResult delete_job(std::int64_t id);

  // The Slurm executor's record of its submissions, kept across restarts. A row goes with
  // its job.
  void save_slurm_job(const SlurmJobRecord& record);
  std::vector<SlurmJobRecord> slurm_jobs();  // by job id
  void forget_slurm_job(std::int64_t job);

  // At start: jobs left running by a crash go back to the queue with note, unless they
  // have been recovered so (a transition with note) max_crash_retries times already: those
  // fail with the reason, as the job may be what brings the daemon down.
  struct Recovery {
    std::vector<std::int64_t> requeued, failed;
  };
  Recovery recover_running(const std::string& note, int max_crash_retries);

  // Users. add_user throws StoreError when the name is taken; the others return false
  // for an unknown name. update_user writes admin and quota; set_token gives the user a
  // new token (also after a revoke); revoke_user leaves the user without one.
  void add_user(const UserRecord& user, const StoredToken& token);
  bool update_user(const UserRecord& user);
  bool set_token(const std::string& name, const StoredToken& token);
  bool revoke_user(const std::string& name);
  std::vector<UserRecord> users();  // by name
  std::optional<UserRecord> user(const std::string& name);
  // The user holding the token with this id, with the token's hash.
  std::optional<std::pair<UserRecord, StoredToken>> user_by_token(const std::string& token_id);

  // A consistent copy of the whole database at dest (SQLite's online backup: the daemon
  // may go on writing meanwhile), checked with PRAGMA integrity_check, written to a
  // temporary name and renamed.
  void backup_to(const std::filesystem::path& dest);

 private:
  class Statement;
  class Transaction;
  void exec(const char* sql);
  void migrate();
  JobRecord read_job_locked(std::int64_t id, bool with_transitions);
  void check_room_locked(std::size_t adding, std::size_t max_queued, const std::optional<std::string>& owner,
                         std::size_t max_owner_active, double adding_work = 0, double max_owner_work = 0);
  std::pair<std::int64_t, Transition> insert_job_locked(const std::string& name, const std::string& spec_json,
                                                        int priority, const std::optional<std::string>& owner,
                                                        const JobResources& resources, double work);
  std::vector<SweepRecord> read_sweeps_locked(std::optional<std::int64_t> id, const std::optional<std::string>& owner,
                                              int limit, std::int64_t offset);
  std::vector<UserRecord> read_users_locked(const std::string& where, const std::string& arg);
  std::optional<JobState> state_locked(std::int64_t id);
  Transition transition_locked(std::int64_t id, JobState to, const std::string& note);
  void notify(std::int64_t id, const Transition& t);
  void append_series_locked(std::int64_t id, const std::vector<SeriesRow>& rows);
  std::optional<std::string> frame_column(std::int64_t id, long step, const char* column);
  void save_checkpoint_locked(std::int64_t id, const StoredCheckpoint& c);
  void end_job(std::int64_t id, JobState state, const std::string& note, bool set_error);

  std::mutex mutex_;
  sqlite3* db_ = nullptr;
  int lock_fd_ = -1;  // flock on the database file: one store per file
  std::filesystem::path path_;
  TransitionListener listener_;
};

// Unix time now, in milliseconds.
std::int64_t now_ms();

}  // namespace magalign
