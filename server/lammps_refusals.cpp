// What the LAMMPS deck cannot express, apart from the deck itself: the spec parser checks a
// job with engine "lammps" against it without the engine's headers.
#include "lammps_deck.hpp"

namespace magalign {

std::vector<std::pair<std::string, std::string>> lammps_deck_refusals(const Spec& spec) {
  std::vector<std::pair<std::string, std::string>> out;
  if (spec.particles.shape != "sphere")
    out.emplace_back("/particles/shape", "only spheres go to LAMMPS here (a clump would need fix rigid/small; "
                                         "docs/lammps.md), got \"" + spec.particles.shape + "\"");
  // The options beyond the paper's model have no counterpart in the deck (yet).
  const Spec paper;
  const std::string why = "the LAMMPS deck has the paper's model only; leave it at its default";
  if (spec.material.restitution) out.emplace_back("/material/restitution", why);
  if (spec.medium.viscosity_Pa_s != paper.medium.viscosity_Pa_s) out.emplace_back("/medium/viscosity_Pa_s", why);
  if (spec.alignment.field_ramp_us != paper.alignment.field_ramp_us) out.emplace_back("/alignment/field_ramp_us", why);
  if (spec.alignment.field_pulse_us) out.emplace_back("/alignment/field_pulse_us", why);
  if (spec.alignment.dipoles != paper.alignment.dipoles) out.emplace_back("/alignment/dipoles", why);
  if (spec.alignment.mean_field != paper.alignment.mean_field) out.emplace_back("/alignment/mean_field", why);
  if (spec.particles.size_distribution.kind != paper.particles.size_distribution.kind)
    out.emplace_back("/particles/size_distribution", why);
  if (spec.material.hamaker_J != paper.material.hamaker_J) out.emplace_back("/material/hamaker_J", why);
  if (spec.material.rolling_friction != paper.material.rolling_friction)
    out.emplace_back("/material/rolling_friction", why);
  if (spec.particles.magnetization != paper.particles.magnetization) out.emplace_back("/particles/magnetization", why);
  if (spec.particles.anisotropy_field_T) out.emplace_back("/particles/anisotropy_field_T", why);
  return out;
}

std::vector<std::pair<std::string, std::string>> lammps_engine_refusals(const Spec& spec) {
  auto out = lammps_deck_refusals(spec);
  if (spec.material.contact_lever != "radius")
    out.emplace_back("/material/contact_lever",
                     "engine \"lammps\" puts the contact point at R from each centre, as gran/hertz/history does: "
                     "set \"radius\" to run this model there, got \"" + spec.material.contact_lever + "\"");
  if (spec.alignment.plateau.enabled)
    out.emplace_back("/alignment/plateau/enabled",
                     "engine \"lammps\" runs the whole alignment.duration_us and cannot stop on a plateau");
  return out;
}

}  // namespace magalign
