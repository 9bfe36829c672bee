#include "job_store.hpp"

#include <fcntl.h>
#include <sqlite3.h>
#include <sys/file.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>

#include <nlohmann/json.hpp>

#include "result_files.hpp"
#include "series_columns.hpp"

namespace magalign {

using nlohmann::json;

namespace {

// Numbered migrations: entry i takes the schema from version i to i + 1. Never edit one
// that has shipped; add the next.
const char* const kMigrations[] = {
    // 1: the first schema.
    R"sql(
CREATE TABLE jobs (
  id INTEGER PRIMARY KEY AUTOINCREMENT,
  name TEXT NOT NULL,
  spec_json TEXT NOT NULL,
  priority INTEGER NOT NULL DEFAULT 0,
  state TEXT NOT NULL CHECK (state IN ('queued', 'running', 'succeeded', 'failed', 'cancelled')),
  stage INTEGER NOT NULL DEFAULT 1,
  progress REAL NOT NULL DEFAULT 0,
  alpha REAL,
  error TEXT,
  created_ms INTEGER NOT NULL,
  started_ms INTEGER,
  finished_ms INTEGER
);
CREATE INDEX jobs_by_state ON jobs (state, priority DESC, id);
CREATE TABLE transitions (
  id INTEGER PRIMARY KEY AUTOINCREMENT,
  job_id INTEGER NOT NULL REFERENCES jobs (id) ON DELETE CASCADE,
  state TEXT NOT NULL,
  at_ms INTEGER NOT NULL,
  note TEXT NOT NULL
);
CREATE INDEX transitions_by_job ON transitions (job_id, id);
CREATE TABLE series (
  job_id INTEGER NOT NULL REFERENCES jobs (id) ON DELETE CASCADE,
  stage INTEGER NOT NULL,
  idx INTEGER NOT NULL,
  t_s REAL,
  step INTEGER NOT NULL,
  alpha REAL,
  p2 REAL,
  ke_trans_J REAL,
  ke_rot_J REAL,
  e_zeeman_J REAL,
  e_dipolar_J REAL,
  e_elastic_J REAL,
  e_gravity_J REAL,
  coordination REAL,
  max_overlap_d REAL,
  sliding_fraction REAL,
  bed_height_d REAL,
  packing_fraction REAL,
  lid_height_d REAL,
  rms_speed_m_s REAL,
  PRIMARY KEY (job_id, stage, idx)
) WITHOUT ROWID;
CREATE TABLE summaries (
  job_id INTEGER PRIMARY KEY REFERENCES jobs (id) ON DELETE CASCADE,
  summary_json TEXT NOT NULL,
  alpha_final REAL,
  t90_s REAL,
  wall_time_s REAL,
  particle_steps_per_s REAL
);
CREATE TABLE packings (
  job_id INTEGER PRIMARY KEY REFERENCES jobs (id) ON DELETE CASCADE,
  blob BLOB NOT NULL,
  created_ms INTEGER NOT NULL
);
CREATE TABLE checkpoints (
  job_id INTEGER PRIMARY KEY REFERENCES jobs (id) ON DELETE CASCADE,
  stage INTEGER NOT NULL,
  step INTEGER NOT NULL,
  wall_s REAL NOT NULL,
  blob BLOB NOT NULL,
  created_ms INTEGER NOT NULL
);
)sql",
    // 2: frames of stage 2 (positions and moment directions, Frame's binary encoding) and
    // their pictures.
    R"sql(
CREATE TABLE frames (
  job_id INTEGER NOT NULL REFERENCES jobs (id) ON DELETE CASCADE,
  step INTEGER NOT NULL,
  t_s REAL NOT NULL,
  alpha REAL NOT NULL,
  blob BLOB NOT NULL,
  png BLOB,
  created_ms INTEGER NOT NULL,
  UNIQUE (job_id, step)
);
)sql",
    // 3: sweeps; a job's place in its sweep, and the job whose packing it starts from.
    R"sql(
CREATE TABLE sweeps (
  id INTEGER PRIMARY KEY AUTOINCREMENT,
  name TEXT NOT NULL,
  definition_json TEXT NOT NULL,
  packings INTEGER NOT NULL,
  created_ms INTEGER NOT NULL
);
ALTER TABLE jobs ADD COLUMN sweep_id INTEGER REFERENCES sweeps (id);
ALTER TABLE jobs ADD COLUMN sweep_values TEXT;
ALTER TABLE jobs ADD COLUMN packing_from INTEGER REFERENCES jobs (id) ON DELETE SET NULL;
CREATE INDEX jobs_by_sweep ON jobs (sweep_id, id);
CREATE INDEX jobs_by_packing_from ON jobs (packing_from);
)sql",
    // 4: users with their token hashes and quota overrides; every job's and sweep's owner
    // (NULL: submitted before auth existed, or with auth off).
    R"sql(
CREATE TABLE users (
  name TEXT PRIMARY KEY,
  admin INTEGER NOT NULL DEFAULT 0,
  token_id TEXT UNIQUE,
  token_salt TEXT,
  token_hash TEXT,
  max_jobs INTEGER,
  max_particles INTEGER,
  max_simulated_us REAL,
  created_ms INTEGER NOT NULL,
  revoked_ms INTEGER
);
ALTER TABLE jobs ADD COLUMN owner TEXT;
ALTER TABLE sweeps ADD COLUMN owner TEXT;
CREATE INDEX jobs_by_owner ON jobs (owner, state);
)sql",
    // 5: per-job resources for a cluster (NULL: the daemon's default), and the Slurm job
    // that runs each job submitted to Slurm.
    R"sql(
ALTER TABLE jobs ADD COLUMN time_limit_min INTEGER;
ALTER TABLE jobs ADD COLUMN cpus INTEGER;
CREATE TABLE slurm_jobs (
  job_id INTEGER PRIMARY KEY REFERENCES jobs (id) ON DELETE CASCADE,
  slurm_id INTEGER NOT NULL,
  submissions INTEGER NOT NULL,
  cancel_requested INTEGER NOT NULL DEFAULT 0
);
)sql",
    // 6: each job's estimated work (sphere-steps), which a user's queued and running jobs
    // are bounded by together (NULL for jobs from before: counted as none).
    R"sql(
ALTER TABLE jobs ADD COLUMN work REAL;
)sql",
    // 7: the moments' alignment and magnetisation in the series (NULL for older rows).
    R"sql(
ALTER TABLE series ADD COLUMN alpha_moment REAL;
ALTER TABLE series ADD COLUMN magnetization REAL;
)sql",
};

std::string series_insert_sql() {
  std::string cols = "job_id, stage, idx, t_s, step", marks = "?, ?, ?, ?, ?";
  for (const auto& c : kSeriesValueColumns) {
    cols += std::string(", ") + c.name;
    marks += ", ?";
  }
  return "INSERT OR REPLACE INTO series (" + cols + ") VALUES (" + marks + ")";
}

