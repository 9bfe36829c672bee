// What POST /jobs accepts (docs/api.md): a spec as the CLI reads it, or a preset with
// overrides, each with an optional priority; checked against the daemon's limits. No
// HTTP here: problems come back as RequestError.
#pragma once

#include <cstddef>
#include <optional>
#include <stdexcept>
#include <string>

#include <nlohmann/json.hpp>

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
};

struct ApiLimits {
  int max_particles = 100000;      // per job; a user's quota may override it
  double max_simulated_us = 20000;  // per job; a user's quota may override it
  std::size_t max_body_bytes = 1 << 20;
  std::size_t max_queued_jobs = 1000;  // all users together
  std::size_t max_jobs = 100;          // queued plus running per user (auth on); a user's quota may override it
  int max_time_limit_min = 7 * 24 * 60;  // largest resources.time_limit_min
  int max_cpus = 64;                     // largest resources.cpus
};

inline constexpr int kMaxPriority = 1000;

struct Submission {
  Spec spec;
  int priority = 0;
  JobResources resources;
};

class ShapeVolumes;

// Throws RequestError listing every problem found. volumes: as parse_spec takes it (none:
// this call's own).
Submission parse_submission(const nlohmann::json& body, const ApiLimits& limits, ShapeVolumes* volumes = nullptr);

// Throws RequestError (with the limit named) when the spec is over one of limits.
void check_limits(const Spec& spec, const ApiLimits& limits, ShapeVolumes* volumes = nullptr);

}  // namespace magalign
