#include "result_files.hpp"
#include "series_columns.hpp"

#include <filesystem>
#include <sstream>

#include <gtest/gtest.h>

namespace magalign {
namespace {

using nlohmann::json;

TEST(SummaryToJson, KeysCarryTheirUnits) {
  Summary s;
  s.n_bodies = 10;
  s.dt_packing_s = 1e-9;
  s.alpha_final = 0.97;
  s.t90_s = 2e-7;
  s.cos_histogram = {0, 1, 9};
  s.time_packing.total_s = 2.0;
  s.time_packing.steps = 100;
  s.time_alignment.total_s = 2.0;
  s.time_alignment.steps = 300;
  s.time_alignment.contacts_s = 1.5;
  s.time_alignment.dipoles_s = 0.25;
  Spec spec;
  spec.name = "t";
  json j = summary_to_json(s, spec, 4.5);
  EXPECT_EQ(j["name"], "t");
  EXPECT_EQ(j["n_bodies"], 10);
  EXPECT_EQ(j["dt_packing_s"], 1e-9);
  EXPECT_EQ(j["alpha_final"], 0.97);
  EXPECT_EQ(j["t90_s"], 2e-7);
  EXPECT_EQ(j["cos_histogram"]["counts"], json::array({0, 1, 9}));
  EXPECT_EQ(j["wall_time_s"], 4.5);
  for (const char* stage : {"time_packing", "time_alignment"}) {
    for (const char* key : {"neighbours_s", "contacts_s", "dipoles_s", "walls_s", "field_s", "integrate_s",
                            "observe_s", "total_s", "steps", "particle_steps_per_s"})
      EXPECT_TRUE(j[stage].contains(key)) << stage << "." << key;
  }
  EXPECT_EQ(j["time_alignment"]["contacts_s"], 1.5);
  EXPECT_EQ(j["time_alignment"]["dipoles_s"], 0.25);
  EXPECT_EQ(j["time_alignment"]["steps"], 300);
  // 10 bodies x 400 steps in 4 s of stepping.
  EXPECT_DOUBLE_EQ(j["particle_steps_per_s"].get<double>(), 1000.0);
  for (const char* key : {"dt_alignment_s", "dt_packing_min_s", "steps_packing", "steps_alignment", "lid_height_d", "bed_height_d",
                          "packing_fraction_lid", "packing_fraction_bed", "coordination_packed", "settled",
                          "packing_time_s", "rms_speed_packed_m_s", "alignment_time_s", "plateaued",
                          "alpha_initial", "alpha_max", "p2_final", "coordination_final", "sliding_fraction_final",
                          "normal_damping_ratio", "contact_time_alignment_s"})
    EXPECT_TRUE(j.contains(key)) << key;
}

TEST(SummaryToJson, NeverReachedT90IsNull) {
  Summary s;  // t90_s = -1
  json j = summary_to_json(s, Spec{}, 0);
  EXPECT_TRUE(j["t90_s"].is_null());
  EXPECT_EQ(j["particle_steps_per_s"], 0.0);  // no steps: no division by zero
}

TEST(RunResultToJson, StatusAndWhere) {
  RunResult r{RunStatus::failed, "NaN in positions", Stage::alignment, 1234};
  json j = run_result_to_json(r);
  EXPECT_EQ(j["status"], status_name(RunStatus::failed));
  EXPECT_EQ(j["reason"], "NaN in positions");
  EXPECT_EQ(j["stage"], stage_name(Stage::alignment));
  EXPECT_EQ(j["step"], 1234);
}

TEST(SeriesCsv, HeaderAndFullPrecisionRows) {
  Sample a;
  a.t_s = 1.0 / 3.0;
  a.step = 42;
  a.alpha = 0.1 + 0.2;
  a.rms_speed_m_s = 1e-300;
  Sample b;
  b.step = 43;
  std::ostringstream out;
  write_series_csv(out, {a, b});
  std::istringstream in(out.str());
  std::string header, row1, row2, extra;
  std::getline(in, header);
  std::getline(in, row1);
  std::getline(in, row2);
  EXPECT_FALSE(std::getline(in, extra));
  EXPECT_EQ(header,
            "t_s,step,alpha,p2,ke_trans_J,ke_rot_J,e_zeeman_J,e_dipolar_J,e_elastic_J,e_gravity_J,coordination,"
            "max_overlap_d,sliding_fraction,bed_height_d,packing_fraction,lid_height_d,rms_speed_m_s,alpha_moment,"
            "magnetization");
  std::vector<std::string> cells;
  std::stringstream ss(row1);
  for (std::string c; std::getline(ss, c, ',');) cells.push_back(c);
  ASSERT_EQ(cells.size(), 19u);
  EXPECT_EQ(std::stod(cells[0]), 1.0 / 3.0);
  EXPECT_EQ(cells[1], "42");
  EXPECT_EQ(std::stod(cells[2]), 0.1 + 0.2);
  EXPECT_EQ(std::stod(cells[16]), 1e-300);
  EXPECT_EQ(row2, "0,43,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0");
}

// The CSV, the store and the API follow one list of columns.
TEST(SeriesCsv, HeaderIsTimeStepThenTheColumnList) {
  std::string want = "t_s,step";
  for (const auto& c : kSeriesValueColumns) want += std::string(",") + c.name;
  EXPECT_EQ(series_csv_header(), want);
  Sample s;
  s.*kSeriesValueColumns.back().member = 0.5;
  std::string row;
  append_series_csv_row(row, s);
  EXPECT_EQ(row.substr(row.rfind(',') + 1), "0.5\n") << "the last column is the list's last";
}

class FilesTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = std::filesystem::temp_directory_path() /
           ("magalign_test_" + std::to_string(::testing::UnitTest::GetInstance()->random_seed()) + "_" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    std::filesystem::remove_all(dir_);
    std::filesystem::create_directories(dir_);
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }
  std::filesystem::path dir_;
};

TEST_F(FilesTest, WriteThenReadBackBinary) {
  std::string blob("a\0b\xff\n", 5);
  write_file_atomic(dir_ / "x.bin", blob);
  EXPECT_EQ(read_file(dir_ / "x.bin"), blob);
  EXPECT_FALSE(std::filesystem::exists(dir_ / "x.bin.tmp"));
  write_file_atomic(dir_ / "x.bin", "shorter");
  EXPECT_EQ(read_file(dir_ / "x.bin"), "shorter");
}

TEST_F(FilesTest, ErrorsNameThePath) {
  try {
    read_file(dir_ / "missing.json");
    FAIL() << "no error";
  } catch (const FileError& e) {
    EXPECT_EQ(e.path(), dir_ / "missing.json");
    EXPECT_NE(std::string(e.what()).find("cannot open for reading"), std::string::npos) << e.what();
  }
  EXPECT_THROW(read_file(dir_), FileError);
  EXPECT_THROW(write_file_atomic(dir_ / "no" / "such" / "dir.json", "x"), FileError);
}

}  // namespace
}  // namespace magalign
