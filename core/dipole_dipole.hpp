// Point dipole-dipole interaction: SPEC §3, paper eqs. 3-4 with the prefactor corrected to
// mu0/(4 pi). Stateless and symmetric in use: the caller applies -force to j.
#pragma once

#include "vec.hpp"

namespace magalign {

inline constexpr double kMu0Over4Pi = 1e-7;  // T m / A

struct DipoleDipole {
  struct Result {
    Vec3 force;     // on i; j gets -force
    Vec3 torque_i;  // m_i x B_j(x_i)
    Vec3 torque_j;  // m_j x B_i(x_j)
    double energy;
  };

  // r = x_i - x_j (m), m_i and m_j in A m^2.
  static Result evaluate(const Vec3& r, const Vec3& m_i, const Vec3& m_j) {
    const double r2 = r.squaredNorm();
    const double inv_r = 1.0 / std::sqrt(r2);
    const Vec3 rh = r * inv_r;
    const double a = m_i.dot(rh), b = m_j.dot(rh), c = m_i.dot(m_j);
    const double pre = kMu0Over4Pi * inv_r * inv_r * inv_r;
    Result res;
    res.energy = pre * (c - 3.0 * a * b);
    res.force = (3.0 * pre * inv_r) * (a * m_j + b * m_i + (c - 5.0 * a * b) * rh);
    const Vec3 mixmj = m_i.cross(m_j);
    res.torque_i = pre * (3.0 * b * m_i.cross(rh) - mixmj);
    res.torque_j = pre * (3.0 * a * m_j.cross(rh) + mixmj);
    return res;
  }
};

// Torque and Zeeman energy of a moment in the applied field (SPEC §2, paper eq. 5).
struct FieldTorque {
  struct Result {
    Vec3 torque;
    double energy;
  };
  static Result evaluate(const Vec3& m, const Vec3& B) { return {m.cross(B), -m.dot(B)}; }
};

}  // namespace magalign