std::string series_select_sql() {
  std::string cols = "t_s, step";
  for (const auto& c : kSeriesValueColumns) cols += std::string(", ") + c.name;
  return "SELECT " + cols + " FROM series WHERE job_id = ? AND stage = ? AND idx >= ? ORDER BY idx LIMIT ?";
}

}  // namespace

const int JobStore::kSchemaVersion = static_cast<int>(std::size(kMigrations));

const char* job_state_name(JobState s) {
  switch (s) {
    case JobState::queued: return "queued";
    case JobState::running: return "running";
    case JobState::succeeded: return "succeeded";
    case JobState::failed: return "failed";
    case JobState::cancelled: return "cancelled";
  }
  return "?";
}

std::optional<JobState> parse_job_state(std::string_view name) {
  for (JobState s : kAllJobStates)
    if (name == job_state_name(s)) return s;
  return std::nullopt;
}

std::int64_t now_ms() {
  using namespace std::chrono;
  return duration_cast<milliseconds>(system_clock::now().time_since_epoch()).count();
}

QueueFull::QueueFull(std::string name, double limit, const std::string& message)
    : std::runtime_error(message), name(std::move(name)), limit(limit) {}

class JobStore::Statement {
 public:
  Statement(sqlite3* db, const std::string& sql) : db_(db) {
    if (sqlite3_prepare_v2(db, sql.c_str(), -1, &stmt_, nullptr) != SQLITE_OK)
      throw StoreError(std::string("cannot prepare a query: ") + sqlite3_errmsg(db) + " (" + sql + ")");
  }
  ~Statement() { sqlite3_finalize(stmt_); }
  Statement(const Statement&) = delete;
  Statement& operator=(const Statement&) = delete;

  Statement& bind(int i, std::int64_t v) { return check(sqlite3_bind_int64(stmt_, i, v)); }
  Statement& bind(int i, int v) { return check(sqlite3_bind_int64(stmt_, i, v)); }
  Statement& bind(int i, long long v) { return check(sqlite3_bind_int64(stmt_, i, v)); }
  Statement& bind(int i, double v) { return check(sqlite3_bind_double(stmt_, i, v)); }
  Statement& bind(int i, const std::string& v) {
    return check(sqlite3_bind_text(stmt_, i, v.data(), static_cast<int>(v.size()), SQLITE_TRANSIENT));
  }
  Statement& bind(int i, const char* v) { return bind(i, std::string(v)); }
  Statement& bind_blob(int i, const std::string& v) {
    return check(sqlite3_bind_blob64(stmt_, i, v.data(), v.size(), SQLITE_TRANSIENT));
  }
  Statement& bind_null(int i) { return check(sqlite3_bind_null(stmt_, i)); }
  template <class T>
  Statement& bind(int i, const std::optional<T>& v) {
    return v ? bind(i, *v) : bind_null(i);
  }

  // true: a row is ready; false: done.
  bool step() {
    const int rc = sqlite3_step(stmt_);
    if (rc == SQLITE_ROW) return true;
    if (rc == SQLITE_DONE) return false;
    throw StoreError(std::string("database error: ") + sqlite3_errmsg(db_));
  }
  void run() {
    while (step()) {
    }
  }
  void reset() {
    sqlite3_reset(stmt_);
    sqlite3_clear_bindings(stmt_);
  }

  bool is_null(int c) const { return sqlite3_column_type(stmt_, c) == SQLITE_NULL; }
  std::int64_t int64(int c) const { return sqlite3_column_int64(stmt_, c); }
  // SQLite stores a NaN as NULL; read it back as NaN.
  double real(int c) const {
    return is_null(c) ? std::numeric_limits<double>::quiet_NaN() : sqlite3_column_double(stmt_, c);
  }
  std::string text(int c) const {
    const auto* p = reinterpret_cast<const char*>(sqlite3_column_text(stmt_, c));
    return p ? std::string(p, static_cast<std::size_t>(sqlite3_column_bytes(stmt_, c))) : std::string();
  }
  std::string blob(int c) const {
    const auto* p = static_cast<const char*>(sqlite3_column_blob(stmt_, c));
    return p ? std::string(p, static_cast<std::size_t>(sqlite3_column_bytes(stmt_, c))) : std::string();
  }
  std::optional<std::int64_t> opt_int64(int c) const { return is_null(c) ? std::nullopt : std::optional(int64(c)); }
  std::optional<double> opt_real(int c) const { return is_null(c) ? std::nullopt : std::optional(real(c)); }
  std::optional<std::string> opt_text(int c) const { return is_null(c) ? std::nullopt : std::optional(text(c)); }

 private:
  Statement& check(int rc) {
    if (rc != SQLITE_OK) throw StoreError(std::string("cannot bind a query value: ") + sqlite3_errmsg(db_));
    return *this;
  }
  sqlite3* db_;
  sqlite3_stmt* stmt_ = nullptr;
};

// BEGIN IMMEDIATE takes the write lock up front, so a transaction never fails half way
// for want of it; rolled back unless committed.
class JobStore::Transaction {
 public:
  explicit Transaction(JobStore& s) : s_(s) { s_.exec("BEGIN IMMEDIATE"); }
  ~Transaction() {
    if (!done_) sqlite3_exec(s_.db_, "ROLLBACK", nullptr, nullptr, nullptr);
  }
  void commit() {
    s_.exec("COMMIT");
    done_ = true;
  }

 private:
  JobStore& s_;
  bool done_ = false;
};

void JobStore::exec(const char* sql) {
  char* err = nullptr;
  if (sqlite3_exec(db_, sql, nullptr, nullptr, &err) != SQLITE_OK) {
    std::string what = err ? err : sqlite3_errmsg(db_);
    sqlite3_free(err);
    throw StoreError(path_.string() + ": " + what);
  }
}

