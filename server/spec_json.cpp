#include "spec_json.hpp"

#include "clump.hpp"  // core: no HTTP headers in this file, so Eigen is safe here
#include "model.hpp"
#include "size_distribution.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <limits>
#include <set>
#include <string_view>

#include "json_path.hpp"
#include "lammps_deck.hpp"

namespace magalign {

using nlohmann::json;

namespace {

// Shortest text that reads back to the same double.
std::string num(double x) {
  char buf[64];
  auto r = std::to_chars(buf, buf + sizeof buf, x);
  return std::string(buf, r.ptr);
}

// A value as it appears in a message: numbers as written, strings quoted, others by type.
std::string shown(const json& v) {
  if (v.is_string() || v.is_number() || v.is_boolean() || v.is_null()) {
    std::string s = v.dump(-1, ' ', false, json::error_handler_t::replace);
    if (s.size() > 60) s = s.substr(0, 57) + "...";
    return s;
  }
  return std::string("an ") + v.type_name();
}

// Four significant digits, for figures derived in a message.
std::string approx(double x) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.4g", x);
  return buf;
}

std::string got(const json& v) {
  if (v.is_number() || v.is_null()) return "got " + shown(v);
  return std::string("got ") + v.type_name() + (v.is_string() || v.is_boolean() ? " " + shown(v) : "");
}

std::size_t edit_distance(std::string_view a, std::string_view b) {
  std::vector<std::size_t> row(b.size() + 1);
  for (std::size_t j = 0; j <= b.size(); ++j) row[j] = j;
  for (std::size_t i = 1; i <= a.size(); ++i) {
    std::size_t diag = row[0];
    row[0] = i;
    for (std::size_t j = 1; j <= b.size(); ++j) {
      std::size_t up = row[j];
      bool same = std::tolower(static_cast<unsigned char>(a[i - 1])) ==
                  std::tolower(static_cast<unsigned char>(b[j - 1]));
      row[j] = std::min({row[j] + 1, row[j - 1] + 1, diag + (same ? 0 : 1)});
      diag = up;
    }
  }
  return row[b.size()];
}

// A numeric interval; unbounded sides use infinity.
struct Range {
  double lo, hi;
  bool lo_open, hi_open;
  bool contains(double x) const {
    return (lo_open ? x > lo : x >= lo) && (hi_open ? x < hi : x <= hi);
  }
  std::string text() const {
    bool has_lo = std::isfinite(lo), has_hi = std::isfinite(hi);
    if (has_lo && has_hi)
      return std::string(lo_open ? "(" : "[") + num(lo) + ", " + num(hi) + (hi_open ? ")" : "]");
    if (has_lo) return std::string(lo_open ? "> " : ">= ") + num(lo);
    if (has_hi) return std::string(hi_open ? "< " : "<= ") + num(hi);
    return "any number";
  }
};
constexpr double inf = std::numeric_limits<double>::infinity();
Range closed(double lo, double hi) { return {lo, hi, false, false}; }
Range left_open(double lo, double hi) { return {lo, hi, true, false}; }
Range positive() { return {0, inf, true, true}; }
Range non_negative() { return {0, inf, false, true}; }

// Walks one JSON object at a time, collecting issues instead of throwing.
class Reader {
 public:
  std::vector<SpecIssue> issues;

  void add(std::string path, std::string message) {
    issues.push_back({std::move(path), std::move(message)});
  }

  // Any issue at path or below it among the first n issues?
  bool bad(const std::string& path, std::size_t n) const {
    return std::any_of(issues.begin(), issues.begin() + static_cast<std::ptrdiff_t>(n), [&](const SpecIssue& i) {
      return i.path == path || i.path.starts_with(path + "/");
    });
  }

  // Checks that j is an object with only the allowed keys. False if j is not an object.
  bool object(const json& j, const std::string& path, const std::vector<std::string_view>& keys) {
    if (!j.is_object()) {
      add(path, std::string("expected an object, ") + got(j));
      return false;
    }
    for (const auto& [key, value] : j.items()) {
      if (std::find(keys.begin(), keys.end(), key) != keys.end()) continue;
      std::string list, best;
      std::size_t best_d = std::numeric_limits<std::size_t>::max();
      for (auto k : keys) {
        list += (list.empty() ? "" : ", ") + std::string(k);
        std::size_t d = edit_distance(key, k);
        if (d < best_d) best_d = d, best = std::string(k);
      }
      std::string msg = "unknown key; expected one of: " + list;
      if (best_d <= std::max<std::size_t>(2, key.size() / 3)) msg += " (did you mean \"" + best + "\"?)";
      add(path + "/" + pointer_token(key), msg);
    }
    return true;
  }

  // obj[key], if present, as an array of at most 100 objects with only the keys allowed:
  // each(element, its path) for every element that is such an object, else an issue naming
  // what was expected (shape, e.g. {"x": 1}). False if the key is absent or not such an array.
  template <class Each>
  bool objects(const json& obj, const std::string& path, std::string_view key, const std::string& shape,
               const std::vector<std::string_view>& keys, Each each) {
    const json* v = find(obj, key);
    if (!v) return false;
    const std::string q = path + "/" + std::string(key);
    if (!v->is_array() || v->size() > 100) {
      add(q, "expected an array of at most 100 " + shape + ", " +
                 (v->is_array() ? "got " + std::to_string(v->size()) + " elements" : got(*v)));
      return false;
    }
    for (std::size_t i = 0; i < v->size(); ++i) {
      const std::string e = q + "/" + std::to_string(i);
      if (object((*v)[i], e, keys)) each((*v)[i], e);
    }
    return true;
  }

  static const json* find(const json& obj, std::string_view key) {
    auto it = obj.find(key);
    return it == obj.end() ? nullptr : &*it;
  }

