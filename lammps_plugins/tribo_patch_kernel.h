/* ----------------------------------------------------------------------
   Patch-patch Coulomb forces of one grain with its neighbours, vectorised
   over blocks of LANES patches (used by pair coul/patch; no LAMMPS
   dependency). The law per patch pair is patch_kernel (tribo_coulomb.h).

   Layout: the charged patches of every grain (owned and ghost) are packed
   into blocks of LANES patches, x/y/z/q per lane (structure of arrays);
   unused lanes have q = 0 and a position far from everything, so they fall
   outside every cut-off. A grain with up to LANES charged patches is one
   block: the patches of two grains then meet as one patch a against one
   block, LANES pairs per vector instruction with no gather or scatter, and
   the force on the block's patches accumulates lane by lane (Newton's
   third law pair by pair: +F on a, -F on b).

   The order of the sums: the force on patch a of grain i adds up lane by
   lane of its partners' blocks (few terms each), the lanes are summed in
   order, and every patch force is kept per patch, so that a grain's force
   is the sum of its own patches' forces in their order. Regrouped sums
   were measured only 1-10 % faster (docs/performance.md); runs on 1 and 2
   ranks drift apart after a few hundred steps with any order, as they do
   on 1 rank when only the atoms' memory order changes (roundoff amplified
   by the granular flow).

   A patch a of grain i is paired with neighbour j only if it is within
   r_cut + R_j of j's centre: patches sit on the surface of j, so a patch
   farther away meets none of them (exact pruning). Whether a pair counts
   is decided by r^2 < r_cut^2 alone, as in the scalar definition.
------------------------------------------------------------------------- */

#ifndef TRIBODEM_TRIBO_PATCH_KERNEL_H
#define TRIBODEM_TRIBO_PATCH_KERNEL_H

#include "tribo_coulomb.h"

#include <vector>

// Runtime dispatch to the widest vectors the CPU has (AVX-512, AVX2, else the x86-64 baseline);
// the same arithmetic in every clone.
#if defined(__x86_64__) && defined(__GNUC__) && !defined(__clang__) && !defined(TRIBODEM_NO_CLONES)
#define TRIBODEM_CLONES __attribute__((target_clones("arch=x86-64-v4", "arch=x86-64-v3", "default")))
#define TRIBODEM_VECTOR_PATHS 1
// the AVX-512 code: its 512-bit operations, and 256-bit ones with masks (the mixed kernel); the
// caller checks the CPU for the three AVX-512 parts (pair_coul_patch.cpp; they imply AVX2 and FMA)
#define TRIBODEM_AVX512 __attribute__((target("avx512f,avx512vl,avx512dq,avx2,fma")))
// the AVX2 code (x86-64-v3: AVX2 and FMA, e.g. AMD Zen 1-3 and Intel CPUs without AVX-512)
#define TRIBODEM_AVX2 __attribute__((target("avx2,fma")))
#include <immintrin.h>
#else
#define TRIBODEM_VECTOR_PATHS 0
#define TRIBODEM_CLONES
#endif

