// Parameter sweeps (docs/api.md, "Sweeps"): a base spec and axes (spec paths with lists of
// values) expand into the Cartesian product of specs; points whose stage 1 is the same
// share one packing; finished points reduce to a table of alpha_final, mean and standard
// deviation over the seed axis. No HTTP and no store here: the daemon and the CLI share it.
#pragma once

#include <cstdint>
#include <optional>
#include <ostream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "job_submission.hpp"
#include "spec.hpp"

namespace magalign {

inline constexpr std::size_t kMaxSweepPoints = 1000;

struct SweepAxis {
  std::string path;                   // dotted spec path, e.g. "alignment.field_T", "seed"
  std::vector<nlohmann::json> values;  // as given
};

struct SweepPoint {
  Spec spec;
  nlohmann::json values;  // one per axis, in axis order
  // Index of the earlier point whose packing this one reuses; none: it packs its own.
  std::optional<std::size_t> packing_from;
  double sphere_steps = 0;  // its estimated work (JobCost::sphere_steps)
};

struct SweepRequest {
  std::string name;
  int priority = 0;
  std::vector<SweepAxis> axes;
  std::vector<SweepPoint> points;  // the first axis varies slowest
  std::size_t packings = 0;        // points without packing_from
  nlohmann::json definition;       // {"name", "base": resolved spec, "axes": [{"path", "values"}], "priority"}
};

// {"name", "base": a POST /jobs body (a spec, or {"preset", "set"}), "axes": [{"path",
// "values": [...]}, ...], "priority"}. Throws RequestError listing every problem, with
// JSON-Pointer paths into the body (a bad value of an axis at /axes/I/values/J). Each
// distinct clump shape is computed once (in volumes when given).
SweepRequest parse_sweep(const nlohmann::json& body, const ApiLimits& limits, ShapeVolumes* volumes = nullptr);

// What stage 1 depends on: the spec without its name, alignment and output. Two specs with
// the same key pack the same bed (the core is deterministic).
std::string packing_key(const Spec& spec);

// One finished or unfinished point of a sweep, as the table needs it.
struct SweepRun {
  nlohmann::json values;  // one per axis
  std::int64_t job_id = 0;
  std::string state;                    // job state name
  std::optional<double> alpha_final;    // once succeeded
};

// alpha_final per point of the axes other than "seed": mean and sample standard deviation
// (n - 1) over the seeds of the point that succeeded.
struct SweepRow {
  nlohmann::json values;  // {"path": value} of the non-seed axes
  std::vector<std::int64_t> job_ids;
  std::vector<double> alpha_final;  // of the succeeded ones, in seed order
  int finished = 0;                 // succeeded, failed or cancelled
  std::optional<double> mean, std_dev;
};

// A sweep's table, the one view its JSON ("table" of GET /sweeps/{id}, sweep.json) and its
// CSV are written from.
struct SweepTable {
  std::vector<SweepAxis> axes;
  std::vector<SweepRow> rows;
  nlohmann::json to_json() const;
  // Header: the non-seed axis paths, then n_jobs, n_succeeded, alpha_final_mean, alpha_final_std.
  void write_csv(std::ostream& os) const;
};
SweepTable sweep_table(const std::vector<SweepAxis>& axes, const std::vector<SweepRun>& runs);

}  // namespace magalign