  // Reads a finite number in range into out; leaves out untouched on any problem.
  void number(const json& obj, const std::string& path, std::string_view key, double& out, Range r) {
    const json* v = find(obj, key);
    if (!v) return;
    std::string p = path + "/" + std::string(key);
    if (auto x = checked_number(*v, p, r)) out = *x;
  }

  std::optional<double> checked_number(const json& v, const std::string& p, Range r,
                                       const char* expected = "a number") {
    if (!v.is_number()) {
      add(p, std::string("expected ") + expected + ", " + got(v));
      return std::nullopt;
    }
    double x = v.get<double>();
    if (!std::isfinite(x) || !r.contains(x)) {
      add(p, "must be " + range_words(r) + ", got " + shown(v));
      return std::nullopt;
    }
    return x;
  }

  static std::string range_words(const Range& r) {
    std::string t = r.text();
    return (std::isfinite(r.lo) && std::isfinite(r.hi)) ? "in " + t : t;
  }

  // Integers: JSON integers, or numbers written with a fraction or exponent (1e6) whose
  // value is a whole number.
  std::optional<long double> integer_value(const json& v, const std::string& p) {
    if (v.is_number_unsigned()) return static_cast<long double>(v.get<std::uint64_t>());
    if (v.is_number_integer()) return static_cast<long double>(v.get<std::int64_t>());
    if (v.is_number_float()) {
      double x = v.get<double>();
      if (std::isfinite(x) && x == std::floor(x)) return x;
      add(p, "expected an integer, got " + shown(v));
      return std::nullopt;
    }
    add(p, std::string("expected an integer, ") + got(v));
    return std::nullopt;
  }

  void integer(const json& obj, const std::string& path, std::string_view key, int& out,
               long lo, long hi) {
    const json* v = find(obj, key);
    if (!v) return;
    std::string p = path + "/" + std::string(key);
    auto x = integer_value(*v, p);
    if (!x) return;
    if (*x < lo || *x > hi) {
      add(p, "must be an integer in [" + std::to_string(lo) + ", " + std::to_string(hi) +
                 "], got " + shown(*v));
      return;
    }
    out = static_cast<int>(*x);
  }

  void boolean(const json& obj, const std::string& path, std::string_view key, bool& out) {
    const json* v = find(obj, key);
    if (!v) return;
    if (!v->is_boolean()) {
      add(path + "/" + std::string(key), std::string("expected true or false, ") + got(*v));
      return;
    }
    out = v->get<bool>();
  }

  // A number in r, or the given keyword meaning "unset".
  void number_or_word(const json& obj, const std::string& path, std::string_view key,
                      std::optional<double>& out, Range r, const char* word) {
    const json* v = find(obj, key);
    if (!v) return;
    std::string p = path + "/" + std::string(key);
    if (v->is_string()) {
      if (v->get<std::string>() == word) {
        out.reset();
      } else {
        add(p, std::string("expected \"") + word + "\" or a number " + range_words(r) + ", " + got(*v));
      }
      return;
    }
    std::string expected = std::string("\"") + word + "\" or a number";
    if (auto x = checked_number(*v, p, r, expected.c_str())) out = *x;
  }
  // A direction [x, y, z] of non-zero length, normalised; example names one for the message.
  void direction(const json& obj, const std::string& path, std::string_view key, std::array<double, 3>& out,
                 const char* example) {
    const json* v = find(obj, key);
    if (!v) return;
    const std::string q = path + "/" + std::string(key);
    if (!v->is_array() || v->size() != 3) {
      add(q, std::string("expected an array of 3 numbers [x, y, z], ") +
                 (v->is_array() ? "got " + std::to_string(v->size()) + " elements" : got(*v)));
      return;
    }
    std::array<double, 3> d{};
    bool ok = true;
    for (std::size_t i = 0; i < 3; ++i) {
      auto x = checked_number((*v)[i], q + "/" + std::to_string(i), {-inf, inf, true, true});
      ok = ok && x.has_value();
      if (x) d[i] = *x;
    }
    if (!ok) return;
    const double n2 = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
    if (!(n2 > 0 && std::isfinite(n2))) {
      add(q, std::string("must have non-zero (finite) length, e.g. ") + example);
      return;
    }
    // Leave an already-unit vector alone so that spec_to_json -> parse_spec is exact.
    if (std::abs(n2 - 1.0) > 4 * std::numeric_limits<double>::epsilon()) {
      const double n = std::sqrt(n2);
      for (double& c : d) c /= n;
    }
    out = d;
  }

