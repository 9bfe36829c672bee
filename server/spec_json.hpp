// The one JSON edge for job specs (DESIGN §7: validate once, at the edge). Used by the
// command-line tool and by the daemon: nothing here prints or exits; every problem is
// reported as data in a SpecError.
#pragma once

#include <map>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "spec.hpp"

namespace magalign {

struct SpecIssue {
  std::string path;     // JSON Pointer of the offending key, e.g. "/alignment/field_T"; "" = the whole spec
  std::string message;  // what is wrong and what is allowed
};

// Carries every problem found, not just the first.
class SpecError : public std::runtime_error {
 public:
  explicit SpecError(std::vector<SpecIssue> issues);
  const std::vector<SpecIssue>& issues() const noexcept { return issues_; }

 private:
  std::vector<SpecIssue> issues_;
};

struct ClumpShape;  // core/clump.hpp (Eigen: not in this header, which the HTTP layer includes)

// Each clump shape asked for, computed once: clump_shape integrates the union of
// overlapping spheres, and the points of a sweep share a few shapes. For the checks of
// one request (not shared between threads).
class ShapeVolumes {
 public:
  const ClumpShape& shape(const ParticlesSpec& p);
  int computed() const { return computed_; }  // clump shapes computed so far

 private:
  std::map<std::string, std::shared_ptr<const ClumpShape>> shapes_;  // by the keys that make the shape
  int computed_ = 0;
};

// Spec{} overlaid with the keys of j (names and nesting exactly as in core/spec.hpp),
// range-checked and cross-checked. Throws SpecError listing all problems. volumes: where
// to find a clump's volume (none: computed here).
Spec parse_spec(const nlohmann::json& j, ShapeVolumes* volumes = nullptr);

// The full resolved spec, every key present: parse_spec(spec_to_json(s)) == s.
// Unset optionals are written as "auto" (dt_s), "none" (dipole_cutoff_d), null (wall_friction).
nlohmann::json spec_to_json(const Spec& spec);

// --set support: "alignment.field_T" + "0.5" sets j["alignment"]["field_T"] = 0.5. The value
// is parsed as JSON when it is valid JSON, otherwise taken as a plain string. Missing
// intermediate objects are created. Throws SpecError when the path is empty or runs
// through a value that is not an object.
void set_path(nlohmann::json& j, const std::string& dotted, const std::string& value);

// Figures of the model a spec builds (build_model, no simulation), in the units of their names.
struct SpecFigures {
  double lid_height_d = 0;           // final lid height h = N m / (rho_f side^2), SPEC §5
  double lid_height_um = 0;
  double body_volume_d3 = 0;         // one body (the union of a clump's spheres), in d^3
  double body_mass_kg = 0;           // one body
  double moment_Am2 = 0;             // |m| = sigma * mass, SPEC §1
  double filling_fraction = 0;       // rho_f / rho: volume fraction under the lid at the end
  double start_volume_fraction = 0;  // sphere volume / container volume at the sparse start
  double packing_time_estimate_us = 0;  // lid travel (fast, then slow zone) plus settle_max_us: the longest stage 1 expected
};
SpecFigures spec_figures(const Spec& spec, ShapeVolumes* volumes = nullptr);

// Limits the parser enforces that are not plain ranges of one key.
inline constexpr double kRandomClosePacking = 0.64;  // filling_density / density must stay below
inline constexpr double kMaxStartVolumeFraction = 0.3;
inline constexpr double kMaxSeriesRows = 1e6;  // samples per stage: duration / sample interval
// Smallest packing.dt_s and alignment.dt_s: far below any contact time of a micrometre grain
// (the auto steps are about 1e-10 s), and far above the denormal numbers.
inline constexpr double kMinTimeStep_s = 1e-15;

// [{"path": ..., "message": ...}, ...] for API answers.
nlohmann::json issues_to_json(const std::vector<SpecIssue>& issues);

}  // namespace magalign
