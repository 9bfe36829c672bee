// Van der Waals adhesion between two spheres (material.hamaker_J; docs/model.md, Cohesion):
// the Hamaker sphere-sphere force at gaps small against the radii, F = A R_eff / (6 h^2),
// saturated below the minimum separation h_0 (DMT: in contact, with any overlap, the
// attraction is A R_eff / (6 h_0^2), the pull-off force), and cut off at the gap h_c. The
// potential is shifted to 0 at h_c. Stateless, as HertzContact; the contact evaluator adds it.
#pragma once

namespace magalign {

struct VanDerWaals {
  struct Params {
    double hamaker = 0;         // J; 0: no adhesion
    double min_separation = 0;  // h_0, m
    double cutoff = 0;          // h_c, m (0 without adhesion)
  };
  struct Result {
    double attraction;  // N, >= 0, pulls the spheres together
    double energy;      // J, <= 0
  };
  // gap: |x_i - x_j| - R_i - R_j, negative in overlap.
  static Result evaluate(const Params& p, double r_eff, double gap) {
    if (!(gap < p.cutoff)) return {0, 0};
    const double c = p.hamaker * r_eff / 6, shift = c / p.cutoff;
    if (gap > p.min_separation) return {c / (gap * gap), shift - c / gap};
    const double pull_off = c / (p.min_separation * p.min_separation);
    return {pull_off, shift - c / p.min_separation + pull_off * (gap - p.min_separation)};
  }
};

}  // namespace magalign
