// Pole figures of the easy axes (docs/rendering.md): a random frame reads about 1 m.r.d.
// everywhere within its statistical error, axes along the field make one peak at the
// centre, a tilt puts the peak at the radius of the equal-area projection, clump spheres
// count once per body, and the picture shows the density in its colours.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <random>

#include "canvas.hpp"
#include "colour_map.hpp"
#include "pole_figure.hpp"

namespace magalign {
namespace {

constexpr double kDeg = std::numbers::pi / 180;

// A frame of n bodies of one sphere each, the field along +z, axis i from axis(i).
template <class F>
Frame frame_of(int n, F axis) {
  Frame f;
  f.side_m = 1e-5, f.lid_m = 1e-5;
  f.field_dir = {0, 0, 1};
  double sum = 0;
  for (int i = 0; i < n; ++i) {
    const std::array<double, 3> a = axis(i);
    f.centre_m.push_back({0, 0, 0});
    f.moment_dir.push_back(a);
    f.radius_m.push_back(5e-7);
    f.body.push_back(i);
    sum += a[2];
  }
  f.alpha = sum / n;
  return f;
}

std::array<double, 3> tilted(double theta, double psi) {
  return {std::sin(theta) * std::cos(psi), std::sin(theta) * std::sin(psi), std::cos(theta)};
}

Frame random_frame(int n) {
  std::mt19937_64 rng(7);
  std::normal_distribution<double> g;
  return frame_of(n, [&](int) {
    std::array<double, 3> a{g(rng), g(rng), g(rng)};
    const double len = std::sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2]);
    return std::array<double, 3>{a[0] / len, a[1] / len, a[2] / len};
  });
}

// The grid point with the highest density: its disc coordinates.
std::array<double, 2> peak(const PoleFigure& pf) {
  std::size_t best = 0;
  for (std::size_t k = 0; k < pf.mrd.size(); ++k)
    if (std::isfinite(pf.mrd[k]) && (!std::isfinite(pf.mrd[best]) || pf.mrd[k] > pf.mrd[best])) best = k;
  const int i = static_cast<int>(best % pf.grid), j = static_cast<int>(best / pf.grid);
  return {-1 + 2.0 * i / (pf.grid - 1), -1 + 2.0 * j / (pf.grid - 1)};
}

TEST(PoleFigure, RandomAxesReadOneMultipleOfARandomDistributionEverywhere) {
  const int n = 20000;
  const PoleFigure pf = pole_figure(random_frame(n));
  EXPECT_EQ(pf.n_axes, static_cast<std::size_t>(n));
  // The kernel's statistical error at a point: sqrt((E[w^2] / E[w]^2 - 1) / n).
  const double kappa = std::numbers::ln2 / (1 - std::cos(pf.halfwidth_deg * kDeg));
  const double ew = (1 - std::exp(-kappa)) / kappa, ew2 = (1 - std::exp(-2 * kappa)) / (2 * kappa);
  const double sigma = std::sqrt((ew2 / (ew * ew) - 1) / n);
  ASSERT_LT(sigma, 0.05);
  int inside = 0;
  double sum = 0;
  for (double v : pf.mrd) {
    if (!std::isfinite(v)) continue;
    ++inside;
    sum += v;
    EXPECT_NEAR(v, 1, 5 * sigma);
  }
  EXPECT_GT(inside, pf.grid * pf.grid * 0.7);
  EXPECT_NEAR(sum / inside, 1, sigma);
  EXPECT_NEAR(pf.p2, 0, 5 * std::sqrt(0.2 / n));
  // Every theta bin with a few hundred axes expected, within 5 of its sigmas.
  for (std::size_t k = 2; k < pf.theta_mrd.size(); ++k) {
    const double lo = k * 90.0 / pf.theta_mrd.size() * kDeg, hi = (k + 1) * 90.0 / pf.theta_mrd.size() * kDeg;
    EXPECT_NEAR(pf.theta_mrd[k], 1, 5 / std::sqrt(n * (std::cos(lo) - std::cos(hi)))) << "bin " << k;
  }
}

TEST(PoleFigure, AxesAlongTheFieldEitherWayMakeOnePeakAtTheCentre) {
  const PoleFigure pf = pole_figure(frame_of(500, [](int i) { return std::array<double, 3>{0, 0, i % 2 ? -1.0 : 1.0}; }));
  const auto [x, y] = peak(pf);
  EXPECT_NEAR(x, 0, 1e-9);
  EXPECT_NEAR(y, 0, 1e-9);
  // The kernel's peak: 1 / E[w] = kappa / (1 - exp(-kappa)), about 46 m.r.d. at 10 degrees.
  const double kappa = std::numbers::ln2 / (1 - std::cos(pf.halfwidth_deg * kDeg));
  EXPECT_NEAR(pf.max_mrd, kappa / (1 - std::exp(-kappa)), 1e-6);
  // Half of it a halfwidth away, nothing on the rim.
  const int c = (pf.grid - 1) / 2;
  EXPECT_LT(pf.mrd[static_cast<std::size_t>(c) * pf.grid + pf.grid - 1], 1e-6);
  EXPECT_DOUBLE_EQ(pf.p2, 1);
  EXPECT_NEAR(pf.theta_mrd[0], 1 / (1 - std::cos(90.0 / pf.theta_mrd.size() * kDeg)), 1e-6);
  for (std::size_t k = 1; k < pf.theta_mrd.size(); ++k) EXPECT_EQ(pf.theta_mrd[k], 0) << "bin " << k;
}

