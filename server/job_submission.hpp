// What POST /jobs accepts (docs/api.md): a spec as the CLI reads it, or a preset with
// overrides, each with an optional priority; checked against the daemon's limits. No
// HTTP here: problems come back as RequestError.
#pragma once

#include <cstddef>
#include <optional>
#include <stdexcept>
#include <string>

#include <nlohmann/json.hpp>

#include "job_cost.hpp"
#include "job_resources.hpp"
#include "spec.hpp"

namespace magalign {

// A request the service cannot take, with what is wrong: {"error": message, "details":
// [{"path", "message"}, ...]} plus, over a limit, "limit" and "limit_value". The HTTP layer
// answers it with 400; the command line prints it.
class RequestError : public std::runtime_error {
 public:
  explicit RequestError(const std::string& message, nlohmann::json details = nlohmann::json::array());
  RequestError& with_limit(const std::string& name, nlohmann::json value);
  nlohmann::json body() const;

  nlohmann::json details;
  std::optional<std::string> limit;
  nlohmann::json limit_value;
  nlohmann::json cost;  // over a cost limit: the job's estimate (job_cost.hpp cost_to_json)
};

struct ApiLimits {
  int max_particles = 100000;      // per job; a user's quota may override it
  double max_simulated_us = 20000;  // per job; a user's quota may override it
  std::size_t max_body_bytes = 1 << 20;
  std::size_t max_queued_jobs = 1000;  // all users together
  std::size_t max_jobs = 100;          // queued plus running per user (auth on); a user's quota may override it
  int max_time_limit_min = 7 * 24 * 60;  // largest resources.time_limit_min
  int max_cpus = 64;                     // largest resources.cpus
  // A job's estimated cost (job_cost.hpp), each per job (docs/deploy.md, "Limits").
  double max_spheres = 300000;     // bodies x spheres per body
  double max_steps = 1e9;          // both stages, from the resolved time steps
  double max_pairs = 5e7;          // entries of the contact or of the dipole list
  double max_frames = 2000;        // stage 2 frames kept
  double max_samples = 2e6;        // series rows, both stages
  double max_grid_cells = 2e7;     // placement and neighbour grids
  double max_memory_mb = 4000;     // the run in memory
  double max_stored_mb = 2000;     // what the store keeps of it
  // Per user, over all of the user's queued and running jobs (with auth off, all jobs are
  // one user's): the sphere-steps of their estimates together. One job over it is a 400,
  // a job that would take the user's jobs over it a 429.
  double max_user_sphere_steps = 1e14;
};

// The cost limits, e.g. to lift them all where the command line runs what it is given.
inline constexpr double ApiLimits::*kCostLimits[] = {
    &ApiLimits::max_spheres, &ApiLimits::max_steps,      &ApiLimits::max_pairs,     &ApiLimits::max_frames,
    &ApiLimits::max_samples, &ApiLimits::max_grid_cells, &ApiLimits::max_memory_mb, &ApiLimits::max_stored_mb,
    &ApiLimits::max_user_sphere_steps};

inline constexpr int kMaxPriority = 1000;
// Most object keys in one POST /jobs or /sweeps body, all levels together (a full spec has
// about 60): a body of many unknown keys costs its checks, not a simulation.
inline constexpr std::size_t kMaxBodyKeys = 1000;
// Entries a neighbour list can index (its offsets are int), whatever max_pairs says.
inline constexpr double kMaxListEntries = 1e9;
// Throws RequestError (limit max_body_keys) when body has more object keys than kMaxBodyKeys.
void check_body_keys(const nlohmann::json& body);

struct Submission {
  Spec spec;
  int priority = 0;
  JobResources resources;
  double sphere_steps = 0;  // its estimated work (JobCost::sphere_steps)
};

class ShapeVolumes;

// Throws RequestError listing every problem found. volumes: as parse_spec takes it (none:
// this call's own).
Submission parse_submission(const nlohmann::json& body, const ApiLimits& limits, ShapeVolumes* volumes = nullptr);

// Throws RequestError (with the limit named, and the estimate as "cost") when the spec is
// over one of limits: max_particles, max_simulated_us and the cost limits; else the estimate.
JobCost check_limits(const Spec& spec, const ApiLimits& limits, ShapeVolumes* volumes = nullptr);

}  // namespace magalign