JobStore::JobStore(const std::filesystem::path& path, Open mode) : path_(path) {
  std::error_code ec;
  if (path.has_parent_path()) {
    std::filesystem::create_directories(path.parent_path(), ec);
    if (ec) throw StoreError(path.parent_path().string() + ": cannot create the database folder: " + ec.message());
  }
  if (sqlite3_open_v2(path.string().c_str(), &db_, SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE | SQLITE_OPEN_FULLMUTEX,
                      nullptr) != SQLITE_OK) {
    std::string what = db_ ? sqlite3_errmsg(db_) : "out of memory";
    sqlite3_close(db_);
    db_ = nullptr;
    throw StoreError(path.string() + ": cannot open the database: " + what);
  }
  try {
    // One daemon per database: two would each take the other's running jobs for crashed
    // ones. The lock goes with the process, also after kill -9.
    lock_fd_ = ::open(path.string().c_str(), O_RDWR | O_CLOEXEC);
    if (lock_fd_ < 0)  // a read-only file system or no write permission: no other process is to blame
      throw StoreError(path.string() + ": cannot open the database for writing: " + std::strerror(errno) +
                       "; magalignd needs a writable --db (and its folder, for the -wal and -shm files)");
    const bool locked = ::flock(lock_fd_, LOCK_EX | LOCK_NB) == 0;
    if (!locked && mode == Open::exclusive)
      throw StoreError(path.string() + ": the database is in use by another process (another magalignd?); give "
                       "each daemon its own --db");
    sqlite3_busy_timeout(db_, 5000);  // another process (a backup, the sqlite3 shell) may hold the lock briefly
    {
      Statement wal(db_, "PRAGMA journal_mode = WAL");
      if (!wal.step() || wal.text(0) != "wal")
        throw StoreError(path.string() + ": cannot switch the database to WAL mode");
    }
    // In WAL mode NORMAL survives a crash of the process; only a power cut may lose the
    // last commits.
    exec("PRAGMA synchronous = NORMAL");
    exec("PRAGMA foreign_keys = ON");
    if (locked) migrate();
    else if (schema_version() != kSchemaVersion)
      throw StoreError(path.string() + ": the running daemon's database has schema version " +
                       std::to_string(schema_version()) + ", this magalignd writes " + std::to_string(kSchemaVersion) +
                       "; use the daemon's own magalignd, or stop it first");
    if (locked && mode == Open::shared) {
      ::close(lock_fd_);  // a daemon may start meanwhile: SQLite's locks keep the two apart
      lock_fd_ = -1;
    }
  } catch (...) {
    sqlite3_close(db_);
    db_ = nullptr;
    if (lock_fd_ >= 0) ::close(lock_fd_);
    throw;
  }
}

JobStore::~JobStore() {
  sqlite3_close(db_);
  if (lock_fd_ >= 0) ::close(lock_fd_);  // releases the lock
}

void JobStore::migrate() {
  exec("CREATE TABLE IF NOT EXISTS schema_version (version INTEGER NOT NULL)");
  int current = schema_version();
  if (current > kSchemaVersion)
    throw StoreError(path_.string() + ": the database has schema version " + std::to_string(current) +
                     ", newer than this magalignd understands (" + std::to_string(kSchemaVersion) +
                     "); use a newer magalignd or another --db");
  for (int v = current; v < kSchemaVersion; ++v) {
    Transaction t(*this);
    exec(kMigrations[v]);
    exec("DELETE FROM schema_version");
    Statement(db_, "INSERT INTO schema_version (version) VALUES (?)").bind(1, v + 1).run();
    t.commit();
  }
}

int JobStore::schema_version() {
  Statement q(db_, "SELECT MAX(version) FROM schema_version");
  return q.step() && !q.is_null(0) ? static_cast<int>(q.int64(0)) : 0;
}

void JobStore::set_transition_listener(TransitionListener listener) {
  std::lock_guard lock(mutex_);
  listener_ = std::move(listener);
}

std::optional<JobState> JobStore::state_locked(std::int64_t id) {
  Statement q(db_, "SELECT state FROM jobs WHERE id = ?");
  q.bind(1, id);
  if (!q.step()) return std::nullopt;
  return parse_job_state(q.text(0));
}

Transition JobStore::transition_locked(std::int64_t id, JobState to, const std::string& note) {
  Transition t{to, now_ms(), note};
  Statement(db_, "INSERT INTO transitions (job_id, state, at_ms, note) VALUES (?, ?, ?, ?)")
      .bind(1, id)
      .bind(2, job_state_name(to))
      .bind(3, t.at_ms)
      .bind(4, note)
      .run();
  return t;
}

JobRecord JobStore::read_job_locked(std::int64_t id, bool with_transitions) {
  Statement q(db_,
              "SELECT j.id, j.name, j.spec_json, j.priority, j.state, j.stage, j.progress, j.alpha, j.error, "
              "j.created_ms, j.started_ms, j.finished_ms, "
              "EXISTS (SELECT 1 FROM packings p WHERE p.job_id = j.id), "
              "(SELECT s.summary_json FROM summaries s WHERE s.job_id = j.id), j.sweep_id, j.packing_from, j.owner, "
              "j.time_limit_min, j.cpus "
              "FROM jobs j WHERE j.id = ?");
  q.bind(1, id);
  if (!q.step()) throw StoreError("job " + std::to_string(id) + " vanished while being read");
  JobRecord r;
  r.id = q.int64(0);
  r.name = q.text(1);
  r.spec_json = q.text(2);
  r.priority = static_cast<int>(q.int64(3));
  r.state = parse_job_state(q.text(4)).value_or(JobState::failed);
  r.stage = static_cast<Stage>(q.int64(5));
  r.progress = q.real(6);
  r.alpha = q.opt_real(7);
  r.error = q.opt_text(8);
  r.created_ms = q.int64(9);
  r.started_ms = q.opt_int64(10);
  r.finished_ms = q.opt_int64(11);
  r.has_packing = q.int64(12) != 0;
  r.summary_json = q.opt_text(13);
  r.sweep_id = q.opt_int64(14);
  r.packing_from = q.opt_int64(15);
  r.owner = q.opt_text(16);
  if (const auto v = q.opt_int64(17)) r.resources.time_limit_min = static_cast<int>(*v);
  if (const auto v = q.opt_int64(18)) r.resources.cpus = static_cast<int>(*v);
  if (with_transitions) {
    Statement t(db_, "SELECT state, at_ms, note FROM transitions WHERE job_id = ? ORDER BY id");
    t.bind(1, id);
    while (t.step()) r.transitions.push_back({parse_job_state(t.text(0)).value_or(JobState::failed), t.int64(1), t.text(2)});
  }
  return r;
}

void JobStore::notify(std::int64_t id, const Transition& t) {
  TransitionListener listener;
  JobRecord r;
  {
    std::lock_guard lock(mutex_);
    if (!listener_) return;
    listener = listener_;
    if (!state_locked(id)) return;  // deleted meanwhile
    r = read_job_locked(id, false);
  }
  r.state = t.state;  // the event is about this transition, even if another followed
  listener(r, t);
}

