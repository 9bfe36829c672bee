// Point dipole-dipole interaction: SPEC §3, paper eqs. 3-4 with the prefactor corrected to
// mu0/(4 pi). Stateless and symmetric in use: the caller applies -force to j.
#pragma once

#include <cmath>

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

  // The kernel on plain numbers, so that the engine's batched pair loop can vectorise it.
  // r = x_i - x_j (m), m_i and m_j in A m^2.
  struct Terms {
    double fx, fy, fz, tix, tiy, tiz, tjx, tjy, tjz, u;
  };
  static inline Terms kernel(double rx, double ry, double rz, double ix, double iy, double iz,
                             double jx, double jy, double jz) {
    const double inv_r2 = 1.0 / (rx * rx + ry * ry + rz * rz);
    const double inv_r = std::sqrt(inv_r2);
    const double pre = kMu0Over4Pi * inv_r2 * inv_r;  // mu0 / (4 pi r^3)
    const double a = (ix * rx + iy * ry + iz * rz);      // (m_i . r^) r
    const double b = (jx * rx + jy * ry + jz * rz);      // (m_j . r^) r
    const double c = ix * jx + iy * jy + iz * jz;
    const double ab = a * b * inv_r2;
    const double fp = 3.0 * pre * inv_r2, fr = c - 5.0 * ab;
    const double cx = iy * jz - iz * jy, cy = iz * jx - ix * jz, cz = ix * jy - iy * jx;
    const double bi = 3.0 * b * inv_r2, aj = 3.0 * a * inv_r2;
    return {fp * (a * jx + b * ix + fr * rx),   fp * (a * jy + b * iy + fr * ry),
            fp * (a * jz + b * iz + fr * rz),   pre * (bi * (iy * rz - iz * ry) - cx),
            pre * (bi * (iz * rx - ix * rz) - cy), pre * (bi * (ix * ry - iy * rx) - cz),
            pre * (aj * (jy * rz - jz * ry) + cx), pre * (aj * (jz * rx - jx * rz) + cy),
            pre * (aj * (jx * ry - jy * rx) + cz), pre * (c - 3.0 * ab)};
  }

  static Result evaluate(const Vec3& r, const Vec3& m_i, const Vec3& m_j) {
    const Terms o = kernel(r.x(), r.y(), r.z(), m_i.x(), m_i.y(), m_i.z(), m_j.x(), m_j.y(), m_j.z());
    return {Vec3(o.fx, o.fy, o.fz), Vec3(o.tix, o.tiy, o.tiz), Vec3(o.tjx, o.tjy, o.tjz), o.u};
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
