// The force loops, written once (HOOMD-blue's PotentialPair idea). pair_loop walks a half
// neighbour list, asks an evaluator which listed pairs interact, has it evaluate them a batch
// at a time, and applies Newton's third law and the accumulation; one_body_loop hands the
// spheres an evaluator of a force on one body (a wall, an applied field) acts on to it.
// The evaluators are in core/evaluators.hpp; docs/extending.md shows how to add one.
#pragma once

#include <algorithm>

#include "neighbour_grid.hpp"
#include "vec.hpp"

// A kernel in clones for the CPU's vector units, chosen at run time (the loader calls a
// resolver). ThreadSanitizer's instrumentation of that resolver runs before the sanitizer has
// started and crashes the program, so a TSan build has the default version only.
#if defined(__SANITIZE_THREAD__)
#define MAGALIGN_TARGET_CLONES(...)
#else
#define MAGALIGN_TARGET_CLONES(...) __attribute__((target_clones(__VA_ARGS__)))
#endif

namespace magalign {

// Interacting pairs gathered into plain arrays, a batch at a time across the rows of the
// loop, so that an evaluator can vectorise over them, and what the evaluator made of each.
struct PairBatch {
  static constexpr int kSize = 64;
  int n = 0;                                       // pairs held
  int i[kSize];                                    // owner (pairs in list order: by owner, then partner)
  int j[kSize];                                    // partner
  int k[kSize];                                    // its slot in the list (for per-pair history)
  int at[kSize];                                   // the partner's entry in the sums f and t
  double rx[kSize], ry[kSize], rz[kSize], r2[kSize];  // r = x_i - x_j, m; |r|^2
  // The owner's and the partner's per-sphere vectors, for an evaluator that asks for them (a
  // dipole's moment; HOOMD-blue's needsCharge), gathered with the pair so that the
  // evaluation can vectorise.
  double px[kSize], py[kSize], pz[kSize];  // the owner's
  double qx[kSize], qy[kSize], qz[kSize];  // the partner's
  // Filled by the evaluator: the force on i (j gets minus it), the torques on i and on j,
  // the pair's energy.
  double fx[kSize], fy[kSize], fz[kSize];
  double tix[kSize], tiy[kSize], tiz[kSize], tjx[kSize], tjy[kSize], tjz[kSize];
  double u[kSize];

  void set(int p, const Vec3& force, const Vec3& torque_i, const Vec3& torque_j, double energy) {
    fx[p] = force.x(), fy[p] = force.y(), fz[p] = force.z();
    tix[p] = torque_i.x(), tiy[p] = torque_i.y(), tiz[p] = torque_i.z();
    tjx[p] = torque_j.x(), tjy[p] = torque_j.y(), tjz[p] = torque_j.z();
    u[p] = energy;
  }
};

// A pair evaluator provides
//   bool interacts(int i, int j, int k, double r2);  // the pair at list slot k, |x_i - x_j|^2 = r2
//   void evaluate(PairBatch& b);                    // fill the outputs of b's n pairs
//   const Vec3* partner_vector;                     // (n_spheres x 3) to gather into p and q, or nullptr
// interacts may update the pair's history (a contact that has parted forgets its spring).

// The sums of the row being added up: its owner and what its pairs gave it so far.
struct RowSums {
  int i = -1;
  Vec3 f = Vec3::Zero(), t = Vec3::Zero();
};

// Adds each pair's contributions in list order, and each owner's own sum once its row is
// done (row.i < 0: none yet), so that the result does not depend on the batch size or on how
// an evaluator vectorises (pair_loop.cpp). Sphere i's entry in f and t is i - begin.
void accumulate_pairs(const PairBatch& b, int begin, RowSums& row, Vec3* f, Vec3* t, double& energy);

template <class Pair>
void flush_pairs(Pair& pair, PairBatch& b, int begin, RowSums& row, Vec3* f, Vec3* t, double& energy) {
  pair.evaluate(b);
  accumulate_pairs(b, begin, row, f, t, energy);
  b.n = 0;
}

// Forces and torques of every interacting pair of `list` owned by the spheres begin ... end-1
// (positions x) added to f and t, their energies to `energy`. Sphere i's sums are at
// f[i - begin], the partner at list slot k's at f[at[k]]. The engine runs blocks of rows on
// threads, each into sums of its own: the block's spheres, then the partners beyond it.
template <class Pair>
void pair_loop(const NeighbourList& list, const Vec3* x, int begin, int end, Pair& pair, Vec3* f, Vec3* t,
               const int* at, double& energy) {
  PairBatch b;
  RowSums row;
  const int* start = list.start.data();
  const int* partner = list.j.data();
  const Vec3* q = pair.partner_vector;
  for (int i = begin; i < end; ++i) {
    const Vec3 xi = x[i];
    for (int k = start[i]; k < start[i + 1]; ++k) {
      const int j = partner[k];
      const Vec3 r = xi - x[j];
      const double r2 = r.squaredNorm();
      if (!pair.interacts(i, j, k, r2)) continue;
      const int p = b.n;
      b.i[p] = i, b.j[p] = j, b.k[p] = k, b.at[p] = at[k];
      b.rx[p] = r.x(), b.ry[p] = r.y(), b.rz[p] = r.z(), b.r2[p] = r2;
      if (q) b.px[p] = q[i].x(), b.py[p] = q[i].y(), b.pz[p] = q[i].z(), b.qx[p] = q[j].x(), b.qy[p] = q[j].y(), b.qz[p] = q[j].z();
      if (++b.n == PairBatch::kSize) flush_pairs(pair, b, begin, row, f, t, energy);
    }
  }
  if (b.n) flush_pairs(pair, b, begin, row, f, t, energy);
  if (row.i >= 0) f[row.i - begin] += row.f, t[row.i - begin] += row.t;
}

// A one-body evaluator provides
//   bool acts_on(int i) const;                                  // cheap: whether to evaluate i
//   void evaluate(int i, Vec3& f_i, Vec3& t_i, double& energy);  // adds its part for sphere i
// or in place of evaluate, for spheres in order (to vectorise over them)
//   void evaluate_batch(const int* take, int count, Vec3* f, Vec3* t, double& energy);
// The spheres it acts on are gathered a batch at a time by the cheap test alone, which then
// runs without the stores of the evaluation in between (most spheres touch no wall).
// Spheres begin ... end-1.
template <class Body>
void one_body_loop(int begin, int end, Body& body, Vec3* f, Vec3* t, double& energy) {
  constexpr int kSize = 64;
  int take[kSize];
  for (int start = begin; start < end; start += kSize) {
    const int stop = std::min(end, start + kSize);
    int count = 0;
    for (int i = start; i < stop; ++i) {
      take[count] = i;
      count += body.acts_on(i);
    }
    if constexpr (requires { body.evaluate_batch(take, count, f, t, energy); })
      body.evaluate_batch(take, count, f, t, energy);
    else
      for (int k = 0; k < count; ++k) body.evaluate(take[k], f[take[k]], t[take[k]], energy);
  }
}

}  // namespace magalign
