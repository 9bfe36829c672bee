#include "lammps_deck.hpp"

#include <algorithm>
#include <cmath>
#include <iomanip>
#include <cstdio>
#include <cstring>
#include <map>
#include <numbers>
#include <optional>
#include <sstream>

#include "engine.hpp"
#include "model.hpp"
#include "simulation.hpp"
#include "spec_json.hpp"
#include "step_count.hpp"

namespace magalign {
namespace {

constexpr double kQqr2eSi = 8.9876e9;  // LAMMPS force->qqr2e in units si

// atom_style hybrid wants a per-type mass too; the per-atom masses (from the densities) are
// the ones used.
constexpr const char* kTypeMass = "mass * 1.0\n";

std::string num(double v) {
  std::ostringstream os;
  os << std::setprecision(17) << v;
  return os.str();
}

// The box of a data file: the container with a margin of one diameter, so that no atom is
// lost at a fixed boundary; the walls are fixes at the container's faces.
std::string box_lines(const Model& m, double height) {
  const double pad = m.diameter;
  return num(-pad) + " " + num(m.side + pad) + " xlo xhi\n" + num(-pad) + " " + num(m.side + pad) + " ylo yhi\n" +
         num(-pad) + " " + num(height + pad) + " zlo zhi\n";
}

std::string head(const Model& m, const Spec& spec, const std::string& what) {
  std::ostringstream os;
  os << "# magalign spec \"" << spec.name << "\" (seed " << spec.seed << "): " << what << "\n"
     << "# A deck of the same model for LAMMPS 20220106 (GRANULAR, DIPOLE), units si; the key-by-key\n"
     << "# mapping and what cannot match exactly: docs/lammps.md.\n"
     << "units si\natom_style hybrid sphere dipole\natom_modify map array\nboundary f f f\n"
     << "comm_modify vel yes\n"
     << "variable side equal " << num(m.side) << "\n";
  return os.str();
}

// Hertz with tangential history and the Coulomb cap, SPEC §4; dampflag 1 keeps the
// tangential dashpot. gran/hertz/history and fix wall/gran take k_n, k_t as in the spec.
std::string hertz_args(const HertzContact::Params& c) {
  return num(c.kn) + " " + num(c.kt) + " " + num(c.gamma_n) + " " + num(c.gamma_t) + " " + num(c.mu) + " 1";
}

std::string contact_notes(const Spec& spec) {
  std::string s =
      "# Contacts: gran/hertz/history puts the contact point at R from each centre for the\n"
      "# relative velocity and the torques; magalign's material.contact_lever is \"" +
      spec.material.contact_lever +
      "\"\n"
      "# (\"radius\" is LAMMPS's choice, \"overlap_middle\" is R - delta/2). LAMMPS adds v_t dt to the\n"
      "# spring and then drops its normal part; magalign first turns the spring into the new\n"
      "# tangent plane keeping its length: the same to first order in the rotation per step.\n";
  return s;
}

std::string side_walls(const HertzContact::Params& wall) {
  const std::string w = hertz_args(wall);
  return "fix wall_x all wall/gran hertz/history " + w + " xplane 0 ${side}\n" +
         "fix wall_y all wall/gran hertz/history " + w + " yplane 0 ${side}\n";
}

std::string neighbours(const Model& m) {
  return "neighbor " + num(m.skin) + " bin\nneigh_modify delay 0 every 1 check yes\n";
}

Model model_for_deck(const Spec& spec) {
  const auto refusals = lammps_deck_refusals(spec);
  if (!refusals.empty()) {
    std::string key = refusals.front().first.substr(1);
    std::replace(key.begin(), key.end(), '/', '.');
    throw std::invalid_argument(key + ": " + refusals.front().second);
  }
  return build_model(spec);
}

std::string stage1_deck(const Spec& spec, const Model& m) {
  std::ostringstream os;
  const double h = m.final_height, h0 = m.initial_height;
  // The lid: fast down to slow_zone above h, then slow, then at h (docs/model.md).
  const double z_slow = std::max(h, std::min(h0, h + m.slow_zone));
  const double t_fast = (h0 - z_slow) / m.lid_speed;
  const double t_lid = t_fast + (z_slow - h) / m.lid_slow_speed;
  // Fixed dt: magalign's auto rule for an impact at twice the fast lid's speed, capped by
  // the resting-contact step; magalign also shortens it when the gas is faster.
  const double dt = m.dt_packing_fixed
                        ? m.dt_packing
                        : std::min(m.dt_packing, m.shortest_contact_time(2 * m.lid_speed) / m.packing_impact_steps);
  os << head(m, spec, "stage 1, the packing under the moving lid")
     << "# Reads start.data (magalign's sparse placement from the seed), writes packed.data.\n"
     << "read_data start.data\n" << kTypeMass
     << contact_notes(spec);
  const bool unloads = m.packing_gravity_scale != 1 || m.unload_time > 0;
  const long settle_steps = static_cast<long>(std::clamp(std::ceil(m.settle_max_time / dt), 0.0, kMaxStageSteps));
  if (spec.packing.protocol == "fast")
    os << "# packing.protocol \"fast\": gravity is packing.gravity_scale = " << num(m.packing_gravity_scale)
       << " g until the bed settles, then comes\n# down to g over packing.unload_us with the contacts damped to "
          "packing.damping_ratio = "
       << num(spec.packing.damping_ratio) << "\n# and a Stokes drag of packing.unload_viscosity_Pa_s = "
       << num(m.unload_viscosity) << " Pa s.\n";
  os << "pair_style gran/hertz/history " << hertz_args(m.contact) << "\npair_coeff * *\n"
     << neighbours(m) << side_walls(m.wall_contact)
     << "fix wall_floor all wall/gran hertz/history " << hertz_args(m.wall_contact) << " zplane 0 NULL\n"
     << "# The lid: a plane region moved by a variable of time, so fix wall/gran/region sees its speed.\n"
     << "variable zgo equal (time<" << num(t_fast) << ")*(" << num(h0) << "-" << num(m.lid_speed) << "*time)+(time>="
     << num(t_fast) << ")*(" << num(z_slow) << "-" << num(m.lid_slow_speed) << "*(time-" << num(t_fast) << "))\n"
     << "variable zlid equal (v_zgo>" << num(h) << ")*v_zgo+(v_zgo<=" << num(h) << ")*" << num(h) << "\n"
     << "variable dz equal v_zlid-" << num(h0) << "\n"
     << "region lid plane 0 0 " << num(h0) << " 0 0 -1 side in move NULL NULL v_dz units box\n"
     << "fix wall_lid all wall/gran/region hertz/history " << hertz_args(m.wall_contact) << " region lid\n"
     << "variable g equal " << num(-m.gravity.z() * m.packing_gravity_scale) << "\n"
     << "fix gravity all gravity v_g vector 0 0 -1\n"
     << "fix integrate all nve/sphere\n"
     << "# magalign's packing.dt_s \"auto\" adapts dt every 64 steps; here it is fixed.\n"
     << "timestep " << num(dt) << "\n"
     << "compute ke all ke\nvariable rms equal sqrt(2*c_ke/mass(all))\n"
     << "compute contact all contact/atom\ncompute ncontact all reduce ave c_contact\n"
     << "variable top equal bound(all,zmax)+" << num(m.diameter / 2) << "\n"
     << "fix series all print " << clamped_steps(steps_in(m.packing_sample_every, dt))
     << " \"$(step*dt:%.12e),$(step),$(v_zlid/" << num(m.diameter) << ":%.12e),$(v_top/" << num(m.diameter)
     << ":%.12e),$(v_rms:%.9e),$(c_ncontact:%.9e)\" file packing.csv screen no title "
        "\"t_s,step,lid_height_d,bed_height_d,rms_speed_m_s,coordination\"\n"
     << "thermo_style custom step time v_zlid v_rms\nthermo " << clamped_steps(steps_in(m.packing_sample_every, dt))
     << "\n"
     << "run " << static_cast<long>(std::clamp(std::ceil(t_lid / dt), 0.0, kMaxStageSteps)) << "\n"
     << "# Settled: rms body speed below packing.settle_rms_speed_m_s (checked every 64 steps), or\n"
     << "# packing.settle_max_us with the lid at h.\n"
     << "fix settle all halt 64 v_rms < " << num(m.settle_rms_speed * std::sqrt(m.packing_gravity_scale))
     << " error continue\n"
     << "run " << settle_steps << "\n";
  if (unloads) {
    const double g = -m.gravity.z(), lambda = m.packing_gravity_scale;
    const long unload_steps = static_cast<long>(std::clamp(std::ceil(m.unload_time / dt), 1.0, kMaxStageSteps));
    const double gamma = 6 * std::numbers::pi * m.unload_viscosity * m.diameter / 2;
    os << "# Unloading: gravity from " << num(lambda) << " g down to g, geometrically over packing.unload_us, with\n"
       << "# the damped contacts and a Stokes drag 6 pi eta R (fix viscous: on the velocity only, magalign's\n"
       << "# also on the spin); then settled again under g with the damped contacts alone (magalign bounds\n"
       << "# both settlings together by packing.settle_max_us). The walls are fixed anew with the damped\n"
       << "# contacts, which drops their tangential springs (magalign keeps them).\n"
       << "# Only a bed that settled under the load is unloaded (as magalign does); else stage 1 ends here.\n"
       << "variable settled equal v_rms<" << num(m.settle_rms_speed * std::sqrt(lambda)) << "\n"
       << "if \"${settled} == 0\" then \"jump SELF packed\"\n"
       << "unfix settle\nvariable g delete\n"
       << "pair_style gran/hertz/history " << hertz_args(m.packing_contact) << "\npair_coeff * *\n"
       << "unfix wall_x\nunfix wall_y\nunfix wall_floor\nunfix wall_lid\n" << side_walls(m.packing_wall_contact)
       << "fix wall_floor all wall/gran hertz/history " << hertz_args(m.packing_wall_contact) << " zplane 0 NULL\n"
       << "fix wall_lid all wall/gran/region hertz/history " << hertz_args(m.packing_wall_contact) << " region lid\n"
       << "variable g equal " << num(g) << "*" << num(lambda) << "^(1-elapsed/" << unload_steps << ")\n"
       << (gamma > 0 ? "fix drag all viscous " + num(gamma) + "\n" : "") << "run " << unload_steps << "\n"
       << (gamma > 0 ? "unfix drag\n" : "") << "variable g delete\nvariable g equal " << num(g) << "\n"
       << "fix settle all halt 64 v_rms < " << num(m.settle_rms_speed) << " error continue\n"
       << "run " << settle_steps << "\n";
  }
  if (unloads) os << "label packed\n";
  os << "write_data packed.data\n";
  return os.str();
}

// from_step > 0: the bed is a checkpoint's, moving, at that stage 2 step.
std::string stage2_deck(const Spec& spec, const Model& m, bool from_bed, long from_step) {
  std::ostringstream os;
  const double c = lammps_dipole_scale();
  const Vec3 e = m.field * c;
  const Vec3 bhat = m.field.norm() > 0 ? Vec3(m.field.normalized()) : Vec3(0, 0, 1);
  const double dt = m.dt_alignment;
  const long steps = std::max(1L, clamped_steps(steps_in(m.duration, dt)) - from_step);
  const long sample = clamped_steps(steps_in(m.sample_every, dt));
  // "none": every pair, as a cutoff longer than the container's diagonal.
  const double rc = m.dipole_cutoff ? *m.dipole_cutoff
                                    : 1.01 * std::sqrt(2 * m.side * m.side + m.final_height * m.final_height);
  os << head(m, spec, "stage 2, the alignment")
     << (from_bed ? "# Starts from bed.data with the moments it holds (p = m/c).\nread_data bed.data\n"
                  : "# Starts from packed.data (in.stage1) without its contact springs (a data file does not\n"
                    "# hold them; magalign keeps them).\nread_data packed.data\n")
     << "variable bx equal " << num(bhat.x()) << "\nvariable by equal " << num(bhat.y()) << "\nvariable bz equal "
     << num(bhat.z()) << "\n";
  os << kTypeMass
     << (from_step > 0 ? "# The checkpoint's bed as it moves, at stage 2 step " + std::to_string(from_step) +
                             ": the rest of stage 2 (t_s = step dt).\nreset_timestep " +
                             std::to_string(from_step) + "\n"
                       : std::string("# Stage 2 from rest (SPEC §5).\nvelocity all set 0 0 0\nset group all omega 0 0 0\n"
                                     "reset_timestep 0\n"))
     << contact_notes(spec)
     << "# Dipoles: lj/cut/dipole/cut with the LJ part off (epsilon 0), point dipoles within the\n"
     << "# cutoff alignment.dipole_cutoff_d (centre distance), SPEC §3"
     << (m.dipole_cutoff ? ".\n" : "; \"none\" (all pairs) as a cutoff beyond the container's diagonal.\n")
     << "pair_style hybrid/overlay gran/hertz/history " << hertz_args(m.contact) << " lj/cut/dipole/cut " << num(rc)
     << " " << num(rc) << "\npair_coeff * * gran/hertz/history\npair_coeff * * lj/cut/dipole/cut 0.0 "
     << num(m.diameter) << "\n"
     << neighbours(m) << side_walls(m.wall_contact)
     << "fix wall_z all wall/gran hertz/history " << hertz_args(m.wall_contact) << " zplane 0 "
     << num(m.final_height) << "\n"
     << "fix gravity all gravity " << num(-m.gravity.z()) << " vector 0 0 -1\n"
     << "# magalign's numerics.dipole_every = " << m.dipole_every << " evaluates the dipoles every that many\n"
     << "# steps as impulses (r-RESPA); LAMMPS evaluates them every step.\n"
     << "# The field: E = c B on the dipoles p = m/c gives the torque m x B and the energy -m.B.\n"
     << "fix field all efield " << num(e.x()) << " " << num(e.y()) << " " << num(e.z()) << "\n"
     << "fix_modify field energy yes\n"
     << "# Velocity Verlet for spheres; the dipoles turn with the spins (renormalised first-order\n"
     << "# rotation; magalign turns the body by the exact angle |w| dt).\n"
     << "fix integrate all nve/sphere update dipole\n"
     << "timestep " << num(dt) << "\n";
  if (!from_bed)
    os << "# Fresh moments, |p| = sigma m / c, each along a random axis the way that has a positive\n"
       << "# projection on the field (SPEC §5); LAMMPS's random numbers, not magalign's.\n"
       << "set group all dipole/random " << spec.seed << " " << num(m.moment / c) << "\n"
       << "compute p0 all property/atom mux muy muz\ncompute sp0 all reduce sum c_p0[1]\n"
       << "thermo_style custom step c_sp0\nthermo 1\nrun 0 post no\n"
       << "variable flip atom 2*(c_p0[1]*v_bx+c_p0[2]*v_by+c_p0[3]*v_bz>=0)-1\n"
       << "variable px atom v_flip*c_p0[1]\nvariable py atom v_flip*c_p0[2]\nvariable pz atom v_flip*c_p0[3]\n"
       << "set group all dipole v_px v_py v_pz\nuncompute sp0\nuncompute p0\n";
  if (spec.alignment.plateau.enabled)
    os << "# alignment.plateau is not expressed here: the run lasts alignment.duration_us.\n";
  const std::string row =
      "$(step*dt:%.12e),$(step),$(v_alpha:%.15f),$(c_ke:%.9e),$(c_krot:%.9e),$(f_field:%.9e),$(c_dip:%.9e),"
      "$(c_p2:%.15f),$(c_ncontact:%.9e)";
  os << "compute p all property/atom mux muy muz mu\n"
     << "compute sp all reduce sum c_p[1] c_p[2] c_p[3] c_p[4]\n"
     << "variable alpha equal (c_sp[1]*v_bx+c_sp[2]*v_by+c_sp[3]*v_bz)/c_sp[4]\n"
     << "variable p2atom atom 1.5*((c_p[1]*v_bx+c_p[2]*v_by+c_p[3]*v_bz)/c_p[4])^2-0.5\n"
     << "compute p2 all reduce ave v_p2atom\n"
     << "compute contact all contact/atom\ncompute ncontact all reduce ave c_contact\n"
     << "compute ke all ke\ncompute krot all erotate/sphere\ncompute dip all pair lj/cut/dipole/cut\n"
     << "fix series all print " << sample << " \"" << row << "\" "
        "file alpha.csv screen no title "
        "\"t_s,step,alpha,ke_trans_J,ke_rot_J,e_zeeman_J,e_dipolar_J,p2,coordination\"\n"
     << "# -var dump_every N: positions and moments every N steps into dump.bed (for comparisons).\n"
     << "variable dump_every index 0\n"
     << "if \"${dump_every} > 0\" then \"dump bed all custom ${dump_every} dump.bed id x y z mux muy muz\" "
        "\"dump_modify bed sort id format float %.17g\"\n"
     << "thermo_style custom step time v_alpha\nthermo " << sample * 10 << "\n"
     << "run " << steps << "\n"
     << "# The last step as a sample when it was not one (magalign's series ends there too).\n"
     << "thermo_style custom step v_alpha c_ke c_krot f_field c_dip c_p2 c_ncontact\nrun 0 post no\n"
     << "if \"$(step%" << sample << ") != 0\" then 'print \"" << row << "\" append alpha.csv screen no'\n"
     << "write_dump all custom final.bed id x y z vx vy vz omegax omegay omegaz mux muy muz modify sort id "
        "format float %.17g\n";
  return os.str();
}

}  // namespace

double lammps_dipole_scale() { return std::sqrt(kQqr2eSi / 1e-7); }

std::string lammps_data(const Spec& spec, const std::vector<LammpsAtom>& atoms, double height_m,
                        const std::string& title) {
  const Model m = model_for_deck(spec);
  const double c = lammps_dipole_scale();
  std::ostringstream os;
  os << "LAMMPS data file: " << title << " (magalign; atom_style hybrid sphere dipole, units si)\n\n"
     << atoms.size() << " atoms\n1 atom types\n\n"
     << box_lines(m, height_m) << "\nAtoms # hybrid\n\n";
  for (size_t i = 0; i < atoms.size(); ++i) {
    const LammpsAtom& a = atoms[i];
    os << i + 1 << " 1 " << num(a.x[0]) << " " << num(a.x[1]) << " " << num(a.x[2]) << " " << num(a.diameter) << " "
       << num(a.density) << " 0 " << num(a.moment[0] / c) << " " << num(a.moment[1] / c) << " "
       << num(a.moment[2] / c) << "\n";
  }
  os << "\nVelocities\n\n";
  for (size_t i = 0; i < atoms.size(); ++i) {
    const LammpsAtom& a = atoms[i];
    os << i + 1 << " " << num(a.v[0]) << " " << num(a.v[1]) << " " << num(a.v[2]) << " " << num(a.omega[0]) << " "
       << num(a.omega[1]) << " " << num(a.omega[2]) << "\n";
  }
  return os.str();
}

DeckFiles lammps_stage1_files(const Spec& spec) {
  const Model m = model_for_deck(spec);
  Simulation start(spec);  // the seeded sparse placement, at rest
  DeckFiles files;
  files.emplace_back("spec.json", spec_to_json(spec).dump(2) + "\n");
  files.emplace_back("start.data", lammps_data(spec, lammps_atoms(spec, start), m.initial_height,
                                               "stage 1 start, the sparse placement"));
  files.emplace_back("in.stage1", stage1_deck(spec, m));
  return files;
}

DeckFiles lammps_stage2_files(const Spec& spec, const std::vector<LammpsAtom>* bed, long from_step) {
  const Model m = model_for_deck(spec);
  DeckFiles files;
  files.emplace_back("in.stage2", stage2_deck(spec, m, bed != nullptr, from_step));
  if (bed) files.emplace_back("bed.data", lammps_data(spec, *bed, m.final_height, "the bed of stage 2"));
  return files;
}

DeckFiles lammps_deck(const Spec& spec, const std::vector<LammpsAtom>* bed, long from_step) {
  DeckFiles files = lammps_stage1_files(spec);
  for (auto& f : lammps_stage2_files(spec, bed, from_step)) files.push_back(std::move(f));
  return files;
}

DeckFiles lammps_deck_of_run(const Spec& spec, const std::string& packing_blob, const std::string& checkpoint_blob,
                             std::string* bed_from) {
  std::optional<Simulation> sim;
  std::string from;
  if (!checkpoint_blob.empty()) {
    sim.emplace(Simulation::resume(spec, checkpoint_blob));
    from = "checkpoint";
    if (sim->stage() == Stage::packing) sim.reset(), from.clear();  // no moments yet
  }
  if (!sim && !packing_blob.empty()) sim.emplace(Simulation::from_packing(spec, packing_blob)), from = "packing";
  if (bed_from) *bed_from = from;
  if (!sim) return lammps_deck(spec, nullptr);
  const std::vector<LammpsAtom> bed = lammps_atoms(spec, *sim);
  return lammps_deck(spec, &bed, from == "checkpoint" ? sim->engine().state().step : 0);
}

std::string tar_archive(const DeckFiles& files, const std::string& folder) {
  std::string out;
  auto field = [](char* at, size_t width, unsigned long long v) {  // octal, NUL-terminated
    std::snprintf(at, width, "%0*llo", static_cast<int>(width - 1), v);
  };
  for (const auto& [name, text] : files) {
    char h[512] = {};
    const std::string path = folder + "/" + name;
    if (path.size() >= 100) throw std::invalid_argument("tar_archive: name too long: " + path);
    std::memcpy(h, path.data(), path.size());
    field(h + 100, 8, 0644), field(h + 108, 8, 0), field(h + 116, 8, 0);
    field(h + 124, 12, text.size()), field(h + 136, 12, 0);
    h[156] = '0';
    std::memcpy(h + 257, "ustar", 6), std::memcpy(h + 263, "00", 2);
    std::memset(h + 148, ' ', 8);
    unsigned sum = 0;
    for (unsigned char ch : h) sum += ch;
    std::snprintf(h + 148, 8, "%06o", sum);
    out.append(h, 512);
    out += text;
    out.append((512 - text.size() % 512) % 512, '\0');
  }
  out.append(1024, '\0');
  return out;
}

std::vector<LammpsAtom> lammps_atoms(const Spec& spec, const Simulation& sim) {
  const Model m = model_for_deck(spec);
  const State& s = sim.engine().state();
  const Frame f = sim.frame();
  const bool magnetic = sim.stage() != Stage::packing;
  std::vector<LammpsAtom> atoms(f.centre_m.size());
  for (size_t i = 0; i < atoms.size(); ++i) {
    LammpsAtom& a = atoms[i];
    a.x = f.centre_m[i];
    for (int k = 0; k < 3; ++k) {
      a.v[k] = s.v[i][k], a.omega[k] = s.w[i][k];
      a.moment[k] = magnetic ? m.sphere_moment[i] * f.moment_dir[i][k] : 0.0;
    }
    a.diameter = 2 * f.radius_m[i];
    a.density = m.body_mass[i] / m.body_volume[i];
  }
  return atoms;
}

std::vector<LammpsAtom> read_lammps_data(const std::string& text) {
  std::istringstream in(text);
  std::string line;
  int lineno = 0;
  auto fail = [&](const std::string& why) -> LammpsDataError {
    return LammpsDataError("line " + std::to_string(lineno) + ": " + why);
  };
  auto strip = [](std::string s) {
    if (auto h = s.find('#'); h != std::string::npos) s.erase(h);
    const auto b = s.find_first_not_of(" \t\r"), e = s.find_last_not_of(" \t\r");
    return b == std::string::npos ? std::string() : s.substr(b, e - b + 1);
  };
  auto numbers = [&](const std::string& s, size_t want_min, size_t want_max, const char* what) {
    std::istringstream ls(s);
    std::vector<double> v;
    std::string tok;
    while (ls >> tok) {
      size_t used = 0;
      double x = 0;
      try {
        x = std::stod(tok, &used);
      } catch (const std::exception&) {
        used = 0;
      }
      if (used != tok.size() || !std::isfinite(x)) throw fail(std::string(what) + ": \"" + tok + "\" is not a number");
      v.push_back(x);
    }
    if (v.size() < want_min || v.size() > want_max)
      throw fail(std::string(what) + ": expected " + std::to_string(want_min) +
                 (want_max > want_min ? " to " + std::to_string(want_max) : std::string()) + " numbers, got " +
                 std::to_string(v.size()));
    return v;
  };
  std::getline(in, line), ++lineno;  // the title line
  long n_atoms = -1;
  std::map<long, LammpsAtom> atoms;
  std::map<long, bool> has_velocity;
  std::string section;
  // A section's body starts after its heading and one blank line and runs to the next heading.
  while (std::getline(in, line)) {
    ++lineno;
    const std::string raw = line;
    const std::string s = strip(line);
    if (s.empty()) continue;
    if (std::isalpha(static_cast<unsigned char>(s[0]))) {
      section = s;
      if (s == "Atoms") {
        const auto hint = raw.find('#');
        const std::string style = hint == std::string::npos ? "" : strip(raw.substr(hint + 1));
        if (!style.empty() && style != "hybrid" && style.rfind("hybrid sphere dipole", 0) != 0)
          throw fail("Atoms section of atom_style \"" + style + "\"; expected hybrid sphere dipole");
      } else if (s != "Velocities" && s != "Masses" && s != "Pair Coeffs" && s != "PairIJ Coeffs") {
        throw fail("unsupported section \"" + s + "\" (a bed of spheres has Atoms and Velocities)");
      }
      if (n_atoms < 0) throw fail("section \"" + s + "\" before the \"N atoms\" line");
      continue;
    }
    if (section.empty()) {  // the header
      std::istringstream ls(s);
      std::vector<std::string> w;
      for (std::string t; ls >> t;) w.push_back(t);
      if (w.size() == 2 && w[1] == "atoms") {
        const double count = numbers(w[0], 1, 1, "atom count")[0];
        if (!(count >= 1 && count <= 2e6 && count == std::floor(count)))
          throw fail("atom count " + num(count) + "; a bed has 1 ... 2000000 atoms");
        n_atoms = static_cast<long>(count);
      } else if (w.size() == 3 && w[1] == "atom" && w[2] == "types") {
        if (numbers(w[0], 1, 1, "atom types")[0] != 1) throw fail("one atom type expected (all spheres alike)");
      } else if (w.size() == 4 && ((w[2] == "xlo" && w[3] == "xhi") || (w[2] == "ylo" && w[3] == "yhi") ||
                                   (w[2] == "zlo" && w[3] == "zhi"))) {
        numbers(w[0] + " " + w[1], 2, 2, "box bounds");  // xlo xhi and the like: the walls come from the spec
      } else if (w.size() == 5 && w[3] == "xz" && w[4] == "yz") {
        throw fail("a triclinic box; the container is a rectangular box");
      } else if (w.size() >= 2 && (w[1] == "bonds" || w[1] == "angles" || w[1] == "dihedrals" || w[1] == "impropers" ||
                                   w[1] == "ellipsoids" || w[1] == "lines" || w[1] == "triangles" || w[1] == "bodies")) {
        if (numbers(w[0], 1, 1, w[1].c_str())[0] != 0) throw fail("unsupported: " + s + " (a bed of spheres has none)");
      } else if (!(w.size() >= 3 && w[1] == "bond" && w[2] == "types") &&
                 !(w.size() >= 3 && w[1] == "angle" && w[2] == "types")) {
        throw fail("unknown header line \"" + s + "\"");
      }
      continue;
    }
    if (section == "Atoms") {
      // id type x y z diameter density q mux muy muz [ix iy iz]
      std::vector<double> v = numbers(s, 11, 14, "atom");
      if (v.size() == 12 || v.size() == 13) throw fail("atom: expected 11 numbers, or 14 with image flags");
      const long id = v[0] >= 1 && v[0] <= n_atoms ? std::lround(v[0]) : 0;  // in range before the rounding
      if (id < 1 || id != v[0]) throw fail("atom id " + num(v[0]) + " is not in 1 ... " + std::to_string(n_atoms));
      if (atoms.count(id)) throw fail("atom id " + std::to_string(id) + " twice");
      if (v[1] != 1) throw fail("atom type " + num(v[1]) + "; one atom type expected");
      if (v.size() == 14 && (v[11] != 0 || v[12] != 0 || v[13] != 0))
        throw fail("image flags other than 0: the container has no periodic faces");
      if (v[5] <= 0 || v[6] <= 0) throw fail("diameter and density must be > 0 (a point particle is no sphere)");
      if (v[7] != 0) throw fail("charge " + num(v[7]) + "; magalign's spheres carry no charge");
      LammpsAtom a;
      const double c = lammps_dipole_scale();
      for (int k = 0; k < 3; ++k) a.x[k] = v[2 + k], a.moment[k] = v[8 + k] * c;
      a.diameter = v[5], a.density = v[6];
      atoms[id] = a;
    } else if (section == "Velocities") {
      std::vector<double> v = numbers(s, 7, 7, "velocity (id vx vy vz wx wy wz)");
      const long id = v[0] >= 1 && v[0] <= n_atoms ? std::lround(v[0]) : 0;
      if (!atoms.count(id)) throw fail("velocity of atom " + num(v[0]) + ", which the Atoms section does not have");
      if (has_velocity[id]) throw fail("velocity of atom " + std::to_string(id) + " twice");
      has_velocity[id] = true;
      for (int k = 0; k < 3; ++k) atoms[id].v[k] = v[1 + k], atoms[id].omega[k] = v[4 + k];
    }
  }
  ++lineno;
  if (n_atoms < 0) throw fail("no \"N atoms\" line");
  if (static_cast<long>(atoms.size()) != n_atoms)
    throw fail("end of file: " + std::to_string(atoms.size()) + " atoms in the Atoms section, the header says " +
               std::to_string(n_atoms));
  std::vector<LammpsAtom> out;
  for (auto& [id, a] : atoms) out.push_back(a);
  return out;
}

std::string packing_from_atoms(const Spec& spec, const std::vector<LammpsAtom>& atoms, bool keep_moments,
                               int* reversed) {
  const Model m = model_for_deck(spec);
  if (static_cast<int>(atoms.size()) != m.n_bodies)
    throw LammpsDataError(std::to_string(atoms.size()) + " atoms, but particles.count is " + std::to_string(m.n_bodies));
  std::vector<std::array<double, 3>> centre, axis;
  const Vec3 bhat = m.field.norm() > 0 ? Vec3(m.field.normalized()) : Vec3(0, 0, 1);
  int against = 0;
  for (size_t i = 0; i < atoms.size(); ++i) {
    const LammpsAtom& a = atoms[i];
    const std::string atom = "atom " + std::to_string(i + 1) + ": ";
    if (std::abs(a.diameter - m.diameter) > 1e-9 * m.diameter)
      throw LammpsDataError(atom + "diameter " + num(a.diameter) + " m, but particles.diameter_um gives " + num(m.diameter));
    const double rho = m.body_mass[0] / m.body_volume[0];
    if (std::abs(a.density - rho) > 1e-9 * rho)
      throw LammpsDataError(atom + "density " + num(a.density) + " kg/m^3, but particles.density_g_cm3 gives " + num(rho));
    for (int k = 0; k < 3; ++k) {
      const double hi = k < 2 ? m.side : m.final_height;
      if (a.x[k] < 0 || a.x[k] > hi)
        throw LammpsDataError(atom + "centre " + "xyz"[k] + " = " + num(a.x[k]) + " m is outside the container [0, " +
                              num(hi) + "] (container.side_d, packing.filling_density_g_cm3)");
    }
    centre.push_back(a.x);
    if (keep_moments) {
      const Vec3 p(a.moment[0], a.moment[1], a.moment[2]);
      if (p.norm() == 0) throw LammpsDataError(atom + "a zero moment cannot be kept (leave out --keep-moments)");
      against += p.dot(bhat) < 0;
      const Vec3 u = p.normalized();
      axis.push_back({u.x(), u.y(), u.z()});
    }
  }
  if (reversed) *reversed = against;
  return Simulation::packing_of_bed(spec, centre, axis);
}

}  // namespace magalign