void JobStore::check_room_locked(std::size_t adding, std::size_t max_queued, const std::optional<std::string>& owner,
                                 std::size_t max_owner_active, double adding_work, double max_owner_work) {
  const auto more = static_cast<std::int64_t>(adding);
  if (max_queued > 0) {
    Statement q(db_, "SELECT COUNT(*) FROM jobs WHERE state = 'queued'");
    q.step();
    if (q.int64(0) + more > static_cast<std::int64_t>(max_queued))
      throw QueueFull("max_queued_jobs", max_queued,
                      "the queue is full: max_queued_jobs = " + std::to_string(max_queued) + " jobs are waiting");
  }
  if (owner && max_owner_active > 0) {
    Statement q(db_, "SELECT COUNT(*) FROM jobs WHERE owner = ? AND state IN ('queued', 'running')");
    q.bind(1, *owner).step();
    if (q.int64(0) + more > static_cast<std::int64_t>(max_owner_active))
      throw QueueFull("max_jobs", max_owner_active,
                      "over your quota: max_jobs = " + std::to_string(max_owner_active) + " queued or running jobs, and " +
                          std::to_string(q.int64(0)) + " of yours are; submit again when some have finished");
  }
  if (max_owner_work > 0) {
    Statement q(db_, "SELECT TOTAL(work) FROM jobs WHERE owner IS ? AND state IN ('queued', 'running')");
    q.bind(1, owner).step();
    const double active = q.real(0);
    if (active + adding_work > max_owner_work) {
      char msg[300];
      std::snprintf(msg, sizeof msg,
                    "over your quota: max_user_sphere_steps = %.6g sphere-steps of queued or running jobs together; "
                    "yours take %.6g and this would add %.6g; submit again when some have finished",
                    max_owner_work, active, adding_work);
      throw QueueFull("max_user_sphere_steps", max_owner_work, msg);
    }
  }
}

std::pair<std::int64_t, Transition> JobStore::insert_job_locked(const std::string& name, const std::string& spec_json,
                                                                int priority, const std::optional<std::string>& owner,
                                                                const JobResources& resources, double work) {
  Statement ins(db_,
                "INSERT INTO jobs (name, spec_json, priority, state, created_ms, owner, time_limit_min, cpus, work) "
                "VALUES (?, ?, ?, 'queued', ?, ?, ?, ?, ?)");
  ins.bind(1, name).bind(2, spec_json).bind(3, priority).bind(4, now_ms()).bind(5, owner);
  ins.bind(6, resources.time_limit_min).bind(7, resources.cpus).bind(8, work).run();
  const std::int64_t id = sqlite3_last_insert_rowid(db_);
  const Transition t = transition_locked(id, JobState::queued, "submitted");
  Statement(db_, "UPDATE jobs SET created_ms = ? WHERE id = ?").bind(1, t.at_ms).bind(2, id).run();
  return {id, t};
}

std::int64_t JobStore::create_job(const std::string& name, const std::string& spec_json, int priority,
                                  std::size_t max_queued, const std::optional<std::string>& owner,
                                  std::size_t max_owner_active, const JobResources& resources, double work,
                                  double max_owner_work) {
  std::pair<std::int64_t, Transition> job;
  {
    std::lock_guard lock(mutex_);
    Transaction txn(*this);
    check_room_locked(1, max_queued, owner, max_owner_active, work, max_owner_work);
    job = insert_job_locked(name, spec_json, priority, owner, resources, work);
    txn.commit();
  }
  notify(job.first, job.second);
  return job.first;
}

CreatedSweep JobStore::create_sweep(const NewSweep& sweep, std::size_t max_queued,
                                   const std::optional<std::string>& owner, std::size_t max_owner_active,
                                   double max_owner_work) {
  CreatedSweep out;
  std::vector<Transition> transitions;
  {
    std::lock_guard lock(mutex_);
    Transaction txn(*this);
    double work = 0;
    for (const NewSweepJob& j : sweep.jobs) work += j.work;
    check_room_locked(sweep.jobs.size(), max_queued, owner, max_owner_active, work, max_owner_work);
    Statement(db_, "INSERT INTO sweeps (name, definition_json, packings, created_ms, owner) VALUES (?, ?, ?, ?, ?)")
        .bind(1, sweep.name)
        .bind(2, sweep.definition_json)
        .bind(3, static_cast<std::int64_t>(sweep.packings))
        .bind(4, now_ms())
        .bind(5, owner)
        .run();
    out.id = sqlite3_last_insert_rowid(db_);
    for (const NewSweepJob& j : sweep.jobs) {
      const auto [id, t] = insert_job_locked(j.name, j.spec_json, sweep.priority, owner, {}, j.work);
      Statement set(db_, "UPDATE jobs SET sweep_id = ?, sweep_values = ?, packing_from = ? WHERE id = ?");
      set.bind(1, out.id).bind(2, j.values_json);
      if (j.packing_from) set.bind(3, out.job_ids.at(*j.packing_from));
      else set.bind_null(3);
      set.bind(4, id).run();
      out.job_ids.push_back(id);
      transitions.push_back(t);
    }
    txn.commit();
  }
  for (std::size_t i = 0; i < out.job_ids.size(); ++i) notify(out.job_ids[i], transitions[i]);
  return out;
}

std::optional<SweepRecord> JobStore::sweep(std::int64_t id) {
  std::lock_guard lock(mutex_);
  auto list = read_sweeps_locked(id, std::nullopt, 1, 0);
  if (list.empty()) return std::nullopt;
  return std::move(list.front());
}

std::vector<SweepRecord> JobStore::list_sweeps(int limit, std::int64_t offset, const std::optional<std::string>& owner) {
  std::lock_guard lock(mutex_);
  return read_sweeps_locked(std::nullopt, owner, limit, offset);
}

std::vector<SweepRecord> JobStore::read_sweeps_locked(std::optional<std::int64_t> id,
                                                      const std::optional<std::string>& owner, int limit,
                                                      std::int64_t offset) {
  Statement q(db_, "SELECT id, name, definition_json, packings, created_ms, owner FROM sweeps "
                   "WHERE (?1 IS NULL OR id = ?1) AND (?2 IS NULL OR owner = ?2) ORDER BY id DESC LIMIT ?3 OFFSET ?4");
  q.bind(1, id).bind(2, owner).bind(3, limit).bind(4, offset);
  std::vector<SweepRecord> out;
  while (q.step())
    out.push_back({q.int64(0), q.text(1), q.text(2), static_cast<std::size_t>(q.int64(3)), q.int64(4), q.opt_text(5), {}});
  for (SweepRecord& s : out) {
    Statement j(db_,
                "SELECT j.id, j.state, j.progress, j.sweep_values, j.packing_from, "
                "EXISTS (SELECT 1 FROM packings p WHERE p.job_id = j.id), "
                "(SELECT m.alpha_final FROM summaries m WHERE m.job_id = j.id) "
                "FROM jobs j WHERE j.sweep_id = ? ORDER BY j.id");
    j.bind(1, s.id);
    while (j.step())
      s.jobs.push_back({j.int64(0), parse_job_state(j.text(1)).value_or(JobState::failed), j.real(2), j.text(3),
                        j.opt_int64(4), j.int64(5) != 0, j.opt_real(6)});
  }
  return out;
}

