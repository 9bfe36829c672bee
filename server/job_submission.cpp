#include "job_submission.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>

#include "job_cost.hpp"
#include "json_path.hpp"
#include "presets.hpp"
#include "spec_json.hpp"

namespace magalign {

using nlohmann::json;

RequestError::RequestError(const std::string& message, json details)
    : std::runtime_error(message), details(std::move(details)) {}

RequestError& RequestError::with_limit(const std::string& name, json value) {
  limit = name;
  limit_value = std::move(value);
  return *this;
}

json RequestError::body() const {
  json b = {{"error", what()}, {"details", details.is_array() ? details : json::array()}};
  if (limit) {
    b["limit"] = *limit;
    b["limit_value"] = limit_value;
  }
  if (!cost.is_null()) b["cost"] = cost;
  return b;
}

namespace {

std::optional<int> read_priority(const json& body, std::vector<SpecIssue>& issues) {
  auto it = body.find("priority");
  if (it == body.end()) return 0;
  const json& p = *it;
  std::string range = "[-";
  range += std::to_string(kMaxPriority) + ", " + std::to_string(kMaxPriority) + "]";
  if (!p.is_number() || (p.is_number_float() && std::floor(p.get<double>()) != p.get<double>())) {
    issues.push_back({"/priority", "expected an integer in " + range + ", got " + std::string(p.type_name()) + " " + p.dump()});
    return std::nullopt;
  }
  const double v = p.get<double>();
  if (v < -kMaxPriority || v > kMaxPriority) {
    issues.push_back({"/priority", "must be in " + range + ", got " + p.dump()});
    return std::nullopt;
  }
  return static_cast<int>(v);
}

// {"time_limit_min": N, "cpus": N}, each optional, each an integer in [1, its cap].
JobResources read_resources(const json& body, const ApiLimits& limits, std::vector<SpecIssue>& issues) {
  JobResources r;
  auto it = body.find("resources");
  if (it == body.end()) return r;
  if (!it->is_object()) {
    issues.push_back({"/resources", "expected an object such as {\"time_limit_min\": 60, \"cpus\": 2}, got " +
                                        std::string(it->type_name())});
    return r;
  }
  const std::pair<const char*, std::pair<std::optional<int>*, int>> fields[] = {
      {"time_limit_min", {&r.time_limit_min, limits.max_time_limit_min}}, {"cpus", {&r.cpus, limits.max_cpus}}};
  for (const auto& [key, value] : it->items()) {
    const std::string at = std::string("/resources/").append(pointer_token(key));
    const std::string& name = key;  // clang 14 cannot capture a structured binding
    const auto field = std::find_if(std::begin(fields), std::end(fields), [&](const auto& f) { return name == f.first; });
    if (field == std::end(fields)) {
      issues.push_back({at, "unknown key; expected time_limit_min, cpus"});
      continue;
    }
    const int cap = field->second.second;
    const std::string range = "[1, " + std::to_string(cap) + "]";
    if (!value.is_number() || std::floor(value.get<double>()) != value.get<double>() || value.get<double>() < 1 ||
        value.get<double>() > cap) {
      issues.push_back({at, "expected an integer in " + range + " (the daemon's max_" + key + "), got " + value.dump()});
      continue;
    }
    *field->second.first = static_cast<int>(value.get<double>());
  }
  return r;
}

// {"preset": NAME, "set": {...}, "priority": N} -> the spec JSON; problems into issues.
json preset_spec_json(const json& body, std::vector<SpecIssue>& issues) {
  for (const auto& [key, value] : body.items())
    if (key != "preset" && key != "set" && key != "priority" && key != "resources")
      issues.push_back({std::string("/").append(pointer_token(key)),
                        "unknown key next to \"preset\"; expected preset, set, priority, resources (change spec keys with "
                        "\"set\": {\"" + key + "\": ...} or send a full spec without \"preset\")"});
  const json& name = body.at("preset");
  if (!name.is_string()) {
    issues.push_back({"/preset", "expected the name of a preset (a string), got " + std::string(name.type_name())});
    return nullptr;
  }
  json spec;
  try {
    spec = find_preset(name.get<std::string>()).overlay;
  } catch (const UnknownPreset& e) {
    issues.push_back({"/preset", e.what()});
    return nullptr;
  }
  if (auto it = body.find("set"); it != body.end()) {
    if (!it->is_object()) {
      issues.push_back({"/set", "expected an object of dotted keys and values, e.g. {\"alignment.field_T\": 0.5}, got " +
                                    std::string(it->type_name())});
      return nullptr;
    }
    for (const auto& [key, value] : it->items()) {
      try {
        set_path(spec, key, value.dump());
      } catch (const SpecError& e) {
        const std::string at = std::string("/set/").append(pointer_token(key));
        for (const auto& i : e.issues()) issues.push_back({at, i.message});
      }
    }
  }
  return spec;
}

// The "set" keys by the pointers they write and every pointer above them (the first key
// in order wins), built once per body: an unknown key in the spec (a typo in "set") is
// reported at /set/KEY, where the user wrote it. A bad value stays at its path in the
// resolved spec.
std::map<std::string, std::string> set_keys_by_pointer(const json& body) {
  std::map<std::string, std::string> out;
  auto set = body.find("set");
  if (!body.contains("preset") || set == body.end() || !set->is_object()) return out;
  for (const auto& [key, value] : set->items()) {
    std::string pointer;
    for (const auto& k : split_dotted(key)) out.emplace(pointer += "/" + pointer_token(k), key);
  }
  return out;
}

std::size_t count_keys(const json& j, std::size_t so_far) {
  if (j.is_object()) so_far += j.size();
  if (j.is_structured())
    for (const auto& v : j) {
      if (so_far > kMaxBodyKeys) break;
      so_far = count_keys(v, so_far);
    }
  return so_far;
}

// A figure of the estimate over its limit: the limit's name, its value, the figure, what
// the message calls it, and the spec key that most changes it.
struct Over {
  const char* limit;
  double max, value;
  const char* what;
  std::string path;
};

std::string figure(double x) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.4g", x);
  return buf;
}

}  // namespace

