#include "job_submission.hpp"

#include <algorithm>
#include <cmath>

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
    const auto field = std::find_if(std::begin(fields), std::end(fields), [&](const auto& f) { return key == f.first; });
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

// The "set" key that put an unknown key into the spec (a typo in it), if any: such a
// problem is reported at /set/KEY, where the user wrote it. A bad value stays at its
// path in the resolved spec.
std::optional<std::string> set_key_behind(const json& body, const SpecIssue& issue) {
  auto set = body.find("set");
  if (!body.contains("preset") || set == body.end() || !set->is_object()) return std::nullopt;
  if (issue.message.rfind("unknown key", 0) != 0) return std::nullopt;
  for (const auto& [key, value] : set->items()) {
    std::string pointer;
    for (const auto& k : split_dotted(key)) {
      pointer += "/" + pointer_token(k);
      if (pointer == issue.path) return key;
    }
  }
  return std::nullopt;
}

}  // namespace

void check_limits(const Spec& spec, const ApiLimits& limits, ShapeVolumes* volumes) {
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
}

Submission parse_submission(const json& body, const ApiLimits& limits, ShapeVolumes* volumes) {
  if (!body.is_object())
    throw RequestError(std::string("the body must be a JSON object (a spec, or {\"preset\": NAME}), got ") +
                            body.type_name());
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
      for (SpecIssue i : e.issues()) {
        if (auto key = set_key_behind(body, i)) i.path = "/set/" + pointer_token(*key);
        issues.push_back(i);
      }
    }
  }
  if (!issues.empty() || !spec || !priority) throw RequestError("invalid spec", issues_to_json(issues));
  check_limits(*spec, limits, volumes);
  return {*spec, *priority, resources};
}

}  // namespace magalign