namespace {
template <class Query>
std::vector<QueuedJob> queued_rows(Query& q) {
  std::vector<QueuedJob> out;
  while (q.step()) out.push_back({q.int64(0), static_cast<int>(q.int64(1)), q.text(2)});
  return out;
}
}  // namespace

std::vector<QueuedJob> JobStore::followers_ready(std::int64_t source) {
  std::lock_guard lock(mutex_);
  Statement q(db_,
              "SELECT id, priority, COALESCE(owner, '') FROM jobs WHERE packing_from = ? AND state = 'queued' ORDER BY id");
  q.bind(1, source);
  return queued_rows(q);
}

std::vector<QueuedJob> JobStore::release_followers(std::optional<std::int64_t> source) {
  std::lock_guard lock(mutex_);
  Transaction txn(*this);
  // Waiting for a packing that will not come: the source ended without one.
  const std::string stranded =
      "state = 'queued' AND packing_from IS NOT NULL AND NOT EXISTS (SELECT 1 FROM packings p WHERE p.job_id = "
      "jobs.packing_from) AND (SELECT s.state FROM jobs s WHERE s.id = jobs.packing_from) IN ('succeeded', 'failed', "
      "'cancelled')" + std::string(source ? " AND packing_from = ?" : "");
  Statement q(db_, "SELECT id, priority, COALESCE(owner, '') FROM jobs WHERE " + stranded + " ORDER BY id");
  if (source) q.bind(1, *source);
  const std::vector<QueuedJob> out = queued_rows(q);
  for (const QueuedJob& j : out) Statement(db_, "UPDATE jobs SET packing_from = NULL WHERE id = ?").bind(1, j.id).run();
  txn.commit();
  return out;
}

std::optional<JobRecord> JobStore::job(std::int64_t id) {
  std::lock_guard lock(mutex_);
  if (!state_locked(id)) return std::nullopt;
  return read_job_locked(id, true);
}

JobStore::JobPage JobStore::list_jobs(std::optional<JobState> state, int limit, std::int64_t offset,
                                      const std::optional<std::string>& owner) {
  std::lock_guard lock(mutex_);
  JobPage page;
  const std::string where = std::string(" WHERE (? IS NULL OR state = ?)") + (owner ? " AND owner = ?" : "");
  auto bind_filter = [&](Statement& q) {
    const std::optional<std::string> s = state ? std::optional<std::string>(job_state_name(*state)) : std::nullopt;
    q.bind(1, s).bind(2, s);
    if (owner) q.bind(3, *owner);
    return owner ? 4 : 3;
  };
  {
    Statement q(db_, "SELECT COUNT(*) FROM jobs" + where);
    bind_filter(q);
    q.step();
    page.total = q.int64(0);
  }
  std::vector<std::int64_t> ids;
  {
    Statement q(db_, "SELECT id FROM jobs" + where + " ORDER BY id DESC LIMIT ? OFFSET ?");
    const int i = bind_filter(q);
    q.bind(i, limit);
    q.bind(i + 1, offset);
    while (q.step()) ids.push_back(q.int64(0));
  }
  for (auto id : ids) page.jobs.push_back(read_job_locked(id, true));
  return page;
}

std::map<JobState, std::int64_t> JobStore::count_by_state() {
  std::lock_guard lock(mutex_);
  std::map<JobState, std::int64_t> counts;
  for (JobState s : kAllJobStates) counts[s] = 0;
  Statement q(db_, "SELECT state, COUNT(*) FROM jobs GROUP BY state");
  while (q.step())
    if (auto s = parse_job_state(q.text(0))) counts[*s] = q.int64(1);
  return counts;
}

std::vector<QueuedJob> JobStore::queued_jobs() {
  std::lock_guard lock(mutex_);
  Statement q(db_,
              "SELECT id, priority, COALESCE(owner, '') FROM jobs j WHERE state = 'queued' AND (packing_from IS NULL OR "
              "EXISTS (SELECT 1 FROM packings p WHERE p.job_id = j.packing_from)) ORDER BY priority DESC, id");
  return queued_rows(q);
}

bool JobStore::start_job(std::int64_t id, const std::string& note) {
  Transition t;
  {
    std::lock_guard lock(mutex_);
    Transaction txn(*this);
    if (state_locked(id) != JobState::queued) return false;
    t = transition_locked(id, JobState::running, note);
    Statement(db_, "UPDATE jobs SET state = 'running', started_ms = COALESCE(started_ms, ?) WHERE id = ?")
        .bind(1, t.at_ms)
        .bind(2, id)
        .run();
    txn.commit();
  }
  notify(id, t);
  return true;
}

void JobStore::update_progress(std::int64_t id, Stage stage, double progress, std::optional<double> alpha) {
  std::lock_guard lock(mutex_);
  Transaction txn(*this);
  Statement(db_, "UPDATE jobs SET stage = ?, progress = ?, alpha = ? WHERE id = ?")
      .bind(1, static_cast<int>(stage))
      .bind(2, progress)
      .bind(3, alpha)
      .bind(4, id)
      .run();
  txn.commit();
}

void JobStore::append_series_locked(std::int64_t id, const std::vector<SeriesRow>& rows) {
  Statement ins(db_, series_insert_sql());
  for (const SeriesRow& r : rows) {
    const Sample& s = r.sample;
    ins.bind(1, id).bind(2, static_cast<int>(s.stage)).bind(3, r.index).bind(4, s.t_s).bind(5, s.step);
    int i = 6;
    for (const auto& c : kSeriesValueColumns) ins.bind(i++, s.*(c.member));
    ins.run();
    ins.reset();
  }
}

void JobStore::append_series(std::int64_t id, const std::vector<SeriesRow>& rows) {
  if (rows.empty()) return;
  std::lock_guard lock(mutex_);
  Transaction txn(*this);
  append_series_locked(id, rows);
  txn.commit();
}

void JobStore::replace_series(std::int64_t id, const std::vector<Sample>& packing,
                              const std::vector<Sample>& alignment) {
  std::vector<SeriesRow> rows;
  rows.reserve(packing.size() + alignment.size());
  for (const auto* samples : {&packing, &alignment})
    for (std::size_t i = 0; i < samples->size(); ++i) rows.push_back({static_cast<long>(i), (*samples)[i]});
  std::lock_guard lock(mutex_);
  Transaction txn(*this);
  Statement(db_, "DELETE FROM series WHERE job_id = ?").bind(1, id).run();
  append_series_locked(id, rows);
  txn.commit();
}