void check_body_keys(const json& body) {
  const std::size_t n = count_keys(body, 0);
  if (n <= kMaxBodyKeys) return;
  const std::string msg = "the body has more than " + std::to_string(kMaxBodyKeys) +
                          " object keys (a full spec has about 60); send fewer";
  throw RequestError("over a limit: " + msg, json::array({{{"path", ""}, {"message", msg}}}))
      .with_limit("max_body_keys", kMaxBodyKeys);
}

JobCost check_limits(const Spec& spec, const ApiLimits& limits, ShapeVolumes* volumes) {
  if (spec.particles.count > limits.max_particles) {
    const std::string msg = "particles.count is " + std::to_string(spec.particles.count) +
                            ", over the daemon's limit max_particles = " + std::to_string(limits.max_particles);
    throw RequestError("over a limit: " + msg, json::array({{{"path", "/particles/count"}, {"message", msg}}}))
        .with_limit("max_particles", limits.max_particles);
  }
  const double stage1_us = spec_figures(spec, volumes).packing_time_estimate_us;
  const double total_us = stage1_us + spec.alignment.duration_us;
  if (total_us > limits.max_simulated_us) {
    char msg[400];
    std::snprintf(msg, sizeof msg,
                  "the run would simulate up to %.6g us (stage 1 up to %.6g us, stage 2 %.6g us), over the "
                  "daemon's limit max_simulated_us = %.6g us",
                  total_us, stage1_us, spec.alignment.duration_us, limits.max_simulated_us);
    throw RequestError(std::string("over a limit: ") + msg,
                   json::array({{{"path", "/alignment/duration_us"}, {"message", msg}}}))
        .with_limit("max_simulated_us", limits.max_simulated_us);
  }

  const JobCost c = estimate_cost(spec, volumes);
  const bool clumps = spec.particles.shape != "sphere";
  const bool fixed_packing_dt = spec.packing.dt_s.has_value(), fixed_alignment_dt = spec.alignment.dt_s.has_value();
  const std::string step_path = c.steps_packing >= c.steps_alignment
                                    ? (fixed_packing_dt ? "/packing/dt_s" : "/particles/count")
                                    : (fixed_alignment_dt ? "/alignment/dt_s" : "/alignment/duration_us");
  // The lists index their entries with int: beyond that no max_pairs lets a job in.
  const double max_pairs = std::min(limits.max_pairs, kMaxListEntries);
  const bool all_pairs = !spec.alignment.dipole_cutoff_d;
  const Over figures[] = {
      {"max_spheres", limits.max_spheres, c.spheres, "spheres (bodies x spheres per body)",
       spec.particles.shape == "rod" ? "/particles/rod_spheres" : clumps ? "/particles/shape" : "/particles/count"},
      {"max_steps", limits.max_steps, c.steps, "time steps (both stages, from the resolved dt)", step_path},
      {"max_pairs", max_pairs, std::max(c.contact_pairs, c.dipole_pairs), "pairs in a neighbour list",
       c.dipole_pairs > c.contact_pairs && (all_pairs || c.dipole_pairs > max_pairs) ? "/alignment/dipole_cutoff_d"
                                                                                    : "/particles/count"},
      {"max_frames", limits.max_frames, c.frames, "stage 2 frames",
       spec.output.snapshot_every_us ? "/output/snapshot_every_us" : "/output/snapshot_count"},
      {"max_samples", limits.max_samples, c.samples, "series rows (both stages)", "/output/sample_every_us"},
      {"max_grid_cells", limits.max_grid_cells, c.grid_cells, "grid cells (placement and neighbour grids)",
       "/container/initial_height_d"},
      {"max_memory_mb", limits.max_memory_mb, c.memory_bytes / 1e6, "MB of memory while it runs", "/particles/count"},
      {"max_stored_mb", limits.max_stored_mb, c.stored_bytes / 1e6, "MB in the store",
       c.frames * c.spheres * 60 > c.samples * 300 ? (spec.output.snapshot_every_us ? "/output/snapshot_every_us"
                                                                                      : "/output/snapshot_count")
                                                   : "/output/sample_every_us"},
      {"max_user_sphere_steps", limits.max_user_sphere_steps, c.sphere_steps,
       "sphere-steps (spheres x steps), more than all of a user's jobs together may take", step_path}};
  json details = json::array();
  const Over* first = nullptr;
  for (const Over& o : figures) {
    if (!(o.value > o.max)) continue;
    if (!first) first = &o;
    std::string msg = "the job would need about " + figure(o.value) + " " + o.what + ", over the daemon's limit " +
                      o.limit + " = " + figure(o.max);
    if (o.max == kMaxListEntries) msg += " (the most a list can index)";
    details.push_back({{"path", o.path}, {"message", msg}});
  }
  if (!first) return c;
  RequestError e("over a limit: " + details[0]["message"].get<std::string>(), details);
  e.with_limit(first->limit, first->max);
  e.cost = cost_to_json(c);
  throw e;
}

