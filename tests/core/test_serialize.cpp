// Stored formats: checkpoints and packings written by an earlier build still load and carry
// on to the result they would have reached then, bit for bit.
//
// tests/core/fixtures/format4_*.bin were written by format 4 (commit 29f2bfe) from
// fixture_spec() below: a checkpoint in the middle of stage 1, one in the middle of stage 2,
// the packing of that run, and a checkpoint in the middle of stage 2 of a bed of rods. They
// stand for files users keep: never regenerate them. format4_expected.txt holds what each
// continues to (the final bodies, every sample, the summary's figures). A deliberate change
// of the physics changes those results: explain it, then rewrite only the expectations with
//   MAGALIGN_WRITE_FIXTURE=1 build/tests/core/test_core --gtest_filter='StoredFormat*'
// (which writes a blob only where it is missing).
#include <gtest/gtest.h>

#include <bit>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "engine.hpp"
#include "simulation.hpp"

namespace magalign {
namespace {

const std::string kDir = MAGALIGN_CORE_FIXTURES;

// 30 spheres (or 10 rods of 3) in a narrow column: files of 10 to 30 kB.
Spec fixture_spec(bool rods) {
  Spec s;
  s.name = "format-fixture";
  s.seed = 7;
  s.particles.count = rods ? 10 : 30;
  if (rods) s.particles.shape = "rod";
  s.container.side_d = rods ? 4 : 3.5;
  s.container.initial_height_d = rods ? 18 : 12;
  // A column of rods this narrow jams under the default 3.4 g/cm3 and the lid crushes it.
  if (rods) s.packing.filling_density_g_cm3 = 2.0;
  s.packing.settle_max_us = 1;
  s.alignment.field_T = 1.0;
  s.alignment.duration_us = 0.05;
  s.output.sample_every_us = 0.005;
  s.output.packing_sample_every_us = 1.0;
  return s;
}

std::string read_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream os;
  os << in.rdbuf();
  return os.str();
}

// FNV-1a over the bits of the values handed to it.
struct Hash {
  std::uint64_t h = 0xcbf29ce484222325ULL;
  void add(double x) { add_bits(std::bit_cast<std::uint64_t>(x)); }
  void add(long x) { add_bits(static_cast<std::uint64_t>(x)); }
  void add(const Vec3& v) { add(v.x()), add(v.y()), add(v.z()); }
  void add_bits(std::uint64_t b) {
    for (int k = 0; k < 8; ++k) h = (h ^ ((b >> (8 * k)) & 0xff)) * 0x100000001b3ULL;
  }
};

// What a continued run reached, as `key value` lines (doubles in hex, exactly).
std::map<std::string, std::string> outcome(Simulation& sim) {
  std::map<std::string, std::string> o;
  const RunResult r = sim.run();
  o["status"] = status_name(r.status);
  auto hex = [](double x) {
    char buf[40];
    std::snprintf(buf, sizeof buf, "%a", x);
    return std::string(buf);
  };
  auto hash_text = [](const Hash& h) {
    char buf[24];
    std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(h.h));
    return std::string(buf);
  };
  const State& s = sim.engine().state();
  Hash bodies;
  for (size_t b = 0; b < s.x.size(); ++b) {
    bodies.add(s.x[b]), bodies.add(s.v[b]), bodies.add(s.w[b]);
    bodies.add(Vec3(s.q[b].x(), s.q[b].y(), s.q[b].z())), bodies.add(s.q[b].w());
    if (!s.lb.empty()) bodies.add(s.lb[b]);
  }
  o["bodies_hash"] = hash_text(bodies);
  for (Stage st : {Stage::packing, Stage::alignment}) {
    const std::vector<Sample>& series = sim.series(st);
    Hash h;
    for (const Sample& x : series) {
      h.add(x.step);
      for (double v : {x.t_s, x.alpha, x.p2, x.ke_trans_J, x.ke_rot_J, x.e_zeeman_J, x.e_dipolar_J,
                       x.e_elastic_J, x.e_gravity_J, x.coordination, x.max_overlap_d, x.sliding_fraction,
                       x.bed_height_d, x.packing_fraction, x.lid_height_d, x.rms_speed_m_s})
        h.add(v);
    }
    const std::string name = st == Stage::packing ? "packing" : "alignment";
    o[name + "_samples"] = std::to_string(series.size());
    o[name + "_series_hash"] = hash_text(h);
  }
  const auto& a = sim.series(Stage::alignment);
  for (size_t k = 0; k < a.size(); ++k) o["alpha_" + std::to_string(100 + k).substr(1)] = hex(a[k].alpha);
  const Summary& m = sim.summary();
  o["steps_packing"] = std::to_string(m.steps_packing);
  o["steps_alignment"] = std::to_string(m.steps_alignment);
  o["alpha_final"] = hex(m.alpha_final);
  o["bed_height_d"] = hex(m.bed_height_d);
  o["coordination_final"] = hex(m.coordination_final);
  Hash sh;
  for (double v : {m.dt_packing_s, m.dt_packing_min_s, m.lid_height_d, m.bed_height_d, m.packing_fraction_lid,
                   m.packing_fraction_bed, m.coordination_packed, m.packing_time_s, m.rms_speed_packed_m_s,
                   m.dt_alignment_s, m.alignment_time_s, m.alpha_initial, m.alpha_final, m.alpha_max, m.p2_final,
                   m.t90_s, m.coordination_final, m.sliding_fraction_final, m.normal_damping_ratio,
                   m.contact_time_alignment_s})
    sh.add(v);
  for (double v : m.cos_histogram) sh.add(v);
  sh.add(static_cast<long>(m.settled)), sh.add(static_cast<long>(m.plateaued));
  sh.add(m.time_packing.steps), sh.add(m.time_alignment.steps);
  o["summary_hash"] = hash_text(sh);
  return o;
}

