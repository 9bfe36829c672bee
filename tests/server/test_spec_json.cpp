#include "spec_json.hpp"

#include <cmath>
#include <map>
#include <numbers>

#include <gtest/gtest.h>

namespace magalign {
namespace {

using nlohmann::json;

// Field-by-field equality: core/spec.hpp has no operator==, and comparing through
// spec_to_json would hide a key that spec_to_json forgets.
void expect_same(const Spec& a, const Spec& b) {
  EXPECT_EQ(a.name, b.name);
  EXPECT_EQ(a.seed, b.seed);
  EXPECT_EQ(a.particles.count, b.particles.count);
  EXPECT_EQ(a.particles.diameter_um, b.particles.diameter_um);
  EXPECT_EQ(a.particles.density_g_cm3, b.particles.density_g_cm3);
  EXPECT_EQ(a.particles.specific_magnetization_Am2_kg, b.particles.specific_magnetization_Am2_kg);
  EXPECT_EQ(a.particles.shape, b.particles.shape);
  EXPECT_EQ(a.particles.spacing_d, b.particles.spacing_d);
  EXPECT_EQ(a.particles.rod_spheres, b.particles.rod_spheres);
  EXPECT_EQ(a.particles.plate_kind, b.particles.plate_kind);
  EXPECT_EQ(a.particles.custom_spheres, b.particles.custom_spheres);
  EXPECT_EQ(a.particles.easy_axis_body, b.particles.easy_axis_body);
  EXPECT_EQ(a.particles.size_distribution, b.particles.size_distribution);
  EXPECT_EQ(a.material.hamaker_J, b.material.hamaker_J);
  EXPECT_EQ(a.material.vdw_min_separation_nm, b.material.vdw_min_separation_nm);
  EXPECT_EQ(a.material.vdw_cutoff_d, b.material.vdw_cutoff_d);
  EXPECT_EQ(a.material.rolling_friction, b.material.rolling_friction);
  EXPECT_EQ(a.material.rolling_stiffness_over_kt, b.material.rolling_stiffness_over_kt);
  EXPECT_EQ(a.material.rolling_damping_over_gammat, b.material.rolling_damping_over_gammat);
  EXPECT_EQ(a.particles.magnetization, b.particles.magnetization);
  EXPECT_EQ(a.particles.anisotropy_field_T, b.particles.anisotropy_field_T);
  EXPECT_EQ(a.particles.polarization_T, b.particles.polarization_T);
  EXPECT_EQ(a.particles.phase_fraction, b.particles.phase_fraction);
  EXPECT_EQ(a.material.youngs_modulus_GPa, b.material.youngs_modulus_GPa);
  EXPECT_EQ(a.material.kn_over_E, b.material.kn_over_E);
  EXPECT_EQ(a.material.kt_over_kn, b.material.kt_over_kn);
  EXPECT_EQ(a.material.gamma_n_per_s_m, b.material.gamma_n_per_s_m);
  EXPECT_EQ(a.material.gammat_over_gamman, b.material.gammat_over_gamman);
  EXPECT_EQ(a.material.friction, b.material.friction);
  EXPECT_EQ(a.material.wall_friction, b.material.wall_friction);
  EXPECT_EQ(a.material.contact_lever, b.material.contact_lever);
  EXPECT_EQ(a.material.restitution, b.material.restitution);
  EXPECT_EQ(a.medium.viscosity_Pa_s, b.medium.viscosity_Pa_s);
  EXPECT_EQ(a.container.side_d, b.container.side_d);
  EXPECT_EQ(a.container.initial_height_d, b.container.initial_height_d);
  EXPECT_EQ(a.packing.filling_density_g_cm3, b.packing.filling_density_g_cm3);
  EXPECT_EQ(a.packing.gravity_m_s2, b.packing.gravity_m_s2);
  EXPECT_EQ(a.packing.lid_speed_m_s, b.packing.lid_speed_m_s);
  EXPECT_EQ(a.packing.lid_slow_speed_m_s, b.packing.lid_slow_speed_m_s);
  EXPECT_EQ(a.packing.slow_zone_d, b.packing.slow_zone_d);
  EXPECT_EQ(a.packing.settle_rms_speed_m_s, b.packing.settle_rms_speed_m_s);
  EXPECT_EQ(a.packing.settle_max_us, b.packing.settle_max_us);
  EXPECT_EQ(a.packing.impact_steps, b.packing.impact_steps);
  EXPECT_EQ(a.packing.dt_s, b.packing.dt_s);
  EXPECT_EQ(a.packing.protocol, b.packing.protocol);
  EXPECT_EQ(a.packing.gravity_scale, b.packing.gravity_scale);
  EXPECT_EQ(a.packing.damping_ratio, b.packing.damping_ratio);
  EXPECT_EQ(a.packing.unload_viscosity_Pa_s, b.packing.unload_viscosity_Pa_s);
  EXPECT_EQ(a.packing.unload_us, b.packing.unload_us);
  EXPECT_EQ(a.alignment.field_T, b.alignment.field_T);
  EXPECT_EQ(a.alignment.field_direction, b.alignment.field_direction);
  EXPECT_EQ(a.alignment.duration_us, b.alignment.duration_us);
  EXPECT_EQ(a.alignment.plateau.enabled, b.alignment.plateau.enabled);
  EXPECT_EQ(a.alignment.plateau.window_us, b.alignment.plateau.window_us);
  EXPECT_EQ(a.alignment.plateau.tolerance, b.alignment.plateau.tolerance);
  EXPECT_EQ(a.alignment.dt_s, b.alignment.dt_s);
  EXPECT_EQ(a.alignment.dipole_cutoff_d, b.alignment.dipole_cutoff_d);
  EXPECT_EQ(a.alignment.mean_field, b.alignment.mean_field);
  EXPECT_EQ(a.alignment.easy_axes, b.alignment.easy_axes);
  EXPECT_EQ(a.alignment.dipoles, b.alignment.dipoles);
  EXPECT_EQ(a.alignment.field_ramp_us, b.alignment.field_ramp_us);
  EXPECT_EQ(a.alignment.field_ramp, b.alignment.field_ramp);
  EXPECT_EQ(a.alignment.field_pulse_us, b.alignment.field_pulse_us);
  EXPECT_EQ(a.numerics.skin_d, b.numerics.skin_d);
  EXPECT_EQ(a.numerics.contact_steps, b.numerics.contact_steps);
  EXPECT_EQ(a.numerics.max_overlap_d, b.numerics.max_overlap_d);
  EXPECT_EQ(a.numerics.dipole_every, b.numerics.dipole_every);
  EXPECT_EQ(a.numerics.threads, b.numerics.threads);
  EXPECT_EQ(a.output.sample_every_us, b.output.sample_every_us);
  EXPECT_EQ(a.output.packing_sample_every_us, b.output.packing_sample_every_us);
  EXPECT_EQ(a.output.histogram_bins, b.output.histogram_bins);
  EXPECT_EQ(a.output.snapshot_count, b.output.snapshot_count);
  EXPECT_EQ(a.output.snapshot_every_us, b.output.snapshot_every_us);
  EXPECT_EQ(a.output.contact_gap_d, b.output.contact_gap_d);
}

// The issues parse_spec reports for j; fails the test if it accepts j.
std::vector<SpecIssue> issues_of(const json& j) {
  try {
    parse_spec(j);
  } catch (const SpecError& e) {
    return e.issues();
  }
  ADD_FAILURE() << "parse_spec accepted " << j.dump();
  return {};
}

// The single issue for j, which must be at path; returns its message.
std::string only_issue(const json& j, const std::string& path) {
  auto issues = issues_of(j);
  if (issues.size() != 1) {
    std::string all;
    for (const auto& i : issues) all += "\n  " + i.path + ": " + i.message;
    ADD_FAILURE() << "expected one issue at " << path << ", got " << issues.size() << ":" << all;
    return {};
  }
  EXPECT_EQ(issues[0].path, path);
  return issues[0].message;
}

bool contains(const std::string& s, const std::string& part) { return s.find(part) != std::string::npos; }

TEST(ParseSpec, EmptyObjectGivesTheDefaults) { expect_same(parse_spec(json::object()), Spec{}); }

TEST(ParseSpec, OverlaysOnlyTheGivenKeys) {
  Spec s = parse_spec({{"alignment", {{"field_T", 0.5}, {"plateau", {{"enabled", true}}}}},
                       {"particles", {{"count", 400}}}});
  EXPECT_EQ(s.alignment.field_T, 0.5);
  EXPECT_TRUE(s.alignment.plateau.enabled);
  EXPECT_EQ(s.alignment.plateau.window_us, Spec{}.alignment.plateau.window_us);
  EXPECT_EQ(s.particles.count, 400);
  EXPECT_EQ(s.particles.diameter_um, Spec{}.particles.diameter_um);
}

TEST(ParseSpec, DefaultsWrittenOutRoundTrip) { expect_same(parse_spec(spec_to_json(Spec{})), Spec{}); }

TEST(ParseSpec, EveryKeyChangedRoundTrips) {
  Spec s;
  s.name = "round trip ü";
  s.seed = 18446744073709551615ull;
  s.particles.count = 1234;
  s.particles.diameter_um = 2.5;
  s.particles.density_g_cm3 = 7.6;
  s.particles.specific_magnetization_Am2_kg = 150.1;
  s.particles.shape = "custom";
  s.particles.spacing_d = 0.7;
  s.particles.rod_spheres = 5;
  s.particles.plate_kind = "triangle";
  s.particles.custom_spheres = {{{0.0, 0.0, 0.0}, 0.5}, {{0.1 + 0.2, -0.6, 0.0}, 0.4}};
  s.particles.easy_axis_body = {0.0, 1.0, 0.0};
  s.particles.polarization_T = 1.6 + 0.01;
  s.particles.phase_fraction = 0.97;
  s.material.youngs_modulus_GPa = 160;
  s.material.kn_over_E = 0.7;
  s.material.kt_over_kn = 0.6;
  s.material.gamma_n_per_s_m = 1e6;
  s.material.gammat_over_gamman = 0.3;
  s.material.friction = 0.1 + 0.2;  // not exactly 0.3: the digits must survive
  s.material.wall_friction = 0.25;
  s.material.contact_lever = "radius";
  s.alignment.easy_axes = "packing";
  s.material.restitution = 0.1 + 0.4;
  s.medium.viscosity_Pa_s = 1.8e-5;
  s.alignment.dipoles = false;
  s.alignment.field_ramp_us = 0.35;
  s.alignment.field_ramp = "exponential";
  s.alignment.field_pulse_us = 0.1 + 0.7;
  s.output.contact_gap_d = 0.02;
  s.container.side_d = 12;
  s.container.initial_height_d = 250;
  s.packing.filling_density_g_cm3 = 3.0;
  s.packing.gravity_m_s2 = 9.8;
  s.packing.lid_speed_m_s = 4;
  s.packing.lid_slow_speed_m_s = 0.4;
  s.packing.slow_zone_d = 6;
  s.packing.settle_rms_speed_m_s = 0.01;
  s.packing.settle_max_us = 30;
  s.packing.impact_steps = 12.5;
  s.packing.dt_s = 1e-9;
  s.packing.protocol = "fast";
  s.packing.gravity_scale = 321;
  s.packing.damping_ratio = 0.7;
  s.packing.unload_viscosity_Pa_s = 2e-3;
  s.packing.unload_us = 4.5;
  s.alignment.field_T = 0.7;
  s.alignment.field_direction = {1.0 / std::sqrt(2.0), 0.0, 1.0 / std::sqrt(2.0)};
  s.alignment.duration_us = 2;
  s.alignment.plateau = {true, 0.25, 1e-4};
  s.alignment.dt_s = 1e-11;
  s.alignment.dipole_cutoff_d.reset();
  s.numerics.skin_d = 0.2;
  s.numerics.contact_steps = 60;
  s.numerics.max_overlap_d = 0.05;
  s.numerics.dipole_every = 7;
  s.numerics.threads = 3;
  s.output.sample_every_us = 0.02;
  s.output.packing_sample_every_us = 0.5;
  s.output.histogram_bins = 40;
  s.output.snapshot_count = 7;
  s.output.snapshot_every_us = 0.25;
  json j = spec_to_json(s);
  expect_same(parse_spec(j), s);
  // Through text as well, as spec.json is written and read.
  expect_same(parse_spec(json::parse(j.dump(2))), s);
}

TEST(SpecToJson, WritesEveryKeyAndTheWordsForUnsetOptionals) {
  json j = spec_to_json(Spec{});
  EXPECT_EQ(j["packing"]["dt_s"], "auto");
  EXPECT_EQ(j["alignment"]["dt_s"], "auto");
  EXPECT_EQ(j["alignment"]["dipole_cutoff_d"], 2.5);
  EXPECT_TRUE(j["material"]["wall_friction"].is_null());
  EXPECT_EQ(j["material"]["contact_lever"], "overlap_middle");
  EXPECT_EQ(j["alignment"]["easy_axes"], "random");
  EXPECT_EQ(j["alignment"]["plateau"]["enabled"], false);
  Spec s;
  s.alignment.dipole_cutoff_d.reset();
  EXPECT_EQ(spec_to_json(s)["alignment"]["dipole_cutoff_d"], "none");
  EXPECT_TRUE(j["material"]["restitution"].is_null());
  EXPECT_EQ(j["medium"]["viscosity_Pa_s"], 0.0);
  EXPECT_EQ(j["alignment"]["dipoles"], true);
  EXPECT_EQ(j["alignment"]["field_ramp_us"], 0.0);
  EXPECT_EQ(j["alignment"]["field_ramp"], "linear");
  EXPECT_EQ(j["alignment"]["field_pulse_us"], "none");
  EXPECT_EQ(j["alignment"]["mean_field"], "none");
  EXPECT_EQ(j.size(), 11u);
  EXPECT_EQ(j["engine"], "magalign");
  EXPECT_EQ(j["medium"].size(), 1u);
  EXPECT_EQ(j["particles"].size(), 15u);
  EXPECT_EQ(j["particles"]["size_distribution"]["kind"], "monodisperse");
  EXPECT_EQ(j["particles"]["magnetization"], "rigid");
  EXPECT_TRUE(j["particles"]["anisotropy_field_T"].is_null());
  EXPECT_TRUE(j["particles"]["polarization_T"].is_null());
  EXPECT_EQ(j["particles"]["custom_spheres"], json::array());
  EXPECT_EQ(j["material"].size(), 15u);
  EXPECT_EQ(j["material"]["hamaker_J"], 0.0);
  EXPECT_EQ(j["material"]["rolling_friction"], 0.0);
  EXPECT_EQ(j["container"].size(), 2u);
  EXPECT_EQ(j["packing"].size(), 14u);
  EXPECT_EQ(j["packing"]["protocol"], "paper");
  EXPECT_TRUE(j["packing"]["gravity_scale"].is_null());
  EXPECT_EQ(j["alignment"].size(), 12u);
  EXPECT_EQ(j["alignment"]["plateau"].size(), 3u);
  EXPECT_EQ(j["numerics"].size(), 5u);
  EXPECT_EQ(j["numerics"]["threads"], "auto");
  EXPECT_EQ(j["output"].size(), 6u);
  EXPECT_EQ(j["output"]["snapshot_every_us"], "auto");
  EXPECT_EQ(j["output"]["snapshot_count"], 10);
}

TEST(ParseSpec, TopLevelMustBeAnObject) {
  auto m = only_issue(json::array({1, 2}), "");
  EXPECT_TRUE(contains(m, "expected an object, got array")) << m;
}

TEST(ParseSpec, UnknownTopLevelKey) {
  auto m = only_issue({{"alignmnet", json::object()}}, "/alignmnet");
  EXPECT_TRUE(contains(m, "unknown key; expected one of: name, seed, engine, particles")) << m;
  EXPECT_TRUE(contains(m, "did you mean \"alignment\"")) << m;
}

TEST(ParseSpec, EngineLammpsRefusesWhatItsDeckCannotExpress) {
  EXPECT_EQ(parse_spec(json{{"engine", "lammps"}, {"material", {{"contact_lever", "radius"}}}}).engine, "lammps");
  auto m = only_issue({{"engine", "lammps"}}, "/material/contact_lever");
  EXPECT_TRUE(contains(m, "set \"radius\"")) << m;
  only_issue({{"engine", "lammps"}, {"material", {{"contact_lever", "radius"}}}, {"particles", {{"shape", "rod"}}}},
             "/particles/shape");
  only_issue({{"engine", "LAMMPS"}}, "/engine");
}

TEST(ParseSpec, UnknownNestedKey) {
  auto m = only_issue({{"alignment", {{"plateau", {{"windows_us", 1.0}}}}}}, "/alignment/plateau/windows_us");
  EXPECT_TRUE(contains(m, "expected one of: enabled, window_us, tolerance")) << m;
  EXPECT_TRUE(contains(m, "did you mean \"window_us\"")) << m;
}

TEST(ParseSpec, UnknownKeyFarFromAnyGetsNoGuess) {
  auto m = only_issue({{"particles", {{"zzzzzzzzzz", 1}}}}, "/particles/zzzzzzzzzz");
  EXPECT_FALSE(contains(m, "did you mean")) << m;
}

TEST(ParseSpec, PointerEscapesSlashAndTilde) {
  only_issue({{"output", {{"a/b~c", 1}}}}, "/output/a~1b~0c");
}

TEST(ParseSpec, SectionOfTheWrongType) {
  auto m = only_issue({{"material", 3}}, "/material");
  EXPECT_EQ(m, "expected an object, got 3");
}

TEST(ParseSpec, WrongTypes) {
  EXPECT_EQ(only_issue({{"alignment", {{"field_T", "1.4"}}}}, "/alignment/field_T"),
            "expected a number, got string \"1.4\"");
  EXPECT_EQ(only_issue({{"material", {{"friction", true}}}}, "/material/friction"),
            "expected a number, got boolean true");
  EXPECT_EQ(only_issue({{"particles", {{"count", "many"}}}}, "/particles/count"),
            "expected an integer, got string \"many\"");
  EXPECT_EQ(only_issue({{"alignment", {{"plateau", {{"enabled", 1}}}}}}, "/alignment/plateau/enabled"),
            "expected true or false, got 1");
  EXPECT_EQ(only_issue({{"name", 5}}, "/name"), "expected a string, got 5");
  EXPECT_EQ(only_issue({{"particles", {{"shape", nullptr}}}}, "/particles/shape"),
            "expected one of \"sphere\", \"dimer\", \"rod\", \"plate\", \"custom\", got null");
  EXPECT_EQ(only_issue({{"container", {{"side_d", json::array()}}}}, "/container/side_d"),
            "expected a number, got array");
}

TEST(ParseSpec, OutOfRangeNamesTheRange) {
  EXPECT_EQ(only_issue({{"alignment", {{"field_T", 101}}}}, "/alignment/field_T"), "must be in [0, 100], got 101");
  EXPECT_EQ(only_issue({{"particles", {{"diameter_um", 0}}}}, "/particles/diameter_um"),
            "must be in (0, 1000], got 0");
  EXPECT_EQ(only_issue({{"material", {{"friction", -0.1}}}}, "/material/friction"), "must be in [0, 1], got -0.1");
  EXPECT_EQ(only_issue({{"numerics", {{"contact_steps", 4}}}}, "/numerics/contact_steps"),
            "must be in [5, 1000], got 4");
  EXPECT_EQ(only_issue({{"packing", {{"impact_steps", 0.5}}}}, "/packing/impact_steps"),
            "must be in [1, 1000], got 0.5");
  EXPECT_EQ(only_issue({{"numerics", {{"dipole_every", 0}}}}, "/numerics/dipole_every"),
            "must be an integer in [1, 1000], got 0");
  EXPECT_EQ(only_issue({{"numerics", {{"threads", 0}}}}, "/numerics/threads"),
            "must be an integer in [1, 256], got 0");
  EXPECT_EQ(only_issue({{"numerics", {{"threads", "many"}}}}, "/numerics/threads"),
            "expected \"auto\" or an integer in [1, 256], got string \"many\"");
  EXPECT_EQ(only_issue({{"output", {{"sample_every_us", 0}}}}, "/output/sample_every_us"), "must be > 0, got 0");
  EXPECT_EQ(only_issue({{"packing", {{"settle_rms_speed_m_s", -1}}}}, "/packing/settle_rms_speed_m_s"),
            "must be >= 0, got -1");
  EXPECT_EQ(only_issue({{"particles", {{"count", 0}}}}, "/particles/count"),
            "must be an integer in [1, 2000000], got 0");
  EXPECT_NE(only_issue({{"output", {{"snapshot_count", 0}}}}, "/output/snapshot_count"), "");
  EXPECT_NE(only_issue({{"output", {{"snapshot_every_us", -1}}}}, "/output/snapshot_every_us"), "");
  EXPECT_EQ(only_issue({{"output", {{"histogram_bins", 1001}}}}, "/output/histogram_bins"),
            "must be an integer in [1, 1000], got 1001");
}

TEST(ParseSpec, RangeEdgesAreInclusiveWhereStated) {
  Spec s = parse_spec({{"material", {{"friction", 0}, {"kt_over_kn", 0}, {"gamma_n_per_s_m", 0}}},
                       {"alignment", {{"field_T", 0}, {"dipole_cutoff_d", 1.0}}},
                       {"numerics", {{"max_overlap_d", 0.5}, {"skin_d", 1}}},
                       {"packing", {{"gravity_m_s2", 0}, {"slow_zone_d", 0}, {"settle_max_us", 0}}}});
  EXPECT_EQ(s.material.friction, 0);
  EXPECT_EQ(s.alignment.dipole_cutoff_d, 1.0);
  EXPECT_EQ(s.numerics.max_overlap_d, 0.5);
  only_issue({{"numerics", {{"max_overlap_d", 0.50001}}}}, "/numerics/max_overlap_d");
  only_issue({{"alignment", {{"dipole_cutoff_d", 0.999}}}}, "/alignment/dipole_cutoff_d");
}

TEST(ParseSpec, IntegersMayBeWrittenAsWholeFloats) {
  EXPECT_EQ(parse_spec({{"particles", {{"count", 1e3}}}}).particles.count, 1000);
  EXPECT_EQ(only_issue({{"particles", {{"count", 10.5}}}}, "/particles/count"), "expected an integer, got 10.5");
  EXPECT_EQ(only_issue({{"output", {{"histogram_bins", 2.5}}}}, "/output/histogram_bins"),
            "expected an integer, got 2.5");
}

TEST(ParseSpec, Seed) {
  EXPECT_EQ(parse_spec({{"seed", 0}}).seed, 0u);
  EXPECT_EQ(parse_spec(json::parse(R"({"seed": 18446744073709551615})")).seed, 18446744073709551615ull);
  EXPECT_EQ(parse_spec({{"seed", 42.0}}).seed, 42u);
  EXPECT_TRUE(contains(only_issue({{"seed", -1}}, "/seed"), "non-negative integer")) << "negative";
  EXPECT_EQ(only_issue({{"seed", 1.5}}, "/seed"), "expected an integer, got 1.5");
  EXPECT_TRUE(contains(only_issue({{"seed", 1e30}}, "/seed"), "non-negative integer"));
  EXPECT_EQ(only_issue({{"seed", "1"}}, "/seed"), "expected an integer, got string \"1\"");
}

TEST(ParseSpec, Name) {
  EXPECT_EQ(parse_spec({{"name", std::string(200, 'x')}}).name, std::string(200, 'x'));
  // 200 two-byte characters are 200 characters, not 400.
  std::string umlauts;
  for (int i = 0; i < 200; ++i) umlauts += "ü";
  EXPECT_EQ(parse_spec({{"name", umlauts}}).name, umlauts);
  EXPECT_EQ(only_issue({{"name", std::string(201, 'x')}}, "/name"), "must be at most 200 characters, got 201");
  EXPECT_EQ(only_issue({{"name", std::string("bad \xff byte")}}, "/name"), "is not valid UTF-8");
}

TEST(ParseSpec, ShapesAndTheirKeys) {
  for (const char* shape : {"sphere", "dimer", "rod", "plate"})
    EXPECT_EQ(parse_spec({{"particles", {{"shape", shape}}}}).particles.shape, shape);
  Spec s = parse_spec({{"particles",
                        {{"shape", "rod"}, {"rod_spheres", 4}, {"spacing_d", 0.5}, {"easy_axis_body", {2, 0, 0}}}}});
  EXPECT_EQ(s.particles.rod_spheres, 4);
  EXPECT_EQ(s.particles.spacing_d, 0.5);
  EXPECT_EQ(s.particles.easy_axis_body, (std::array<double, 3>{1, 0, 0}));
  EXPECT_EQ(parse_spec({{"particles", {{"shape", "plate"}, {"plate_kind", "triangle"}}}}).particles.plate_kind,
            "triangle");
  s = parse_spec({{"particles",
                   {{"shape", "custom"},
                    {"custom_spheres", {{{"offset_d", {0, 0, 0}}}, {{"offset_d", {0.8, 0, 0}}, {"radius_d", 0.3}}}}}}});
  ASSERT_EQ(s.particles.custom_spheres.size(), 2u);
  EXPECT_EQ(s.particles.custom_spheres[0].radius_d, 0.5);  // default: a sphere of diameter d
  EXPECT_EQ(s.particles.custom_spheres[1].offset_d, (std::array<double, 3>{0.8, 0, 0}));
  EXPECT_EQ(s.particles.custom_spheres[1].radius_d, 0.3);
}

// A rod of 3 touching spheres has 3 times a sphere's volume: the lid stops 3 times higher
// for the same count, and the body is 3 times as heavy.
TEST(SpecFigures, ClumpsCountTheirVolume) {
  Spec s;
  const SpecFigures sphere = spec_figures(s);
  s.particles.shape = "rod";
  const SpecFigures rod = spec_figures(s);
  EXPECT_NEAR(rod.body_volume_d3, 3 * std::numbers::pi / 6, 1e-14);
  EXPECT_NEAR(rod.lid_height_d / sphere.lid_height_d, 3, 1e-12);
  EXPECT_NEAR(rod.body_mass_kg / sphere.body_mass_kg, 3, 1e-12);
}

TEST(ParseSpec, ShapeProblemsAllAtOnce) {
  auto issues = issues_of({{"particles",
                            {{"shape", "clump"},
                             {"spacing_d", 1.5},
                             {"rod_spheres", 1},
                             {"plate_kind", "square"},
                             {"easy_axis_body", {0, 0, 0}},
                             {"custom_spheres", {{{"offset_d", {0, "x", 0}}, {"radius_d", 0}, {"size", 1}}, 3}}}}});
  std::map<std::string, std::string> by_path;
  for (const auto& i : issues) by_path[i.path] = i.message;
  EXPECT_EQ(by_path["/particles/shape"],
            "expected one of \"sphere\", \"dimer\", \"rod\", \"plate\", \"custom\", got string \"clump\"");
  EXPECT_EQ(by_path["/particles/spacing_d"], "must be in (0, 1], got 1.5");
  EXPECT_EQ(by_path["/particles/rod_spheres"], "must be an integer in [2, 100], got 1");
  EXPECT_EQ(by_path["/particles/plate_kind"], "expected one of \"triangle\", \"hexagon\", got string \"square\"");
  EXPECT_TRUE(contains(by_path["/particles/easy_axis_body"], "non-zero")) << by_path["/particles/easy_axis_body"];
  EXPECT_EQ(by_path["/particles/custom_spheres/0/offset_d/1"], "expected a number, got string \"x\"");
  EXPECT_EQ(by_path["/particles/custom_spheres/0/radius_d"], "must be in (0, 5], got 0");
  EXPECT_TRUE(contains(by_path["/particles/custom_spheres/0/size"], "unknown key"));
  EXPECT_EQ(by_path["/particles/custom_spheres/1"], "expected an object, got 3");
  EXPECT_EQ(issues.size(), 9u);
}

TEST(ParseSpec, CustomShapeNeedsItsSpheres) {
  EXPECT_TRUE(contains(only_issue({{"particles", {{"shape", "custom"}}}}, "/particles/custom_spheres"),
                       "needs its spheres"));
  EXPECT_EQ(only_issue({{"particles", {{"shape", "custom"}, {"custom_spheres", {{{"radius_d", 0.5}}}}}}},
                       "/particles/custom_spheres/0"),
            "needs \"offset_d\": [x, y, z] (in d)");
}

TEST(ParseSpec, WallFrictionNullOrNumber) {
  EXPECT_FALSE(parse_spec(json::object()).material.wall_friction.has_value());
  EXPECT_EQ(parse_spec({{"material", {{"wall_friction", 0.5}}}}).material.wall_friction, 0.5);
  Spec s = parse_spec({{"material", {{"wall_friction", nullptr}}}});
  EXPECT_FALSE(s.material.wall_friction.has_value());
  EXPECT_EQ(only_issue({{"material", {{"wall_friction", 2}}}}, "/material/wall_friction"),
            "must be in [0, 1], got 2");
  EXPECT_EQ(only_issue({{"material", {{"wall_friction", "same"}}}}, "/material/wall_friction"),
            "expected null (same as friction) or a number, got string \"same\"");
}

// The magnetisation model and the remanence's inputs: off by default, each range and word
// checked; spheres only; the LAMMPS deck refuses them by name.
TEST(ParseSpec, MagnetizationModel) {
  const Spec d = parse_spec(json::object());
  EXPECT_EQ(d.particles.magnetization, "rigid");
  EXPECT_FALSE(d.particles.anisotropy_field_T.has_value());
  EXPECT_FALSE(d.particles.polarization_T.has_value());
  const Spec s = parse_spec({{"particles", {{"magnetization", "demag_limited"}, {"anisotropy_field_T", 7.5},
                                            {"polarization_T", 1.61}, {"phase_fraction", 0.95}}}});
  EXPECT_EQ(s.particles.magnetization, "demag_limited");
  EXPECT_EQ(s.particles.anisotropy_field_T, 7.5);
  EXPECT_EQ(s.particles.polarization_T, 1.61);
  EXPECT_EQ(s.particles.phase_fraction, 0.95);
  expect_same(parse_spec(spec_to_json(s)), s);
  EXPECT_TRUE(contains(only_issue({{"particles", {{"magnetization", "soft"}}}}, "/particles/magnetization"),
                       "expected one of"));
  EXPECT_EQ(only_issue({{"particles", {{"anisotropy_field_T", 0}}}}, "/particles/anisotropy_field_T"),
            "must be in [0.01, 1000], got 0");
  EXPECT_TRUE(contains(only_issue({{"particles", {{"anisotropy_field_T", "high"}}}}, "/particles/anisotropy_field_T"),
                       "null (the moment stays on the easy axis) or a number"));
  EXPECT_EQ(only_issue({{"particles", {{"phase_fraction", 0}}}}, "/particles/phase_fraction"), "must be in (0, 1], got 0");
  EXPECT_TRUE(contains(only_issue({{"particles", {{"shape", "dimer"}, {"magnetization", "demag_limited"}}}},
                                  "/particles/magnetization"), "spheres only"));
  EXPECT_TRUE(contains(only_issue({{"particles", {{"shape", "rod"}, {"anisotropy_field_T", 7}}}},
                                  "/particles/anisotropy_field_T"), "spheres only"));
  const json lammps = {{"engine", "lammps"}, {"material", {{"contact_lever", "radius"}}}};
  json a = lammps, b = lammps;
  a["particles"] = {{"magnetization", "demag_limited"}};
  b["particles"] = {{"anisotropy_field_T", 7.5}};
  only_issue(a, "/particles/magnetization");
  only_issue(b, "/particles/anisotropy_field_T");
}

// The options beyond the paper's model: off by default, each range and word checked.
TEST(ParseSpec, PhysicsOptionsBeyondThePaper) {
  const Spec d = parse_spec(json::object());
  EXPECT_FALSE(d.material.restitution.has_value());
  EXPECT_EQ(d.medium.viscosity_Pa_s, 0);
  EXPECT_TRUE(d.alignment.dipoles);
  EXPECT_EQ(d.alignment.field_ramp_us, 0);
  EXPECT_FALSE(d.alignment.field_pulse_us.has_value());
  EXPECT_EQ(spec_to_json(d)["alignment"]["field_pulse_us"], "none");
  const Spec s = parse_spec({{"material", {{"restitution", 0.5}}},
                             {"medium", {{"viscosity_Pa_s", 1.8e-5}}},
                             {"alignment", {{"dipoles", false}, {"field_ramp_us", 0.5}, {"field_ramp", "exponential"},
                                            {"field_pulse_us", 1.5}}},
                             {"output", {{"contact_gap_d", 0.05}}}});
  EXPECT_EQ(s.material.restitution, 0.5);
  EXPECT_EQ(s.medium.viscosity_Pa_s, 1.8e-5);
  EXPECT_FALSE(s.alignment.dipoles);
  EXPECT_EQ(s.alignment.field_ramp_us, 0.5);
  EXPECT_EQ(s.alignment.field_ramp, "exponential");
  EXPECT_EQ(s.alignment.field_pulse_us, 1.5);
  EXPECT_EQ(s.output.contact_gap_d, 0.05);
  EXPECT_FALSE(parse_spec({{"alignment", {{"field_pulse_us", "none"}}}}).alignment.field_pulse_us.has_value());
  EXPECT_EQ(only_issue({{"alignment", {{"field_pulse_us", 0}}}}, "/alignment/field_pulse_us"),
            "must be in (0, 1e+05], got 0");
  EXPECT_FALSE(parse_spec({{"material", {{"restitution", nullptr}}}}).material.restitution.has_value());
  EXPECT_EQ(only_issue({{"material", {{"restitution", 0}}}}, "/material/restitution"), "must be in [0.01, 1], got 0");
  EXPECT_EQ(only_issue({{"material", {{"restitution", "high"}}}}, "/material/restitution"),
            "expected null (the damping of gamma_n_per_s_m) or a number, got string \"high\"");
  EXPECT_EQ(only_issue({{"medium", {{"viscosity_Pa_s", -1}}}}, "/medium/viscosity_Pa_s"), "must be in [0, 1000], got -1");
  EXPECT_TRUE(contains(only_issue({{"medium", {{"viscosity", 1}}}}, "/medium/viscosity"), "unknown key"));
  EXPECT_TRUE(contains(only_issue({{"alignment", {{"dipoles", "off"}}}}, "/alignment/dipoles"), "expected true or false"));
  EXPECT_EQ(only_issue({{"alignment", {{"field_ramp_us", -0.1}}}}, "/alignment/field_ramp_us"),
            "must be in [0, 1e+05], got -0.1");
  EXPECT_TRUE(contains(only_issue({{"alignment", {{"field_ramp", "step"}}}}, "/alignment/field_ramp"),
                       "\"linear\", \"exponential\""));
  EXPECT_EQ(only_issue({{"output", {{"contact_gap_d", 0}}}}, "/output/contact_gap_d"), "must be in (0, 1], got 0");
}

// alignment.mean_field: "none" by default, "box" reads back, and it is refused by name where
// there is no remainder of a cutoff to stand for (all pairs, no dipoles) and by LAMMPS.
TEST(ParseSpec, MeanFieldBeyondTheCutoff) {
  EXPECT_EQ(parse_spec(json::object()).alignment.mean_field, "none");
  const Spec s = parse_spec({{"alignment", {{"mean_field", "box"}, {"dipole_cutoff_d", 4}}}});
  EXPECT_EQ(s.alignment.mean_field, "box");
  expect_same(parse_spec(spec_to_json(s)), s);
  EXPECT_TRUE(contains(only_issue({{"alignment", {{"mean_field", "sphere"}}}}, "/alignment/mean_field"),
                       "\"none\", \"box\""));
  EXPECT_TRUE(contains(only_issue({{"alignment", {{"mean_field", "box"}, {"dipole_cutoff_d", "none"}}}},
                                  "/alignment/mean_field"),
                       "all pairs interact already"));
  EXPECT_TRUE(contains(only_issue({{"alignment", {{"mean_field", "box"}, {"dipoles", false}}}}, "/alignment/mean_field"),
                       "alignment.dipoles is false"));
  // Without the option, neither refusal.
  EXPECT_NO_THROW(parse_spec({{"alignment", {{"dipole_cutoff_d", "none"}, {"dipoles", false}}}}));
  json lammps = {{"engine", "lammps"}, {"material", {{"contact_lever", "radius"}}}, {"alignment", {{"mean_field", "box"}}}};
  EXPECT_TRUE(contains(only_issue(lammps, "/alignment/mean_field"), "the paper's model only"));
}

// Stage 1's protocol: "paper" by default, with none of the fast protocol's four keys (null in
// the resolved spec, which reads back), and refusing them by name; "fast" with its keys and
// its faster lid unless the spec gives the lid's speeds.
TEST(ParseSpec, PackingProtocolAndItsKeys) {
  const Spec d = parse_spec({{"packing", {{"protocol", "fast"}}}});
  EXPECT_EQ(parse_spec(json::object()).packing.protocol, "paper");
  EXPECT_EQ(d.packing.protocol, "fast");
  EXPECT_EQ(d.packing.gravity_scale, 1e4);
  EXPECT_EQ(d.packing.damping_ratio, 0.3);
  EXPECT_EQ(d.packing.unload_viscosity_Pa_s, 1e-3);
  EXPECT_EQ(d.packing.unload_us, 10);
  EXPECT_EQ(d.packing.lid_speed_m_s, kFastLidSpeed_m_s);
  EXPECT_EQ(d.packing.lid_slow_speed_m_s, kFastLidSlowSpeed_m_s);
  EXPECT_EQ(parse_spec(json::object()).packing.lid_speed_m_s, 5) << "the paper's lid";
  EXPECT_EQ(parse_spec(json::object()).packing.lid_slow_speed_m_s, 0.5);
  const Spec given = parse_spec({{"packing", {{"protocol", "fast"}, {"lid_speed_m_s", 5}, {"lid_slow_speed_m_s", 0.5}}}});
  EXPECT_EQ(given.packing.lid_speed_m_s, 5) << "a speed the spec gives stays";
  EXPECT_EQ(given.packing.lid_slow_speed_m_s, 0.5);
  expect_same(parse_spec(spec_to_json(d)), d);
  const Spec f = parse_spec({{"packing",
                              {{"protocol", "fast"}, {"gravity_scale", 100}, {"damping_ratio", 0.1},
                               {"unload_viscosity_Pa_s", 0.5}, {"unload_us", 5}}}});
  EXPECT_EQ(f.packing.gravity_scale, 100);
  EXPECT_EQ(f.packing.damping_ratio, 0.1);
  EXPECT_EQ(f.packing.unload_viscosity_Pa_s, 0.5);
  EXPECT_EQ(f.packing.unload_us, 5);
  EXPECT_EQ(parse_spec({{"packing", {{"protocol", "fast"}, {"gravity_scale", nullptr}}}}).packing.gravity_scale, 1e4)
      << "null: the default";

  const Spec p = parse_spec(json::object());
  EXPECT_EQ(p.packing.protocol, "paper");
  const json resolved = spec_to_json(p);
  for (const char* key : {"gravity_scale", "damping_ratio", "unload_viscosity_Pa_s", "unload_us"}) {
    EXPECT_TRUE(resolved["packing"][key].is_null()) << key;
    EXPECT_TRUE(contains(only_issue({{"packing", {{"protocol", "paper"}, {key, 1}}}}, std::string("/packing/") + key),
                         "applies to packing.protocol \"fast\" only"))
        << key;
  }
  expect_same(parse_spec(resolved), p);
  EXPECT_EQ(spec_to_json(d)["packing"]["gravity_scale"], 1e4);

  EXPECT_TRUE(contains(only_issue({{"packing", {{"protocol", "literal"}}}}, "/packing/protocol"), "\"fast\", \"paper\""));
  EXPECT_EQ(only_issue({{"packing", {{"protocol", "fast"}, {"gravity_scale", 0.5}}}}, "/packing/gravity_scale"),
            "must be in [1, 1e+05], got 0.5");
  EXPECT_EQ(only_issue({{"packing", {{"protocol", "fast"}, {"damping_ratio", -1}}}}, "/packing/damping_ratio"),
            "must be in [0, 2], got -1");
  EXPECT_EQ(only_issue({{"packing", {{"protocol", "fast"}, {"unload_us", 2000}}}}, "/packing/unload_us"),
            "must be in [0, 1000], got 2000");
  EXPECT_EQ(only_issue({{"packing", {{"protocol", "fast"}, {"unload_viscosity_Pa_s", -1}}}},
                       "/packing/unload_viscosity_Pa_s"),
            "must be in [0, 1000], got -1");
}

TEST(ParseSpec, ContactLeverAndEasyAxesAreWords) {
  const Spec s = parse_spec({{"material", {{"contact_lever", "radius"}}}, {"alignment", {{"easy_axes", "packing"}}}});
  EXPECT_EQ(s.material.contact_lever, "radius");
  EXPECT_EQ(s.alignment.easy_axes, "packing");
  EXPECT_EQ(parse_spec(json::object()).material.contact_lever, "overlap_middle");
  EXPECT_TRUE(contains(only_issue({{"material", {{"contact_lever", "R"}}}}, "/material/contact_lever"),
                       "\"overlap_middle\", \"radius\""));
  EXPECT_TRUE(contains(only_issue({{"alignment", {{"easy_axes", 1}}}}, "/alignment/easy_axes"), "\"random\""));
}

TEST(ParseSpec, DtAutoOrNumber) {
  Spec s = parse_spec({{"packing", {{"dt_s", 1e-9}}}, {"alignment", {{"dt_s", 1e-6}}}});
  EXPECT_EQ(s.packing.dt_s, 1e-9);
  EXPECT_EQ(s.alignment.dt_s, 1e-6);
  s = parse_spec({{"packing", {{"dt_s", "auto"}}}, {"alignment", {{"dt_s", "auto"}}}});
  EXPECT_FALSE(s.packing.dt_s.has_value());
  EXPECT_FALSE(s.alignment.dt_s.has_value());
  EXPECT_EQ(only_issue({{"packing", {{"dt_s", 2e-6}}}}, "/packing/dt_s"), "must be in [1e-15, 1e-06], got 2e-06");
  EXPECT_EQ(only_issue({{"alignment", {{"dt_s", 0}}}}, "/alignment/dt_s"), "must be in [1e-15, 1e-06], got 0");
  EXPECT_EQ(only_issue({{"alignment", {{"dt_s", "Auto"}}}}, "/alignment/dt_s"),
            "expected \"auto\" or a number in [1e-15, 1e-06], got string \"Auto\"");
  EXPECT_EQ(only_issue({{"packing", {{"dt_s", nullptr}}}}, "/packing/dt_s"),
            "expected \"auto\" or a number, got null");
}

TEST(ParseSpec, CutoffNoneOrNumber) {
  EXPECT_FALSE(parse_spec({{"alignment", {{"dipole_cutoff_d", "none"}}}}).alignment.dipole_cutoff_d.has_value());
  EXPECT_EQ(parse_spec({{"alignment", {{"dipole_cutoff_d", 4}}}}).alignment.dipole_cutoff_d, 4.0);
  EXPECT_EQ(only_issue({{"alignment", {{"dipole_cutoff_d", "all"}}}}, "/alignment/dipole_cutoff_d"),
            "expected \"none\" or a number >= 1, got string \"all\"");
  EXPECT_EQ(only_issue({{"alignment", {{"dipole_cutoff_d", 0.5}}}}, "/alignment/dipole_cutoff_d"),
            "must be >= 1, got 0.5");
}

TEST(ParseSpec, FieldDirectionIsNormalised) {
  Spec s = parse_spec({{"alignment", {{"field_direction", {3, 0, 4}}}}});
  EXPECT_DOUBLE_EQ(s.alignment.field_direction[0], 0.6);
  EXPECT_DOUBLE_EQ(s.alignment.field_direction[1], 0.0);
  EXPECT_DOUBLE_EQ(s.alignment.field_direction[2], 0.8);
  s = parse_spec({{"alignment", {{"field_direction", {0, -2, 0}}}}});
  EXPECT_EQ(s.alignment.field_direction, (std::array<double, 3>{0, -1, 0}));
}

TEST(ParseSpec, FieldDirectionProblems) {
  EXPECT_TRUE(contains(only_issue({{"alignment", {{"field_direction", {0, 0, 0}}}}}, "/alignment/field_direction"),
                       "non-zero"));
  EXPECT_EQ(only_issue({{"alignment", {{"field_direction", {0, 1}}}}}, "/alignment/field_direction"),
            "expected an array of 3 numbers [x, y, z], got 2 elements");
  EXPECT_EQ(only_issue({{"alignment", {{"field_direction", "z"}}}}, "/alignment/field_direction"),
            "expected an array of 3 numbers [x, y, z], got string \"z\"");
  EXPECT_EQ(only_issue({{"alignment", {{"field_direction", {0, "1", 0}}}}}, "/alignment/field_direction/1"),
            "expected a number, got string \"1\"");
}

TEST(ParseSpec, SlowLidNotFasterThanFastLid) {
  EXPECT_EQ(only_issue({{"packing", {{"lid_speed_m_s", 1}, {"lid_slow_speed_m_s", 2}}}},
                       "/packing/lid_slow_speed_m_s"),
            "must be in (0, packing.lid_speed_m_s = 1], got 2");
  EXPECT_EQ(parse_spec({{"packing", {{"lid_speed_m_s", 1}, {"lid_slow_speed_m_s", 1}}}}).packing.lid_slow_speed_m_s,
            1.0);
}

TEST(ParseSpec, FillingDensityBelowRandomClosePacking) {
  // 0.64 x 7.5 = 4.8 g/cm3.
  auto m = only_issue({{"packing", {{"filling_density_g_cm3", 4.8}}}}, "/packing/filling_density_g_cm3");
  EXPECT_TRUE(contains(m, "below 0.64 x particles.density_g_cm3 = 4.8 g/cm3 (random close packing)")) << m;
  EXPECT_TRUE(contains(m, "got 4.8")) << m;
  EXPECT_EQ(only_issue({{"packing", {{"filling_density_g_cm3", 0}}}}, "/packing/filling_density_g_cm3"),
            "must be > 0, got 0");
  // The same ratio is fine for a denser material.
  parse_spec({{"packing", {{"filling_density_g_cm3", 4.8}}}, {"particles", {{"density_g_cm3", 8}}}});
}

TEST(ParseSpec, FinalLidHeightAtLeastOneDiameter) {
  // h = N pi rho / (6 rho_f side^2) = 10 pi 7.5 / (6 3.4 100) = 0.1155 d
  auto m = only_issue({{"particles", {{"count", 10}}}}, "/packing/filling_density_g_cm3");
  EXPECT_TRUE(contains(m, "final lid height would be 0.1155 d")) << m;
  EXPECT_TRUE(contains(m, "below one diameter")) << m;
}

TEST(ParseSpec, FinalLidHeightBelowInitialHeight) {
  // 30000 spheres under a 10 d base: h = 346.5 d > 200 d. The sparse start fails too.
  auto issues = issues_of({{"particles", {{"count", 30000}}}});
  ASSERT_EQ(issues.size(), 2u);
  EXPECT_EQ(issues[0].path, "/container/initial_height_d");
  EXPECT_TRUE(contains(issues[0].message, "must be above the final lid height 346.5")) << issues[0].message;
  EXPECT_EQ(issues[1].path, "/container/initial_height_d");
  EXPECT_TRUE(contains(issues[1].message, "sparse start")) << issues[1].message;
}

TEST(ParseSpec, SparseStartMustFit) {
  // 10000 spheres: 10000 pi/6 / (100 200) = 26.2 % fits; 12000 = 31.4 % does not.
  parse_spec({{"particles", {{"count", 10000}}}, {"packing", {{"filling_density_g_cm3", 4.0}}}});
  auto m = only_issue({{"particles", {{"count", 12000}}}, {"packing", {{"filling_density_g_cm3", 4.0}}}},
                      "/container/initial_height_d");
  // minimum height: 12000 pi/6 / (0.3 100) = 209.44 d
  EXPECT_TRUE(contains(m, "needs at least 209.5 d")) << m;
  EXPECT_TRUE(contains(m, "31.4 %")) << m;
}

TEST(ParseSpec, SeriesLengthIsCapped) {
  // 1e5 us / 0.01 us = 1e7 stage 2 samples.
  auto m = only_issue({{"alignment", {{"duration_us", 1e5}}}}, "/output/sample_every_us");
  EXPECT_TRUE(contains(m, "would give 1e+07 stage 2 samples")) << m;
  EXPECT_TRUE(contains(m, "use at least 0.1 us")) << m;
  parse_spec({{"alignment", {{"duration_us", 1e5}}}, {"output", {{"sample_every_us", 0.1}}}});
  // Stage 1: (200 - 11.55 - 5) d at 5 m/s + 5 d at 0.5 m/s + settle_max_us, sampled every 1e-5 us.
  const double estimate = (200 - spec_figures(Spec{}).lid_height_d - 5) / 5 + 5 / 0.5 + Spec{}.packing.settle_max_us;
  EXPECT_NEAR(spec_figures(Spec{}).packing_time_estimate_us, estimate, 1e-9);
  m = only_issue({{"output", {{"packing_sample_every_us", 1e-5}}}}, "/output/packing_sample_every_us");
  EXPECT_TRUE(contains(m, "stage 1 samples over the estimated")) << m;
}

TEST(ParseSpec, DerivedChecksSkipFieldsThatAreAlreadyWrong) {
  // A bad count must not also produce lid-height complaints computed from the default.
  only_issue({{"particles", {{"count", "ten"}}}, {"packing", {{"filling_density_g_cm3", 4.0}}}}, "/particles/count");
  only_issue({{"packing", {{"filling_density_g_cm3", -1}}}}, "/packing/filling_density_g_cm3");
}

TEST(ParseSpec, CollectsAllProblemsAtOnce) {
  json j = {
      {"seed", -3},
      {"particles", {{"count", 0}, {"shape", "clump"}}},
      {"alignment", {{"field_T", "strong"}, {"extra", 1}, {"plateau", {{"tolerance", 0}}}}},
      {"output", 7},
      {"colour", "red"},
  };
  auto issues = issues_of(j);
  std::vector<std::string> paths;
  for (const auto& i : issues) paths.push_back(i.path);
  std::sort(paths.begin(), paths.end());
  EXPECT_EQ(paths, (std::vector<std::string>{"/alignment/extra", "/alignment/field_T", "/alignment/plateau/tolerance",
                                             "/colour", "/output", "/particles/count", "/particles/shape", "/seed"}));
  try {
    parse_spec(j);
  } catch (const SpecError& e) {
    EXPECT_TRUE(contains(e.what(), "invalid spec: ")) << e.what();
    EXPECT_TRUE(contains(e.what(), "(and 7 more)")) << e.what();
  }
}

TEST(IssuesToJson, PathAndMessage) {
  json a = issues_to_json({{"/a", "bad"}, {"", "worse"}});
  EXPECT_EQ(a, json::parse(R"([{"path":"/a","message":"bad"},{"path":"","message":"worse"}])"));
}

TEST(SpecFigures, PaperNumbers) {
  SpecFigures f = spec_figures(Spec{});
  EXPECT_NEAR(f.lid_height_d, 1000 * std::numbers::pi * 7.5 / (6 * 3.4 * 100), 1e-12);
  EXPECT_NEAR(f.lid_height_um, f.lid_height_d, 1e-12);
  EXPECT_NEAR(f.body_mass_kg / (7500 * std::numbers::pi / 6 * 1e-18), 1, 1e-15);
  EXPECT_NEAR(f.moment_Am2, 5.84e-13, 0.01e-13);  // SPEC §1
  EXPECT_NEAR(f.filling_fraction, 3.4 / 7.5, 1e-15);
  EXPECT_NEAR(f.start_volume_fraction, 1000 * std::numbers::pi / 6 / 20000, 1e-15);
}

TEST(SetPath, NumbersStringsAndJson) {
  json j = json::object();
  set_path(j, "alignment.field_T", "0.5");
  set_path(j, "alignment.dt_s", "auto");
  set_path(j, "alignment.dipole_cutoff_d", "\"none\"");
  set_path(j, "alignment.field_direction", "[1, 0, 0]");
  set_path(j, "alignment.plateau.enabled", "true");
  set_path(j, "material.wall_friction", "null");
  set_path(j, "name", "my run");
  set_path(j, "seed", "7");
  EXPECT_EQ(j["alignment"]["field_T"], 0.5);
  EXPECT_EQ(j["alignment"]["dt_s"], "auto");
  EXPECT_EQ(j["alignment"]["dipole_cutoff_d"], "none");
  EXPECT_EQ(j["alignment"]["field_direction"], json::array({1, 0, 0}));
  EXPECT_EQ(j["alignment"]["plateau"]["enabled"], true);
  EXPECT_TRUE(j["material"].contains("wall_friction"));
  EXPECT_TRUE(j["material"]["wall_friction"].is_null());
  EXPECT_EQ(j["name"], "my run");
  Spec s = parse_spec(j);
  EXPECT_EQ(s.alignment.field_T, 0.5);
  EXPECT_FALSE(s.alignment.dipole_cutoff_d.has_value());
  EXPECT_EQ(s.alignment.field_direction, (std::array<double, 3>{1, 0, 0}));
  EXPECT_EQ(s.seed, 7u);
}

TEST(SetPath, OverwritesAndKeepsSiblings) {
  json j = {{"alignment", {{"field_T", 1.4}, {"duration_us", 2}}}};
  set_path(j, "alignment.field_T", "0.1");
  EXPECT_EQ(j["alignment"]["field_T"], 0.1);
  EXPECT_EQ(j["alignment"]["duration_us"], 2);
  json n;  // null becomes an object
  set_path(n, "particles.count", "5");
  EXPECT_EQ(n["particles"]["count"], 5);
}

TEST(SetPath, UnknownKeysAreLeftForParseSpecToReport) {
  json j = json::object();
  set_path(j, "alignment.feild_T", "1");
  only_issue(j, "/alignment/feild_T");
}

TEST(SetPath, Errors) {
  json j = {{"alignment", {{"field_T", 1.4}}}};
  try {
    set_path(j, "alignment.field_T.x", "1");
    ADD_FAILURE() << "no error for a path through a number";
  } catch (const SpecError& e) {
    ASSERT_EQ(e.issues().size(), 1u);
    EXPECT_EQ(e.issues()[0].path, "/alignment/field_T");
    EXPECT_TRUE(contains(e.issues()[0].message, "/alignment/field_T is a number, not an object"))
        << e.issues()[0].message;
  }
  for (const char* bad : {"", "alignment.", ".field_T", "a..b"}) {
    EXPECT_THROW(set_path(j, bad, "1"), SpecError) << bad;
  }
  json arr = json::array();
  EXPECT_THROW(set_path(arr, "a", "1"), SpecError);
}

}  // namespace
// Real powders (docs/spec.md): the size distribution, adhesion and rolling resistance keys
// round-trip, and each bad value is a 400 at its path.
TEST(ParseSpec, RealPowderKeysRoundTrip) {
  Spec s;
  s.particles.size_distribution.kind = "table";
  s.particles.size_distribution.table = {{0.5, 0.1 + 0.2}, {1.5, 2}};
  s.particles.size_distribution.fractions = "volume";
  s.particles.size_distribution.gsd = 1.7;
  s.particles.size_distribution.truncate_quantiles = {0.05, 0.9};
  s.material.hamaker_J = 1.5e-19;
  s.material.vdw_min_separation_nm = 0.3;
  s.material.vdw_cutoff_d = 0.1;
  s.material.rolling_friction = 0.05;
  s.material.rolling_stiffness_over_kt = 0.5;
  s.material.rolling_damping_over_gammat = 0.2;
  expect_same(parse_spec(json::parse(spec_to_json(s).dump())), s);
  s.particles.size_distribution = {};
  s.particles.size_distribution.kind = "lognormal";
  expect_same(parse_spec(spec_to_json(s)), s);
}

TEST(ParseSpec, RealPowderKeysAreChecked) {
  const std::string p = "/particles/size_distribution";
  auto dist = [](json d) { return json{{"particles", {{"size_distribution", d}}}}; };
  only_issue(dist({{"kind", "gaussian"}}), p + "/kind");
  only_issue(dist({{"kind", "lognormal"}, {"gsd", 1.0}}), p + "/gsd");
  only_issue(dist({{"kind", "lognormal"}, {"truncate_quantiles", {0.9, 0.1}}}), p + "/truncate_quantiles");
  only_issue(dist({{"kind", "lognormal"}, {"truncate_quantiles", {0.0, 0.9}}}), p + "/truncate_quantiles/0");
  only_issue(dist({{"kind", "table"}}), p + "/table");
  only_issue(dist({{"kind", "table"}, {"table", {{{"diameter_d", 0.01}, {"fraction", 1}}}}}), p + "/table/0/diameter_d");
  only_issue(dist({{"kind", "table"}, {"table", {{{"diameter_d", 1}, {"fraction", 0}}}}}), p + "/table/0/fraction");
  only_issue(dist({{"kind", "table"}, {"table", {{{"diameter_d", 1}}}}}), p + "/table/0");
  only_issue(dist({{"kind", "table"}, {"fractions", "mass"}, {"table", {{{"diameter_d", 1}, {"fraction", 1}}}}}),
             p + "/fractions");
  only_issue(dist({{"knid", "table"}}), p + "/knid");
  // Clumps take no distribution; the largest sphere must fit the box.
  auto m = only_issue({{"particles", {{"shape", "rod"}, {"size_distribution", {{"kind", "lognormal"}}}}}}, p);
  EXPECT_TRUE(contains(m, "spheres only")) << m;
  m = only_issue({{"particles",
                  {{"count", 10}, {"size_distribution", {{"kind", "table"}, {"table", {{{"diameter_d", 6}, {"fraction", 1}}}}}}}}},
                 p);
  EXPECT_TRUE(contains(m, "half of container.side_d")) << m;
  // Adhesion and rolling resistance.
  only_issue({{"material", {{"hamaker_J", -1e-19}}}}, "/material/hamaker_J");
  only_issue({{"material", {{"hamaker_J", 1e-19}, {"vdw_cutoff_d", 0.0001}}}}, "/material/vdw_cutoff_d");
  only_issue({{"material", {{"rolling_friction", 2}}}}, "/material/rolling_friction");
  only_issue({{"material", {{"rolling_stiffness_over_kt", 0}}}}, "/material/rolling_stiffness_over_kt");
  // The LAMMPS engine refuses each, naming it.
  const json lammps = {{"engine", "lammps"}, {"material", {{"contact_lever", "radius"}}}};
  json j = lammps;
  j["material"]["hamaker_J"] = 1e-19;
  only_issue(j, "/material/hamaker_J");
  j = lammps;
  j["material"]["rolling_friction"] = 0.1;
  only_issue(j, "/material/rolling_friction");
  j = lammps;
  j["particles"] = {{"size_distribution", {{"kind", "lognormal"}}}};
  only_issue(j, p);
  // A log-normal bed's figures are the mean body's: the lid height grows with <d^3>.
  Spec wide;
  wide.particles.size_distribution.kind = "lognormal";
  EXPECT_GT(spec_figures(wide).lid_height_d, 1.5 * spec_figures(Spec{}).lid_height_d);
}

}  // namespace magalign
