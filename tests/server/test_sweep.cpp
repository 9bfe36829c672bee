// Sweeps without HTTP: the Cartesian product of the axes, which points share a packing,
// every problem located where the user wrote it, and the alpha_final table.
#include "sweep.hpp"

#include <cmath>
#include <sstream>

#include <gtest/gtest.h>

#include "spec_json.hpp"

namespace magalign {
namespace {

using nlohmann::json;

json base() {
  return {{"name", "b"},
          {"particles", {{"count", 60}}},
          {"container", {{"side_d", 4}, {"initial_height_d", 20}}},
          {"alignment", {{"duration_us", 0.2}}}};
}

RequestError error_of(const json& body) {
  try {
    parse_sweep(body, {});
  } catch (const RequestError& e) {
    return e;
  }
  ADD_FAILURE() << "accepted " << body.dump();
  return RequestError("");
}

// Whether the error has a detail at path whose message contains text.
bool has_detail(const RequestError& e, const std::string& path, const std::string& text = "") {
  for (const auto& d : e.details)
    if (d.value("path", "") == path && d.value("message", "").find(text) != std::string::npos) return true;
  return false;
}

TEST(Sweep, TheProductOfTheAxesInOrderWithNamesFromTheValues) {
  const SweepRequest s = parse_sweep(
      {{"name", "fs"},
       {"base", {{"preset", "quick"}, {"priority", 4}}},
       {"axes", {{{"path", "alignment.field_T"}, {"values", {0.1, 0.5, 1.4}}}, {{"path", "seed"}, {"values", {1, 2}}}}}},
      {});
  EXPECT_EQ(s.name, "fs");
  EXPECT_EQ(s.priority, 4);
  ASSERT_EQ(s.points.size(), 6u);
  EXPECT_EQ(s.points[0].values, json({0.1, 1}));
  EXPECT_EQ(s.points[1].values, json({0.1, 2}));
  EXPECT_EQ(s.points[5].values, json({1.4, 2}));
  EXPECT_EQ(s.points[3].spec.alignment.field_T, 0.5);
  EXPECT_EQ(s.points[3].spec.seed, 2u);
  EXPECT_EQ(s.points[3].spec.name, "fs field_T=0.5 seed=2");
  EXPECT_EQ(s.points[3].spec.particles.count, 300) << "the rest comes from the preset";
  EXPECT_EQ(s.definition["axes"][0]["path"], "alignment.field_T");
  EXPECT_EQ(s.definition["base"]["particles"]["count"], 300) << "the base is stored resolved";
}

// clump_shape integrates the union of overlapping spheres: a sweep computes each distinct
// shape once, not once per point (and per check).
TEST(Sweep, EachDistinctClumpShapeIsComputedOnce) {
  json rods = base();
  rods["particles"]["shape"] = "rod";
  rods["particles"]["spacing_d"] = 0.8;
  json fields = json::array();
  for (int i = 1; i <= 100; ++i) fields.push_back(0.01 * i);
  ShapeVolumes volumes;
  const SweepRequest s = parse_sweep(
      {{"base", rods},
       {"axes", {{{"path", "alignment.field_T"}, {"values", fields}}, {{"path", "seed"}, {"values", {1, 2}}}}}},
      {}, &volumes);
  ASSERT_EQ(s.points.size(), 200u);
  EXPECT_EQ(volumes.computed(), 1);
  EXPECT_EQ(spec_figures(s.points[0].spec, &volumes).body_volume_d3, spec_figures(s.points[0].spec).body_volume_d3);

  ShapeVolumes per_spacing;
  parse_sweep({{"base", rods},
               {"axes", {{{"path", "particles.spacing_d"}, {"values", {0.6, 0.8, 1.0}}}, {{"path", "seed"}, {"values", {1, 2, 3}}}}}},
              {}, &per_spacing);
  EXPECT_EQ(per_spacing.computed(), 3);
}

TEST(Sweep, PointsThatDifferOnlyInStageTwoShareThePackingOfTheFirst) {
  const SweepRequest s = parse_sweep(
      {{"base", base()},
       {"axes", {{{"path", "alignment.field_T"}, {"values", {0.1, 1.0}}}, {{"path", "seed"}, {"values", {1, 2}}}}}},
      {});
  EXPECT_EQ(s.name, "b sweep");
  EXPECT_EQ(s.packings, 2u);  // one per seed
  ASSERT_EQ(s.points.size(), 4u);
  EXPECT_FALSE(s.points[0].packing_from);
  EXPECT_FALSE(s.points[1].packing_from);
  EXPECT_EQ(s.points[2].packing_from, 0u);  // field 1.0 seed 1 packs as field 0.1 seed 1
  EXPECT_EQ(s.points[3].packing_from, 1u);

  // Friction acts in stage 1 too: every point packs its own bed.
  const SweepRequest f =
      parse_sweep({{"base", base()}, {"axes", {{{"path", "material.friction"}, {"values", {0.1, 0.3, 0.5}}}}}}, {});
  EXPECT_EQ(f.packings, 3u);
  for (const auto& p : f.points) EXPECT_FALSE(p.packing_from);
  // Output keys do not change the bed either.
  EXPECT_EQ(packing_key(s.points[0].spec), packing_key(s.points[2].spec));
  Spec other = s.points[0].spec;
  other.output.snapshot_count = 3;
  EXPECT_EQ(packing_key(other), packing_key(s.points[0].spec));
  // Nor do stage 2's multiple time stepping and the thread count; the skin does.
  other.numerics.dipole_every = 7, other.numerics.threads = 2;
  EXPECT_EQ(packing_key(other), packing_key(s.points[0].spec));
  // Nor the magnetisation model and the remanence's inputs (stage 1 has no magnetics).
  other.particles.magnetization = "demag_limited", other.particles.anisotropy_field_T = 7.5;
  other.particles.polarization_T = 1.6, other.particles.phase_fraction = 0.9;
  EXPECT_EQ(packing_key(other), packing_key(s.points[0].spec));
  other.numerics.skin_d = 0.2;
  EXPECT_NE(packing_key(other), packing_key(s.points[0].spec));
  other.packing.filling_density_g_cm3 = 3.0;
  EXPECT_NE(packing_key(other), packing_key(s.points[0].spec));
}

TEST(Sweep, EveryProblemIsReportedWhereItWasWritten) {
  const RequestError e = error_of({{"base", base()},
                               {"colour", 1},
                               {"axes",
                                {{{"path", "alignment.field_T"}, {"values", {0.5, -1, "strong"}}},
                                 {{"path", "alignment.feild_T"}, {"values", {1}}},
                                 {{"path", "seed"}, {"values", json::array()}},
                                 {{"path", "alignment.field_T"}, {"values", {2}}, {"unit", "T"}}}}});
  EXPECT_TRUE(has_detail(e, "/colour", "unknown key")) << e.details.dump();
  EXPECT_TRUE(has_detail(e, "/axes/2/values", "non-empty")) << e.details.dump();
  EXPECT_TRUE(has_detail(e, "/axes/3/path", "already an axis")) << e.details.dump();
  EXPECT_TRUE(has_detail(e, "/axes/3/unit", "unknown key")) << e.details.dump();

  const RequestError v = error_of({{"base", base()},
                               {"axes",
                                {{{"path", "alignment.field_T"}, {"values", {0.5, -1, "strong"}}},
                                 {{"path", "alignment.feild_T"}, {"values", {1}}}}}});
  EXPECT_TRUE(has_detail(v, "/axes/0/values/1", "alignment.field_T = -1")) << v.details.dump();
  EXPECT_TRUE(has_detail(v, "/axes/0/values/2", "strong")) << v.details.dump();
  EXPECT_TRUE(has_detail(v, "/axes/1/path", "unknown key")) << v.details.dump();
  EXPECT_FALSE(has_detail(v, "/axes/0/values/0")) << "0.5 is fine";
  // Each problem once, however many points repeat it.
  EXPECT_EQ(v.details.size(), 3u) << v.details.dump();

  json bad_base = base();
  bad_base["particles"]["count"] = 0;
  EXPECT_TRUE(has_detail(error_of({{"base", bad_base}, {"axes", {{{"path", "seed"}, {"values", {1}}}}}}),
                         "/base/particles/count"));
  // A base value that only some points make wrong says which.
  EXPECT_TRUE(has_detail(error_of({{"base", base()}, {"axes", {{{"path", "particles.count"}, {"values", {60, 500}}}}}}),
                         "/base/container/initial_height_d", "with count=500: "));
  EXPECT_TRUE(has_detail(error_of({{"axes", {{{"path", "seed"}, {"values", {1}}}}}}), "/base", "missing"));
  EXPECT_TRUE(has_detail(error_of({{"base", base()}}), "/axes"));
  EXPECT_TRUE(has_detail(error_of({{"base", base()}, {"axes", {{{"path", "name"}, {"values", {"x"}}}}}}), "/axes/0/path"));

  json many = json::array();
  for (int i = 0; i < 1001; ++i) many.push_back(i + 1);
  EXPECT_TRUE(has_detail(error_of({{"base", base()}, {"axes", {{{"path", "seed"}, {"values", many}}}}}), "/axes", "1000"));
}

TEST(Sweep, OverALimitPointsAtTheAxis) {
  ApiLimits limits;
  limits.max_particles = 100;
  try {
    json b = base();
    b["container"]["initial_height_d"] = 200;
    parse_sweep({{"base", b}, {"axes", {{{"path", "particles.count"}, {"values", {50, 500}}}}}}, limits);
    FAIL() << "accepted";
  } catch (const RequestError& e) {
    EXPECT_TRUE(has_detail(e, "/axes/0/values/1", "max_particles")) << e.details.dump();
  }
}

TEST(Sweep, TheTableAveragesOverSeedsWithTheSampleStandardDeviation) {
  const std::vector<SweepAxis> axes = {{"alignment.field_T", {0.1, 1.0}}, {"seed", {1, 2, 3}}};
  const std::vector<SweepRun> runs = {
      {json({0.1, 1}), 1, "succeeded", 0.5}, {json({0.1, 2}), 2, "succeeded", 0.6}, {json({0.1, 3}), 3, "succeeded", 0.7},
      {json({1.0, 1}), 4, "succeeded", 0.9}, {json({1.0, 2}), 5, "failed", std::nullopt},
      {json({1.0, 3}), 6, "running", std::nullopt}};
  const SweepTable table = sweep_table(axes, runs);
  ASSERT_EQ(table.rows.size(), 2u);
  EXPECT_EQ(table.rows[0].values, json({{"alignment.field_T", 0.1}}));
  EXPECT_EQ(table.rows[0].job_ids, (std::vector<std::int64_t>{1, 2, 3}));
  EXPECT_NEAR(*table.rows[0].mean, 0.6, 1e-15);
  EXPECT_NEAR(*table.rows[0].std_dev, 0.1, 1e-15);  // sqrt(((0.1)^2 + 0 + (0.1)^2) / 2)
  EXPECT_EQ(table.rows[0].finished, 3);
  EXPECT_EQ(*table.rows[1].mean, 0.9);
  EXPECT_FALSE(table.rows[1].std_dev) << "one succeeded run has no spread";
  EXPECT_EQ(table.rows[1].finished, 2);

  std::ostringstream csv;
  table.write_csv(csv);
  std::istringstream lines(csv.str());
  std::string header, first, second;
  std::getline(lines, header);
  std::getline(lines, first);
  std::getline(lines, second);
  EXPECT_EQ(header, "alignment.field_T,n_jobs,n_succeeded,alpha_final_mean,alpha_final_std");
  EXPECT_EQ(first.substr(0, 10), "0.1,3,3,0.");
  EXPECT_EQ(second, "1.0,3,1,0.90000000000000002,");
}

TEST(Sweep, CsvCellsWithCommasOrQuotesAreQuoted) {
  const std::vector<SweepAxis> axes = {{"alignment.field_direction", {json({0, 0, 1}), json({1, 0, 0})}},
                                       {"name", {"plain", "say \"hi\", twice"}}};
  const SweepTable table = sweep_table(axes, {{json({json({0, 0, 1}), "plain"}), 1, "succeeded", 0.5},
                                       {json({json({1, 0, 0}), "say \"hi\", twice"}), 2, "queued", std::nullopt}});
  std::ostringstream csv;
  table.write_csv(csv);
  EXPECT_EQ(csv.str(),
            "alignment.field_direction,name,n_jobs,n_succeeded,alpha_final_mean,alpha_final_std\n"
            "\"[0,0,1]\",plain,1,1,0.5,\n"
            "\"[1,0,0]\",\"say \"\"hi\"\", twice\",1,0,,\n");
}

TEST(Sweep, WithoutASeedAxisEachPointIsARow) {
  const std::vector<SweepAxis> axes = {{"material.friction", {0.1, 0.3}}};
  const SweepTable table = sweep_table(axes, {{json({0.1}), 1, "succeeded", 0.8}, {json({0.3}), 2, "queued", std::nullopt}});
  ASSERT_EQ(table.rows.size(), 2u);
  EXPECT_EQ(*table.rows[0].mean, 0.8);
  EXPECT_FALSE(table.rows[1].mean);
  EXPECT_EQ(table.to_json()[1]["alpha_final_mean"], nullptr);
}

}  // namespace
}  // namespace magalign
