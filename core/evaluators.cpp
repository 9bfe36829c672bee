#include "evaluators.hpp"

namespace magalign {
namespace {

// The dipole kernel over a batch (the partners' moments in q), in an AVX-512 or AVX2 clone
// where the CPU has one. No clone uses fused multiply-add (-ffp-contract=off), so all give
// the same bits.
MAGALIGN_TARGET_CLONES("avx512f", "avx2", "default") void dipole_batch(PairBatch& b, double ix, double iy,
                                                                    double iz) {
  for (int p = 0; p < b.n; ++p) {
    const auto o = DipoleDipole::kernel(b.rx[p], b.ry[p], b.rz[p], ix, iy, iz, b.qx[p], b.qy[p], b.qz[p]);
    b.fx[p] = o.fx, b.fy[p] = o.fy, b.fz[p] = o.fz;
    b.tix[p] = o.tix, b.tiy[p] = o.tiy, b.tiz[p] = o.tiz;
    b.tjx[p] = o.tjx, b.tjy[p] = o.tjy, b.tjz[p] = o.tjz, b.u[p] = o.u;
  }
}

}  // namespace

void DipolePairs::evaluate(int i, PairBatch& b) const {
  const Vec3& m = partner_vector[i];
  dipole_batch(b, m.x(), m.y(), m.z());
}

}  // namespace magalign