  // One of a list of words.
  void word(const json& obj, const std::string& path, std::string_view key, std::string& out,
            const std::vector<std::string_view>& words) {
    const json* v = find(obj, key);
    if (!v) return;
    std::string list;
    for (auto w : words) list += (list.empty() ? "\"" : ", \"") + std::string(w) + "\"";
    if (v->is_string() && std::find(words.begin(), words.end(), v->get<std::string>()) != words.end())
      out = v->get<std::string>();
    else
      add(path + "/" + std::string(key), "expected one of " + list + ", " + got(*v));
  }
};

std::size_t utf8_length(const std::string& s) {
  return static_cast<std::size_t>(
      std::count_if(s.begin(), s.end(), [](char c) { return (static_cast<unsigned char>(c) & 0xC0) != 0x80; }));
}

bool valid_utf8(const std::string& s) {
  try {
    (void)json(s).dump();
    return true;
  } catch (const json::type_error&) {
    return false;
  }
}

// particles.size_distribution (docs/spec.md); on any issue it stays monodisperse, so that the
// later checks see a bed they can measure.
void read_size_distribution(Reader& r, const json& j, SizeDistributionSpec& s) {
  const std::string p = "/particles/size_distribution";
  const std::size_t before = r.issues.size();
  SizeDistributionSpec d;
  if (!r.object(j, p, {"kind", "gsd", "truncate_quantiles", "table", "fractions"})) return;
  r.word(j, p, "kind", d.kind, {"monodisperse", "lognormal", "table"});
  r.number(j, p, "gsd", d.gsd, {1, 10, true, false});
  if (const json* v = Reader::find(j, "truncate_quantiles")) {
    const std::string q = p + "/truncate_quantiles";
    if (!v->is_array() || v->size() != 2) {
      r.add(q, "expected [lower, upper] quantiles in (0, 1), e.g. [0.01, 0.99], " + got(*v));
    } else {
      for (std::size_t k = 0; k < 2; ++k)
        if (auto x = r.checked_number((*v)[k], q + "/" + std::to_string(k), {0, 1, true, true}))
          d.truncate_quantiles[k] = *x;
      if (r.issues.size() == before && !(d.truncate_quantiles[0] < d.truncate_quantiles[1]))
        r.add(q, "the lower quantile must be below the upper, got " + shown(*v));
    }
  }
  r.word(j, p, "fractions", d.fractions, {"number", "volume"});
  r.objects(j, p, "table", "classes {\"diameter_d\": d, \"fraction\": f}", {"diameter_d", "fraction"},
            [&](const json& c, const std::string& e) {
              SizeClass k;
              if (!Reader::find(c, "diameter_d") || !Reader::find(c, "fraction"))
                r.add(e, "needs \"diameter_d\" (in particles.diameter_um) and \"fraction\"");
              r.number(c, e, "diameter_d", k.diameter_d, closed(0.05, 20));
              r.number(c, e, "fraction", k.fraction, positive());
              d.table.push_back(k);
            });
  if (d.kind == "table" && d.table.empty() && r.issues.size() == before)
    r.add(p + "/table", "kind \"table\" needs its classes here, e.g. [{\"diameter_d\": 0.5, \"fraction\": 1}, "
                        "{\"diameter_d\": 1, \"fraction\": 1}]");
  if (r.issues.size() == before) s = std::move(d);
}

void read_particles(Reader& r, const json& j, ParticlesSpec& s) {
  const std::string p = "/particles";
  if (!r.object(j, p, {"count", "diameter_um", "density_g_cm3", "specific_magnetization_Am2_kg", "shape",
                       "spacing_d", "rod_spheres", "plate_kind", "custom_spheres", "easy_axis_body",
                       "size_distribution", "magnetization", "anisotropy_field_T", "polarization_T", "phase_fraction"}))
    return;
  r.integer(j, p, "count", s.count, 1, 2'000'000);
  r.number(j, p, "diameter_um", s.diameter_um, left_open(0, 1000));
  r.number(j, p, "density_g_cm3", s.density_g_cm3, left_open(0, 30));
  r.number(j, p, "specific_magnetization_Am2_kg", s.specific_magnetization_Am2_kg, closed(0, 1000));
  r.word(j, p, "shape", s.shape, {"sphere", "dimer", "rod", "plate", "custom"});
  r.number(j, p, "spacing_d", s.spacing_d, left_open(0, 1));
  r.integer(j, p, "rod_spheres", s.rod_spheres, 2, 100);
  r.word(j, p, "plate_kind", s.plate_kind, {"triangle", "hexagon"});
  const std::size_t before_spheres = r.issues.size();
  std::vector<CustomSphere> spheres;
  const bool listed = r.objects(
      j, p, "custom_spheres", "spheres {\"offset_d\": [x, y, z], \"radius_d\": r}", {"offset_d", "radius_d"},
      [&](const json& c, const std::string& e) {
        CustomSphere& sphere = spheres.emplace_back();
        const json* o = Reader::find(c, "offset_d");
        if (!o) {
          r.add(e, "needs \"offset_d\": [x, y, z] (in d)");
        } else if (!o->is_array() || o->size() != 3) {
          r.add(e + "/offset_d", "expected an array of 3 numbers [x, y, z], " + got(*o));
        } else {
          for (std::size_t k = 0; k < 3; ++k)
            if (auto x = r.checked_number((*o)[k], e + "/offset_d/" + std::to_string(k), closed(-100, 100)))
              sphere.offset_d[k] = *x;
        }
        r.number(c, e, "radius_d", sphere.radius_d, left_open(0, 5));
      });
  if (listed && r.issues.size() == before_spheres) s.custom_spheres = std::move(spheres);
  r.direction(j, p, "easy_axis_body", s.easy_axis_body, "[0, 0, 1] along a rod");
  if (const json* v = Reader::find(j, "size_distribution")) read_size_distribution(r, *v, s.size_distribution);
  if (s.shape != "sphere" && s.size_distribution.kind != "monodisperse") {
    r.add(p + "/size_distribution", "a size distribution is for spheres only (particles.shape \"sphere\"; "
                                    "docs/model.md, Size distributions), got particles.shape \"" + s.shape + "\"");
    s.size_distribution = SizeDistributionSpec{};
  }
  r.word(j, p, "magnetization", s.magnetization, {"rigid", "demag_limited"});
  auto optional_number = [&](const char* key, std::optional<double>& out, Range range, const char* what) {
    if (const json* v = Reader::find(j, key)) {
      if (v->is_null()) out.reset();
      else if (auto x = r.checked_number(*v, p + "/" + key, range, what)) out = *x;
    }
  };
  optional_number("anisotropy_field_T", s.anisotropy_field_T, closed(0.01, 1000),
                  "null (the moment stays on the easy axis) or a number");
  optional_number("polarization_T", s.polarization_T, closed(0, 10), "null (no predicted remanence) or a number");
  r.number(j, p, "phase_fraction", s.phase_fraction, left_open(0, 1));
  if (s.shape != "sphere" && !r.bad(p + "/shape", r.issues.size())) {
    if (s.magnetization != "rigid")
      r.add(p + "/magnetization", "\"" + s.magnetization + "\" is for spheres only (particles.shape \"sphere\"), got shape \"" + s.shape + "\"");
    if (s.anisotropy_field_T)
      r.add(p + "/anisotropy_field_T", "is for spheres only (particles.shape \"sphere\"), got shape \"" + s.shape + "\"");
  }
  if (s.shape == "custom" && s.custom_spheres.empty()) {
    if (!r.bad(p + "/custom_spheres", r.issues.size()))
      r.add(p + "/custom_spheres", "particles.shape \"custom\" needs its spheres here, e.g. "
                                   "[{\"offset_d\": [0, 0, 0], \"radius_d\": 0.5}]");
    s.shape = ParticlesSpec{}.shape;  // the later checks see a body they can measure
  }
}

void read_material(Reader& r, const json& j, MaterialSpec& s) {
  const std::string p = "/material";
  if (!r.object(j, p, {"youngs_modulus_GPa", "kn_over_E", "kt_over_kn", "gamma_n_per_s_m",
                       "gammat_over_gamman", "friction", "wall_friction", "contact_lever", "restitution",
                       "hamaker_J", "vdw_min_separation_nm", "vdw_cutoff_d", "rolling_friction",
                       "rolling_stiffness_over_kt", "rolling_damping_over_gammat"}))
    return;
  r.number(j, p, "youngs_modulus_GPa", s.youngs_modulus_GPa, left_open(0, 2000));
  r.number(j, p, "kn_over_E", s.kn_over_E, left_open(0, 10));
  r.number(j, p, "kt_over_kn", s.kt_over_kn, closed(0, 10));
  r.number(j, p, "gamma_n_per_s_m", s.gamma_n_per_s_m, closed(0, 1e15));
  r.number(j, p, "gammat_over_gamman", s.gammat_over_gamman, closed(0, 10));
  r.number(j, p, "friction", s.friction, closed(0, 1));
  if (const json* v = Reader::find(j, "wall_friction")) {
    if (v->is_null()) {
      s.wall_friction.reset();
    } else if (auto x = r.checked_number(*v, p + "/wall_friction", closed(0, 1),
                                         "null (same as friction) or a number")) {
      s.wall_friction = *x;
    }
  }
  r.word(j, p, "contact_lever", s.contact_lever, {"overlap_middle", "radius"});
  if (const json* v = Reader::find(j, "restitution")) {
    if (v->is_null()) {
      s.restitution.reset();
    } else if (auto x = r.checked_number(*v, p + "/restitution", closed(0.01, 1),
                                         "null (the damping of gamma_n_per_s_m) or a number")) {
      s.restitution = *x;
    }
  }
  r.number(j, p, "hamaker_J", s.hamaker_J, closed(0, 1e-17));
  r.number(j, p, "vdw_min_separation_nm", s.vdw_min_separation_nm, left_open(0, 100));
  r.number(j, p, "vdw_cutoff_d", s.vdw_cutoff_d, left_open(0, 1));
  r.number(j, p, "rolling_friction", s.rolling_friction, closed(0, 1));
  r.number(j, p, "rolling_stiffness_over_kt", s.rolling_stiffness_over_kt, left_open(0, 10));
  r.number(j, p, "rolling_damping_over_gammat", s.rolling_damping_over_gammat, closed(0, 10));
}

void read_medium(Reader& r, const json& j, MediumSpec& s) {
  const std::string p = "/medium";
  if (!r.object(j, p, {"viscosity_Pa_s"})) return;
  r.number(j, p, "viscosity_Pa_s", s.viscosity_Pa_s, closed(0, 1e3));
}

void read_container(Reader& r, const json& j, ContainerSpec& s) {
  const std::string p = "/container";
  if (!r.object(j, p, {"side_d", "initial_height_d"})) return;
  r.number(j, p, "side_d", s.side_d, closed(2, 10000));
  r.number(j, p, "initial_height_d", s.initial_height_d, closed(2, 1e6));
}

void read_packing(Reader& r, const json& j, PackingSpec& s) {
  const std::string p = "/packing";
  if (!r.object(j, p, {"filling_density_g_cm3", "gravity_m_s2", "lid_speed_m_s", "lid_slow_speed_m_s",
                       "slow_zone_d", "settle_rms_speed_m_s", "settle_max_us", "impact_steps", "dt_s", "protocol",
                       "gravity_scale", "damping_ratio", "unload_viscosity_Pa_s", "unload_us"}))
    return;
  r.word(j, p, "protocol", s.protocol, {"fast", "paper"});
  // The lid's speeds default by the protocol: the fast one's bed forms under its heavier
  // gravity after the lid has stopped, so its lid need not come down at the paper's pace.
  if (s.protocol == "fast") s.lid_speed_m_s = kFastLidSpeed_m_s, s.lid_slow_speed_m_s = kFastLidSlowSpeed_m_s;
  r.number(j, p, "filling_density_g_cm3", s.filling_density_g_cm3, positive());
  r.number(j, p, "gravity_m_s2", s.gravity_m_s2, closed(0, 1000));
  r.number(j, p, "lid_speed_m_s", s.lid_speed_m_s, left_open(0, 100));
  // The bound depends on lid_speed_m_s: checked in cross_check once both are known.
  r.number(j, p, "lid_slow_speed_m_s", s.lid_slow_speed_m_s, left_open(0, 100));
  r.number(j, p, "slow_zone_d", s.slow_zone_d, closed(0, 1000));
  r.number(j, p, "settle_rms_speed_m_s", s.settle_rms_speed_m_s, non_negative());
  r.number(j, p, "settle_max_us", s.settle_max_us, closed(0, 1e4));
  r.number(j, p, "impact_steps", s.impact_steps, closed(1, 1000));
  r.number_or_word(j, p, "dt_s", s.dt_s, closed(kMinTimeStep_s, 1e-6), "auto");
  // The fast protocol's keys: null is its default; with "paper" they must stay unset.
  const std::pair<const char*, double*> fast_keys[] = {
      {"gravity_scale", &s.gravity_scale}, {"damping_ratio", &s.damping_ratio}, {"unload_viscosity_Pa_s", &s.unload_viscosity_Pa_s},
      {"unload_us", &s.unload_us}};
  for (const auto& [key, out] : fast_keys) {
    const json* v = Reader::find(j, key);
    if (!v || v->is_null()) continue;
    if (s.protocol == "paper") {
      r.add(p + "/" + key, "applies to packing.protocol \"fast\" only (the paper's protocol settles under 1 g with "
                           "the material's damping); leave it out or set packing.protocol to \"fast\"");
      continue;
    }
    const std::string k = key;
    if (k == "gravity_scale") r.number(j, p, key, *out, closed(1, 1e5));
    else if (k == "damping_ratio") r.number(j, p, key, *out, closed(0, 2));
    else if (k == "unload_viscosity_Pa_s") r.number(j, p, key, *out, closed(0, 1e3));
    else r.number(j, p, key, *out, closed(0, 1000));
  }
}

void read_alignment(Reader& r, const json& j, AlignmentSpec& s) {
  const std::string p = "/alignment";
  if (!r.object(j, p, {"field_T", "field_direction", "duration_us", "plateau", "dt_s", "dipole_cutoff_d",
                       "mean_field", "easy_axes", "dipoles", "field_ramp_us", "field_ramp", "field_pulse_us"}))
    return;
  r.number(j, p, "field_T", s.field_T, closed(0, 100));
  r.direction(j, p, "field_direction", s.field_direction, "[0, 0, 1] for +z");
  r.number(j, p, "duration_us", s.duration_us, left_open(0, 1e5));
  if (const json* v = Reader::find(j, "plateau")) {
    const std::string q = p + "/plateau";
    if (r.object(*v, q, {"enabled", "window_us", "tolerance"})) {
      r.boolean(*v, q, "enabled", s.plateau.enabled);
      r.number(*v, q, "window_us", s.plateau.window_us, positive());
      r.number(*v, q, "tolerance", s.plateau.tolerance, positive());
    }
  }
  r.number_or_word(j, p, "dt_s", s.dt_s, closed(kMinTimeStep_s, 1e-6), "auto");
  r.number_or_word(j, p, "dipole_cutoff_d", s.dipole_cutoff_d, {1.0, inf, false, true}, "none");
  r.word(j, p, "easy_axes", s.easy_axes, {"random", "packing"});
  r.boolean(j, p, "dipoles", s.dipoles);
  r.number(j, p, "field_ramp_us", s.field_ramp_us, closed(0, 1e5));
  r.word(j, p, "field_ramp", s.field_ramp, {"linear", "exponential"});
  r.number_or_word(j, p, "field_pulse_us", s.field_pulse_us, left_open(0, 1e5), "none");
  r.word(j, p, "mean_field", s.mean_field, {"none", "box"});
  // The mean field stands for the pairs beyond the cutoff: there are none without one, and no
  // far field without dipoles.
  if (s.mean_field != "none" && !s.dipole_cutoff_d)
    r.add(p + "/mean_field", "\"" + s.mean_field + "\" is the field of the pairs beyond alignment.dipole_cutoff_d, "
                             "which is \"none\" (all pairs interact already); set a cutoff or leave mean_field \"none\"");
  else if (s.mean_field != "none" && !s.dipoles)
    r.add(p + "/mean_field", "\"" + s.mean_field + "\" is a dipolar field, but alignment.dipoles is false; "
                             "leave mean_field \"none\"");
}

void read_numerics(Reader& r, const json& j, NumericsSpec& s) {
  const std::string p = "/numerics";
  if (!r.object(j, p, {"skin_d", "contact_steps", "max_overlap_d", "dipole_every", "threads"})) return;
  r.number(j, p, "skin_d", s.skin_d, left_open(0, 1));
  r.number(j, p, "contact_steps", s.contact_steps, closed(5, 1000));
  r.number(j, p, "max_overlap_d", s.max_overlap_d, left_open(0, 0.5));
  r.integer(j, p, "dipole_every", s.dipole_every, 1, 1000);
  if (auto v = j.find("threads"); v != j.end() && v->is_string()) {
    if (*v == "auto") s.threads = 0;
    else r.add(p + "/threads", "expected \"auto\" or an integer in [1, " + std::to_string(kMaxThreads) + "], " + got(*v));
  } else {
    r.integer(j, p, "threads", s.threads, 1, kMaxThreads);
  }
}

void read_output(Reader& r, const json& j, OutputSpec& s) {
  const std::string p = "/output";
  if (!r.object(j, p, {"sample_every_us", "packing_sample_every_us", "histogram_bins", "snapshot_count",
                       "snapshot_every_us", "contact_gap_d"}))
    return;
  r.number(j, p, "sample_every_us", s.sample_every_us, positive());
  r.number(j, p, "packing_sample_every_us", s.packing_sample_every_us, positive());
  r.integer(j, p, "histogram_bins", s.histogram_bins, 1, 1000);
  r.integer(j, p, "snapshot_count", s.snapshot_count, 1, 1000);
  r.number_or_word(j, p, "snapshot_every_us", s.snapshot_every_us, positive(), "auto");
  r.number(j, p, "contact_gap_d", s.contact_gap_d, left_open(0, 1));
}

void read_top(Reader& r, const json& j, Spec& s) {
  if (!r.object(j, "", {"name", "seed", "engine", "particles", "material", "medium", "container", "packing", "alignment",
                        "numerics", "output"}))
    return;
  if (const json* v = Reader::find(j, "name")) {
    if (!v->is_string()) {
      r.add("/name", std::string("expected a string, ") + got(*v));
    } else {
      std::string name = v->get<std::string>();
      if (!valid_utf8(name)) r.add("/name", "is not valid UTF-8");
      else if (utf8_length(name) > 200)
        r.add("/name", "must be at most 200 characters, got " + std::to_string(utf8_length(name)));
      else s.name = std::move(name);
    }
  }
  if (const json* v = Reader::find(j, "seed")) {
    if (v->is_number_unsigned()) {
      s.seed = v->get<std::uint64_t>();
    } else if (v->is_number_integer()) {
      if (v->get<std::int64_t>() < 0) r.add("/seed", "must be a non-negative integer, got " + shown(*v));
      else s.seed = static_cast<std::uint64_t>(v->get<std::int64_t>());
    } else if (auto x = r.integer_value(*v, "/seed")) {
      // Whole numbers written as floats; beyond 2^53 they are not exact, so refuse them.
      if (*x < 0 || *x > 9007199254740992.0L)
        r.add("/seed", "must be a non-negative integer (write large seeds without exponent), got " + shown(*v));
      else s.seed = static_cast<std::uint64_t>(*x);
    }
  }
  r.word(j, "", "engine", s.engine, {"magalign", "lammps"});
  if (const json* v = Reader::find(j, "particles")) read_particles(r, *v, s.particles);
  if (const json* v = Reader::find(j, "material")) read_material(r, *v, s.material);
  if (const json* v = Reader::find(j, "medium")) read_medium(r, *v, s.medium);
  if (const json* v = Reader::find(j, "container")) read_container(r, *v, s.container);
  if (const json* v = Reader::find(j, "packing")) read_packing(r, *v, s.packing);
  if (const json* v = Reader::find(j, "alignment")) read_alignment(r, *v, s.alignment);
  if (const json* v = Reader::find(j, "numerics")) read_numerics(r, *v, s.numerics);
  if (const json* v = Reader::find(j, "output")) read_output(r, *v, s.output);
}

// Checks that tie several keys together; each runs only when its inputs were read cleanly,
// so one typo does not cascade into a list of follow-up complaints.
void cross_check(Reader& r, const Spec& s, ShapeVolumes* volumes) {
  const std::size_t read_issues = r.issues.size();  // judge inputs by the reading only
  auto clean = [&](std::initializer_list<const char*> paths) {
    return std::none_of(paths.begin(), paths.end(), [&](const char* p) { return r.bad(p, read_issues); });
  };
  const SpecFigures f = spec_figures(s, volumes);

  if (clean({"/packing/lid_speed_m_s", "/packing/lid_slow_speed_m_s"}) &&
      s.packing.lid_slow_speed_m_s > s.packing.lid_speed_m_s) {
    r.add("/packing/lid_slow_speed_m_s",
          "must be in (0, packing.lid_speed_m_s = " + num(s.packing.lid_speed_m_s) + "], got " +
              num(s.packing.lid_slow_speed_m_s));
  }

  bool densities = clean({"/particles/density_g_cm3", "/packing/filling_density_g_cm3"});
  if (densities && f.filling_fraction >= kRandomClosePacking) {
    r.add("/packing/filling_density_g_cm3",
          "must be below " + num(kRandomClosePacking) + " x particles.density_g_cm3 = " +
              num(kRandomClosePacking * s.particles.density_g_cm3) +
              " g/cm3 (random close packing), got " + num(s.packing.filling_density_g_cm3) +
              " (" + num(std::round(f.filling_fraction * 1000) / 10) + " % of particles.density_g_cm3)");
    densities = false;
  }

  const bool geometry = densities && clean({"/particles/count", "/container/side_d"});
  if (geometry && f.lid_height_d < 1.0) {
    r.add("/packing/filling_density_g_cm3",
          "final lid height would be " + approx(f.lid_height_d) +
              " d, below one diameter; lower packing.filling_density_g_cm3 or container.side_d, or raise "
              "particles.count");
  }
  if (geometry && clean({"/container/initial_height_d"}) && f.lid_height_d >= s.container.initial_height_d) {
    r.add("/container/initial_height_d",
          "must be above the final lid height " + approx(f.lid_height_d) + " d (from particles.count, " +
              "container.side_d and packing.filling_density_g_cm3), got " + num(s.container.initial_height_d));
  }
  if (clean({"/particles/count", "/container/side_d", "/container/initial_height_d"}) &&
      f.start_volume_fraction > kMaxStartVolumeFraction) {
    const double need = s.particles.count * f.body_volume_d3 /
                        (kMaxStartVolumeFraction * s.container.side_d * s.container.side_d);
    r.add("/container/initial_height_d",
          "too low for a sparse start: " + std::to_string(s.particles.count) + " bodies would fill " +
              num(std::round(f.start_volume_fraction * 1000) / 10) + " % of the container (at most " +
              num(kMaxStartVolumeFraction * 100) + " %); needs at least " + num(std::ceil(need * 10) / 10) +
              " d for container.side_d = " + num(s.container.side_d) + ", got " + num(s.container.initial_height_d));
  }
  // The largest sphere of a size distribution must fit the box.
  if (clean({"/particles/size_distribution", "/container/side_d"}) && s.particles.size_distribution.kind != "monodisperse") {
    const SizeDistributionSpec& d = s.particles.size_distribution;
    double largest = 0;
    if (d.kind == "lognormal") largest = std::exp(std::log(d.gsd) * normal_quantile(d.truncate_quantiles[1]));
    for (const SizeClass& c : d.table) largest = d.kind == "table" ? std::max(largest, c.diameter_d) : largest;
    if (largest > 0.5 * s.container.side_d)
      r.add("/particles/size_distribution",
            "its largest sphere, " + approx(largest) + " d, must be at most half of container.side_d = " +
                num(s.container.side_d));
  }
  // Adhesion: the gap where it saturates must lie within its range.
  if (s.material.hamaker_J > 0 &&
      clean({"/material/vdw_min_separation_nm", "/material/vdw_cutoff_d", "/particles/diameter_um"}) &&
      !(s.material.vdw_min_separation_nm * 1e-3 < s.material.vdw_cutoff_d * s.particles.diameter_um))
    r.add("/material/vdw_cutoff_d", "the adhesive range, " + num(s.material.vdw_cutoff_d) + " d = " +
                                        approx(s.material.vdw_cutoff_d * s.particles.diameter_um * 1e3) +
                                        " nm, must exceed material.vdw_min_separation_nm = " +
                                        num(s.material.vdw_min_separation_nm));
  // A series is held in memory and written as CSV: keep each below kMaxSeriesRows rows.
  if (clean({"/alignment/duration_us", "/output/sample_every_us"})) {
    const double rows = s.alignment.duration_us / s.output.sample_every_us;
    if (rows > kMaxSeriesRows)
      r.add("/output/sample_every_us",
            "would give " + approx(rows) + " stage 2 samples over alignment.duration_us = " +
                num(s.alignment.duration_us) + " us (at most " + approx(kMaxSeriesRows) + "); use at least " +
                approx(s.alignment.duration_us / kMaxSeriesRows) + " us");
  }
  if (geometry && clean({"/container/initial_height_d", "/packing/lid_speed_m_s", "/packing/lid_slow_speed_m_s",
                         "/packing/slow_zone_d", "/packing/settle_max_us", "/output/packing_sample_every_us"})) {
    const double rows = f.packing_time_estimate_us / s.output.packing_sample_every_us;
    if (rows > kMaxSeriesRows)
      r.add("/output/packing_sample_every_us",
            "would give about " + approx(rows) + " stage 1 samples over the estimated " +
                approx(f.packing_time_estimate_us) + " us of packing (at most " + approx(kMaxSeriesRows) +
                "); use at least " + approx(f.packing_time_estimate_us / kMaxSeriesRows) + " us");
  }
  if (s.engine == "lammps")
    for (auto& [path, why] : lammps_engine_refusals(s)) r.add(path, why);
}

std::string summary_of(const std::vector<SpecIssue>& issues) {
  std::string s = "invalid spec: ";
  if (issues.empty()) return s + "(no details)";
  const auto& first = issues.front();
  s += (first.path.empty() ? std::string("(top level)") : first.path) + ": " + first.message;
  if (issues.size() > 1) s += " (and " + std::to_string(issues.size() - 1) + " more)";
  return s;
}

}  // namespace

