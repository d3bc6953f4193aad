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
#define TRIBODEM_AVX512_PATH 1
// the AVX-512 code: its 512-bit operations, and 256-bit ones with masks (the mixed kernel); the
// caller checks the CPU for the three AVX-512 parts (pair_coul_patch.cpp; they imply AVX2 and FMA)
#define TRIBODEM_AVX512 __attribute__((target("avx512f,avx512vl,avx512dq,avx2,fma")))
#include <immintrin.h>
#else
#define TRIBODEM_AVX512_PATH 0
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

// a grain's force (0-2) and torque about its centre c (3-5) from the forces f on the patches of one
// of its blocks p, added to fti, patch by patch in order (unused lanes: no force, and their far
// lever arm is not used)
inline void add_block_to_grain(const PatchBlock &p, const ForceBlock &f, const double *c, double *fti)
{
  for (int l = 0; l < LANES; l++) {
    if (p.q[l] == 0.0) continue;
    const double lx = p.x[l] - c[0], ly = p.y[l] - c[1], lz = p.z[l] - c[2];
    fti[0] += f.x[l];
    fti[1] += f.y[l];
    fti[2] += f.z[l];
    fti[3] += ly * f.z[l] - lz * f.y[l];
    fti[4] += lz * f.x[l] - lx * f.z[l];
    fti[5] += lx * f.y[l] - ly * f.x[l];
  }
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

#if TRIBODEM_AVX512_PATH
// The AVX-512 operations the vector laws need, for one register type: double (8 lanes of 512 bits,
// the double kernel) and float (8 lanes of 256 bits, the mixed kernel, tribo_patch_kernel_mixed.h),
// so that each law is written once for both (vector_law below).
struct VecDouble {
  using scalar = double;
  using reg = __m512d;
  using mask = __mmask16;    // (8 lanes used)
  static inline TRIBODEM_AVX512 reg load(const scalar *p) { return _mm512_load_pd(p); }
  static inline TRIBODEM_AVX512 void store(scalar *p, reg a) { _mm512_store_pd(p, a); }
  static inline TRIBODEM_AVX512 mask less(reg a, reg b) { return _mm512_cmp_pd_mask(a, b, _CMP_LT_OQ); }
  static inline TRIBODEM_AVX512 mask not_greater(reg a, reg b) { return _mm512_cmp_pd_mask(a, b, _CMP_LE_OQ); }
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

struct VecFloat8 {
  using scalar = float;
  using reg = __m256;
  using mask = __mmask8;
  static inline TRIBODEM_AVX512 reg load(const scalar *p) { return _mm256_load_ps(p); }
  static inline TRIBODEM_AVX512 void store(scalar *p, reg a) { _mm256_store_ps(p, a); }
  static inline TRIBODEM_AVX512 mask less(reg a, reg b) { return _mm256_cmp_ps_mask(a, b, _CMP_LT_OQ); }
  static inline TRIBODEM_AVX512 mask not_greater(reg a, reg b) { return _mm256_cmp_ps_mask(a, b, _CMP_LE_OQ); }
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
};

// The hard and shifted laws of tribo_coulomb.h on a vector of patch pairs: from r^2 and ke q_a q_b,
// the force per unit separation fs (F = fs d) and the energy e, lanes outside the cut-off
// included (the caller masks them). shift: the grain pair's shifted-force terms.
template <class V, int STYLE, bool SOFT>
TRIBODEM_AVX512 inline void vector_law(typename V::reg r2, typename V::reg eps2,
                                                          typename V::reg kq, const ShiftTerms &shift,
                                                          typename V::reg &fs, typename V::reg &e)
{
  using reg = typename V::reg;
  const reg s2 = SOFT ? V::add(r2, eps2) : r2;
  const reg sinv = V::rsqrt(s2);
  if (STYLE == CUT_HARD) {
    e = V::mul(kq, sinv);
    fs = V::mul(e, V::mul(sinv, sinv));
    return;
  }
  // shifted: F = kq (1/s^3 - fc/r), U = kq (1/s - uc + (r - rc) fc)
  reg rinv, r;
  if (SOFT) {
    // r = 0: the direction is 0, so is the force (finite fscale), as in patch_kernel
    rinv = V::maskz(V::positive(r2), V::rsqrt(r2));
    r = V::mul(r2, rinv);
  } else {
    rinv = sinv;
    r = V::mul(s2, sinv);
  }
  const reg fc = V::set1(shift.fc);
  const reg s3 = V::mul(sinv, V::mul(sinv, sinv));
  fs = V::mul(kq, V::fnmadd(fc, rinv, s3));
  e = V::mul(kq, V::fmadd(V::sub(r, V::set1(shift.rc)), fc, V::sub(sinv, V::set1(shift.uc))));
}

// which of a block's patches (ax, ay, az) lie within reach (reach2: its square) of a centre
// (cx, cy, cz), one bit per lane; unused lanes are far: never. For the double and the mixed kernel.
template <class V>
TRIBODEM_AVX512 inline unsigned reach_mask(typename V::reg ax, typename V::reg ay, typename V::reg az,
                                           typename V::reg cx, typename V::reg cy, typename V::reg cz,
                                           typename V::reg reach2)
{
  const typename V::reg ex = V::sub(ax, cx), ey = V::sub(ay, cy), ez = V::sub(az, cz);
  return V::not_greater(V::fmadd(ez, ez, V::fmadd(ey, ey, V::mul(ex, ex))), reach2);
}

// the sum of a vector's lanes, in double and in lane order
template <class V>
TRIBODEM_AVX512 inline double lane_sum(typename V::reg v)
{
  alignas(64) typename V::scalar lanes[LANES];
  V::store(lanes, v);
  double sum = 0.0;
  for (int l = 0; l < LANES; l++) sum += lanes[l];
  return sum;
}

// One row of the AVX-512 kernels: patch a (position ax, ay, az; kq = k_e q_a) against a block of j
// (positions bx, by, bz, charges bq) in the lanes of V. The force on the block's patches is
// subtracted from fbx, fby, fbz, the force on a added lane by lane to acc[0..2] (LANES values
// each), with EFLAG the energies inside the cut-off added to el. For the double and the mixed kernel.
template <class V, int STYLE, bool SOFT, bool EFLAG>
TRIBODEM_AVX512 inline void patch_row(typename V::scalar ax, typename V::scalar ay, typename V::scalar az,
                                      typename V::scalar kq, typename V::reg bx, typename V::reg by,
                                      typename V::reg bz, typename V::reg bq, typename V::reg rc2,
                                      typename V::reg eps2, const ShiftTerms &shift, typename V::reg &fbx,
                                      typename V::reg &fby, typename V::reg &fbz, typename V::scalar *const (&acc)[3],
                                      typename V::reg &el)
{
  using reg = typename V::reg;
  const reg dx = V::sub(V::set1(ax), bx), dy = V::sub(V::set1(ay), by), dz = V::sub(V::set1(az), bz);
  const reg r2 = V::fmadd(dz, dz, V::fmadd(dy, dy, V::mul(dx, dx)));
  const typename V::mask inside = V::less(r2, rc2);
  reg fs, e;
  vector_law<V, STYLE, SOFT>(r2, eps2, V::mul(V::set1(kq), bq), shift, fs, e);
  const reg f = V::maskz(inside, fs);
  fbx = V::fnmadd(f, dx, fbx);
  fby = V::fnmadd(f, dy, fby);
  fbz = V::fnmadd(f, dz, fbz);
  V::store(acc[0], V::fmadd(f, dx, V::load(acc[0])));
  V::store(acc[1], V::fmadd(f, dy, V::load(acc[1])));
  V::store(acc[2], V::fmadd(f, dz, V::load(acc[2])));
  if (EFLAG) el = V::add(el, V::maskz(inside, e));
}

// the rows of the AVX-512 kernel for one neighbour (terms t): the patches la of block pa in
// in_reach (kq[la]: their ke q) against each block of the neighbour, 8 of its patches per vector.
// The force on la adds up lane by lane in acc[la]; that on the block's patches in registers, from
// and back to forces[] once per block (the same sums, term by term, as one read-modify-write per
// row); with EFLAG each row's energy is added to *epair_r
template <int STYLE, bool SOFT, bool EFLAG>
TRIBODEM_AVX512 inline void neighbour_rows_avx512(const PatchBlock *__restrict blocks,
                                                                     ForceBlock *__restrict forces,
                                                                     const PatchBlock &pa, unsigned in_reach,
                                                                     const double *kq, const ReachTerms &t,
                                                                     ForceBlock *__restrict acc, double *epair_r)
{
  const PairLaw &law = *t.law;
  const __m512d rc2 = _mm512_set1_pd(law.rc2), eps2 = _mm512_set1_pd(law.eps2);
  __m512d el[LANES];
  if (EFLAG)
    for (int la = 0; la < LANES; la++) el[la] = _mm512_setzero_pd();
  for (int B = t.b0; B < t.b1; B++) {
    const PatchBlock &pb = blocks[B];
    const __m512d bx = _mm512_load_pd(pb.x), by = _mm512_load_pd(pb.y), bz = _mm512_load_pd(pb.z);
    const __m512d bq = _mm512_load_pd(pb.q);
    ForceBlock &fb = forces[B];
    __m512d fbx = _mm512_load_pd(fb.x), fby = _mm512_load_pd(fb.y), fbz = _mm512_load_pd(fb.z);
    for (unsigned m = in_reach; m; m &= m - 1) {
      const int la = __builtin_ctz(m);
      double *const fa[3] = {acc[la].x, acc[la].y, acc[la].z};
      patch_row<VecDouble, STYLE, SOFT, EFLAG>(pa.x[la], pa.y[la], pa.z[la], kq[la], bx, by, bz, bq, rc2, eps2,
                                               law.shift, fbx, fby, fbz, fa, el[la]);
    }
    _mm512_store_pd(fb.x, fbx);
    _mm512_store_pd(fb.y, fby);
    _mm512_store_pd(fb.z, fbz);
  }
  if (EFLAG)
    for (unsigned m = in_reach; m; m &= m - 1) *epair_r += lane_sum<VecDouble>(el[__builtin_ctz(m)]);
}

// The same forces as grain_patch_forces for the hard and shifted cut-offs, with AVX-512
// intrinsics and VecDouble::rsqrt in place of the square root and division (the divider's
// throughput bounded the generic code). The patches of a block of i in reach of a neighbour are
// found as one mask (8 patches per vector operation), and every force and energy receives its
// terms in the generic code's order. The caller checks the
// CPU (__builtin_cpu_supports: avx512f, avx512vl, avx512dq).
template <int STYLE, bool SOFT, bool EFLAG>
TRIBODEM_AVX512 void grain_patch_forces_avx512(
    const PatchBlock *__restrict blocks, ForceBlock *__restrict forces, int ib0, int ib1,
    const ReachTerms *__restrict reach, int nreach, double ke, double, double *__restrict epair, KernelScratch &)
{
  static_assert(STYLE == CUT_HARD || STYLE == CUT_SHIFTED, "yukawa: generic code only");
  for (int A = ib0; A < ib1; A++) {
    const PatchBlock &pa = blocks[A];
    const __m512d ax = _mm512_load_pd(pa.x), ay = _mm512_load_pd(pa.y), az = _mm512_load_pd(pa.z);
    ForceBlock acc[LANES];
    for (int la = 0; la < LANES; la++) acc[la] = ForceBlock{};
    alignas(64) double kq[LANES];
    _mm512_store_pd(kq, _mm512_mul_pd(_mm512_set1_pd(ke), _mm512_load_pd(pa.q)));
    for (int r = 0; r < nreach; r++) {
      const ReachTerms &t = reach[r];
      const unsigned in_reach = reach_mask<VecDouble>(ax, ay, az, _mm512_set1_pd(t.cx), _mm512_set1_pd(t.cy),
                                                      _mm512_set1_pd(t.cz), _mm512_set1_pd(t.law->reach2));
      if (in_reach) neighbour_rows_avx512<STYLE, SOFT, EFLAG>(blocks, forces, pa, in_reach, kq, t, acc, epair + r);
    }
    add_patch_sums(acc, forces[A]);
  }
}
#endif

}    // namespace TriboDEM

#endif
