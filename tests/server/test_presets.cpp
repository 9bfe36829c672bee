#include "presets.hpp"

#include <set>

#include <gtest/gtest.h>

#include "spec_json.hpp"

namespace magalign {
namespace {

TEST(Presets, NamesAreUniqueAndDescribed) {
  std::set<std::string> names;
  for (const auto& p : presets()) {
    EXPECT_TRUE(names.insert(p.name).second) << p.name;
    EXPECT_FALSE(p.description.empty()) << p.name;
    EXPECT_EQ(p.description.find('\n'), std::string::npos) << p.name;
  }
  EXPECT_EQ(names, (std::set<std::string>{"quick", "quick-rod", "paper-0.1T", "paper-0.5T", "paper-1.4T"}));
}

TEST(Presets, EveryPresetParsesAndRoundTrips) {
  for (const auto& p : presets()) {
    SCOPED_TRACE(p.name);
    Spec s;
    try {
      s = parse_spec(p.overlay);
    } catch (const SpecError& e) {
      FAIL() << e.what();
    }
    EXPECT_EQ(s.name, p.name);
    EXPECT_EQ(spec_to_json(parse_spec(spec_to_json(s))), spec_to_json(s));
  }
}

TEST(Presets, QuickIsTheSmallDemo) {
  Spec s = parse_spec(find_preset("quick").overlay);
  EXPECT_EQ(s.particles.count, 300);
  EXPECT_EQ(s.container.side_d, 6.0);
  EXPECT_EQ(s.container.initial_height_d, 40.0);
  EXPECT_EQ(s.alignment.duration_us, 1.0);
  EXPECT_EQ(s.alignment.field_T, 1.0);
  EXPECT_EQ(s.output.sample_every_us, 0.01);
}

// quick-rod is quick with its spheres grouped three to a rod: the same spheres, bed and run.
TEST(Presets, QuickRodIsQuickWithRodsOfThree) {
  Spec s = parse_spec(find_preset("quick-rod").overlay);
  EXPECT_EQ(s.particles.shape, "rod");
  EXPECT_EQ(s.particles.count * s.particles.rod_spheres, 300);
  EXPECT_EQ(s.particles.spacing_d, 1.0);
  auto j = spec_to_json(s);
  auto quick = spec_to_json(parse_spec(find_preset("quick").overlay));
  j["particles"] = quick["particles"];
  j["name"] = quick["name"];
  EXPECT_EQ(j, quick);
  EXPECT_NEAR(spec_figures(s).lid_height_d, spec_figures(parse_spec(quick)).lid_height_d, 1e-12);
}

TEST(Presets, PaperRunsDifferOnlyInFieldAndName) {
  for (auto [name, field] : {std::pair{"paper-0.1T", 0.1}, {"paper-0.5T", 0.5}, {"paper-1.4T", 1.4}}) {
    SCOPED_TRACE(name);
    Spec s = parse_spec(find_preset(name).overlay);
    EXPECT_EQ(s.alignment.field_T, field);
    EXPECT_EQ(s.particles.count, 1000);
    EXPECT_EQ(s.material.friction, 0.3);
    EXPECT_EQ(s.alignment.duration_us, 3.0);
    EXPECT_EQ(s.packing.filling_density_g_cm3, 3.4);
    EXPECT_EQ(s.packing.protocol, "fast") << "docs/RESULTS.md, the packing protocol";
    EXPECT_EQ(s.packing.lid_speed_m_s, kFastLidSpeed_m_s);
    // The paper's literal stage 1 by one key.
    nlohmann::json literal = find_preset(name).overlay;
    literal.merge_patch({{"packing", {{"protocol", "paper"}}}});
    const Spec paper = parse_spec(literal);
    EXPECT_EQ(paper.packing.lid_speed_m_s, 5);
    EXPECT_EQ(paper.packing.lid_slow_speed_m_s, 0.5);
    auto j = spec_to_json(s);
    auto base = spec_to_json(parse_spec(find_preset("paper-1.4T").overlay));
    j["alignment"]["field_T"] = base["alignment"]["field_T"];
    j["name"] = base["name"];
    EXPECT_EQ(j, base);
  }
}

TEST(Presets, UnknownNameListsTheValidOnes) {
  try {
    find_preset("paper-2T");
    FAIL() << "no error";
  } catch (const UnknownPreset& e) {
    EXPECT_EQ(std::string(e.what()),
              "unknown preset \"paper-2T\"; valid presets: quick, quick-rod, paper-0.1T, paper-0.5T, paper-1.4T");
    EXPECT_EQ(e.names().size(), presets().size());
  }
}

}  // namespace
}  // namespace magalign
