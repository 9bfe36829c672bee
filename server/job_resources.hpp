// What a job asks of a cluster (POST /jobs "resources", docs/api.md): read and capped in
// job_submission, kept by the store, used by the Slurm executor.
#pragma once

#include <optional>

namespace magalign {

// Unset: the daemon's default (slurm_time_limit_min, slurm_cpus).
struct JobResources {
  std::optional<int> time_limit_min;
  std::optional<int> cpus;
  bool operator==(const JobResources&) const = default;
};

}  // namespace magalign