std::map<std::string, std::map<std::string, std::string>> read_expected() {
  std::map<std::string, std::map<std::string, std::string>> e;
  std::ifstream in(kDir + "/format4_expected.txt");
  std::string line;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    std::istringstream ls(line);
    std::string group, key, value;
    ls >> group >> key >> value;
    e[group][key] = value;
  }
  return e;
}

// Runs `spec` and returns a checkpoint taken at the first poll at or past `step` of `stage`.
std::string checkpoint_at(const Spec& spec, Stage stage, long step) {
  Simulation sim(spec);
  Hooks h;
  h.stop_requested = [&] { return sim.stage() == stage && sim.engine().state().step >= step; };
  EXPECT_EQ(sim.run(h).status, RunStatus::cancelled);
  return sim.checkpoint();
}

struct Case {
  const char* name;
  bool rods;
  bool packing;  // the blob is a packing (else a checkpoint)
};
const Case kCases[] = {{"checkpoint_packing", false, false},
                       {"checkpoint_alignment", false, false},
                       {"packing", false, true},
                       {"rods_checkpoint_alignment", true, false}};

// Writes the blobs that are missing (never one that exists) and the expectations.
void write_fixtures() {
  for (const Case& c : kCases) {
    const std::string path = kDir + "/format4_" + c.name + ".bin";
    if (!read_file(path).empty()) continue;
    const Spec spec = fixture_spec(c.rods);
    std::string blob;
    if (std::string(c.name) == "checkpoint_packing") {
      blob = checkpoint_at(spec, Stage::packing, 1500);
    } else if (c.packing) {
      Simulation sim(spec);
      EXPECT_EQ(sim.run().status, RunStatus::completed);
      blob = sim.packing();
    } else {
      blob = checkpoint_at(spec, Stage::alignment, 700);
    }
    std::ofstream(path, std::ios::binary) << blob;
  }
  std::ofstream out(kDir + "/format4_expected.txt");
  out << "# What each format4_*.bin continues to; see tests/core/test_serialize.cpp.\n";
  for (const Case& c : kCases) {
    const Spec spec = fixture_spec(c.rods);
    const std::string blob = read_file(kDir + "/format4_" + c.name + ".bin");
    Simulation sim = c.packing ? Simulation::from_packing(spec, blob) : Simulation::resume(spec, blob);
    for (const auto& [k, v] : outcome(sim)) out << c.name << " " << k << " " << v << "\n";
  }
}

TEST(StoredFormat, Format4FilesContinueToTheirResults) {
  if (std::getenv("MAGALIGN_WRITE_FIXTURE")) {
    write_fixtures();
    GTEST_SKIP() << "wrote the fixtures in " << kDir;
  }
  const auto expected = read_expected();
  ASSERT_EQ(expected.size(), std::size(kCases)) << "no or incomplete " << kDir << "/format4_expected.txt";
  for (const Case& c : kCases) {
    SCOPED_TRACE(c.name);
    const Spec spec = fixture_spec(c.rods);
    const std::string blob = read_file(kDir + "/format4_" + c.name + ".bin");
    ASSERT_FALSE(blob.empty()) << "missing fixture format4_" << c.name << ".bin";
    Simulation sim = c.packing ? Simulation::from_packing(spec, blob) : Simulation::resume(spec, blob);
    const auto got = outcome(sim);
    const auto& want = expected.at(c.name);
    ASSERT_EQ(got.size(), want.size());
    for (const auto& [k, v] : want) {
      ASSERT_TRUE(got.count(k)) << k;
      EXPECT_EQ(got.at(k), v) << k;
    }
  }
}

// The stage of each checkpoint is the one it claims (so the cases cover both stages).
TEST(StoredFormat, Format4CheckpointsAreMidStage) {
  for (const Case& c : kCases) {
    if (c.packing) continue;
    const std::string blob = read_file(kDir + "/format4_" + c.name + ".bin");
    ASSERT_FALSE(blob.empty()) << c.name;
    const Simulation sim = Simulation::resume(fixture_spec(c.rods), blob);
    const Stage want = std::string(c.name) == "checkpoint_packing" ? Stage::packing : Stage::alignment;
    EXPECT_EQ(sim.stage(), want) << c.name;
    EXPECT_GT(sim.engine().state().step, 0) << c.name;
    // Format 4 kept one time for both pair loops: it is read as the contacts'.
    const StageTimes& t = want == Stage::packing ? sim.summary().time_packing : sim.summary().time_alignment;
    EXPECT_GT(t.contacts_s, 0) << c.name;
    EXPECT_EQ(t.dipoles_s, 0) << c.name;
    EXPECT_GT(t.steps, 0) << c.name;
  }
  const Frame f = Simulation::packing_frame(read_file(kDir + "/format4_packing.bin"));
  EXPECT_EQ(f.centre_m.size(), 30u);
}

}  // namespace
}  // namespace magalign