namespace TriboDEM {

constexpr int LANES = 8;
// far from every grain: unused lanes are outside every cut-off (its square is still finite)
constexpr double FAR_LANE = 1.0e100;

struct alignas(64) PatchBlock {
  double x[LANES], y[LANES], z[LANES], q[LANES];
};

struct alignas(64) ForceBlock {
  double x[LANES], y[LANES], z[LANES];
};

// the mixed kernel's blocks: LANES patches as offsets from the grain's centre, float32 (unused
// lanes: far, q = 0)
struct alignas(32) PatchBlockF {
  float x[LANES], y[LANES], z[LANES], q[LANES];
};
constexpr float FAR_LANE_F = 1.0e18f;    // squared still finite in float

// the mixed kernel's force on a patch of grain i, lane by lane of its partners' blocks, float32
struct alignas(32) LaneForceF {
  float x[LANES], y[LANES], z[LANES];
};

// the terms of a grain pair that depend only on the two radii
struct PairLaw {
  double reach2;       // (r_cut + R_j)^2: patches of i farther from j's centre meet none of j's
  double rc2, eps2;    // cut-off^2, softening^2
  ShiftTerms shift;    // shifted-force terms
};

// a neighbour j of grain i within reach
struct ReachTerms {
  int b0, b1;            // j's blocks
  double cx, cy, cz;     // j's centre
  const PairLaw *law;    // the pair's terms (shared by the neighbours of one radius)
};

// the lane-by-lane forces acc[0..LANES-1] on the patches of a block, each summed over its lanes in
// order (in double), added to the patches' forces f; Acc: ForceBlock, or the mixed kernel's floats
template <class Acc>
inline void add_patch_sums(const Acc *acc, ForceBlock &f)
{
  for (int la = 0; la < LANES; la++) {
    double sx = 0.0, sy = 0.0, sz = 0.0;
    for (int l = 0; l < LANES; l++) {
      sx += acc[la].x[l];
      sy += acc[la].y[l];
      sz += acc[la].z[l];
    }
    f.x[la] += sx;
    f.y[la] += sy;
    f.z[la] += sz;
  }
}

// a grain's force (0-2) and torque about its centre c (3-5) from the force (fx, fy, fz) on one of
// its patches, at (px, py, pz), added to fti
inline void add_patch_to_grain(double px, double py, double pz, double fx, double fy, double fz, const double *c,
                               double *fti)
{
  const double lx = px - c[0], ly = py - c[1], lz = pz - c[2];
  fti[0] += fx;
  fti[1] += fy;
  fti[2] += fz;
  fti[3] += ly * fz - lz * fy;
  fti[4] += lz * fx - lx * fz;
  fti[5] += lx * fy - ly * fx;
}

// the same for the forces f on the patches of one of its blocks p, patch by patch in order (unused
// lanes: no force, and their far lever arm is not used)
inline void add_block_to_grain(const PatchBlock &p, const ForceBlock &f, const double *c, double *fti)
{
  for (int l = 0; l < LANES; l++)
    if (p.q[l] != 0.0) add_patch_to_grain(p.x[l], p.y[l], p.z[l], f.x[l], f.y[l], f.z[l], c, fti);
}

// scratch of grain_patch_forces, sized for grains with up to maxblocks blocks and nreach neighbours
struct KernelScratch {
  struct Work {
    int a, r;    // patch a of grain i (block * LANES + lane), neighbour r
  };
  std::vector<Work> work;
  std::vector<ForceBlock> acc;           // per patch a of i: its force, lane by lane
  void reserve(int maxblocks, int nreach)
  {
    if (static_cast<int>(acc.size()) < maxblocks * LANES) acc.resize(static_cast<size_t>(maxblocks) * LANES);
    const size_t nwork = static_cast<size_t>(maxblocks) * LANES * nreach;
    if (work.size() < nwork) work.resize(nwork);
  }
};

// pass 1: the (patch a of i, neighbour r) pairs in reach, listed branch-free; zeroes acc
inline int list_work(const PatchBlock *__restrict blocks, int ib0, int ib1, const ReachTerms *__restrict reach,
                     int nreach, KernelScratch::Work *__restrict work, ForceBlock *__restrict acc)
{
  const int npa = (ib1 - ib0) * LANES;
  int nw = 0;
  for (int a = 0; a < npa; a++) {
    const PatchBlock &pa = blocks[ib0 + a / LANES];
    const int la = a % LANES;
    const double ax = pa.x[la], ay = pa.y[la], az = pa.z[la];
    for (int r = 0; r < nreach; r++) {
      const double cx = ax - reach[r].cx, cy = ay - reach[r].cy, cz = az - reach[r].cz;
      work[nw].a = a;
      work[nw].r = r;
      nw += (cx * cx + cy * cy + cz * cz <= reach[r].law->reach2) ? 1 : 0;    // unused lanes: far, never
    }
    for (int l = 0; l < LANES; l++) acc[a].x[l] = acc[a].y[l] = acc[a].z[l] = 0.0;
  }
  return nw;
}

// pass 3: each patch a's lane-by-lane force into forces[]
inline void add_row_forces(ForceBlock *__restrict forces, int ib0, int ib1, const ForceBlock *__restrict acc)
{
  for (int A = ib0; A < ib1; A++) add_patch_sums(acc + (A - ib0) * LANES, forces[A]);
}

// Forces between the patches of grain i (blocks ib0..ib1-1) and those of its neighbours
// reach[0..nreach-1], added to forces[] (+F on i's patches, -F on the neighbours'); with EFLAG
// the energy of each grain pair is added to epair[r]. ke: Coulomb's constant; lambinv: 1/lambda.
// Three passes: the (patch a, neighbour) pairs in reach are listed first (branch-free), so the
// vector evaluations that follow have no unpredictable branch between them and overlap (a
// branch per patch and neighbour was measured 24 % slower on AVX2).
template <int STYLE, bool SOFT, bool EFLAG>
TRIBODEM_CLONES void grain_patch_forces(const PatchBlock *__restrict blocks, ForceBlock *__restrict forces,
                                        int ib0, int ib1, const ReachTerms *__restrict reach, int nreach,
                                        double ke, double lambinv, double *__restrict epair, KernelScratch &scratch)
{
  KernelScratch::Work *__restrict work = scratch.work.data();
  ForceBlock *__restrict acc = scratch.acc.data();
  const int nw = list_work(blocks, ib0, ib1, reach, nreach, work, acc);
  for (int w = 0; w < nw; w++) {
    const int a = work[w].a;
    const ReachTerms &t = reach[work[w].r];
    const PatchBlock &pa = blocks[ib0 + a / LANES];
    const int la = a % LANES;
    const double ax = pa.x[la], ay = pa.y[la], az = pa.z[la];
    const double kqa = ke * pa.q[la];
    ForceBlock &fa = acc[a];
    double el[LANES] = {};
    for (int B = t.b0; B < t.b1; B++) {
      const PatchBlock &pb = blocks[B];
      ForceBlock &fb = forces[B];
      for (int l = 0; l < LANES; l++) {
        const double dx = ax - pb.x[l], dy = ay - pb.y[l], dz = az - pb.z[l];
        const double r2 = dx * dx + dy * dy + dz * dz;
        double e;
        const double s = patch_kernel<STYLE, SOFT>(r2, t.law->eps2, kqa * pb.q[l], t.law->shift, lambinv, e);
        const bool inside = r2 < t.law->rc2;
        const double f = inside ? s : 0.0;
        const double gx = f * dx, gy = f * dy, gz = f * dz;
        fa.x[l] += gx;
        fa.y[l] += gy;
        fa.z[l] += gz;
        fb.x[l] -= gx;
        fb.y[l] -= gy;
        fb.z[l] -= gz;
        if (EFLAG) el[l] += inside ? e : 0.0;
      }
    }
    if (EFLAG) {
      double sum = 0.0;
      for (int l = 0; l < LANES; l++) sum += el[l];
      epair[work[w].r] += sum;
    }
  }
  add_row_forces(forces, ib0, ib1, acc);
}

#if TRIBODEM_VECTOR_PATHS
// The vector operations the rows need (tribo_patch_rows.h), for one register type each: double in
// 8 lanes of 512 bits (AVX-512, the double kernel), double in 4 lanes of 256 bits (AVX2, the
// double kernel on CPUs without AVX-512), float in 8 lanes of 256 bits (the mixed kernel: with
// AVX-512VL's masks and estimate, VecFloat8, or with AVX2's, VecFloat8Avx2); each law is written
// once for all (vector_law).
struct VecDouble {
  using scalar = double;
  using reg = __m512d;
  using mask = __mmask16;    // (8 lanes used)
  static constexpr int WIDTH = 8;
  static inline TRIBODEM_AVX512 reg load(const scalar *p) { return _mm512_load_pd(p); }
  static inline TRIBODEM_AVX512 void store(scalar *p, reg a) { _mm512_store_pd(p, a); }
  static inline TRIBODEM_AVX512 mask less(reg a, reg b) { return _mm512_cmp_pd_mask(a, b, _CMP_LT_OQ); }
  static inline TRIBODEM_AVX512 mask not_greater(reg a, reg b) { return _mm512_cmp_pd_mask(a, b, _CMP_LE_OQ); }
  static inline TRIBODEM_AVX512 unsigned bits(mask m) { return m & 0xFFu; }
  static inline TRIBODEM_AVX512 reg set1(double v) { return _mm512_set1_pd(v); }
  static inline TRIBODEM_AVX512 reg zero() { return _mm512_setzero_pd(); }
  static inline TRIBODEM_AVX512 reg add(reg a, reg b) { return _mm512_add_pd(a, b); }
  static inline TRIBODEM_AVX512 reg sub(reg a, reg b) { return _mm512_sub_pd(a, b); }
  static inline TRIBODEM_AVX512 reg mul(reg a, reg b) { return _mm512_mul_pd(a, b); }
  // a b + c and c - a b
  static inline TRIBODEM_AVX512 reg fmadd(reg a, reg b, reg c) { return _mm512_fmadd_pd(a, b, c); }
  static inline TRIBODEM_AVX512 reg fnmadd(reg a, reg b, reg c) { return _mm512_fnmadd_pd(a, b, c); }
  static inline TRIBODEM_AVX512 mask positive(reg a)
  {
    return _mm512_cmp_pd_mask(a, _mm512_setzero_pd(), _CMP_GT_OQ);
  }
  static inline TRIBODEM_AVX512 reg maskz(mask m, reg a)
  {
    return _mm512_maskz_mov_pd(static_cast<__mmask8>(m), a);
  }
  // 1/sqrt(s2) without the divider: 14-bit estimate and two Newton steps (relative error ~1e-16)
  static inline TRIBODEM_AVX512 reg rsqrt(reg s2)
  {
    const reg hs = mul(set1(0.5), s2), three_halves = set1(1.5);
    reg y = _mm512_maskz_rsqrt14_pd(0xFF, s2);    // (the unmasked form warns in GCC 12)
    y = mul(y, fnmadd(hs, mul(y, y), three_halves));
    return mul(y, fnmadd(hs, mul(y, y), three_halves));
  }
};

struct VecDouble4 {
  using scalar = double;
  using reg = __m256d;
  using mask = __m256d;    // all bits set in the lanes that hold
  static constexpr int WIDTH = 4;
  static inline TRIBODEM_AVX2 reg load(const scalar *p) { return _mm256_load_pd(p); }
  static inline TRIBODEM_AVX2 void store(scalar *p, reg a) { _mm256_store_pd(p, a); }
  static inline TRIBODEM_AVX2 mask less(reg a, reg b) { return _mm256_cmp_pd(a, b, _CMP_LT_OQ); }
  static inline TRIBODEM_AVX2 mask not_greater(reg a, reg b) { return _mm256_cmp_pd(a, b, _CMP_LE_OQ); }
  static inline TRIBODEM_AVX2 unsigned bits(mask m) { return static_cast<unsigned>(_mm256_movemask_pd(m)); }
  static inline TRIBODEM_AVX2 reg set1(double v) { return _mm256_set1_pd(v); }
  static inline TRIBODEM_AVX2 reg zero() { return _mm256_setzero_pd(); }
  static inline TRIBODEM_AVX2 reg add(reg a, reg b) { return _mm256_add_pd(a, b); }
  static inline TRIBODEM_AVX2 reg sub(reg a, reg b) { return _mm256_sub_pd(a, b); }
  static inline TRIBODEM_AVX2 reg mul(reg a, reg b) { return _mm256_mul_pd(a, b); }
  static inline TRIBODEM_AVX2 reg fmadd(reg a, reg b, reg c) { return _mm256_fmadd_pd(a, b, c); }
  static inline TRIBODEM_AVX2 reg fnmadd(reg a, reg b, reg c) { return _mm256_fnmadd_pd(a, b, c); }
  static inline TRIBODEM_AVX2 mask positive(reg a) { return _mm256_cmp_pd(a, _mm256_setzero_pd(), _CMP_GT_OQ); }
  static inline TRIBODEM_AVX2 reg maskz(mask m, reg a) { return _mm256_and_pd(m, a); }
  // 1/sqrt(s2) by the square root and one division (correctly rounded each): AVX2 has no double
  // estimate, and an estimate from the bits with four Newton steps was ~20 % slower on AMD Zen 3
  static inline TRIBODEM_AVX2 reg rsqrt(reg s2) { return _mm256_div_pd(_mm256_set1_pd(1.0), _mm256_sqrt_pd(s2)); }
};

struct VecFloat8 {
  using scalar = float;
  using reg = __m256;
  using mask = __mmask8;
  static constexpr int WIDTH = 8;
  static inline TRIBODEM_AVX512 reg load(const scalar *p) { return _mm256_load_ps(p); }
  static inline TRIBODEM_AVX512 void store(scalar *p, reg a) { _mm256_store_ps(p, a); }
  static inline TRIBODEM_AVX512 mask less(reg a, reg b) { return _mm256_cmp_ps_mask(a, b, _CMP_LT_OQ); }
  static inline TRIBODEM_AVX512 mask not_greater(reg a, reg b) { return _mm256_cmp_ps_mask(a, b, _CMP_LE_OQ); }
  static inline TRIBODEM_AVX512 unsigned bits(mask m) { return m; }
  static inline TRIBODEM_AVX512 reg set1(double v) { return _mm256_set1_ps(static_cast<float>(v)); }
  static inline TRIBODEM_AVX512 reg zero() { return _mm256_setzero_ps(); }
  static inline TRIBODEM_AVX512 reg add(reg a, reg b) { return _mm256_add_ps(a, b); }
  static inline TRIBODEM_AVX512 reg sub(reg a, reg b) { return _mm256_sub_ps(a, b); }
  static inline TRIBODEM_AVX512 reg mul(reg a, reg b) { return _mm256_mul_ps(a, b); }
  static inline TRIBODEM_AVX512 reg fmadd(reg a, reg b, reg c) { return _mm256_fmadd_ps(a, b, c); }
  static inline TRIBODEM_AVX512 reg fnmadd(reg a, reg b, reg c) { return _mm256_fnmadd_ps(a, b, c); }
  static inline TRIBODEM_AVX512 mask positive(reg a) { return _mm256_cmp_ps_mask(a, _mm256_setzero_ps(), _CMP_GT_OQ); }
  static inline TRIBODEM_AVX512 reg maskz(mask m, reg a) { return _mm256_maskz_mov_ps(m, a); }
  // 1/sqrt(s2) in float32: 14-bit estimate and one Newton step (relative error ~6e-9)
  static inline TRIBODEM_AVX512 reg rsqrt(reg s2)
  {
    const reg y = _mm256_rsqrt14_ps(s2);
    return mul(y, fnmadd(mul(set1(0.5), s2), mul(y, y), set1(1.5)));
  }
  // d[0..7] += the 8 lanes of a, in double
  static inline TRIBODEM_AVX512 void add_to_doubles(double *d, reg a)
  {
    _mm512_store_pd(d, _mm512_add_pd(_mm512_load_pd(d), _mm512_cvtps_pd(a)));
  }
};

// float in 8 lanes of 256 bits with AVX2 only (the mixed kernel on CPUs without AVX-512)
struct VecFloat8Avx2 {
  using scalar = float;
  using reg = __m256;
  using mask = __m256;    // all bits set in the lanes that hold
  static constexpr int WIDTH = 8;
  static inline TRIBODEM_AVX2 reg load(const scalar *p) { return _mm256_load_ps(p); }
  static inline TRIBODEM_AVX2 void store(scalar *p, reg a) { _mm256_store_ps(p, a); }
  static inline TRIBODEM_AVX2 mask less(reg a, reg b) { return _mm256_cmp_ps(a, b, _CMP_LT_OQ); }
  static inline TRIBODEM_AVX2 mask not_greater(reg a, reg b) { return _mm256_cmp_ps(a, b, _CMP_LE_OQ); }
  static inline TRIBODEM_AVX2 unsigned bits(mask m) { return static_cast<unsigned>(_mm256_movemask_ps(m)); }
  static inline TRIBODEM_AVX2 reg set1(double v) { return _mm256_set1_ps(static_cast<float>(v)); }
  static inline TRIBODEM_AVX2 reg zero() { return _mm256_setzero_ps(); }
  static inline TRIBODEM_AVX2 reg add(reg a, reg b) { return _mm256_add_ps(a, b); }
  static inline TRIBODEM_AVX2 reg sub(reg a, reg b) { return _mm256_sub_ps(a, b); }
  static inline TRIBODEM_AVX2 reg mul(reg a, reg b) { return _mm256_mul_ps(a, b); }
  static inline TRIBODEM_AVX2 reg fmadd(reg a, reg b, reg c) { return _mm256_fmadd_ps(a, b, c); }
  static inline TRIBODEM_AVX2 reg fnmadd(reg a, reg b, reg c) { return _mm256_fnmadd_ps(a, b, c); }
  static inline TRIBODEM_AVX2 mask positive(reg a) { return _mm256_cmp_ps(a, _mm256_setzero_ps(), _CMP_GT_OQ); }
  static inline TRIBODEM_AVX2 reg maskz(mask m, reg a) { return _mm256_and_ps(m, a); }
  // 1/sqrt(s2) in float32: 12-bit estimate and two Newton steps (relative error ~1e-7, float
  // rounding; one step would leave ~2e-7 of the estimate's error)
  static inline TRIBODEM_AVX2 reg rsqrt(reg s2)
  {
    const reg hs = mul(set1(0.5), s2), three_halves = set1(1.5);
    reg y = _mm256_rsqrt_ps(s2);
    y = mul(y, fnmadd(hs, mul(y, y), three_halves));
    return mul(y, fnmadd(hs, mul(y, y), three_halves));
  }
  // d[0..7] += the 8 lanes of a, in double
  static inline TRIBODEM_AVX2 void add_to_doubles(double *d, reg a)
  {
    _mm256_store_pd(d, _mm256_add_pd(_mm256_load_pd(d), _mm256_cvtps_pd(_mm256_castps256_ps128(a))));
    _mm256_store_pd(d + 4, _mm256_add_pd(_mm256_load_pd(d + 4), _mm256_cvtps_pd(_mm256_extractf128_ps(a, 1))));
  }
};

// the rows, once per instruction set (tribo_patch_rows.h)
namespace avx512 {
#define TRIBODEM_VEC_TARGET TRIBODEM_AVX512
#include "tribo_patch_rows.h"
#undef TRIBODEM_VEC_TARGET
}    // namespace avx512

namespace avx2 {
#define TRIBODEM_VEC_TARGET TRIBODEM_AVX2
#include "tribo_patch_rows.h"
#undef TRIBODEM_VEC_TARGET
}    // namespace avx2
#endif

}    // namespace TriboDEM

#endif
