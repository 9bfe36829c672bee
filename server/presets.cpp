#include "presets.hpp"

namespace magalign {

using nlohmann::json;

namespace {

// The demo's numbers, in one place: small enough to finish in well under a minute on a
// laptop, large enough to show the packing and the alignment swing.
json quick_overlay() {
  return {
      {"name", "quick"},
      {"particles", {{"count", 300}}},
      {"container", {{"side_d", 6.0}, {"initial_height_d", 40.0}}},
      // 0.1 ms: the bed is compressed and cooled, not yet collapsed under gravity (~2.5 ms).
      {"packing", {{"settle_max_us", 100.0}}},
      {"alignment", {{"field_T", 1.0}, {"duration_us", 1.0}}},
      {"output", {{"sample_every_us", 0.01}}},
  };
}

// quick with clumps: rods of three touching spheres, as many spheres as quick (so about as
// fast and as high a bed); the rods' easy axis lies along them.
json quick_rod_overlay() {
  json j = quick_overlay();
  j["name"] = "quick-rod";
  j["particles"] = {{"count", 100}, {"shape", "rod"}, {"rod_spheres", 3}, {"spacing_d", 1.0}};
  return j;
}

// The paper's Fig. 2 runs (SPEC §7): 1000 spheres of 1 µm, rho_f = 3.4 g/cm3, mu = 0.3.
// The values that are also defaults are written out so a preset does not drift when a
// default changes. Stage 1 by the fast protocol, whose beds give the paper protocol's packing
// fraction, coordination and alpha_final within its seed spread (docs/RESULTS.md, "The
// packing protocol"); --set packing.protocol=paper runs the paper's literal stage 1.
json paper_overlay(const std::string& name, double field_T) {
  return {
      {"name", name},
      {"particles", {{"count", 1000}, {"diameter_um", 1.0}}},
      {"material", {{"friction", 0.3}}},
      {"container", {{"side_d", 10.0}, {"initial_height_d", 200.0}}},
      {"packing", {{"filling_density_g_cm3", 3.4}, {"protocol", "fast"}}},
      {"alignment", {{"field_T", field_T}, {"duration_us", 3.0}}},
  };
}

std::vector<Preset> make_presets() {
  return {
      {"quick", "demo: 300 spheres in a 6 d box, 0.1 ms of settling, 1 T for 1 us; checks an install end to end", quick_overlay()},
      {"quick-rod", "demo with clumps: quick's 300 spheres as 100 rods of 3, easy axis along the rods",
       quick_rod_overlay()},
      {"paper-0.1T", "the paper's Fig. 2 run at 0.1 T: 1000 spheres, mu = 0.3, 3 us; stage 1 by the fast protocol",
       paper_overlay("paper-0.1T", 0.1)},
      {"paper-0.5T", "the paper's Fig. 2 run at 0.5 T: 1000 spheres, mu = 0.3, 3 us; stage 1 by the fast protocol",
       paper_overlay("paper-0.5T", 0.5)},
      {"paper-1.4T", "the paper's Fig. 2 run at 1.4 T: 1000 spheres, mu = 0.3, 3 us; stage 1 by the fast protocol",
       paper_overlay("paper-1.4T", 1.4)},
  };
}

std::string unknown_message(const std::string& name, const std::vector<std::string>& valid) {
  std::string list;
  for (const auto& v : valid) list += (list.empty() ? "" : ", ") + v;
  return "unknown preset \"" + name + "\"; valid presets: " + list;
}

std::vector<std::string> preset_names() {
  std::vector<std::string> names;
  for (const auto& p : presets()) names.push_back(p.name);
  return names;
}

}  // namespace

const std::vector<Preset>& presets() {
  static const std::vector<Preset> all = make_presets();
  return all;
}

UnknownPreset::UnknownPreset(const std::string& name, std::vector<std::string> valid)
    : std::invalid_argument(unknown_message(name, valid)), valid_(std::move(valid)) {}

const Preset& find_preset(const std::string& name) {
  for (const auto& p : presets())
    if (p.name == name) return p;
  throw UnknownPreset(name, preset_names());
}

}  // namespace magalign
