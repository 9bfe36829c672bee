#include "evaluators.hpp"

namespace magalign {
namespace {

// The dipole kernel over a batch (the owners' moments in p, the partners' in q), in an
// AVX-512 or AVX2 clone where the CPU has one. No clone uses fused multiply-add
// (-ffp-contract=off), so all give the same bits.
// Pairs at or beyond the cutoff get zeros.
MAGALIGN_TARGET_CLONES("avx512f", "avx2", "default") void dipole_batch(PairBatch& b, double cutoff2) {
  for (int p = 0; p < b.n; ++p) {
    const auto o = DipoleDipole::kernel(b.rx[p], b.ry[p], b.rz[p], b.px[p], b.py[p], b.pz[p], b.qx[p], b.qy[p], b.qz[p]);
    const bool in = b.r2[p] < cutoff2;
    b.fx[p] = select(in, o.fx, 0.0), b.fy[p] = select(in, o.fy, 0.0), b.fz[p] = select(in, o.fz, 0.0);
    b.tix[p] = select(in, o.tix, 0.0), b.tiy[p] = select(in, o.tiy, 0.0), b.tiz[p] = select(in, o.tiz, 0.0);
    b.tjx[p] = select(in, o.tjx, 0.0), b.tjy[p] = select(in, o.tjy, 0.0), b.tjz[p] = select(in, o.tjz, 0.0);
    b.u[p] = select(in, o.u, 0.0);
  }
}

template <bool law>
[[gnu::always_inline]] inline void contact_lanes(const HertzContact::Params p, bool lever_at_radius, double dt,
                                                 PairBatch& __restrict b, ContactBatch& __restrict c) {
  const int n = b.n;
  for (int k = 0; k < n; ++k) {
    const double ri = c.ri[k], rj = c.rj[k], mi = c.mi[k], mj = c.mj[k];
    const double reach = ri + rj;
    const double dist = std::sqrt(b.r2[k]);
    const double delta = reach - dist;
    const double inset = select(lever_at_radius, 0.0, 0.5 * delta);
    const double nx = b.rx[k] / dist, ny = b.ry[k] / dist, nz = b.rz[k] / dist;
    const double r_eff = ri * rj / reach, m_eff = mi * mj / (mi + mj);
    const auto o = HertzContact::kernel(p, law, nx, ny, nz, delta, ri - inset, rj - inset, r_eff, m_eff, c.vix[k],
                                        c.viy[k], c.viz[k], c.vjx[k], c.vjy[k], c.vjz[k], c.wix[k], c.wiy[k],
                                        c.wiz[k], c.wjx[k], c.wjy[k], c.wjz[k], c.hx[k], c.hy[k], c.hz[k], dt);
    b.fx[k] = o.fx, b.fy[k] = o.fy, b.fz[k] = o.fz;
    b.tix[k] = o.tix, b.tiy[k] = o.tiy, b.tiz[k] = o.tiz, b.tjx[k] = o.tjx, b.tjy[k] = o.tjy, b.tjz[k] = o.tjz;
    b.u[k] = o.u;
    c.hx[k] = o.hx, c.hy[k] = o.hy, c.hz[k] = o.hz;
    c.nx[k] = nx, c.ny[k] = ny, c.nz[k] = nz, c.delta[k] = delta, c.r_eff[k] = r_eff, c.m_eff[k] = m_eff;
    c.fn[k] = o.fn, c.sliding[k] = o.sliding;
  }
}

}  // namespace

MAGALIGN_TARGET_CLONES("avx512f", "avx2", "default")
void contact_batch(const HertzContact::Params& law, bool lever_at_radius, double dt, PairBatch& b, ContactBatch& c) {
  if (law.eta > 0) contact_lanes<true>(law, lever_at_radius, dt, b, c);
  else contact_lanes<false>(law, lever_at_radius, dt, b, c);
}

void DipolePairs::evaluate(PairBatch& b) const { dipole_batch(b, cutoff2); }

}  // namespace magalign
