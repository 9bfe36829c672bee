// The same model as a LAMMPS deck (units si, Debian's LAMMPS 20220106 with GRANULAR and
// DIPOLE), and beds in and out as LAMMPS data files (atom_style hybrid sphere dipole). What
// maps exactly and what does not: docs/lammps.md. No Eigen in this header.
#pragma once

#include <array>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "spec.hpp"

namespace magalign {

class Simulation;

// One sphere as a data file holds it, SI; the moment in A m^2 (the file holds it divided by
// kLammpsDipoleScale).
struct LammpsAtom {
  std::array<double, 3> x{}, v{}, omega{}, moment{};
  double diameter = 0, density = 0;
};

// The units trick: LAMMPS's dipoles are electric, with the coupling 1/(4 pi eps0) = qqr2e
// (8.9876e9 in units si); magnetic ones couple by mu0/(4 pi) = 1e-7. With p = m/c and
// E = c B, c = sqrt(qqr2e / 1e-7), the energies, forces and torques are the magnetic ones.
double lammps_dipole_scale();

// What the deck cannot write at all, each as (JSON path of the key, why): export refuses
// the first (server/lammps_refusals.cpp).
std::vector<std::pair<std::string, std::string>> lammps_deck_refusals(const Spec& spec);
// What a job with engine "lammps" cannot have: the above, and the model the deck would run
// differently (docs/lammps.md). Empty: LAMMPS runs this spec's model.
std::vector<std::pair<std::string, std::string>> lammps_engine_refusals(const Spec& spec);

// The deck's files, name and text, in the order they are written.
using DeckFiles = std::vector<std::pair<std::string, std::string>>;

// spec.json (the resolved spec), in.stage1 (the lid packing from start.data, magalign's seeded sparse placement; writes
// packed.data), in.stage2 (the alignment, writes alpha.csv) and, with a bed, bed.data:
// stage 2 then starts from it with its moments (at rest, or moving from stage 2 step
// from_step of a checkpoint), else from packed.data with moments drawn in LAMMPS. Throws
// std::invalid_argument naming the spec key a deck cannot express.
DeckFiles lammps_deck(const Spec& spec, const std::vector<LammpsAtom>* bed, long from_step = 0);
// The deck in its two halves: spec.json, start.data and in.stage1 (writes packing.csv and
// packed.data); in.stage2 and bed.data (writes alpha.csv and, at the end, final.bed: a dump
// of ids, centres, velocities, spins and dipoles).
DeckFiles lammps_stage1_files(const Spec& spec);
DeckFiles lammps_stage2_files(const Spec& spec, const std::vector<LammpsAtom>* bed, long from_step = 0);

// The deck of a run: its bed from a checkpoint in stage 2, else from a packing (the start
// of stage 2, with the moments magalign draws for it), else none (the deck packs its own).
// *bed_from says which: "checkpoint", "packing" or "".
DeckFiles lammps_deck_of_run(const Spec& spec, const std::string& packing_blob, const std::string& checkpoint_blob,
                             std::string* bed_from);

// The files as an uncompressed tar archive (ustar) under the folder name.
std::string tar_archive(const DeckFiles& files, const std::string& folder);

// A data file of the given atoms in the container of the spec (up to height_m).
std::string lammps_data(const Spec& spec, const std::vector<LammpsAtom>& atoms, double height_m,
                        const std::string& title);

// The bed of a simulation as it is now (a packing at the start of stage 2 with the moments
// magalign gives it, or a checkpoint), one atom per sphere.
std::vector<LammpsAtom> lammps_atoms(const Spec& spec, const Simulation& sim);

// A bad or unsupported data file; what() names the line and the reason.
struct LammpsDataError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

// The atoms of a data file of atom_style hybrid sphere dipole (as lammps_data or LAMMPS's
// write_data write it), ordered by atom id. Throws LammpsDataError.
std::vector<LammpsAtom> read_lammps_data(const std::string& text);

// A packing file for the spec from the atoms of a data file: checks diameter, density and
// that every atom is inside the container (LammpsDataError naming the atom's line number
// is not known here: the atom id). keep_moments: the easy axes along the atoms' moments
// (run it with alignment.easy_axes "packing"); *reversed counts the moments that then
// point against the field and will start reversed (magalign's moments start towards it).
std::string packing_from_atoms(const Spec& spec, const std::vector<LammpsAtom>& atoms, bool keep_moments,
                               int* reversed);

}  // namespace magalign
