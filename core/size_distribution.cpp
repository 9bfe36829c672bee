#include "size_distribution.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <random>

namespace magalign {

double normal_quantile(double p) {
  static const double a[] = {-3.969683028665376e+01, 2.209460984245205e+02, -2.759285104469687e+02,
                             1.383577518672690e+02,  -3.066479806614716e+01, 2.506628277459239e+00};
  static const double b[] = {-5.447609879822406e+01, 1.615858368580409e+02, -1.556989798598866e+02,
                             6.680131188771972e+01,  -1.328068155288572e+01};
  static const double c[] = {-7.784894002430293e-03, -3.223964580411365e-01, -2.400758277161838e+00,
                             -2.549732539343734e+00, 4.374664141464968e+00,  2.938163982698783e+00};
  static const double d[] = {7.784695709041462e-03, 3.224671290700398e-01, 2.445134137142996e+00,
                             3.754408661907416e+00};
  const double lo = 0.02425;
  double x;
  if (p < lo || p > 1 - lo) {
    const double q = std::sqrt(-2 * std::log(p < lo ? p : 1 - p));
    x = (((((c[0] * q + c[1]) * q + c[2]) * q + c[3]) * q + c[4]) * q + c[5]) /
        ((((d[0] * q + d[1]) * q + d[2]) * q + d[3]) * q + 1);
    if (p > 1 - lo) x = -x;
  } else {
    const double q = p - 0.5, r = q * q;
    x = (((((a[0] * r + a[1]) * r + a[2]) * r + a[3]) * r + a[4]) * r + a[5]) * q /
        (((((b[0] * r + b[1]) * r + b[2]) * r + b[3]) * r + b[4]) * r + 1);
  }
  // Halley: e = Phi(x) - p, u = e sqrt(2 pi) exp(x^2 / 2).
  const double e = 0.5 * std::erfc(-x / std::numbers::sqrt2) - p;
  const double u = e * std::sqrt(2 * std::numbers::pi) * std::exp(0.5 * x * x);
  return x - u / (1 + 0.5 * x * u);
}

std::vector<double> body_diameters_d(const ParticlesSpec& p, int n, std::uint64_t seed) {
  const SizeDistributionSpec& s = p.size_distribution;
  std::vector<double> out;
  if (s.kind == "monodisperse" || n <= 0) return out;
  out.reserve(n);
  if (s.kind == "lognormal") {
    const double q0 = s.truncate_quantiles[0], q1 = s.truncate_quantiles[1], sl = std::log(s.gsd);
    for (int k = 0; k < n; ++k) out.push_back(std::exp(sl * normal_quantile(q0 + (q1 - q0) * (k + 0.5) / n)));
  } else {  // table: counts by largest remainder of the number shares
    std::vector<double> share;
    double sum = 0;
    for (const SizeClass& c : s.table) {
      share.push_back(s.fractions == "volume" ? c.fraction / std::pow(c.diameter_d, 3) : c.fraction);
      sum += share.back();
    }
    std::vector<long> count(share.size());
    std::vector<std::pair<double, size_t>> rest;
    long given = 0;
    for (size_t c = 0; c < share.size(); ++c) {
      const double exact = n * share[c] / sum;
      count[c] = static_cast<long>(std::floor(exact));
      given += count[c];
      rest.push_back({-(exact - count[c]), c});
    }
    std::stable_sort(rest.begin(), rest.end());
    for (size_t k = 0; given < n; ++k, ++given) ++count[rest[k % rest.size()].second];
    for (size_t c = 0; c < share.size(); ++c) out.insert(out.end(), count[c], s.table[c].diameter_d);
  }
  // Fisher-Yates on the portable mt19937_64 stream (its sequence is fixed by the standard).
  std::mt19937_64 rng(seed * 0x9E3779B97F4A7C15ULL + 4);
  for (int k = n - 1; k > 0; --k) {
    const auto j = static_cast<int>(rng() % static_cast<std::uint64_t>(k + 1));
    std::swap(out[k], out[j]);
  }
  return out;
}

}  // namespace magalign
