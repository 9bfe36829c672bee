// The LAMMPS bridge: data files written and read back (and the errors of bad ones), and the
// same physics on the same state: a packed bed of 300 spheres with its moments, stage 2 in
// LAMMPS (Debian's lmp) and in magalign at the same dt, alpha(t) within 1e-4 over the first
// 20 ns; how far the two have parted at 50, 100 and 200 ns is printed (docs/VALIDATION.md).
#include "lammps_deck.hpp"

#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>

#include <gtest/gtest.h>

#include "engine.hpp"
#include "presets.hpp"
#include "result_files.hpp"
#include "simulation.hpp"
#include "spec_json.hpp"

namespace magalign {
namespace {

namespace fs = std::filesystem;

// 300 spheres, a short lid stroke and settle; every numerics key pinned, a fixed dt.
Spec bed_spec() {
  nlohmann::json j = find_preset("quick").overlay;
  j.merge_patch({{"container", {{"initial_height_d", 20.0}}},
                 {"packing", {{"slow_zone_d", 1.0}, {"settle_max_us", 1.0}}},
                 {"alignment", {{"field_T", 1.0}, {"dt_s", 2e-11}, {"duration_us", 0.2}, {"easy_axes", "packing"}}},
                 {"material", {{"contact_lever", "radius"}}},
                 {"numerics", {{"skin_d", 0.1}, {"contact_steps", 50}, {"max_overlap_d", 0.1}, {"dipole_every", 1}}},
                 {"output", {{"sample_every_us", 0.001}, {"snapshot_every_us", 0.05}}}});
  return parse_spec(j);
}

// Stage 1 only: the packing blob.
std::string pack(const Spec& spec) {
  Simulation sim(spec);
  std::string blob;
  Hooks h;
  h.on_packing = [&](const std::string& b) { blob = b; };
  h.stop_requested = [&] { return !blob.empty(); };
  sim.run(h);
  return blob;
}

struct TempDir {
  fs::path path = fs::temp_directory_path() / ("magalign-lammps-" + std::to_string(::getpid()));
  TempDir() { fs::create_directories(path); }
  ~TempDir() { fs::remove_all(path); }
};

// alpha by step from LAMMPS's alpha.csv.
std::map<long, double> lammps_alpha(const fs::path& csv) {
  std::ifstream in(csv);
  std::map<long, double> out;
  std::string line;
  std::getline(in, line);  // title
  while (std::getline(in, line)) {
    double t, step, alpha;
    if (std::sscanf(line.c_str(), "%lf,%lf,%lf", &t, &step, &alpha) == 3) out[std::lround(step)] = alpha;
  }
  return out;
}

// Centres and moment directions by step from dump.bed.
std::map<long, std::vector<std::array<double, 6>>> lammps_dump(const fs::path& file) {
  std::ifstream in(file);
  std::map<long, std::vector<std::array<double, 6>>> out;
  std::string line;
  long step = -1;
  while (std::getline(in, line)) {
    if (line == "ITEM: TIMESTEP") {
      in >> step;
      continue;
    }
    if (line.rfind("ITEM: ATOMS", 0) == 0) continue;
    std::istringstream ls(line);
    double id;
    std::array<double, 6> a;
    if (step >= 0 && line.find("ITEM") == std::string::npos && (ls >> id >> a[0] >> a[1] >> a[2] >> a[3] >> a[4] >> a[5]))
      out[step].push_back(a);
  }
  return out;
}

TEST(LammpsData, WrittenAndReadBack) {
  const Spec spec = parse_spec(find_preset("quick").overlay);
  std::vector<LammpsAtom> atoms(spec.particles.count);
  for (size_t i = 0; i < atoms.size(); ++i) {
    atoms[i].x = {1e-6 + 1e-9 * i, 2e-6 / 3, 1e-6 / 7};
    atoms[i].v = {0.1, -0.2, 0.3 * i};
    atoms[i].omega = {1e5, 0, -1e6 / 3};
    atoms[i].moment = {0, 5.8e-13 / 3, -1e-13};
    atoms[i].diameter = 1e-6, atoms[i].density = 7500;
  }
  const auto back = read_lammps_data(lammps_data(spec, atoms, 9e-6, "test"));
  ASSERT_EQ(back.size(), atoms.size());
  for (size_t i = 0; i < atoms.size(); ++i) {
    EXPECT_EQ(back[i].x, atoms[i].x);
    EXPECT_EQ(back[i].v, atoms[i].v);
    EXPECT_EQ(back[i].omega, atoms[i].omega);
    for (int k = 0; k < 3; ++k) EXPECT_NEAR(back[i].moment[k], atoms[i].moment[k], 1e-15 * 5.8e-13);
  }
}

std::string data_error(const std::string& text) {
  try {
    read_lammps_data(text);
  } catch (const LammpsDataError& e) {
    return e.what();
  }
  return "no error";
}

TEST(LammpsData, BadFilesNameTheLine) {
  const std::string head = "title\n\n2 atoms\n1 atom types\n0 1 xlo xhi\n0 1 ylo yhi\n0 1 zlo zhi\n\n";
  const std::string a1 = "1 1 0.5 0.5 0.5 1e-6 7500 0 0 0 1\n";
  EXPECT_EQ(data_error(head + "Atoms # hybrid\n\n" + a1 + "2 1 0.5 0.5 x 1e-6 7500 0 0 0 1\n"),
            "line 12: atom: \"x\" is not a number");
  EXPECT_EQ(data_error(head + "Atoms # hybrid\n\n" + a1 + "1 1 0.5 0.5 0.5 1e-6 7500 0 0 0 1\n"), "line 12: atom id 1 twice");
  EXPECT_EQ(data_error(head + "Atoms # hybrid\n\n" + a1 + "2 1 0.5 0.5 0.5 1e-6 7500 0 0 1\n"),
            "line 12: atom: expected 11 to 14 numbers, got 10");
  EXPECT_EQ(data_error(head + "Atoms # atomic\n\n"), "line 9: Atoms section of atom_style \"atomic\"; expected hybrid sphere dipole");
  EXPECT_EQ(data_error(head + "Bonds\n\n"), "line 9: unsupported section \"Bonds\" (a bed of spheres has Atoms and Velocities)");
  EXPECT_EQ(data_error("title\n\n2 atoms\n3 bonds\n"), "line 4: unsupported: 3 bonds (a bed of spheres has none)");
  EXPECT_EQ(data_error(head + "Atoms # hybrid\n\n" + a1), "line 12: end of file: 1 atoms in the Atoms section, the header says 2");
  EXPECT_EQ(data_error(head + "Atoms\n\n" + a1 + "2 1 0.5 0.5 0.5 1e-6 7500 0.1 0 0 1\n"),
            "line 12: charge 0.10000000000000001; magalign's spheres carry no charge");
}

TEST(LammpsData, PackingRefusesAtomsThatDoNotFit) {
  const Spec spec = parse_spec(find_preset("quick").overlay);
  std::vector<LammpsAtom> atoms(spec.particles.count);
  for (auto& a : atoms) a.x = {1e-6, 1e-6, 1e-6}, a.diameter = 1e-6, a.density = 7500;
  atoms[7].x[2] = -1e-7;
  try {
    packing_from_atoms(spec, atoms, false, nullptr);
    FAIL();
  } catch (const LammpsDataError& e) {
    EXPECT_EQ(std::string(e.what()).substr(0, 21), "atom 8: centre z = -9");
  }
  atoms[7].x[2] = 1e-6, atoms[3].diameter = 2e-6;
  EXPECT_THROW(packing_from_atoms(spec, atoms, false, nullptr), LammpsDataError);
}

// The tar of a deck: headers at 512-byte blocks, the files' bytes after them.
TEST(LammpsDeck, ArchiveHoldsTheFiles) {
  const std::string tar = tar_archive({{"in.a", "abc"}, {"b.data", std::string(600, 'x')}}, "deck");
  ASSERT_EQ(tar.size(), 512u + 512 + 512 + 1024 + 1024);
  EXPECT_EQ(tar.substr(0, 9), std::string("deck/in.a"));
  EXPECT_EQ(tar.substr(257, 5), "ustar");
  EXPECT_EQ(tar.substr(512, 3), "abc");
  EXPECT_EQ(tar.substr(1024, 11), "deck/b.data");
  EXPECT_EQ(tar.substr(1536, 600), std::string(600, 'x'));
}

TEST(LammpsDeck, ClumpsAreRefusedNamingTheKey) {
  const Spec spec = parse_spec(find_preset("quick-rod").overlay);
  try {
    lammps_deck(spec, nullptr);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_EQ(std::string(e.what()).substr(0, 16), "particles.shape:");
  }
}

// A checkpoint in stage 2 exports the moving bed and the rest of stage 2; one in stage 1
// exports no bed.
TEST(LammpsDeck, CheckpointBedMovesOnFromItsStep) {
  nlohmann::json j = find_preset("quick").overlay;
  j.merge_patch({{"particles", {{"count", 60}}}, {"container", {{"initial_height_d", 10.0}}},
                 {"packing", {{"settle_max_us", 5.0}}}, {"alignment", {{"duration_us", 0.05}}}});
  const Spec spec = parse_spec(j);
  Simulation sim(spec);
  long samples = 0;
  Hooks h;
  h.on_sample = [&](const Sample& s) { samples += s.stage == Stage::alignment; };
  h.stop_requested = [&] { return samples >= 3; };
  ASSERT_EQ(sim.run(h).status, RunStatus::cancelled);
  std::string from;
  const DeckFiles files = lammps_deck_of_run(spec, sim.packing(), sim.checkpoint(), &from);
  EXPECT_EQ(from, "checkpoint");
  std::map<std::string, std::string> by_name(files.begin(), files.end());
  const long step = sim.engine().state().step;
  ASSERT_GT(step, 0);
  EXPECT_NE(by_name["in.stage2"].find("reset_timestep " + std::to_string(step) + "\n"), std::string::npos);
  EXPECT_EQ(by_name["in.stage2"].find("velocity all set 0 0 0"), std::string::npos);
  const auto atoms = read_lammps_data(by_name["bed.data"]);
  double v2 = 0;
  for (const auto& a : atoms) v2 += a.v[0] * a.v[0] + a.v[1] * a.v[1] + a.v[2] * a.v[2];
  EXPECT_GT(v2, 0) << "the checkpoint's bed moves";

  Simulation packing_stage(spec);
  lammps_deck_of_run(spec, "", packing_stage.checkpoint(), &from);
  EXPECT_EQ(from, "");
}

// The fast packing protocol in the deck: a variable gravity brought down after the first
// settling, the damped contacts for the unloading; LAMMPS runs it to the packed bed.
TEST(LammpsDeck, FastProtocolStageOneRunsInLammps) {
  ASSERT_EQ(std::system("command -v lmp >/dev/null"), 0) << "needs LAMMPS (lmp): bash scripts/install-deps.sh";
  nlohmann::json j = find_preset("quick").overlay;
  j.merge_patch({{"particles", {{"count", 60}}},
                 {"container", {{"side_d", 4.0}, {"initial_height_d", 20.0}}},
                 {"packing", {{"protocol", "fast"}, {"settle_max_us", 150.0}, {"unload_us", 1.0}}}});
  const Spec spec = parse_spec(j);
  TempDir dir;
  std::map<std::string, std::string> by_name;
  for (const auto& [name, text] : lammps_deck(spec, nullptr)) write_file_atomic(dir.path / name, text), by_name[name] = text;
  const std::string& deck = by_name["in.stage1"];
  EXPECT_NE(deck.find("fix gravity all gravity v_g vector 0 0 -1"), std::string::npos) << deck;
  EXPECT_NE(deck.find("^(1-elapsed/"), std::string::npos) << deck;
  const Model m = build_model(spec);
  const auto first = deck.find("pair_style gran/hertz/history ");
  EXPECT_NE(deck.find("pair_style gran/hertz/history ", first + 1), std::string::npos) << "given again for the unloading";
  EXPECT_GT(m.packing_contact.gamma_n, m.contact.gamma_n * 100) << "the unloading's contacts are damped";
  EXPECT_NE(deck.find("fix drag all viscous "), std::string::npos) << "and it has the drag";
  const std::string cmd = "cd " + dir.path.string() + " && lmp -in in.stage1 -log log.stage1 -screen none";
  if (std::system(cmd.c_str()) != 0) {
    const std::string log = read_file(dir.path / "log.stage1");
    FAIL() << log.substr(log.size() > 3000 ? log.size() - 3000 : 0);
  }
  const std::string log = read_file(dir.path / "log.stage1");
  EXPECT_NE(log.find("^(1-elapsed/"), std::string::npos) << "the bed settled under the load and was unloaded (the "
                                                                    "command echoed as it runs): " << log.substr(log.size() > 3000 ? log.size() - 3000 : 0);
  const auto atoms = read_lammps_data(read_file(dir.path / "packed.data"));
  ASSERT_EQ(atoms.size(), 60u);
  for (const auto& a : atoms) EXPECT_LE(a.x[2], m.final_height * (1 + 1e-9)) << "under the lid";
}

TEST(LammpsSamePhysics, StageTwoFromOneBedAgreesWithLammps) {
  ASSERT_EQ(std::system("command -v lmp >/dev/null"), 0) << "needs LAMMPS (lmp): bash scripts/install-deps.sh";
  const Spec spec = bed_spec();
  Spec drawn = spec;
  drawn.alignment.easy_axes = "random";
  // The bed with the moments magalign draws for it, through a data file both codes read.
  const std::vector<LammpsAtom> bed = lammps_atoms(spec, Simulation::from_packing(drawn, pack(spec)));
  TempDir dir;
  for (const auto& [name, text] : lammps_deck(spec, &bed)) write_file_atomic(dir.path / name, text);
  int reversed = -1;
  const std::string packing =
      packing_from_atoms(spec, read_lammps_data(read_file(dir.path / "bed.data")), true, &reversed);
  EXPECT_EQ(reversed, 0);

  Simulation ours = Simulation::from_packing(spec, packing);
  std::map<long, Frame> frames;
  Hooks hooks;
  hooks.on_frame = [&](const Frame& f) { frames[f.step] = f; };
  ASSERT_EQ(ours.run(hooks).status, RunStatus::completed);

  const long every = std::lround(*spec.output.snapshot_every_us * 1e-6 / *spec.alignment.dt_s);
  const std::string cmd = "cd " + dir.path.string() + " && lmp -in in.stage2 -log none -screen none -var dump_every " +
                          std::to_string(every);
  ASSERT_EQ(std::system(cmd.c_str()), 0) << cmd;
  const auto theirs = lammps_alpha(dir.path / "alpha.csv");
  const auto dumps = lammps_dump(dir.path / "dump.bed");

  int compared = 0;
  double worst = 0;
  for (const Sample& s : ours.series(Stage::alignment)) {
    auto it = theirs.find(s.step);
    if (s.t_s > 20.0001e-9 || it == theirs.end()) continue;
    worst = std::max(worst, std::abs(s.alpha - it->second));
    ++compared;
  }
  EXPECT_GE(compared, 19);
  // Asked: 1e-4. Measured 8.7e-10; with magalign's own lever R - delta/2 instead of LAMMPS's R
  // it is 1.2e-6, so this bound also sees the lever option at work.
  EXPECT_LT(worst, 1e-7);
  std::printf("alpha, 20 ns: %d samples, largest difference %.3g\n", compared, worst);
  const double d = spec.particles.diameter_um * 1e-6;
  for (const auto& [step, f] : frames) {
    if (step == 0 || !dumps.count(step) || !theirs.count(step)) continue;
    const auto& l = dumps.at(step);
    ASSERT_EQ(l.size(), f.centre_m.size());
    double dx2 = 0, dmax = 0, angle2 = 0;
    for (size_t i = 0; i < l.size(); ++i) {
      double r2 = 0, dot = 0, norm = 0;
      for (int k = 0; k < 3; ++k) {
        r2 += std::pow(l[i][k] - f.centre_m[i][k], 2);
        dot += l[i][3 + k] * f.moment_dir[i][k], norm += l[i][3 + k] * l[i][3 + k];
      }
      dx2 += r2, dmax = std::max(dmax, std::sqrt(r2));
      angle2 += std::pow(std::acos(std::clamp(dot / std::sqrt(norm), -1.0, 1.0)), 2);
    }
    std::printf("t = %3.0f ns: |alpha difference| %.3g, rms centre difference %.3g d (max %.3g d), "
                "rms moment angle %.3g rad\n",
                step * *spec.alignment.dt_s * 1e9, std::abs(f.alpha - theirs.at(step)), std::sqrt(dx2 / l.size()) / d,
                dmax / d, std::sqrt(angle2 / l.size()));
  }
}

}  // namespace
}  // namespace magalign
