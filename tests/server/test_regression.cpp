// The quick preset's physics, pinned: alpha at a few sample times and the summary's figures against
// tests/server/fixtures/quick.json, within the tolerance stored there. A change that stays
// deterministic but alters the physics fails here and has to be explained; the fixture's
// note says how its figures were checked. Regenerate (and say why in the commit) with
//   MAGALIGN_WRITE_FIXTURE=1 build/tests/server/test_server --gtest_filter='Regression*'
#include <cmath>
#include <cstdlib>
#include <fstream>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "presets.hpp"
#include "simulation.hpp"
#include "spec_json.hpp"

namespace magalign {
namespace {

using nlohmann::json;

// The figures the fixture holds, from one run of the preset.
json quick_figures() {
  const Spec spec = parse_spec(find_preset("quick").overlay);
  Simulation sim(spec);
  const RunResult r = sim.run();
  EXPECT_EQ(r.status, RunStatus::completed) << r.reason;
  // Samples every 0.01 us: alpha and its time at 0, 0.05, 0.1, 0.25, 0.5 and 1 us.
  json alpha = json::object();
  const auto& series = sim.series(Stage::alignment);
  for (std::size_t k : {0, 5, 10, 25, 50, 100}) {
    if (k >= series.size()) continue;
    alpha["sample_" + std::to_string(k) + "_alpha"] = series[k].alpha;
    alpha["sample_" + std::to_string(k) + "_t_s"] = series[k].t_s;
  }
  const Summary& m = sim.summary();
  return {{"alignment_samples", alpha},
          {"summary",
           {{"alpha_initial", m.alpha_initial},
            {"alpha_final", m.alpha_final},
            {"alpha_max", m.alpha_max},
            {"p2_final", m.p2_final},
            {"t90_s", m.t90_s},
            {"lid_height_d", m.lid_height_d},
            {"bed_height_d", m.bed_height_d},
            {"packing_fraction_bed", m.packing_fraction_bed},
            {"coordination_packed", m.coordination_packed},
            {"coordination_final", m.coordination_final},
            {"sliding_fraction_final", m.sliding_fraction_final},
            {"dt_packing_s", m.dt_packing_s},
            {"dt_alignment_s", m.dt_alignment_s},
            {"steps_packing", m.steps_packing},
            {"steps_alignment", m.steps_alignment}}}};
}

TEST(Regression, QuickPresetMatchesItsFixture) {
  const std::string path = MAGALIGN_FIXTURES "/quick.json";
  const json got = quick_figures();
  std::ifstream in(path);
  ASSERT_TRUE(in) << "no fixture " << path;
  json fixture = json::parse(in);
  if (std::getenv("MAGALIGN_WRITE_FIXTURE")) {
    fixture["alignment_samples"] = got["alignment_samples"];
    fixture["summary"] = got["summary"];
    std::ofstream(path) << fixture.dump(2) << "\n";
    GTEST_SKIP() << "wrote " << path;
  }
  const double tol = fixture.at("tolerance").get<double>();
  for (const char* group : {"alignment_samples", "summary"}) {
    ASSERT_EQ(got[group].size(), fixture[group].size()) << group;
    for (const auto& [key, want] : fixture[group].items()) {
      ASSERT_TRUE(got[group].contains(key)) << group << "." << key;
      const double g = got[group][key].get<double>(), w = want.get<double>();
      EXPECT_LE(std::abs(g - w), tol * std::abs(w))
          << group << "." << key << ": got " << g << ", fixture " << w
          << " (a deterministic change of the physics: explain it, then regenerate as the file's head says)";
    }
  }
}

}  // namespace
}  // namespace magalign