std::vector<Sample> JobStore::series(std::int64_t id, Stage stage, std::int64_t offset, std::int64_t limit) {
  std::lock_guard lock(mutex_);
  Statement q(db_, series_select_sql());
  q.bind(1, id).bind(2, static_cast<int>(stage)).bind(3, offset).bind(4, limit > 0 ? limit : std::int64_t{-1});
  std::vector<Sample> out;
  while (q.step()) {
    Sample s;
    s.stage = stage;
    s.t_s = q.real(0);
    s.step = static_cast<long>(q.int64(1));
    int i = 2;
    for (const auto& c : kSeriesValueColumns) s.*(c.member) = q.real(i++);
    out.push_back(s);
  }
  return out;
}

long JobStore::series_count(std::int64_t id, Stage stage) {
  std::lock_guard lock(mutex_);
  Statement q(db_, "SELECT COUNT(*) FROM series WHERE job_id = ? AND stage = ?");
  q.bind(1, id).bind(2, static_cast<int>(stage));
  q.step();
  return static_cast<long>(q.int64(0));
}

void JobStore::reset_run(std::int64_t id) {
  std::lock_guard lock(mutex_);
  Transaction txn(*this);
  for (const char* table : {"series", "packings", "checkpoints", "frames"})
    Statement(db_, std::string("DELETE FROM ") + table + " WHERE job_id = ?").bind(1, id).run();
  Statement(db_, "UPDATE jobs SET stage = ?, progress = 0, alpha = NULL WHERE id = ?")
      .bind(1, static_cast<int>(Stage::packing))
      .bind(2, id)
      .run();
  txn.commit();
}

void JobStore::save_frame(std::int64_t id, const StoredFrame& frame, const std::string& blob) {
  std::lock_guard lock(mutex_);
  Statement(db_,
            "INSERT INTO frames (job_id, step, t_s, alpha, blob, created_ms) VALUES (?, ?, ?, ?, ?, ?) "
            "ON CONFLICT (job_id, step) DO NOTHING")
      .bind(1, id)
      .bind(2, frame.step)
      .bind(3, frame.t_s)
      .bind(4, frame.alpha)
      .bind_blob(5, blob)
      .bind(6, now_ms())
      .run();
}

std::vector<StoredFrame> JobStore::frames(std::int64_t id) {
  std::lock_guard lock(mutex_);
  Statement q(db_, "SELECT step, t_s, alpha, png IS NOT NULL FROM frames WHERE job_id = ? ORDER BY step");
  q.bind(1, id);
  std::vector<StoredFrame> out;
  while (q.step()) out.push_back({q.int64(0), q.real(1), q.real(2), q.int64(3) != 0});
  return out;
}

std::optional<std::string> JobStore::frame_column(std::int64_t id, long step, const char* column) {
  std::lock_guard lock(mutex_);
  Statement q(db_, std::string("SELECT ") + column + " FROM frames WHERE job_id = ? AND step = ?");
  q.bind(1, id).bind(2, step);
  if (!q.step() || q.is_null(0)) return std::nullopt;
  return q.blob(0);
}

std::optional<std::string> JobStore::frame_blob(std::int64_t id, long step) { return frame_column(id, step, "blob"); }

std::optional<std::string> JobStore::frame_png(std::int64_t id, long step) { return frame_column(id, step, "png"); }

void JobStore::save_frame_png(std::int64_t id, long step, const std::string& png) {
  std::lock_guard lock(mutex_);
  Statement(db_, "UPDATE frames SET png = ? WHERE job_id = ? AND step = ?").bind_blob(1, png).bind(2, id).bind(3, step).run();
}

std::vector<std::pair<std::int64_t, long>> JobStore::frames_without_png() {
  std::lock_guard lock(mutex_);
  Statement q(db_, "SELECT job_id, step FROM frames WHERE png IS NULL ORDER BY job_id, step");
  std::vector<std::pair<std::int64_t, long>> out;
  while (q.step()) out.emplace_back(q.int64(0), static_cast<long>(q.int64(1)));
  return out;
}

void JobStore::save_packing(std::int64_t id, const std::string& blob) {
  std::lock_guard lock(mutex_);
  Transaction txn(*this);
  Statement(db_, "INSERT OR REPLACE INTO packings (job_id, blob, created_ms) VALUES (?, ?, ?)")
      .bind(1, id)
      .bind_blob(2, blob)
      .bind(3, now_ms())
      .run();
  Statement(db_, "UPDATE jobs SET stage = ? WHERE id = ? AND stage < ?")
      .bind(1, static_cast<int>(Stage::alignment))
      .bind(2, id)
      .bind(3, static_cast<int>(Stage::alignment))
      .run();
  txn.commit();
}

std::optional<std::string> JobStore::packing(std::int64_t id) {
  std::lock_guard lock(mutex_);
  Statement q(db_, "SELECT blob FROM packings WHERE job_id = ?");
  q.bind(1, id);
  if (!q.step()) return std::nullopt;
  return q.blob(0);
}

void JobStore::save_checkpoint_locked(std::int64_t id, const StoredCheckpoint& c) {
  Statement(db_,
            "INSERT OR REPLACE INTO checkpoints (job_id, stage, step, wall_s, blob, created_ms) "
            "VALUES (?, ?, ?, ?, ?, ?)")
      .bind(1, id)
      .bind(2, static_cast<int>(c.stage))
      .bind(3, c.step)
      .bind(4, c.wall_s)
      .bind_blob(5, c.blob)
      .bind(6, c.at_ms ? c.at_ms : now_ms())
      .run();
}

void JobStore::save_checkpoint(std::int64_t id, const StoredCheckpoint& c) {
  std::lock_guard lock(mutex_);
  Transaction txn(*this);
  save_checkpoint_locked(id, c);
  txn.commit();
}

std::optional<StoredCheckpoint> JobStore::checkpoint(std::int64_t id) {
  std::lock_guard lock(mutex_);
  Statement q(db_, "SELECT stage, step, wall_s, blob, created_ms FROM checkpoints WHERE job_id = ?");
  q.bind(1, id);
  if (!q.step()) return std::nullopt;
  StoredCheckpoint c;
  c.stage = static_cast<Stage>(q.int64(0));
  c.step = static_cast<long>(q.int64(1));
  c.wall_s = q.real(2);
  c.blob = q.blob(3);
  c.at_ms = q.int64(4);
  return c;
}

