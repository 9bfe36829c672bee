// The figures of a state: alpha is one definition wherever it is reported (samples, frames),
// against the formula of SPEC §6; the histogram counts bodies.
#include "observables.hpp"

#include <gtest/gtest.h>

#include <bit>
#include <cstdint>
#include <random>

namespace magalign {
namespace {

State random_state(const Model& m, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  auto u = [&] { return static_cast<double>(rng() >> 11) * 0x1p-53; };
  std::vector<Vec3> x(m.n_bodies);
  std::vector<Quat> q(m.n_bodies);
  for (int b = 0; b < m.n_bodies; ++b) {
    x[b] = Vec3(u(), u(), u()) * m.side;
    q[b] = random_rotation(u(), u(), u());
  }
  State s = state_at_rest(m, x, q);
  for (int b = 0; b < m.n_bodies; b += 3) s.moment_sign[b] = -1;
  return s;
}

TEST(Observables, AlphaIsOneDefinition) {
  for (const char* shape : {"sphere", "rod"}) {
    Spec spec;
    spec.particles.count = 50;
    spec.particles.shape = shape;
    spec.alignment.field_direction = {1.0, 2.0, 2.0};
    const Model m = build_model(spec);
    const Engine engine(m, random_state(m, 5), false, false);  // spheres placed on their bodies
    const State& s = engine.state();
    const Vec3 bhat = m.field.normalized();
    double weighted = 0, total = 0;  // SPEC §6: sum |m_i| cos(phi_i) / sum |m_i|
    for (int i = 0; i < m.n_spheres; ++i) {
      const int b = m.sphere_body[i];
      weighted += m.sphere_moment[i] * s.moment_sign[b] * (s.q[b] * m.easy_axis_body).dot(bhat);
      total += m.sphere_moment[i];
    }
    const double a = alpha(m, s);
    EXPECT_NEAR(a, weighted / total, 1e-14) << shape;
    EXPECT_EQ(std::bit_cast<std::uint64_t>(observe(m, s, Stage::alignment).alpha), std::bit_cast<std::uint64_t>(a));
    EXPECT_EQ(std::bit_cast<std::uint64_t>(frame(m, s, Stage::alignment).alpha), std::bit_cast<std::uint64_t>(a));
    const std::vector<double> h = cos_histogram(m, s, 10);
    double bodies = 0;
    for (double c : h) bodies += c;
    EXPECT_EQ(bodies, m.n_bodies) << shape;
  }
}

}  // namespace
}  // namespace magalign