SpecError::SpecError(std::vector<SpecIssue> issues)
    : std::runtime_error(summary_of(issues)), issues_(std::move(issues)) {}

const ClumpShape& ShapeVolumes::shape(const ParticlesSpec& p) {
  json key = {p.shape, p.spacing_d, p.rod_spheres, p.plate_kind, json::array()};
  for (const CustomSphere& c : p.custom_spheres) key.back().push_back({c.offset_d, c.radius_d});
  auto [it, fresh] = shapes_.try_emplace(key.dump());
  if (fresh) {
    it->second = std::make_shared<const ClumpShape>(clump_shape(p));
    ++computed_;
  }
  return *it->second;
}

// What the model derives, without its per-body arrays (a spec may ask for two million).
SpecFigures spec_figures(const Spec& s, ShapeVolumes* volumes) {
  const ClumpShape* shape = s.particles.shape != "sphere" && volumes ? &volumes->shape(s.particles) : nullptr;
  const Model m = build_model(s, /*figures_only=*/true, shape);
  const double d3 = m.diameter * m.diameter * m.diameter;
  SpecFigures f;
  f.body_volume_d3 = m.volume / d3;
  f.lid_height_d = m.final_height / m.diameter;
  f.lid_height_um = f.lid_height_d * s.particles.diameter_um;
  f.body_mass_kg = m.mass;
  f.moment_Am2 = m.moment;
  f.filling_fraction = s.packing.filling_density_g_cm3 / s.particles.density_g_cm3;
  f.start_volume_fraction = m.n_bodies * m.volume / (m.side * m.side * m.initial_height);
  f.packing_time_estimate_us = m.packing_time_estimate * 1e6;
  return f;
}