void JobStore::finish_succeeded(std::int64_t id, const std::string& summary_json) {
  const json summary = json::parse(summary_json, nullptr, false);
  if (!summary.is_object()) throw StoreError("job " + std::to_string(id) + ": the summary is not a JSON object");
  auto figure = [&](const char* key) -> std::optional<double> {
    const auto it = summary.find(key);
    if (it == summary.end() || !it->is_number()) return std::nullopt;
    return it->get<double>();
  };
  const std::optional<double> alpha_final = figure("alpha_final"), t90 = figure("t90_s");  // null: never reached
  Transition t;
  {
    std::lock_guard lock(mutex_);
    Transaction txn(*this);
    Statement(db_,
              "INSERT OR REPLACE INTO summaries (job_id, summary_json, alpha_final, t90_s, wall_time_s, "
              "particle_steps_per_s) VALUES (?, ?, ?, ?, ?, ?)")
        .bind(1, id)
        .bind(2, summary_json)
        .bind(3, alpha_final.value_or(0))
        .bind(4, t90)
        .bind(5, figure("wall_time_s").value_or(0))
        .bind(6, figure("particle_steps_per_s").value_or(0))
        .run();
    t = transition_locked(id, JobState::succeeded, "completed");
    Statement(db_,
              "UPDATE jobs SET state = 'succeeded', stage = ?, progress = 1, finished_ms = ?, "
              "alpha = COALESCE(?, alpha), error = NULL WHERE id = ?")
        .bind(1, static_cast<int>(Stage::done))
        .bind(2, t.at_ms)
        .bind(3, alpha_final)
        .bind(4, id)
        .run();
    Statement(db_, "DELETE FROM checkpoints WHERE job_id = ?").bind(1, id).run();
    txn.commit();
  }
  notify(id, t);
}

void JobStore::finish_failed(std::int64_t id, const std::string& reason) {
  end_job(id, JobState::failed, reason, true);
}

void JobStore::finish_cancelled(std::int64_t id, const std::string& note) {
  end_job(id, JobState::cancelled, note, false);
}

// A job ends failed or cancelled: its transition, its row (the note as its error when
// set_error), and its checkpoint gone, in one transaction.
void JobStore::end_job(std::int64_t id, JobState state, const std::string& note, bool set_error) {
  Transition t;
  {
    std::lock_guard lock(mutex_);
    Transaction txn(*this);
    t = transition_locked(id, state, note);
    Statement(db_, "UPDATE jobs SET state = ?, finished_ms = ?, error = CASE WHEN ? THEN ? ELSE error END "
                   "WHERE id = ?")
        .bind(1, std::string(job_state_name(state)))
        .bind(2, t.at_ms)
        .bind(3, static_cast<std::int64_t>(set_error))
        .bind(4, note)
        .bind(5, id)
        .run();
    Statement(db_, "DELETE FROM checkpoints WHERE job_id = ?").bind(1, id).run();
    txn.commit();
  }
  notify(id, t);
}

void JobStore::requeue(std::int64_t id, const std::string& note, const std::optional<StoredCheckpoint>& checkpoint) {
  Transition t;
  {
    std::lock_guard lock(mutex_);
    Transaction txn(*this);
    if (checkpoint) save_checkpoint_locked(id, *checkpoint);
    t = transition_locked(id, JobState::queued, note);
    Statement(db_, "UPDATE jobs SET state = 'queued' WHERE id = ?").bind(1, id).run();
    txn.commit();
  }
  notify(id, t);
}

JobStore::CancelResult JobStore::cancel_if_queued(std::int64_t id) {
  Transition t;
  {
    std::lock_guard lock(mutex_);
    Transaction txn(*this);
    const auto state = state_locked(id);
    if (!state) return CancelResult::not_found;
    if (*state == JobState::running) return CancelResult::running;
    if (*state == JobState::cancelled) return CancelResult::already_cancelled;
    if (*state != JobState::queued) return CancelResult::finished;
    t = transition_locked(id, JobState::cancelled, "cancelled while queued");
    Statement(db_, "UPDATE jobs SET state = 'cancelled', finished_ms = ? WHERE id = ?")
        .bind(1, t.at_ms)
        .bind(2, id)
        .run();
    Statement(db_, "DELETE FROM checkpoints WHERE job_id = ?").bind(1, id).run();
    txn.commit();
  }
  notify(id, t);
  return CancelResult::cancelled;
}

JobStore::DeleteResult JobStore::delete_job(std::int64_t id) {
  std::lock_guard lock(mutex_);
  Transaction txn(*this);
  const auto state = state_locked(id);
  if (!state) return DeleteResult::not_found;
  if (!is_finished(*state)) return DeleteResult::not_finished;
  Statement(db_, "DELETE FROM jobs WHERE id = ?").bind(1, id).run();  // the rest cascades
  txn.commit();
  return DeleteResult::deleted;
}

JobStore::Recovery JobStore::recover_running(const std::string& note, int max_crash_retries) {
  Recovery out;
  std::vector<std::pair<std::int64_t, Transition>> ts;
  {
    std::lock_guard lock(mutex_);
    Transaction txn(*this);
    std::vector<std::int64_t> ids;
    Statement q(db_, "SELECT id FROM jobs WHERE state = 'running' ORDER BY id");
    while (q.step()) ids.push_back(q.int64(0));
    for (auto id : ids) {
      Statement c(db_, "SELECT COUNT(*) FROM transitions WHERE job_id = ? AND state = 'queued' AND note = ?");
      c.bind(1, id).bind(2, note);
      c.step();
      const std::int64_t before = c.int64(0);
      if (before < max_crash_retries) {
        ts.emplace_back(id, transition_locked(id, JobState::queued, note));
        Statement(db_, "UPDATE jobs SET state = 'queued' WHERE id = ?").bind(1, id).run();
        out.requeued.push_back(id);
        continue;
      }
      const std::string why = "the daemon stopped uncleanly " + std::to_string(before + 1) +
                              " times while this job was running (kill -9, a crash or a power loss); not queued "
                              "again after max_crash_retries = " + std::to_string(max_crash_retries) +
                              ", as the job itself may bring the daemon down";
      Transition t = transition_locked(id, JobState::failed, why);
      Statement(db_, "UPDATE jobs SET state = 'failed', finished_ms = ?, error = ? WHERE id = ?")
          .bind(1, t.at_ms)
          .bind(2, why)
          .bind(3, id)
          .run();
      Statement(db_, "DELETE FROM checkpoints WHERE job_id = ?").bind(1, id).run();
      ts.emplace_back(id, t);
      out.failed.push_back(id);
    }
    txn.commit();
  }
  for (const auto& [id, t] : ts) notify(id, t);
  return out;
}

void JobStore::save_slurm_job(const SlurmJobRecord& r) {
  std::lock_guard lock(mutex_);
  Statement(db_, "INSERT OR REPLACE INTO slurm_jobs (job_id, slurm_id, submissions, cancel_requested) VALUES (?, ?, ?, ?)")
      .bind(1, r.job)
      .bind(2, r.slurm_id)
      .bind(3, r.submissions)
      .bind(4, r.cancel_requested ? 1 : 0)
      .run();
}

