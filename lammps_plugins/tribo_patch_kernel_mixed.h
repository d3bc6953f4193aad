/* ----------------------------------------------------------------------
   Mixed-precision patch-patch Coulomb forces of one grain with its
   neighbours (pair coul/patch `precision mixed`; no LAMMPS dependency).
   The same forces as grain_patch_forces (tribo_patch_kernel.h), computed
   as LAMMPS' INTEL and GPU packages do in mixed mode:
   - patch positions are offsets from their grain's centre in float32
     (|offset| = R, so their rounding is ~6e-8 R whatever the box size);
     the centre distance of a grain pair is taken in double, then rounded:
     a patch pair's separation is exact to ~1e-7 of the grain radius;
   - distances and forces in float32, 8 lanes (a patch a of grain i
     against the 8 patches of a block of j, 256-bit AVX-512VL operations),
     1/sqrt by the 14-bit estimate and one Newton step (relative error
     ~6e-9, below float rounding);
   - sums in float32 only over a few terms (one grain pair's patches, or
     one lane's few neighbours), then accumulated per patch in double.
   Which patches of i can reach j (|r_a - r_j| <= r_cut + R_j) is tested
   for the 8 patches of a block at once (a mask), not pair by pair.
   The error against the double kernel is measured and tested
   (docs/pair_coul_patch.md, "Precision").
------------------------------------------------------------------------- */

#ifndef TRIBODEM_TRIBO_PATCH_KERNEL_MIXED_H
#define TRIBODEM_TRIBO_PATCH_KERNEL_MIXED_H

#include "tribo_patch_kernel.h"

#include <vector>

namespace TriboDEM {

// a block of LANES patches as offsets from the grain's centre, float32 (unused lanes: far, q = 0)
struct alignas(32) PatchBlockF {
  float x[LANES], y[LANES], z[LANES], q[LANES];
};
constexpr float FAR_LANE_F = 1.0e18f;    // squared still finite in float

// a patch of grain i: its force over the lanes of the neighbours' blocks, float32
struct alignas(32) LaneForceF {
  float x[LANES], y[LANES], z[LANES];
};

#if TRIBODEM_VECTOR_PATHS
// Forces between the patches of grain i (float blocks ib0..ib1-1, centre xi) and those of its
// neighbours reach[0..nreach-1] (their centres in double), added in double to forces[] (+F on
// i's patches, -F on the neighbours'); with EFLAG the grain-pair energies go to epair[r]. Hard and
// shifted cut-offs. The double kernel's structure and order (tribo_patch_kernel.h) in 8 float lanes.
template <int STYLE, bool SOFT, bool EFLAG>
TRIBODEM_AVX512 void grain_patch_forces_mixed(const PatchBlockF *__restrict blocks, ForceBlock *__restrict forces,
                                              int ib0, int ib1, const double *xi, const ReachTerms *__restrict reach,
                                              int nreach, double ke, double *__restrict epair)
{
  static_assert(STYLE == CUT_HARD || STYLE == CUT_SHIFTED, "mixed precision: hard and shifted cut-offs");
  using V = VecFloat8;
  for (int A = ib0; A < ib1; A++) {
    const PatchBlockF &pa = blocks[A];
    const __m256 ax = _mm256_load_ps(pa.x), ay = _mm256_load_ps(pa.y), az = _mm256_load_ps(pa.z);
    alignas(32) float kq[LANES];
    _mm256_store_ps(kq, _mm256_mul_ps(_mm256_set1_ps(static_cast<float>(ke)), _mm256_load_ps(pa.q)));
    LaneForceF acc[LANES];    // acc[la]: the force on patch la, lane by lane of its partners' blocks
    for (int la = 0; la < LANES; la++) acc[la] = LaneForceF{};
    for (int r = 0; r < nreach; r++) {
      const ReachTerms &t = reach[r];
      const PairLaw &law = *t.law;
      // j's centre relative to i's, in double, then rounded: the patch separations keep ~1e-7 R
      const __m256 cx = V::set1(t.cx - xi[0]), cy = V::set1(t.cy - xi[1]), cz = V::set1(t.cz - xi[2]);
      const unsigned in_reach = avx512::reach_mask<V>(ax, ay, az, cx, cy, cz, V::set1(law.reach2));
      if (!in_reach) continue;
      const __m256 rc2 = V::set1(law.rc2), eps2 = V::set1(law.eps2);
      __m256 el = _mm256_setzero_ps();
      for (int B = t.b0; B < t.b1; B++) {
        const PatchBlockF &pb = blocks[B];
        // j's patches relative to i's centre
        const __m256 bx = _mm256_add_ps(_mm256_load_ps(pb.x), cx), by = _mm256_add_ps(_mm256_load_ps(pb.y), cy),
                     bz = _mm256_add_ps(_mm256_load_ps(pb.z), cz), bq = _mm256_load_ps(pb.q);
        // the force on the block's patches: a float sum over this grain pair's few rows
        __m256 fbx = _mm256_setzero_ps(), fby = _mm256_setzero_ps(), fbz = _mm256_setzero_ps();
        for (unsigned m = in_reach; m; m &= m - 1) {
          const int la = __builtin_ctz(m);
          float *const fa[3] = {acc[la].x, acc[la].y, acc[la].z};
          avx512::patch_row<V, STYLE, SOFT, EFLAG>(pa.x[la], pa.y[la], pa.z[la], kq[la], bx, by, bz, bq, rc2, eps2, law.shift,
                                           fbx, fby, fbz, fa, el);
        }
        ForceBlock &fb = forces[B];
        _mm512_store_pd(fb.x, _mm512_add_pd(_mm512_load_pd(fb.x), _mm512_cvtps_pd(fbx)));
        _mm512_store_pd(fb.y, _mm512_add_pd(_mm512_load_pd(fb.y), _mm512_cvtps_pd(fby)));
        _mm512_store_pd(fb.z, _mm512_add_pd(_mm512_load_pd(fb.z), _mm512_cvtps_pd(fbz)));
      }
      if (EFLAG) epair[r] += avx512::lane_sum<V>(el);
    }
    // each patch of i: its lanes summed in double
    add_patch_sums(acc, forces[A]);
  }
}
#endif

}    // namespace TriboDEM

#endif
