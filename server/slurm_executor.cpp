#include "slurm_executor.hpp"

#include <charconv>
#include <set>

#include "job_json.hpp"
#include "result_files.hpp"
#include "result_folder.hpp"
#include "spec_json.hpp"
#include "store_sink.hpp"

namespace magalign {

namespace fs = std::filesystem;
using nlohmann::json;

SlurmFate slurm_fate(std::string_view s) {
  for (std::string_view w : {"RUNNING", "COMPLETING", "CONFIGURING", "SUSPENDED", "STAGE_OUT", "SIGNALING", "RESIZING",
                             "STOPPED"})
    if (s == w) return SlurmFate::running;
  for (std::string_view e : {"COMPLETED", "FAILED", "OUT_OF_MEMORY", "DEADLINE", "SPECIAL_EXIT", "REVOKED"})
    if (s == e) return SlurmFate::ended;
  if (s == "CANCELLED") return SlurmFate::cancelled;
  for (std::string_view l : {"TIMEOUT", "NODE_FAIL", "PREEMPTED", "BOOT_FAIL"})
    if (s == l) return SlurmFate::lost;
  return SlurmFate::waiting;  // PENDING, REQUEUED, REQUEUE_HOLD, REQUEUE_FED, RESV_DEL_HOLD
}

std::map<std::int64_t, SlurmJobState> parse_squeue(const std::string& text) {
  std::map<std::int64_t, SlurmJobState> out;
  std::size_t pos = 0;
  while (pos < text.size()) {
    std::size_t end = text.find('\n', pos);
    if (end == std::string::npos) end = text.size();
    const std::string line = text.substr(pos, end - pos);
    pos = end + 1;
    const auto bar1 = line.find('|');
    const auto bar2 = bar1 == std::string::npos ? bar1 : line.find('|', bar1 + 1);
    if (bar2 == std::string::npos) continue;
    std::int64_t id = 0;
    const auto r = std::from_chars(line.data(), line.data() + bar1, id);
    if (r.ec != std::errc() || r.ptr != line.data() + bar1) continue;  // an array task 12_3 is not ours
    out[id] = {line.substr(bar1 + 1, bar2 - bar1 - 1), line.substr(bar2 + 1)};
  }
  return out;
}

std::string slurm_job_name(std::int64_t job, const std::optional<std::string>& owner) {
  return "magalign-" + std::to_string(job) + (owner ? "-" + *owner : "");
}

namespace {

std::string shell_quoted(const std::string& s) {
  std::string q = "'";
  for (char c : s) q += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return q + "'";
}

}  // namespace

// One submitted job: its store row, what Slurm said last, and the reader of its folder.
struct SlurmExecutor::Tracked {
  SlurmJobRecord record;
  std::optional<SlurmJobState> slurm;  // unset: not seen in squeue yet
  // Brings the store up to the folder: series rows, progress, the packing and frames as
  // they appear, through the StoreSink a local run uses.
  struct Import {
    Import(JobStore& store, EventHub& hub, std::int64_t id, Spec s, fs::path dir, StoreSink::Listeners listeners)
        : spec(std::move(s)), folder(std::move(dir)),
          sink(store, hub, id, spec, {}, std::make_shared<std::atomic<bool>>(false), {}, std::move(listeners)) {}
    void poll() {
      for (Stage s : {Stage::packing, Stage::alignment}) {
        auto& rows = imported_rows[s == Stage::packing ? 0 : 1];
        const auto samples = folder.series(s);
        // A resumed run starts its file again at its checkpoint: the rows after it come again.
        rows = std::min(rows, samples.size());
        for (; rows < samples.size(); ++rows) sink.sample(samples[rows], static_cast<long>(rows));
      }
      if (const auto p = folder.progress(); p && (!last || p->stage != last->stage || p->step != last->step)) {
        sink.progress(*p);
        last = p;
      }
      if (!has_packing && fs::exists(folder.packing_file())) {
        sink.packing(read_file(folder.packing_file()));
        has_packing = true;
      }
      for (const FrameInfo& f : folder.frames())
        if (frames.insert(f.step).second) sink.frame(read_frame_file(f.path));
    }
    Spec spec;
    ResultFolder folder;
    StoreSink sink;
    std::size_t imported_rows[2] = {0, 0};
    std::optional<Progress> last;
    bool has_packing = false;
    std::set<long> frames;
  };
  std::unique_ptr<Import> import;
  bool scancel_sent = false;
  std::string start_note;  // of a resubmission: where it starts from
};

SlurmExecutor::SlurmExecutor(JobStore& store, JobQueue& queue, EventHub& hub, SlurmOptions options, Log log)
    : store_(store), queue_(queue), hub_(hub), options_(std::move(options)), log_(std::move(log)) {
  for (const SlurmJobRecord& r : store_.slurm_jobs()) {
    auto t = std::make_unique<Tracked>();
    t->record = r;
    tracked_[r.job] = std::move(t);
  }
}

SlurmExecutor::~SlurmExecutor() { stop(); }

void SlurmExecutor::start() {
  std::error_code ec;
  fs::create_directories(options_.workdir, ec);
  if (ec) throw FileError(options_.workdir, "cannot create the Slurm workdir: " + ec.message());
  {
    std::lock_guard lock(mutex_);
    for (const auto& [id, t] : tracked_)
      log_("job " + std::to_string(id) + ": following Slurm job " + std::to_string(t->record.slurm_id) + " again");
  }
  submitter_ = std::jthread([this](std::stop_token st) { submit_loop(st); });
  poller_ = std::jthread([this](std::stop_token st) { poll_loop(st); });
}

void SlurmExecutor::stop() {
  submitter_.request_stop();
  poller_.request_stop();
  queue_.stop();
  submitter_ = {};
  poller_ = {};
}

fs::path SlurmExecutor::folder_of(std::int64_t id) const { return options_.workdir / ("job-" + std::to_string(id)); }

CommandResult SlurmExecutor::slurm(const std::vector<std::string>& argv) {
  CommandResult r = run_command(argv, options_.command_timeout_s);
  std::lock_guard lock(mutex_);
  reachable_ = r.ok();
  if (!r.ok()) {
    last_error_ = r.describe(argv[0]);
    last_error_ms_ = now_ms();
    ++errors_total_;
  }
  return r;
}

bool SlurmExecutor::cancel(std::int64_t id) {
  std::lock_guard lock(mutex_);
  auto it = tracked_.find(id);
  if (it == tracked_.end()) return false;
  it->second->record.cancel_requested = true;
  store_.save_slurm_job(it->second->record);
  return true;
}

int SlurmExecutor::busy() const {
  std::lock_guard lock(mutex_);
  int n = 0;
  for (const auto& [id, t] : tracked_) n += t->slurm && slurm_fate(t->slurm->state) == SlurmFate::running;
  return n;
}

void SlurmExecutor::submit_loop(std::stop_token stop) {
  const auto interval = std::chrono::duration<double>(options_.poll_every_s);
  while (!stop.stop_requested()) {
    {
      std::unique_lock lock(mutex_);
      if (!room_.wait(lock, stop, [&] { return tracked_.size() < static_cast<std::size_t>(options_.max_jobs); })) break;
    }
    const auto id = queue_.pop(stop);
    if (!id || stop.stop_requested()) break;  // popped during shutdown: still queued in the store
    {
      std::lock_guard lock(mutex_);
      if (tracked_.count(*id)) continue;  // in Slurm already (found again after a restart)
    }
    auto t = std::make_unique<Tracked>();
    t->record.job = *id;
    t->record.submissions = 0;
    for (;;) {
      const auto job = store_.job(*id);
      const bool gone = !job || job->state != JobState::queued;  // cancelled or deleted meanwhile
      const bool taken = !gone && submit(*job, *t, "");
      std::unique_lock lock(mutex_);
      waiting_to_submit_.reset();
      if (gone) queue_.done(*id);
      if (taken) tracked_[*id] = std::move(t);
      if (gone || taken) break;
      waiting_to_submit_ = *id;  // Slurm did not take it: again later
      room_.wait_for(lock, stop, interval, [] { return false; });
      if (stop.stop_requested()) return;
    }
    // Its followers wait for it in Slurm (a dependency), not here.
    for (const QueuedJob& f : store_.followers_ready(*id)) queue_.push(f.id, f.priority, f.owner);
  }
}

bool SlurmExecutor::submit(const JobRecord& job, Tracked& t, const std::string& why) {
  const fs::path dir = folder_of(job.id);
  const bool first = t.record.submissions == 0;
  std::optional<std::string> after;  // the Slurm id of the packing this job starts from
  std::string script = "#!/bin/sh\n# magalign job " + std::to_string(job.id) + ", submitted by magalignd\ncd " +
                       shell_quoted(dir.string()) + " || exit 1\n";
  const std::string run = shell_quoted(options_.magalign) + " ";
  std::string every = " --quiet --checkpoint-every " + std::to_string(options_.checkpoint_every_s);
  if (!options_.lammps_command.empty()) {
    std::string words;
    for (const auto& w : options_.lammps_command) words += (words.empty() ? "" : " ") + w;
    every += " --lammps-command " + shell_quoted(words);
  }
  script += "if [ -f checkpoint.bin ]; then exec " + run + "resume ." + every + "; fi\n";
  try {
    if (first) {
      fs::remove_all(dir);
      fs::create_directories(dir);
      write_file_atomic(dir / "spec.json", json::parse(job.spec_json).dump(2) + "\n");
      store_.reset_run(job.id);
    }
    if (job.packing_from) {
      const fs::path source = folder_of(*job.packing_from) / "packing.bin";
      {
        std::lock_guard lock(mutex_);
        if (auto it = tracked_.find(*job.packing_from); it != tracked_.end())
          after = std::to_string(it->second->record.slurm_id);
      }
      if (const auto stored = store_.packing(*job.packing_from); stored && !fs::exists(source)) {
        fs::create_directories(source.parent_path());
        write_file_atomic(source, *stored);
      }
      script += "if [ -f " + shell_quoted(source.string()) + " ]; then exec " + run + "run spec.json --out ." + every +
                " --packing " + shell_quoted(source.string()) + " --packing-source " +
                shell_quoted("job " + std::to_string(*job.packing_from)) + "; fi\n";
    }
    script += "exec " + run + "run spec.json --out ." + every + "\n";
    write_file_atomic(dir / "job.sh", script);
    fs::permissions(dir / "job.sh", fs::perms::owner_all, fs::perm_options::add);
  } catch (const std::exception& e) {
    std::lock_guard lock(mutex_);
    last_error_ = std::string("cannot write the job folder: ") + e.what();
    last_error_ms_ = now_ms();
    ++errors_total_;
    return false;
  }
  std::vector<std::string> argv = {"sbatch", "--parsable", "--job-name=" + slurm_job_name(job.id, job.owner),
                                   "--output=" + (dir / "slurm.out").string(), "--chdir=" + dir.string(),
                                   "--no-requeue",  // a lost run is resubmitted here, from its checkpoint
                                   "--time=" + std::to_string(job.resources.time_limit_min.value_or(options_.time_limit_min)),
                                   ""};
  // A LAMMPS job's cpus are MPI ranks (Slurm may spread them over nodes); ours share one process.
  const bool mpi = json::parse(job.spec_json).value("engine", "") == "lammps";
  argv.back() = (mpi ? "--ntasks=" : "--cpus-per-task=") + std::to_string(job.resources.cpus.value_or(options_.cpus));
  if (!options_.partition.empty()) argv.push_back("--partition=" + options_.partition);
  if (!options_.account.empty()) argv.push_back("--account=" + options_.account);
  if (after) argv.push_back("--dependency=afterany:" + *after);
  argv.insert(argv.end(), options_.sbatch_options.begin(), options_.sbatch_options.end());
  argv.push_back((dir / "job.sh").string());
  const CommandResult r = slurm(argv);
  std::int64_t slurm_id = 0;
  if (!r.ok() || std::from_chars(r.out.data(), r.out.data() + r.out.size(), slurm_id).ec != std::errc()) {
    log_("job " + std::to_string(job.id) + " waits: Slurm did not take it (" + r.describe("sbatch") + ")");
    return false;
  }
  SlurmJobRecord saved;
  {
    std::lock_guard lock(mutex_);
    t.record.slurm_id = slurm_id;
    ++t.record.submissions;
    t.slurm.reset();
    saved = t.record;
  }
  t.scancel_sent = false;
  t.start_note.clear();
  if (!first) {
    const ResultFolder folder(dir);
    const auto at = fs::exists(folder.checkpoint_file()) ? folder.checkpoint_at() : std::nullopt;
    t.start_note = ", resubmission " + std::to_string(t.record.submissions - 1) +
                   (at ? ", resumed from the checkpoint in its folder (" + where_in_run(at->first, at->second) + ")"
                       : ", started over (no checkpoint in its folder)");
  }
  store_.save_slurm_job(saved);
  log_("job " + std::to_string(job.id) + ": submitted as Slurm job " + std::to_string(slurm_id) +
       (after ? " after Slurm job " + *after : "") + why);
  if (first) return true;
  // Followers still waiting on the lost run wait on this one now.
  for (const QueuedJob& f : store_.followers_ready(job.id)) {
    std::optional<std::int64_t> waiting;
    {
      std::lock_guard lock(mutex_);
      if (auto it = tracked_.find(f.id); it != tracked_.end() && it->second->slurm &&
                                         slurm_fate(it->second->slurm->state) == SlurmFate::waiting)
        waiting = it->second->record.slurm_id;
    }
    if (waiting)
      slurm({"scontrol", "update", "JobId=" + std::to_string(*waiting), "Dependency=afterany:" + std::to_string(slurm_id)});
  }
  return true;
}

void SlurmExecutor::poll_loop(std::stop_token stop) {
  const auto interval = std::chrono::duration<double>(options_.poll_every_s);
  while (!stop.stop_requested()) {
    try {
      poll();
    } catch (const std::exception& e) {
      log_(std::string("Slurm poll: internal error: ") + e.what());
    }
    std::unique_lock lock(mutex_);
    room_.wait_for(lock, stop, interval, [] { return false; });
  }
}

void SlurmExecutor::poll() {
  std::vector<Tracked*> jobs;
  {
    std::lock_guard lock(mutex_);
    for (auto& [id, t] : tracked_) jobs.push_back(t.get());
  }
  if (jobs.empty()) return;
  const CommandResult r = slurm({"squeue", "--me", "--noheader", "--states=all", "--format=%i|%T|%r"});
  if (!r.ok()) return;  // jobs wait, and health says why
  const auto states = parse_squeue(r.out);
  for (Tracked* t : jobs) {
    const auto it = states.find(t->record.slurm_id);
    try {
      follow(*t, it == states.end() ? std::nullopt : std::optional(it->second));
    } catch (const std::exception& e) {
      log_("job " + std::to_string(t->record.job) + ": " + e.what());
    }
  }
}

void SlurmExecutor::follow(Tracked& t, const std::optional<SlurmJobState>& seen) {
  SlurmJobRecord rec;  // cancel() may set cancel_requested meanwhile
  {
    std::lock_guard lock(mutex_);
    rec = t.record;
  }
  const std::int64_t id = rec.job;
  const std::string sid = std::to_string(rec.slurm_id);
  const auto job = store_.job(id);
  // Not listed any more (it ended longer than MinJobAge ago): the folder decides, and a
  // run without a summary was lost.
  const SlurmFate fate = seen ? slurm_fate(seen->state) : SlurmFate::lost;
  {
    std::lock_guard lock(mutex_);
    t.slurm = seen;
  }
  const bool active = seen && (fate == SlurmFate::waiting || fate == SlurmFate::running);
  if (!job || is_finished(job->state)) {  // cancelled while it waited in Slurm, or deleted
    if (active) slurm({"scancel", sid});
    return forget(id);
  }
  if (rec.cancel_requested && active && !t.scancel_sent) t.scancel_sent = slurm({"scancel", sid}).ok();
  const std::string said = seen ? "Slurm job " + sid + " " + seen->state + " (" + seen->reason + ")"
                               : "Slurm job " + sid + " is no longer listed by squeue";
  if (fate == SlurmFate::waiting) {
    if (job->state == JobState::running) store_.requeue(id, "requeued: " + said, std::nullopt);
    return;
  }
  const bool ran = fate == SlurmFate::running || fate == SlurmFate::ended;
  if (ran && job->state == JobState::queued &&
      !store_.start_job(id, "running as Slurm job " + sid + t.start_note))
    return;
  if (!t.import) {
    const Spec spec = parse_spec(json::parse(job->spec_json));
    t.import = std::make_unique<Tracked::Import>(store_, hub_, id, spec, folder_of(id),
                                                 sink_listeners(spec.particles.count, log_));
  }
  t.import->poll();
  if (fate == SlurmFate::running) return;

  // It has ended: the folder says how, else Slurm does.
  Tracked::Import& in = *t.import;
  const auto summary = in.folder.summary();
  const std::string status = summary ? summary->value("status", "") : "";
  const bool done = status == status_name(RunStatus::completed) || status == status_name(RunStatus::failed);
  if (done || (fate == SlurmFate::cancelled && rec.cancel_requested)) {
    store_.replace_series(id, in.folder.series(Stage::packing), in.folder.series(Stage::alignment));
    if (done || status == status_name(RunStatus::cancelled)) in.sink.finish(*summary);
    else store_.finish_cancelled(id, "cancelled (" + said + ")");
  } else if (fate == SlurmFate::cancelled) {
    store_.finish_cancelled(id, "cancelled outside magalignd: " + said);
  } else if (fate == SlurmFate::ended) {
    store_.finish_failed(id, said + "; its output is in " + (in.folder.dir() / "slurm.out").string());
  } else if (rec.submissions >= options_.max_submissions) {
    store_.finish_failed(id, said + " after " + std::to_string(rec.submissions) + " submissions (the limit)");
  } else {
    // Lost (TIMEOUT, NODE_FAIL, PREEMPTED, or gone without a summary): once more, from the
    // checkpoint in its folder.
    if (job->state == JobState::running) store_.requeue(id, "resubmitting: " + said, std::nullopt);
    t.import.reset();
    submit(*store_.job(id), t, ", resubmitted: " + said);  // not taken: the next poll tries again
    return;
  }
  log_("job " + std::to_string(id) + ": " + said);
  forget(id);
}

void SlurmExecutor::forget(std::int64_t id) {
  store_.forget_slurm_job(id);
  {
    std::lock_guard lock(mutex_);
    tracked_.erase(id);
  }
  queue_.remove(id);  // still queued there after a restart
  queue_.done(id);
  room_.notify_all();
}

json SlurmExecutor::health() const {
  std::lock_guard lock(mutex_);
  std::map<std::string, int> by_state;  // SUBMITTED: not seen in squeue yet
  for (const auto& [id, t] : tracked_) ++by_state[t->slurm ? t->slurm->state : "SUBMITTED"];
  json s = {{"reachable", reachable_},
            {"errors_total", errors_total_},
            {"workdir", options_.workdir.string()},
            {"jobs", by_state},
            {"last_error", last_error_.empty() ? json(nullptr) : json(last_error_)},
            {"last_error_at", last_error_ms_ ? json(iso8601_utc(last_error_ms_)) : json(nullptr)},
            {"waiting_to_submit", waiting_to_submit_ ? json(*waiting_to_submit_) : json(nullptr)}};
  return {{"executor", "slurm"}, {"slurm", s}};
}

json SlurmExecutor::job_json(std::int64_t id) const {
  std::lock_guard lock(mutex_);
  if (waiting_to_submit_ == id) return {{"slurm", {{"job_id", nullptr}, {"waiting", "Slurm has not taken it: " + last_error_}}}};
  const auto it = tracked_.find(id);
  if (it == tracked_.end()) return json::object();
  const Tracked& t = *it->second;
  return {{"slurm",
           {{"job_id", t.record.slurm_id},
            {"state", t.slurm ? json(t.slurm->state) : json(nullptr)},
            {"reason", t.slurm ? json(t.slurm->reason) : json(nullptr)},
            {"submissions", t.record.submissions}}}};
}

std::string SlurmExecutor::metrics_text() const {
  const json h = health()["slurm"];
  std::string out =
      "# HELP magalign_slurm_up 1 when the last Slurm command answered.\n# TYPE magalign_slurm_up gauge\n"
      "magalign_slurm_up " + std::string(h["reachable"].get<bool>() ? "1" : "0") +
      "\n# HELP magalign_slurm_errors_total Slurm commands that failed.\n# TYPE magalign_slurm_errors_total counter\n"
      "magalign_slurm_errors_total " + h["errors_total"].dump() +
      "\n# HELP magalign_slurm_jobs Jobs submitted to Slurm by their Slurm state.\n# TYPE magalign_slurm_jobs gauge\n";
  for (const auto& [state, n] : h["jobs"].items())
    out += "magalign_slurm_jobs{state=\"" + state + "\"} " + std::to_string(n.get<int>()) + "\n";
  return out;
}

}  // namespace magalign
