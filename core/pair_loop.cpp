#include "pair_loop.hpp"

namespace magalign {

// In an AVX2 clone where the CPU has one (as the dipole kernel): adds only, so both clones
// give the same bits.
MAGALIGN_TARGET_CLONES("avx2", "default") void accumulate_pairs(const PairBatch& b, Vec3& fi, Vec3& ti,
                                                                        Vec3* f, Vec3* t, double& energy) {
  for (int p = 0; p < b.n; ++p) {
    const Vec3 force(b.fx[p], b.fy[p], b.fz[p]);
    fi += force;
    f[b.at[p]] -= force;
    ti += Vec3(b.tix[p], b.tiy[p], b.tiz[p]);
    t[b.at[p]] += Vec3(b.tjx[p], b.tjy[p], b.tjz[p]);
    energy += b.u[p];
  }
}

}  // namespace magalign
