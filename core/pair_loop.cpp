#include "pair_loop.hpp"

namespace magalign {

// In an AVX2 clone where the CPU has one (as the dipole kernel): adds only, so both clones
// give the same bits.
MAGALIGN_TARGET_CLONES("avx2", "default") void accumulate_pairs(const PairBatch& b, int begin, RowSums& row,
                                                                Vec3* f, Vec3* t, double& energy) {
  for (int p = 0; p < b.n; ++p) {
    if (b.i[p] != row.i) {  // a new row: the last one's owner gets its sum
      if (row.i >= 0) f[row.i - begin] += row.f, t[row.i - begin] += row.t;
      row = {b.i[p], Vec3::Zero(), Vec3::Zero()};
    }
    const Vec3 force(b.fx[p], b.fy[p], b.fz[p]);
    row.f += force;
    f[b.at[p]] -= force;
    row.t += Vec3(b.tix[p], b.tiy[p], b.tiz[p]);
    t[b.at[p]] += Vec3(b.tjx[p], b.tjy[p], b.tjz[p]);
    energy += b.u[p];
  }
}

// A loop without a branch per pair, on plain arrays in vector clones (moves and a
// subtraction only: the same bits in every clone).
MAGALIGN_TARGET_CLONES("avx512f", "avx2", "default")
void gather_row(PairBatch& __restrict b, int i, int k, int take, const Vec3* x, const int* __restrict partner,
                const int* __restrict at, const Vec3* q) {
  const double* __restrict xs = x->data();
  const double xi = xs[3 * i], yi = xs[3 * i + 1], zi = xs[3 * i + 2];
  const int p0 = b.n;
  for (int c = 0; c < take; ++c) {
    const int p = p0 + c, j = partner[k + c];
    b.i[p] = i, b.j[p] = j, b.k[p] = k + c, b.at[p] = at[k + c];
    const double rx = xi - xs[3 * j], ry = yi - xs[3 * j + 1], rz = zi - xs[3 * j + 2];
    b.rx[p] = rx, b.ry[p] = ry, b.rz[p] = rz, b.r2[p] = (rx * rx + ry * ry) + rz * rz;
  }
  if (q) {
    const double* __restrict qs = q->data();
    const double qix = qs[3 * i], qiy = qs[3 * i + 1], qiz = qs[3 * i + 2];
    for (int c = 0; c < take; ++c) {
      const int p = p0 + c, j = partner[k + c];
      b.px[p] = qix, b.py[p] = qiy, b.pz[p] = qiz;
      b.qx[p] = qs[3 * j], b.qy[p] = qs[3 * j + 1], b.qz[p] = qs[3 * j + 2];
    }
  }
  b.n += take;
}

}  // namespace magalign
