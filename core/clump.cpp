#include "clump.hpp"

#include <algorithm>
#include <cassert>
#include <cmath>
#include <numbers>
#include <utility>

#include <Eigen/Eigenvalues>

namespace magalign {
namespace {

// Columns per smallest radius for the overlap correction (docs/model.md: its error).
constexpr int kColumnsPerRadius = 200;
constexpr double kMaxColumnTests = 1e8;  // the built-in shapes need at most 1.6e7 (a rod of 100 spheres)

}  // namespace

// The spheres are summed exactly (V, V c, V (c c^T + r^2/5 1) per sphere); what overlaps is
// then subtracted once for every extra sphere covering it: along each column parallel to z
// the intervals of the spheres and their union are integrated exactly (1, z, z^2), across
// the columns by the midpoint rule. Without overlaps the correction is zero and the result
// exact.
UnionMassProperties union_mass_properties(const std::vector<Vec3>& c, const std::vector<double>& r) {
  assert(c.size() == r.size() && !c.empty());
  const int n = static_cast<int>(c.size());
  double volume = 0;
  Vec3 first = Vec3::Zero();
  Eigen::Matrix3d second = Eigen::Matrix3d::Zero();  // integral of x x^T
  for (int i = 0; i < n; ++i) {
    const double v = 4.0 / 3.0 * std::numbers::pi * r[i] * r[i] * r[i];
    volume += v;
    first += v * c[i];
    second += v * (c[i] * c[i].transpose() + r[i] * r[i] / 5 * Eigen::Matrix3d::Identity());
  }

  // The xy box of the spheres that overlap another.
  Eigen::Vector2d lo(INFINITY, INFINITY), hi(-INFINITY, -INFINITY);
  double r_min = INFINITY;
  for (int i = 0; i < n; ++i)
    for (int j = i + 1; j < n; ++j) {
      if ((c[i] - c[j]).norm() >= r[i] + r[j]) continue;
      for (int k : {i, j}) {
        lo = lo.cwiseMin(c[k].head<2>() - Eigen::Vector2d::Constant(r[k]));
        hi = hi.cwiseMax(c[k].head<2>() + Eigen::Vector2d::Constant(r[k]));
        r_min = std::min(r_min, r[k]);
      }
    }
  if (std::isfinite(r_min)) {
    // kColumnsPerRadius columns per smallest radius, but at most kMaxColumnTests column
    // and sphere tests in all: tiny spheres spread wide (a custom clump) would otherwise
    // ask for (extent / radius)^2 columns, beyond an int and beyond any wall time.
    const double h = r_min / kColumnsPerRadius;
    double cols[2] = {std::ceil((hi.x() - lo.x()) / h), std::ceil((hi.y() - lo.y()) / h)};
    while (cols[0] * cols[1] * n > kMaxColumnTests) {
      double& wider = cols[0] >= cols[1] ? cols[0] : cols[1];
      wider = std::max(1.0, std::ceil(wider / 2));
    }
    const int nx = static_cast<int>(cols[0]), ny = static_cast<int>(cols[1]);
    const double hx = (hi.x() - lo.x()) / nx, hy = (hi.y() - lo.y()) / ny, area = hx * hy;
    std::vector<std::pair<double, double>> seg;
    auto moments = [](double a, double b, double m[3]) {
      m[0] += b - a, m[1] += (b * b - a * a) / 2, m[2] += (b * b * b - a * a * a) / 3;
    };
    for (int ix = 0; ix < nx; ++ix)
      for (int iy = 0; iy < ny; ++iy) {
        const double x = lo.x() + (ix + 0.5) * hx, y = lo.y() + (iy + 0.5) * hy;
        seg.clear();
        for (int i = 0; i < n; ++i) {
          const double dx = x - c[i].x(), dy = y - c[i].y(), q = r[i] * r[i] - dx * dx - dy * dy;
          if (q > 0) seg.emplace_back(c[i].z() - std::sqrt(q), c[i].z() + std::sqrt(q));
        }
        if (seg.size() < 2) continue;
        std::sort(seg.begin(), seg.end());
        double extra[3] = {0, 0, 0}, merged[3] = {0, 0, 0};  // sum of intervals, their union
        double a = seg[0].first, b = seg[0].second;
        for (const auto& [s0, s1] : seg) {
          moments(s0, s1, extra);
          if (s0 > b) moments(a, b, merged), a = s0;
          b = std::max(b, s1);
        }
        moments(a, b, merged);
        const double m0 = area * (extra[0] - merged[0]), m1 = area * (extra[1] - merged[1]),
                     m2 = area * (extra[2] - merged[2]);
        volume -= m0;
        first -= Vec3(x * m0, y * m0, m1);
        Eigen::Matrix3d s;
        s << x * x * m0, x * y * m0, x * m1, x * y * m0, y * y * m0, y * m1, x * m1, y * m1, m2;
        second -= s;
      }
  }
  UnionMassProperties u;
  u.volume = volume;
  u.centre = first / volume;
  const Eigen::Matrix3d central = second - volume * u.centre * u.centre.transpose();
  u.inertia = central.trace() * Eigen::Matrix3d::Identity() - central;
  return u;
}

void shape_spheres(const ParticlesSpec& p, std::vector<Vec3>& c, std::vector<double>& r) {
  c.clear(), r.clear();
  const double s = p.spacing_d;
  if (p.shape == "sphere") {
    c.push_back(Vec3::Zero());
  } else if (p.shape == "dimer" || p.shape == "rod") {
    const int n = p.shape == "dimer" ? 2 : p.rod_spheres;
    for (int k = 0; k < n; ++k) c.push_back(Vec3(0, 0, (k - 0.5 * (n - 1)) * s));
  } else if (p.shape == "plate" && p.plate_kind == "triangle") {
    for (int k = 0; k < 3; ++k) {
      const double a = std::numbers::pi / 2 + k * 2 * std::numbers::pi / 3;
      c.push_back(s / std::sqrt(3.0) * Vec3(std::cos(a), std::sin(a), 0));
    }
  } else if (p.shape == "plate") {
    c.push_back(Vec3::Zero());
    for (int k = 0; k < 6; ++k) {
      const double a = k * std::numbers::pi / 3;
      c.push_back(s * Vec3(std::cos(a), std::sin(a), 0));
    }
  } else {
    assert(p.shape == "custom" && !p.custom_spheres.empty());
    for (const CustomSphere& k : p.custom_spheres) {
      c.push_back(Vec3(k.offset_d[0], k.offset_d[1], k.offset_d[2]));
      r.push_back(k.radius_d);
    }
  }
  r.resize(c.size(), 0.5);
}

ClumpShape clump_shape(const ParticlesSpec& p) {
  std::vector<Vec3> c;
  std::vector<double> r;
  shape_spheres(p, c, r);
  const UnionMassProperties u = union_mass_properties(c, r);
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(u.inertia);
  Eigen::Matrix3d axes = eig.eigenvectors();  // columns: principal axes in the shape frame
  if (axes.determinant() < 0) axes.col(2) = -axes.col(2);
  ClumpShape k;
  for (size_t i = 0; i < c.size(); ++i) k.offset.push_back(axes.transpose() * (c[i] - u.centre));
  k.radius = r;
  const Vec3 e(p.easy_axis_body[0], p.easy_axis_body[1], p.easy_axis_body[2]);
  k.easy_axis = (axes.transpose() * e).normalized();
  k.volume = u.volume;
  k.inertia = eig.eigenvalues();
  return k;
}

}  // namespace magalign