Spec parse_spec(const json& j, ShapeVolumes* volumes) {
  Reader r;
  Spec s{};
  read_top(r, j, s);
  if (j.is_object()) cross_check(r, s, volumes);
  if (!r.issues.empty()) throw SpecError(std::move(r.issues));
  return s;
}

json spec_to_json(const Spec& s) {
  auto opt = [](const std::optional<double>& v, const char* word) -> json {
    return v ? json(*v) : json(word);
  };
  auto nullable = [](const std::optional<double>& v) -> json { return v ? json(*v) : json(nullptr); };
  json j;
  j["name"] = s.name;
  j["seed"] = s.seed;
  j["engine"] = s.engine;
  j["particles"] = {
      {"count", s.particles.count},
      {"diameter_um", s.particles.diameter_um},
      {"density_g_cm3", s.particles.density_g_cm3},
      {"specific_magnetization_Am2_kg", s.particles.specific_magnetization_Am2_kg},
      {"shape", s.particles.shape},
      {"spacing_d", s.particles.spacing_d},
      {"rod_spheres", s.particles.rod_spheres},
      {"plate_kind", s.particles.plate_kind},
      {"custom_spheres", json::array()},
      {"easy_axis_body", s.particles.easy_axis_body},
      {"size_distribution",
       {{"kind", s.particles.size_distribution.kind},
        {"gsd", s.particles.size_distribution.gsd},
        {"truncate_quantiles", s.particles.size_distribution.truncate_quantiles},
        {"table", json::array()},
        {"fractions", s.particles.size_distribution.fractions}}},
      {"magnetization", s.particles.magnetization},
      {"anisotropy_field_T", nullable(s.particles.anisotropy_field_T)},
      {"polarization_T", nullable(s.particles.polarization_T)},
      {"phase_fraction", s.particles.phase_fraction},
  };
  for (const SizeClass& c : s.particles.size_distribution.table)
    j["particles"]["size_distribution"]["table"].push_back({{"diameter_d", c.diameter_d}, {"fraction", c.fraction}});
  for (const CustomSphere& c : s.particles.custom_spheres)
    j["particles"]["custom_spheres"].push_back({{"offset_d", c.offset_d}, {"radius_d", c.radius_d}});
  j["material"] = {
      {"youngs_modulus_GPa", s.material.youngs_modulus_GPa},
      {"kn_over_E", s.material.kn_over_E},
      {"kt_over_kn", s.material.kt_over_kn},
      {"gamma_n_per_s_m", s.material.gamma_n_per_s_m},
      {"gammat_over_gamman", s.material.gammat_over_gamman},
      {"friction", s.material.friction},
      {"wall_friction", nullable(s.material.wall_friction)},
      {"contact_lever", s.material.contact_lever},
      {"restitution", nullable(s.material.restitution)},
      {"hamaker_J", s.material.hamaker_J},
      {"vdw_min_separation_nm", s.material.vdw_min_separation_nm},
      {"vdw_cutoff_d", s.material.vdw_cutoff_d},
      {"rolling_friction", s.material.rolling_friction},
      {"rolling_stiffness_over_kt", s.material.rolling_stiffness_over_kt},
      {"rolling_damping_over_gammat", s.material.rolling_damping_over_gammat},
  };
  j["medium"] = {{"viscosity_Pa_s", s.medium.viscosity_Pa_s}};
  j["container"] = {
      {"side_d", s.container.side_d},
      {"initial_height_d", s.container.initial_height_d},
  };
  const bool fast = s.packing.protocol == "fast";
  j["packing"] = {
      {"filling_density_g_cm3", s.packing.filling_density_g_cm3},
      {"gravity_m_s2", s.packing.gravity_m_s2},
      {"lid_speed_m_s", s.packing.lid_speed_m_s},
      {"lid_slow_speed_m_s", s.packing.lid_slow_speed_m_s},
      {"slow_zone_d", s.packing.slow_zone_d},
      {"settle_rms_speed_m_s", s.packing.settle_rms_speed_m_s},
      {"settle_max_us", s.packing.settle_max_us},
      {"impact_steps", s.packing.impact_steps},
      {"dt_s", opt(s.packing.dt_s, "auto")},
      {"protocol", s.packing.protocol},
      {"gravity_scale", fast ? json(s.packing.gravity_scale) : json(nullptr)},
      {"damping_ratio", fast ? json(s.packing.damping_ratio) : json(nullptr)},
      {"unload_viscosity_Pa_s", fast ? json(s.packing.unload_viscosity_Pa_s) : json(nullptr)},
      {"unload_us", fast ? json(s.packing.unload_us) : json(nullptr)},
  };
  j["alignment"] = {
      {"field_T", s.alignment.field_T},
      {"field_direction", s.alignment.field_direction},
      {"duration_us", s.alignment.duration_us},
      {"plateau",
       {{"enabled", s.alignment.plateau.enabled},
        {"window_us", s.alignment.plateau.window_us},
        {"tolerance", s.alignment.plateau.tolerance}}},
      {"dt_s", opt(s.alignment.dt_s, "auto")},
      {"dipole_cutoff_d", opt(s.alignment.dipole_cutoff_d, "none")},
      {"mean_field", s.alignment.mean_field},
      {"easy_axes", s.alignment.easy_axes},
      {"dipoles", s.alignment.dipoles},
      {"field_ramp_us", s.alignment.field_ramp_us},
      {"field_ramp", s.alignment.field_ramp},
      {"field_pulse_us", opt(s.alignment.field_pulse_us, "none")},
  };
  j["numerics"] = {
      {"skin_d", s.numerics.skin_d},
      {"contact_steps", s.numerics.contact_steps},
      {"max_overlap_d", s.numerics.max_overlap_d},
      {"dipole_every", s.numerics.dipole_every},
      {"threads", s.numerics.threads ? json(s.numerics.threads) : json("auto")},
  };
  j["output"] = {
      {"sample_every_us", s.output.sample_every_us},
      {"packing_sample_every_us", s.output.packing_sample_every_us},
      {"histogram_bins", s.output.histogram_bins},
      {"snapshot_count", s.output.snapshot_count},
      {"snapshot_every_us", opt(s.output.snapshot_every_us, "auto")},
      {"contact_gap_d", s.output.contact_gap_d},
  };
  return j;
}

