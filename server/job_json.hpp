// The job as the API shows it, and the data of its server-sent events (docs/api.md).
#pragma once

#include <cstdint>
#include <string>

#include <nlohmann/json.hpp>

#include "job_store.hpp"
#include "sweep.hpp"

namespace magalign {

// "2024-05-01T09:30:12.345Z"
std::string iso8601_utc(std::int64_t unix_ms);

// The job object of docs/api.md.
nlohmann::json job_to_json(const JobRecord& job);

// {"id", "state", "stage", "progress", "alpha", "error", "at", "note"}
nlohmann::json state_event_json(const JobRecord& job, const Transition& t);

// {"id", "state", "stage", "progress", "alpha", "t_s", "step"}
nlohmann::json progress_event_json(std::int64_t id, const Progress& p);

// One snapshot of a job, in the list of GET /jobs/{id}/snapshots and as the data of a
// "snapshot" event: {"job_id", "index", "step", "t_s", "alpha", "rendered", "url"}
nlohmann::json snapshot_json(std::int64_t id, std::size_t index, const StoredFrame& frame);

// GET /sweeps/{id}: the sweep, its jobs with their axis values, how many packings it ran,
// and the alpha_final table (sweep_table).
nlohmann::json sweep_to_json(const SweepRecord& sweep);
SweepTable sweep_table_of(const SweepRecord& sweep);

}  // namespace magalign
