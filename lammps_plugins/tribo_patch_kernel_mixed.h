/* ----------------------------------------------------------------------
   Mixed-precision patch-patch Coulomb forces of one grain with its
   neighbours (pair coul/patch `precision mixed`; no LAMMPS dependency).
   The same forces as grain_patch_forces (tribo_patch_kernel.h), computed
   as LAMMPS' INTEL and GPU packages do in mixed mode:
   - patch positions are offsets from their grain's centre in float32
     (|offset| = R, so their rounding is ~6e-8 R whatever the box size);
     the centre distance of a grain pair is taken in double, then rounded:
     a patch pair's separation is exact to ~1e-7 of the grain radius;
   - distances and forces in float32, 16 lanes of AVX-512 (two patches a,
     a' of grain i against the 8 patches of a block of j), 1/sqrt by the
     14-bit estimate and one Newton step (relative error ~6e-9, below
     float rounding);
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

// per patch a of grain i: its force over the lanes of the neighbours' blocks, float32
struct alignas(32) LaneForceF {
  float x[LANES], y[LANES], z[LANES];
};

#if TRIBODEM_AVX512_PATH
// horizontal halves of a 16-lane vector added: lanes 0-7 + lanes 8-15
__attribute__((target("avx512f,avx512dq,avx512vl,avx2,fma"))) inline __m256 fold_halves(__m512 v)
{
  return _mm256_add_ps(_mm512_castps512_ps256(v), _mm512_extractf32x8_ps(v, 1));
}

// Forces between the patches of grain i (float blocks ib0..ib1-1, centre xi) and those of its
// neighbours reach[0..nreach-1] (their centres in double), added in double to forces[] (+F on
// i's patches, -F on the neighbours'); with EFLAG the grain-pair energies go to epair[r].
// acc: scratch of (ib1 - ib0) * LANES rows. Hard and shifted cut-offs.
template <int STYLE, bool SOFT, bool EFLAG>
__attribute__((target("avx512f,avx512dq,avx512vl,avx2,fma"))) void grain_patch_forces_mixed(
    const PatchBlockF *__restrict blocks, ForceBlock *__restrict forces, int ib0, int ib1, const double *xi,
    const ReachTerms *__restrict reach, int nreach, double ke, double *__restrict epair,
    LaneForceF *__restrict acc)
{
  static_assert(STYLE == CUT_HARD || STYLE == CUT_SHIFTED, "mixed precision: hard and shifted cut-offs");
  const int npa = (ib1 - ib0) * LANES;
  for (int a = 0; a < npa; a++)
    for (int l = 0; l < LANES; l++) acc[a].x[l] = acc[a].y[l] = acc[a].z[l] = 0.0f;
  const float kef = static_cast<float>(ke);
  for (int r = 0; r < nreach; r++) {
    const ReachTerms &t = reach[r];
    // j's centre relative to i's, in double, then rounded: the patch separations keep ~1e-7 R
    const float dcx = static_cast<float>(t.cx - xi[0]), dcy = static_cast<float>(t.cy - xi[1]),
                dcz = static_cast<float>(t.cz - xi[2]);
    const __m256 cx8 = _mm256_set1_ps(dcx), cy8 = _mm256_set1_ps(dcy), cz8 = _mm256_set1_ps(dcz);
    const PairLaw &law = *t.law;
    const __m256 reach2 = _mm256_set1_ps(static_cast<float>(law.reach2));
    const __m512 rc2 = _mm512_set1_ps(static_cast<float>(law.rc2)), eps2 = _mm512_set1_ps(static_cast<float>(law.eps2));
    __m512 el = _mm512_setzero_ps();
    for (int B = t.b0; B < t.b1; B++) {
      const PatchBlockF &pb = blocks[B];
      // j's patches relative to i's centre, in both halves
      const __m512 bx = _mm512_broadcast_f32x8(_mm256_add_ps(_mm256_load_ps(pb.x), cx8));
      const __m512 by = _mm512_broadcast_f32x8(_mm256_add_ps(_mm256_load_ps(pb.y), cy8));
      const __m512 bz = _mm512_broadcast_f32x8(_mm256_add_ps(_mm256_load_ps(pb.z), cz8));
      const __m512 bq = _mm512_broadcast_f32x8(_mm256_load_ps(pb.q));
      __m512 fbx = _mm512_setzero_ps(), fby = _mm512_setzero_ps(), fbz = _mm512_setzero_ps();
      for (int A = ib0; A < ib1; A++) {
        const PatchBlockF &pa = blocks[A];
        const __m256 ax8 = _mm256_load_ps(pa.x), ay8 = _mm256_load_ps(pa.y), az8 = _mm256_load_ps(pa.z);
        // which of this block's patches reach j (unused lanes are far: never)
        const __m256 ex = _mm256_sub_ps(ax8, cx8), ey = _mm256_sub_ps(ay8, cy8), ez = _mm256_sub_ps(az8, cz8);
        const __m256 d2 = _mm256_fmadd_ps(ez, ez, _mm256_fmadd_ps(ey, ey, _mm256_mul_ps(ex, ex)));
        unsigned m = static_cast<unsigned>(_mm256_movemask_ps(_mm256_cmp_ps(d2, reach2, _CMP_LE_OQ)));
        const __m512 ax = _mm512_castps256_ps512(ax8), ay = _mm512_castps256_ps512(ay8),
                     az = _mm512_castps256_ps512(az8);
        const __m512 aq = _mm512_castps256_ps512(_mm256_mul_ps(_mm256_load_ps(pa.q), _mm256_set1_ps(kef)));
        LaneForceF *accA = acc + (A - ib0) * LANES;
        while (m) {
          // two patches a1, a2 in the two halves (a lone last patch: the upper half masked off)
          const int a1 = __builtin_ctz(m);
          m &= m - 1;
          const int a2 = m ? __builtin_ctz(m) : a1;
          const __mmask16 half = m ? 0xFFFF : 0x00FF;
          m &= m - 1;
          const __m512i idx = _mm512_mask_set1_epi32(_mm512_set1_epi32(a1), 0xFF00, a2);
          const __m512 dx = _mm512_sub_ps(_mm512_permutexvar_ps(idx, ax), bx);
          const __m512 dy = _mm512_sub_ps(_mm512_permutexvar_ps(idx, ay), by);
          const __m512 dz = _mm512_sub_ps(_mm512_permutexvar_ps(idx, az), bz);
          const __m512 r2 = _mm512_fmadd_ps(dz, dz, _mm512_fmadd_ps(dy, dy, _mm512_mul_ps(dx, dx)));
          const __mmask16 inside = _mm512_mask_cmp_ps_mask(half, r2, rc2, _CMP_LT_OQ);
          __m512 fs, e;
          vector_law<VecFloat, STYLE, SOFT>(r2, eps2, _mm512_mul_ps(_mm512_permutexvar_ps(idx, aq), bq), law.shift,
                                            fs, e);
          const __m512 f = _mm512_maskz_mov_ps(inside, fs);
          const __m512 gx = _mm512_mul_ps(f, dx), gy = _mm512_mul_ps(f, dy), gz = _mm512_mul_ps(f, dz);
          fbx = _mm512_sub_ps(fbx, gx);
          fby = _mm512_sub_ps(fby, gy);
          fbz = _mm512_sub_ps(fbz, gz);
          // lanes 0-7 act on a1, 8-15 on a2 (zero for a lone patch)
          LaneForceF &f1 = accA[a1];
          LaneForceF &f2 = accA[a2];
          _mm256_store_ps(f1.x, _mm256_add_ps(_mm256_load_ps(f1.x), _mm512_castps512_ps256(gx)));
          _mm256_store_ps(f1.y, _mm256_add_ps(_mm256_load_ps(f1.y), _mm512_castps512_ps256(gy)));
          _mm256_store_ps(f1.z, _mm256_add_ps(_mm256_load_ps(f1.z), _mm512_castps512_ps256(gz)));
          _mm256_store_ps(f2.x, _mm256_add_ps(_mm256_load_ps(f2.x), _mm512_extractf32x8_ps(gx, 1)));
          _mm256_store_ps(f2.y, _mm256_add_ps(_mm256_load_ps(f2.y), _mm512_extractf32x8_ps(gy, 1)));
          _mm256_store_ps(f2.z, _mm256_add_ps(_mm256_load_ps(f2.z), _mm512_extractf32x8_ps(gz, 1)));
          if (EFLAG) el = _mm512_add_ps(el, _mm512_maskz_mov_ps(inside, e));
        }
      }
      // this grain pair's force on j's block: float sum over at most a few patches, then double
      ForceBlock &fb = forces[B];
      const __m512d gxd = _mm512_cvtps_pd(fold_halves(fbx)), gyd = _mm512_cvtps_pd(fold_halves(fby)),
                    gzd = _mm512_cvtps_pd(fold_halves(fbz));
      _mm512_store_pd(fb.x, _mm512_add_pd(_mm512_load_pd(fb.x), gxd));
      _mm512_store_pd(fb.y, _mm512_add_pd(_mm512_load_pd(fb.y), gyd));
      _mm512_store_pd(fb.z, _mm512_add_pd(_mm512_load_pd(fb.z), gzd));
    }
    if (EFLAG) {
      alignas(64) float lanes[2 * LANES];
      _mm512_store_ps(lanes, el);
      double sum = 0.0;
      for (int l = 0; l < 2 * LANES; l++) sum += lanes[l];
      epair[r] += sum;
    }
  }
  // each patch of i: its lanes summed in double
  for (int a = 0; a < npa; a++) {
    double sx = 0.0, sy = 0.0, sz = 0.0;
    for (int l = 0; l < LANES; l++) {
      sx += acc[a].x[l];
      sy += acc[a].y[l];
      sz += acc[a].z[l];
    }
    ForceBlock &f = forces[ib0 + a / LANES];
    f.x[a % LANES] += sx;
    f.y[a % LANES] += sy;
    f.z[a % LANES] += sz;
  }
}
#endif

}    // namespace TriboDEM

#endif
