#include "evaluators.hpp"

namespace magalign {
namespace {

// The dipole kernel over a batch (the owners' moments in p, the partners' in q), in an
// AVX-512 or AVX2 clone where the CPU has one. No clone uses fused multiply-add
// (-ffp-contract=off), so all give the same bits.
MAGALIGN_TARGET_CLONES("avx512f", "avx2", "default") void dipole_batch(PairBatch& b) {
  for (int p = 0; p < b.n; ++p) {
    const auto o = DipoleDipole::kernel(b.rx[p], b.ry[p], b.rz[p], b.px[p], b.py[p], b.pz[p], b.qx[p], b.qy[p], b.qz[p]);
    b.fx[p] = o.fx, b.fy[p] = o.fy, b.fz[p] = o.fz;
    b.tix[p] = o.tix, b.tiy[p] = o.tiy, b.tiz[p] = o.tiz;
    b.tjx[p] = o.tjx, b.tjy[p] = o.tjy, b.tjz[p] = o.tjz, b.u[p] = o.u;
  }
}

template <bool law>
[[gnu::always_inline]] inline void contact_lanes(const HertzContact::Params p, double dt, ContactBatch& __restrict c) {
  const int n = c.n;
  for (int e = 0; e < n; ++e) {
    const auto o = HertzContact::kernel(p, law, c.nx[e], c.ny[e], c.nz[e], c.delta[e], c.li[e], c.lj[e], c.r_eff[e],
                                        c.m_eff[e], c.vix[e], c.viy[e], c.viz[e], c.vjx[e], c.vjy[e], c.vjz[e],
                                        c.wix[e], c.wiy[e], c.wiz[e], c.wjx[e], c.wjy[e], c.wjz[e], c.hx[e], c.hy[e],
                                        c.hz[e], dt);
    c.fx[e] = o.fx, c.fy[e] = o.fy, c.fz[e] = o.fz;
    c.tix[e] = o.tix, c.tiy[e] = o.tiy, c.tiz[e] = o.tiz, c.tjx[e] = o.tjx, c.tjy[e] = o.tjy, c.tjz[e] = o.tjz;
    c.u[e] = o.u, c.fn[e] = o.fn, c.sliding[e] = o.sliding;
    c.hx[e] = o.hx, c.hy[e] = o.hy, c.hz[e] = o.hz;
  }
}

}  // namespace

MAGALIGN_TARGET_CLONES("avx512f", "avx2", "default")
void contact_batch(const HertzContact::Params& law, double dt, ContactBatch& c) {
  if (law.eta > 0) contact_lanes<true>(law, dt, c);
  else contact_lanes<false>(law, dt, c);
}

MAGALIGN_TARGET_CLONES("avx512f", "avx2", "default")
void pair_geometry(bool lever_at_radius, const PairBatch& __restrict b, ContactBatch& __restrict c) {
  const int n = b.n;
  for (int p = 0; p < n; ++p) {
    const double ri = c.ri[p], rj = c.rj[p], mi = c.mi[p], mj = c.mj[p];
    const double reach = ri + rj;
    const double dist = std::sqrt(b.r2[p]);
    const double delta = reach - dist;
    const double inset = select(lever_at_radius, 0.0, 0.5 * delta);
    c.nx[p] = b.rx[p] / dist, c.ny[p] = b.ry[p] / dist, c.nz[p] = b.rz[p] / dist, c.delta[p] = delta;
    c.li[p] = ri - inset, c.lj[p] = rj - inset, c.r_eff[p] = ri * rj / reach, c.m_eff[p] = mi * mj / (mi + mj);
  }
}

void DipolePairs::evaluate(PairBatch& b) const { dipole_batch(b); }

}  // namespace magalign