Submission parse_submission(const json& body, const ApiLimits& limits, ShapeVolumes* volumes) {
  if (!body.is_object())
    throw RequestError(std::string("the body must be a JSON object (a spec, or {\"preset\": NAME}), got ") +
                            body.type_name());
  check_body_keys(body);
  ShapeVolumes own_volumes;  // parse_spec and check_limits share the clump's volume
  if (!volumes) volumes = &own_volumes;
  std::vector<SpecIssue> issues;
  const std::optional<int> priority = read_priority(body, issues);
  const JobResources resources = read_resources(body, limits, issues);
  json spec_json;
  if (body.contains("preset")) {
    spec_json = preset_spec_json(body, issues);
  } else {
    spec_json = body;
    spec_json.erase("priority");
    spec_json.erase("resources");
  }
  std::optional<Spec> spec;
  if (!spec_json.is_null()) {
    try {
      spec = parse_spec(spec_json, volumes);
    } catch (const SpecError& e) {
      const auto set_keys = set_keys_by_pointer(body);
      for (SpecIssue i : e.issues()) {
        if (i.message.rfind("unknown key", 0) == 0)
          if (auto key = set_keys.find(i.path); key != set_keys.end()) i.path = "/set/" + pointer_token(key->second);
        issues.push_back(i);
      }
    }
  }
  if (!issues.empty() || !spec || !priority) throw RequestError("invalid spec", issues_to_json(issues));
  const JobCost cost = check_limits(*spec, limits, volumes);
  return {*spec, *priority, resources, cost.sphere_steps};
}

}  // namespace magalign