void set_path(json& j, const std::string& dotted, const std::string& value) {
  const std::vector<std::string> keys = split_dotted(dotted);
  const std::string pointer = pointer_of_dotted(dotted);
  if (std::any_of(keys.begin(), keys.end(), [](const std::string& k) { return k.empty(); })) {
    throw SpecError({{pointer, "cannot set \"" + dotted + "\": empty key; write e.g. alignment.field_T=0.5"}});
  }
  if (j.is_null()) j = json::object();
  json* node = &j;
  std::string at;
  for (std::size_t i = 0; i < keys.size(); ++i) {
    if (!node->is_object()) {
      const std::string type = node->type_name();
      const std::string article = type == "array" ? "an " : "a ";
      throw SpecError({{at, "cannot set \"" + dotted + "\": " + (at.empty() ? "the spec" : at) + " is " + article +
                                type + ", not an object"}});
    }
    at += '/';
    at += pointer_token(keys[i]);
    node = &(*node)[keys[i]];
    if (i + 1 < keys.size() && node->is_null()) *node = json::object();
  }
  json parsed = json::parse(value, nullptr, /*allow_exceptions=*/false);
  *node = parsed.is_discarded() ? json(value) : std::move(parsed);
}

json issues_to_json(const std::vector<SpecIssue>& issues) {
  json a = json::array();
  for (const auto& i : issues) a.push_back({{"path", i.path}, {"message", i.message}});
  return a;
}

}  // namespace magalign
