#include "job_json.hpp"

#include <ctime>
#include <map>

#include "sweep.hpp"

namespace magalign {

using nlohmann::json;

namespace {

template <class T>
json opt(const std::optional<T>& v) {
  return v ? json(*v) : json(nullptr);
}
json opt_time(const std::optional<std::int64_t>& v) { return v ? json(iso8601_utc(*v)) : json(nullptr); }

json parse_or_null(const std::optional<std::string>& text) {
  if (!text) return nullptr;
  json j = json::parse(*text, nullptr, false);
  return j.is_discarded() ? json(nullptr) : j;
}

}  // namespace

std::string iso8601_utc(std::int64_t unix_ms) {
  const std::time_t secs = static_cast<std::time_t>(unix_ms / 1000);
  std::tm tm{};
  gmtime_r(&secs, &tm);
  char buf[40];
  const std::size_t n = std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%S", &tm);
  std::snprintf(buf + n, sizeof buf - n, ".%03dZ", static_cast<int>(unix_ms % 1000));
  return buf;
}

json job_to_json(const JobRecord& r) {
  json transitions = json::array();
  for (const Transition& t : r.transitions)
    transitions.push_back({{"state", job_state_name(t.state)}, {"at", iso8601_utc(t.at_ms)}, {"note", t.note}});
  json spec = json::parse(r.spec_json, nullptr, false);
  return {
      {"id", r.id},
      {"name", r.name},
      {"owner", opt(r.owner)},
      {"state", job_state_name(r.state)},
      {"stage", stage_name(r.stage)},
      {"progress", r.progress},
      {"alpha", opt(r.alpha)},
      {"priority", r.priority},
      {"created_at", iso8601_utc(r.created_ms)},
      {"started_at", opt_time(r.started_ms)},
      {"finished_at", opt_time(r.finished_ms)},
      {"has_packing", r.has_packing},
      {"sweep_id", opt(r.sweep_id)},
      {"packing_from", opt(r.packing_from)},
      {"resources", {{"time_limit_min", opt(r.resources.time_limit_min)}, {"cpus", opt(r.resources.cpus)}}},
      {"spec", spec.is_discarded() ? json(nullptr) : spec},
      {"summary", r.state == JobState::succeeded ? parse_or_null(r.summary_json) : json(nullptr)},
      {"error", r.state == JobState::failed ? opt(r.error) : json(nullptr)},
      {"transitions", transitions},
  };
}

json state_event_json(const JobRecord& r, const Transition& t) {
  return {
      {"id", r.id},
      {"state", job_state_name(t.state)},
      {"stage", stage_name(r.stage)},
      {"progress", r.progress},
      {"alpha", opt(r.alpha)},
      {"error", t.state == JobState::failed ? opt(r.error) : json(nullptr)},
      {"at", iso8601_utc(t.at_ms)},
      {"note", t.note},
  };
}

json progress_event_json(std::int64_t id, const Progress& p) {
  return {
      {"id", id},
      {"state", "running"},
      {"stage", stage_name(p.stage)},
      {"progress", p.fraction},
      {"alpha", p.stage == Stage::packing ? json(nullptr) : json(p.alpha)},
      {"t_s", p.t_s},
      {"step", p.step},
  };
}

json snapshot_json(std::int64_t id, std::size_t index, const StoredFrame& frame) {
  return {
      {"job_id", id},
      {"index", index},
      {"step", frame.step},
      {"t_s", frame.t_s},
      {"alpha", frame.alpha},
      {"rendered", frame.has_png},
      {"url", "/api/v1/jobs/" + std::to_string(id) + "/snapshots/" + std::to_string(index) + ".png"},
  };
}

SweepTable sweep_table_of(const SweepRecord& s) {
  const json def = json::parse(s.definition_json, nullptr, false);
  std::vector<SweepAxis> axes;
  if (def.is_object())
    for (const auto& a : def.value("axes", json::array()))
      axes.push_back({a.value("path", ""), a.value("values", json::array()).get<std::vector<json>>()});
  std::vector<SweepRun> runs;
  for (const SweepJob& j : s.jobs)
    runs.push_back({json::parse(j.values_json, nullptr, false), j.id, job_state_name(j.state), j.alpha_final});
  return sweep_table(axes, runs);
}

json sweep_to_json(const SweepRecord& s) {
  const json def = json::parse(s.definition_json, nullptr, false);
  json jobs = json::array();
  std::map<std::string, int> counts;
  for (JobState st : kAllJobStates) counts[job_state_name(st)] = 0;
  std::size_t packed = 0;
  double progress = 0;
  for (const SweepJob& j : s.jobs) {
    const json values = json::parse(j.values_json, nullptr, false);
    jobs.push_back({{"id", j.id},
                    {"state", job_state_name(j.state)},
                    {"progress", j.progress},
                    {"values", values},
                    {"packing_from", opt(j.packing_from)},
                    {"alpha_final", opt(j.alpha_final)}});
    ++counts[job_state_name(j.state)];
    if (j.has_packing && !j.packing_from) ++packed;
    progress += j.progress;
  }
  const int unfinished = counts["queued"] + counts["running"];
  return {
      {"id", s.id},
      {"name", s.name},
      {"owner", opt(s.owner)},
      {"created_at", iso8601_utc(s.created_ms)},
      {"state", unfinished == 0 ? "finished" : counts["running"] > 0 || unfinished < static_cast<int>(s.jobs.size())
                                                   ? "running" : "queued"},
      {"progress", s.jobs.empty() ? 0.0 : progress / static_cast<double>(s.jobs.size())},
      {"axes", def.is_object() ? def.value("axes", json::array()) : json::array()},
      {"base", def.is_object() ? def.value("base", json()) : json()},
      {"counts", counts},
      {"packings", {{"planned", s.packings_planned}, {"run", packed}}},
      {"jobs", jobs},
      {"table", sweep_table_of(s).to_json()},
  };
}

}  // namespace magalign