TEST(PoleFigure, ATiltPutsThePeakAtTheRadiusOfTheEqualAreaProjection) {
  for (double theta_deg : {25.0, 52.0, 77.0}) {
    const double theta = theta_deg * kDeg;
    const PoleFigure pf = pole_figure(frame_of(400, [&](int) { return tilted(theta, 0); }));
    const auto [x, y] = peak(pf);
    const double spacing = 2.0 / (pf.grid - 1);
    EXPECT_NEAR(std::hypot(x, y), std::numbers::sqrt2 * std::sin(theta / 2), spacing) << theta_deg << " degrees";
    EXPECT_NEAR(y, 0, spacing) << "azimuth 0 lies along +x";
    EXPECT_GT(x, 0);
    std::size_t best = 0;
    for (std::size_t k = 0; k < pf.theta_mrd.size(); ++k)
      if (pf.theta_mrd[k] > pf.theta_mrd[best]) best = k;
    EXPECT_NEAR(pf.theta_deg[best], theta_deg, 90.0 / pf.theta_mrd.size() / 2) << theta_deg << " degrees";
  }
  EXPECT_DOUBLE_EQ(pole_radius(std::numbers::pi / 2), 1);
  EXPECT_DOUBLE_EQ(pole_radius(0), 0);
}

TEST(PoleFigure, TheSpheresOfAClumpCountOnce) {
  Frame f = frame_of(6, [](int i) { return i < 4 ? std::array<double, 3>{0, 0, 1} : tilted(std::numbers::pi / 2, 0); });
  f.body = {0, 0, 0, 0, 1, 2};  // a clump of four spheres along the field, two axes square to it
  const PoleFigure pf = pole_figure(f);
  EXPECT_EQ(pf.n_axes, 3u);
  EXPECT_NEAR(pf.p2, (1 - 0.5 - 0.5) / 3, 1e-12);
}

TEST(PoleFigure, BadInputIsRefused) {
  EXPECT_THROW(pole_figure(Frame{}), std::invalid_argument);
  EXPECT_THROW(pole_figure(random_frame(10), 5), std::invalid_argument);
  const PoleFigure pf = pole_figure(random_frame(10));
  EXPECT_THROW(draw_pole_figure(pf, kMinPoleFigureHeight - 1), std::invalid_argument);
  EXPECT_THROW(draw_pole_figure(pf, kMaxPoleFigureHeight + 1), std::invalid_argument);
}

// Pixels of the left half (the disc) within a few levels of colour c.
int count_near(const Image& im, const Rgb& c) {
  Image copy = im;
  Canvas cv{copy};
  int n = 0;
  for (int y = 0; y < im.height; ++y)
    for (int x = 0; x < im.width / 2; ++x) {
      const Rgb p = cv.at(x, y);
      if (std::abs(p[0] - c[0]) < 0.02f && std::abs(p[1] - c[1]) < 0.02f && std::abs(p[2] - c[2]) < 0.02f) ++n;
    }
  return n;
}

TEST(PoleFigure, ThePictureShowsTheDensityInTheColoursOfItsBar) {
  // Random: about 1 m.r.d. on a bar from 0 to 2, the middle of viridis over most of the disc.
  const Image random = draw_pole_figure(pole_figure(random_frame(20000)), 400);
  ASSERT_EQ(random.width, 800);
  ASSERT_EQ(random.height, 400);
  const double disc = std::numbers::pi * 0.3 * 400 * 0.3 * 400;  // the disc is more than 0.6 H across
  EXPECT_GT(count_near(random, viridis(0.5)) + count_near(random, viridis(0.48)) + count_near(random, viridis(0.52)),
            0.3 * disc);
  // Aligned: the top of the bar (yellow) at the peak, the bottom (dark purple) most elsewhere.
  const Image aligned = draw_pole_figure(pole_figure(frame_of(300, [](int) { return std::array<double, 3>{0, 0, 1}; })), 400);
  EXPECT_GT(count_near(aligned, viridis(0.98)) + count_near(aligned, viridis(1)), 5);
  EXPECT_GT(count_near(aligned, viridis(0)), 0.5 * disc);
}

}  // namespace
}  // namespace magalign
