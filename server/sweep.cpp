#include "sweep.hpp"

#include <cmath>
#include <map>
#include <set>

#include "json_path.hpp"
#include "spec_json.hpp"

namespace magalign {

using nlohmann::json;

namespace {

std::string last_key(const std::string& dotted) { return dotted.substr(dotted.rfind('.') + 1); }

std::vector<SweepAxis> read_axes(const json& body, std::vector<SpecIssue>& issues) {
  std::vector<SweepAxis> axes;
  auto it = body.find("axes");
  if (it == body.end() || !it->is_array() || it->empty()) {
    issues.push_back({"/axes", "expected a non-empty list of {\"path\": \"alignment.field_T\", \"values\": [0.1, 0.5]}"});
    return axes;
  }
  std::set<std::string> seen;
  for (std::size_t i = 0; i < it->size(); ++i) {
    const json& a = (*it)[i];
    const std::string at = "/axes/" + std::to_string(i);
    if (!a.is_object()) {
      issues.push_back({at, std::string("expected an object {\"path\", \"values\"}, got ") + a.type_name()});
      continue;
    }
    for (const auto& [key, v] : a.items())
      if (key != "path" && key != "values") issues.push_back({at + "/" + pointer_token(key), "unknown key; an axis has path and values"});
    SweepAxis axis;
    const auto path = a.find("path");
    if (path == a.end() || !path->is_string() || path->get<std::string>().empty()) {
      issues.push_back({at + "/path", "expected a dotted spec path such as \"alignment.field_T\" or \"seed\""});
    } else {
      axis.path = path->get<std::string>();
      if (axis.path == "name")
        issues.push_back({at + "/path", "the name of each job is made from the sweep's name and its values"});
      else if (!seen.insert(axis.path).second)
        issues.push_back({at + "/path", "\"" + axis.path + "\" is already an axis; give each path once"});
    }
    const auto values = a.find("values");
    if (values == a.end() || !values->is_array() || values->empty())
      issues.push_back({at + "/values", "expected a non-empty list of values"});
    else
      axis.values.assign(values->begin(), values->end());
    axes.push_back(std::move(axis));
  }
  return axes;
}

// Moves a problem of one point's spec to where the user wrote it: the axis that set the
// key (its path for an unknown key, else the value), or the base.
SpecIssue locate(const SpecIssue& issue, const std::vector<SweepAxis>& axes, const std::vector<std::size_t>& index,
                 const std::string& label) {
  for (std::size_t a = 0; a < axes.size(); ++a) {
    const std::string p = pointer_of_dotted(axes[a].path);
    if (issue.path == p || issue.path.rfind(p + "/", 0) == 0) {
      const bool unknown = issue.message.rfind("unknown key", 0) == 0;
      const std::string at = "/axes/" + std::to_string(a) + (unknown ? "/path" : "/values/" + std::to_string(index[a]));
      return {at, unknown ? issue.message : axes[a].path + " = " + axes[a].values[index[a]].dump() + ": " + issue.message};
    }
  }
  return {"/base" + issue.path, "with" + label + ": " + issue.message};
}

}  // namespace

std::string packing_key(const Spec& spec) {
  json j = spec_to_json(spec);
  for (const char* stage2 : {"name", "alignment", "output"}) j.erase(stage2);
  // Stage 2's multiple time stepping, and the threads, which change no bit.
  for (const char* key : {"dipole_every", "threads"}) j["numerics"].erase(key);
  // The magnetisation model and the remanence's inputs: stage 1 has no magnetics.
  for (const char* key : {"magnetization", "anisotropy_field_T", "polarization_T", "phase_fraction"})
    j["particles"].erase(key);
  return j.dump();
}

namespace {

RequestError sweep_error(const std::vector<SpecIssue>& issues, const std::optional<RequestError>& over) {
  RequestError e("invalid sweep", issues_to_json(issues));
  if (over) {
    e.with_limit(*over->limit, over->limit_value);
    e.cost = over->cost;
  }
  return e;
}

}  // namespace

SweepRequest parse_sweep(const json& body, const ApiLimits& limits, ShapeVolumes* volumes) {
  if (!body.is_object())
    throw RequestError(std::string("the body must be a JSON object {\"name\", \"base\", \"axes\"}, got ") + body.type_name());
  check_body_keys(body);
  std::vector<SpecIssue> issues;
  std::optional<RequestError> over;  // the first point (or the base) over a limit: its name goes with the 400
  for (const auto& [key, v] : body.items())
    if (key != "name" && key != "base" && key != "axes")
      issues.push_back({"/" + pointer_token(key), "unknown key; a sweep has name, base (a job as POST /jobs takes it) and axes"});
  ShapeVolumes own_volumes;
  if (!volumes) volumes = &own_volumes;
  SweepRequest out;
  if (auto name = body.find("name"); name != body.end() && !name->is_string())
    issues.push_back({"/name", std::string("expected a string, got ") + name->type_name()});
  out.axes = read_axes(body, issues);

  std::optional<Submission> base;
  if (!body.contains("base")) {
    issues.push_back({"/base", "missing: the spec every point starts from, e.g. {\"preset\": \"paper-1.4T\"}"});
  } else {
    try {
      base = parse_submission(body.at("base"), limits, volumes);
    } catch (const RequestError& e) {
      if (e.limit && !over) over = e;
      if (e.details.empty()) issues.push_back({"/base", e.what()});
      for (const auto& d : e.details) issues.push_back({"/base" + d.value("path", ""), d.value("message", "")});
    }
  }
  std::size_t count = 1;
  for (const auto& a : out.axes) count = std::min(count * std::max<std::size_t>(a.values.size(), 1), kMaxSweepPoints + 1);
  if (count > kMaxSweepPoints)
    issues.push_back({"/axes", "the axes make more than " + std::to_string(kMaxSweepPoints) + " points; split the sweep"});
  if (!issues.empty()) throw sweep_error(issues, over);

  out.name = body.value("name", base->spec.name + " sweep");
  out.priority = base->priority;
  const json base_json = spec_to_json(base->spec);
  json axes_json = json::array();
  for (const auto& a : out.axes) axes_json.push_back({{"path", a.path}, {"values", a.values}});
  out.definition = {{"name", out.name}, {"base", base_json}, {"axes", axes_json}, {"priority", out.priority}};

  // The odometer over the axes, the last fastest.
  std::vector<std::size_t> index(out.axes.size(), 0);
  std::map<std::string, std::size_t> first_with_key;
  std::set<std::pair<std::string, std::string>> reported;
  for (std::size_t n = 0; n < count; ++n) {
    json j = base_json;
    SweepPoint point;
    point.values = json::array();
    std::string label;
    std::vector<SpecIssue> point_issues;
    for (std::size_t a = 0; a < out.axes.size(); ++a) {
      const json& v = out.axes[a].values[index[a]];
      point.values.push_back(v);
      label.append(" ").append(last_key(out.axes[a].path)).append("=").append(v.dump());
      try {
        set_path(j, out.axes[a].path, v.dump());
      } catch (const SpecError& e) {
        for (const auto& i : e.issues()) point_issues.push_back({"/axes/" + std::to_string(a) + "/path", i.message});
      }
    }
    j["name"] = out.name + label;
    if (point_issues.empty()) {
      try {
        point.spec = parse_spec(j, volumes);
        point.sphere_steps = check_limits(point.spec, limits, volumes).sphere_steps;
      } catch (const SpecError& e) {
        for (const auto& i : e.issues()) point_issues.push_back(locate(i, out.axes, index, label));
      } catch (const RequestError& e) {
        if (e.limit && !over) over = e;
        for (const auto& d : e.details)
          point_issues.push_back(locate({d.value("path", ""), d.value("message", "")}, out.axes, index, label));
      }
    }
    for (auto& i : point_issues)
      if (reported.insert({i.path, i.message}).second) issues.push_back(std::move(i));
    if (point_issues.empty()) {
      auto [it, fresh] = first_with_key.emplace(packing_key(point.spec), out.points.size());
      if (fresh) ++out.packings;
      else point.packing_from = it->second;
    }
    out.points.push_back(std::move(point));
    for (std::size_t a = out.axes.size(); a-- > 0;) {
      if (++index[a] < out.axes[a].values.size()) break;
      index[a] = 0;
    }
  }
  if (!issues.empty()) throw sweep_error(issues, over);
  return out;
}

SweepTable sweep_table(const std::vector<SweepAxis>& axes, const std::vector<SweepRun>& runs) {
  std::vector<SweepRow> rows;
  std::map<std::string, std::size_t> row_of;
  for (const SweepRun& run : runs) {
    json key = json::object();
    for (std::size_t a = 0; a < axes.size() && a < run.values.size(); ++a)
      if (axes[a].path != "seed") key[axes[a].path] = run.values[a];
    auto [it, fresh] = row_of.emplace(key.dump(), rows.size());
    if (fresh) rows.push_back({key, {}, {}, 0, std::nullopt, std::nullopt});
    SweepRow& row = rows[it->second];
    row.job_ids.push_back(run.job_id);
    if (run.alpha_final) row.alpha_final.push_back(*run.alpha_final);
    if (run.state == "succeeded" || run.state == "failed" || run.state == "cancelled") ++row.finished;
  }
  for (SweepRow& row : rows) {
    const auto n = static_cast<double>(row.alpha_final.size());
    if (n < 1) continue;
    double sum = 0;
    for (double a : row.alpha_final) sum += a;
    row.mean = sum / n;
    if (n < 2) continue;
    double ss = 0;
    for (double a : row.alpha_final) ss += (a - *row.mean) * (a - *row.mean);
    row.std_dev = std::sqrt(ss / (n - 1));
  }
  return {axes, std::move(rows)};
}

json SweepTable::to_json() const {
  json out = json::array();
  for (const SweepRow& r : rows)
    out.push_back({{"values", r.values},
                   {"job_ids", r.job_ids},
                   {"n_jobs", r.job_ids.size()},
                   {"n_finished", r.finished},
                   {"n_succeeded", r.alpha_final.size()},
                   {"alpha_final", r.alpha_final},
                   {"alpha_final_mean", r.mean ? json(*r.mean) : json(nullptr)},
                   {"alpha_final_std", r.std_dev ? json(*r.std_dev) : json(nullptr)}});
  return out;
}

void SweepTable::write_csv(std::ostream& os) const {
  // RFC 4180: a cell with a comma, a quote or a line break (a string, or a list such as
  // [0,0,1]) is quoted, its quotes doubled.
  auto cell = [](const json& v) {
    const std::string text = v.is_string() ? v.get<std::string>() : v.dump();
    if (text.find_first_of(",\"\r\n") == std::string::npos) return text;
    std::string quoted = "\"";
    for (char c : text) quoted += c == '"' ? std::string("\"\"") : std::string(1, c);
    return quoted + "\"";
  };
  for (const auto& a : axes)
    if (a.path != "seed") os << a.path << ",";
  os << "n_jobs,n_succeeded,alpha_final_mean,alpha_final_std\n";
  os.precision(17);
  for (const SweepRow& r : rows) {
    for (const auto& a : axes)
      if (a.path != "seed") os << cell(r.values.value(a.path, json())) << ",";
    os << r.job_ids.size() << "," << r.alpha_final.size() << ",";
    if (r.mean) os << *r.mean;
    os << ",";
    if (r.std_dev) os << *r.std_dev;
    os << "\n";
  }
}

}  // namespace magalign
