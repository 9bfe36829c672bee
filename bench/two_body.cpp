// One oblique impact of two Table 1 spheres in free space, printed as the figures a peer
// code can be compared with (scripts/lammps-crosscheck.sh does that with LAMMPS
// gran/hertz/history): contact steps, largest overlap, and the velocity and spin of sphere 1
// afterwards.
//
//   two_body VN VT GAMMA_N MU DT STEPS
//   (each sphere moves at (+-VN, +-VT) m/s; they start 0.02 d apart along x)
#include <cstdio>
#include <cstdlib>

#include "engine.hpp"
#include "model.hpp"

using namespace magalign;

int main(int argc, char** argv) {
  if (argc != 7) {
    std::fprintf(stderr, "usage: two_body VN VT GAMMA_N MU DT STEPS\n");
    return 2;
  }
  const double vn = std::atof(argv[1]), vt = std::atof(argv[2]);
  const double dt = std::atof(argv[5]);
  const long steps = std::atol(argv[6]);
  Spec spec;
  spec.particles.count = 2;
  spec.material.gamma_n_per_s_m = std::atof(argv[3]);
  spec.material.friction = std::atof(argv[4]);
  Model m = build_model(spec);
  m.gravity = Vec3::Zero();
  m.side = m.initial_height = m.final_height = 100 * m.diameter;
  m.walls = box_walls(m.side);
  const Vec3 centre(50 * m.diameter, 50 * m.diameter, 50 * m.diameter);
  State s = state_at_rest(m, {centre - Vec3(0.51 * m.diameter, 0, 0), centre + Vec3(0.51 * m.diameter, 0, 0)},
                          {Quat::Identity(), Quat::Identity()});
  s.lid_z = m.initial_height;
  s.v[0] = Vec3(vn, vt, 0);
  s.v[1] = Vec3(-vn, -vt, 0);
  Engine e(m, std::move(s), false, false);
  StageTimes times;
  if (auto err = e.compute_forces(dt, times); !err.empty()) return std::fprintf(stderr, "%s\n", err.c_str()), 1;
  long in_contact = 0;
  double max_overlap = 0;
  for (long k = 0; k < steps; ++k) {
    if (auto err = e.step(dt, times); !err.empty()) return std::fprintf(stderr, "%s\n", err.c_str()), 1;
    const double d = (e.state().x[1] - e.state().x[0]).norm();
    if (d < m.diameter) ++in_contact, max_overlap = std::max(max_overlap, m.diameter - d);
  }
  const State& f = e.state();
  std::printf("contact_steps %ld max_overlap_m %.6e vx1 %.9e vy1 %.9e wz1 %.9e\n", in_contact,
              max_overlap, f.v[0].x(), f.v[0].y(), f.w[0].z());
  return 0;
}