std::vector<SlurmJobRecord> JobStore::slurm_jobs() {
  std::lock_guard lock(mutex_);
  Statement q(db_, "SELECT job_id, slurm_id, submissions, cancel_requested FROM slurm_jobs ORDER BY job_id");
  std::vector<SlurmJobRecord> out;
  while (q.step()) out.push_back({q.int64(0), q.int64(1), static_cast<int>(q.int64(2)), q.int64(3) != 0});
  return out;
}

void JobStore::forget_slurm_job(std::int64_t job) {
  std::lock_guard lock(mutex_);
  Statement(db_, "DELETE FROM slurm_jobs WHERE job_id = ?").bind(1, job).run();
}

std::vector<UserRecord> JobStore::read_users_locked(const std::string& where, const std::string& arg) {
  Statement q(db_, "SELECT name, admin, max_jobs, max_particles, max_simulated_us, created_ms, revoked_ms FROM users " +
                       where + " ORDER BY name");
  if (!arg.empty()) q.bind(1, arg);
  std::vector<UserRecord> out;
  while (q.step()) {
    UserRecord u;
    u.name = q.text(0);
    u.admin = q.int64(1) != 0;
    u.quota.max_jobs = q.opt_int64(2);
    u.quota.max_particles = q.opt_int64(3);
    u.quota.max_simulated_us = q.opt_real(4);
    u.created_ms = q.int64(5);
    u.revoked_ms = q.opt_int64(6);
    out.push_back(u);
  }
  return out;
}

void JobStore::add_user(const UserRecord& user, const StoredToken& token) {
  std::lock_guard lock(mutex_);
  Transaction txn(*this);
  if (!read_users_locked("WHERE name = ?", user.name).empty())
    throw StoreError("there is already a user \"" + user.name + "\" (a new token: magalignd user token " +
                     user.name + ")");
  Statement(db_, "INSERT INTO users (name, admin, token_id, token_salt, token_hash, max_jobs, max_particles, "
                 "max_simulated_us, created_ms) VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?)")
      .bind(1, user.name)
      .bind(2, static_cast<int>(user.admin))
      .bind(3, token.id)
      .bind(4, token.salt)
      .bind(5, token.hash)
      .bind(6, user.quota.max_jobs)
      .bind(7, user.quota.max_particles)
      .bind(8, user.quota.max_simulated_us)
      .bind(9, now_ms())
      .run();
  txn.commit();
}

bool JobStore::update_user(const UserRecord& user) {
  std::lock_guard lock(mutex_);
  Transaction txn(*this);
  Statement(db_, "UPDATE users SET admin = ?, max_jobs = ?, max_particles = ?, max_simulated_us = ? WHERE name = ?")
      .bind(1, static_cast<int>(user.admin))
      .bind(2, user.quota.max_jobs)
      .bind(3, user.quota.max_particles)
      .bind(4, user.quota.max_simulated_us)
      .bind(5, user.name)
      .run();
  const bool changed = sqlite3_changes(db_) > 0;
  txn.commit();
  return changed;
}

bool JobStore::set_token(const std::string& name, const StoredToken& token) {
  std::lock_guard lock(mutex_);
  Transaction txn(*this);
  Statement(db_, "UPDATE users SET token_id = ?, token_salt = ?, token_hash = ?, revoked_ms = NULL WHERE name = ?")
      .bind(1, token.id)
      .bind(2, token.salt)
      .bind(3, token.hash)
      .bind(4, name)
      .run();
  const bool changed = sqlite3_changes(db_) > 0;
  txn.commit();
  return changed;
}

bool JobStore::revoke_user(const std::string& name) {
  std::lock_guard lock(mutex_);
  Transaction txn(*this);
  Statement(db_, "UPDATE users SET token_id = NULL, token_salt = NULL, token_hash = NULL, "
                 "revoked_ms = COALESCE(revoked_ms, ?) WHERE name = ?")
      .bind(1, now_ms())
      .bind(2, name)
      .run();
  const bool changed = sqlite3_changes(db_) > 0;
  txn.commit();
  return changed;
}

std::vector<UserRecord> JobStore::users() {
  std::lock_guard lock(mutex_);
  return read_users_locked("", "");
}

std::optional<UserRecord> JobStore::user(const std::string& name) {
  std::lock_guard lock(mutex_);
  auto found = read_users_locked("WHERE name = ?", name);
  if (found.empty()) return std::nullopt;
  return found.front();
}

std::optional<std::pair<UserRecord, StoredToken>> JobStore::user_by_token(const std::string& token_id) {
  std::lock_guard lock(mutex_);
  Statement q(db_, "SELECT name, token_salt, token_hash FROM users WHERE token_id = ?");
  q.bind(1, token_id);
  if (!q.step()) return std::nullopt;
  const StoredToken token{token_id, q.text(1), q.text(2)};
  auto found = read_users_locked("WHERE name = ?", q.text(0));
  if (found.empty()) return std::nullopt;
  return std::pair{found.front(), token};
}

void JobStore::backup_to(const std::filesystem::path& dest) {
  const std::filesystem::path tmp = dest.string() + ".tmp";
  std::error_code ec;
  std::filesystem::remove(tmp, ec);
  sqlite3* out = nullptr;
  std::string problem;
  if (sqlite3_open(tmp.string().c_str(), &out) != SQLITE_OK) {
    problem = out ? sqlite3_errmsg(out) : "out of memory";
  } else {
    std::lock_guard lock(mutex_);
    sqlite3_backup* b = sqlite3_backup_init(out, "main", db_, "main");
    if (!b) {
      problem = sqlite3_errmsg(out);
    } else {
      // One step copies everything under one read transaction: a consistent snapshot,
      // while the daemon's writes go on in the WAL.
      const int rc = sqlite3_backup_step(b, -1);
      sqlite3_backup_finish(b);
      if (rc != SQLITE_DONE) problem = sqlite3_errstr(rc);
    }
  }
  if (problem.empty()) {
    sqlite3_stmt* check = nullptr;
    sqlite3_prepare_v2(out, "PRAGMA integrity_check", -1, &check, nullptr);
    const unsigned char* answer = check && sqlite3_step(check) == SQLITE_ROW ? sqlite3_column_text(check, 0) : nullptr;
    const bool ok = answer && std::string(reinterpret_cast<const char*>(answer)) == "ok";
    sqlite3_finalize(check);
    if (!ok) problem = "the copy fails PRAGMA integrity_check";
  }
  sqlite3_close(out);
  if (problem.empty()) std::filesystem::rename(tmp, dest, ec);
  if (!problem.empty() || ec) {
    std::filesystem::remove(tmp, ec);
    throw StoreError(dest.string() + ": cannot write the backup: " + (problem.empty() ? ec.message() : problem));
  }
}

}  // namespace magalign
