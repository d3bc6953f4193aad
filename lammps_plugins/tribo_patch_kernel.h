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

   A patch a of grain i is paired with neighbour j only if it is within
   r_cut + R_j of j's centre: patches sit on the surface of j, so a patch
   farther away meets none of them (exact pruning). Whether a pair counts
   is decided by r^2 < r_cut^2 alone, as in the scalar definition.
------------------------------------------------------------------------- */

#ifndef TRIBODEM_TRIBO_PATCH_KERNEL_H
#define TRIBODEM_TRIBO_PATCH_KERNEL_H

#include "tribo_coulomb.h"

#include <vector>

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

// a neighbour j of grain i within reach, with the terms of the grain pair
struct ReachTerms {
  int b0, b1;             // j's blocks
  double cx, cy, cz;      // j's centre
  double reach2;          // (r_cut + R_j)^2
  double rc2, eps2;       // cut-off^2, softening^2 of the pair
  ShiftTerms shift;       // shifted-force terms of the pair
};

// Runtime dispatch to the widest vectors the CPU has (AVX-512, AVX2, else the x86-64 baseline);
// the same arithmetic in every clone.
#if defined(__x86_64__) && defined(__GNUC__) && !defined(__clang__) && !defined(TRIBODEM_NO_CLONES)
#define TRIBODEM_CLONES __attribute__((target_clones("arch=x86-64-v4", "arch=x86-64-v3", "default")))
#define TRIBODEM_AVX512_PATH 1
#include <immintrin.h>
#else
#define TRIBODEM_AVX512_PATH 0
#define TRIBODEM_CLONES
#endif

// scratch of grain_patch_forces, sized for grains with up to maxblocks blocks and nreach neighbours
struct KernelScratch {
  struct Work {
    int a, r;    // patch a of grain i (block * LANES + lane), neighbour r
  };
  std::vector<Work> work;
  std::vector<ForceBlock> acc;    // per patch a of i: its force, lane by lane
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
      nw += (cx * cx + cy * cy + cz * cz <= reach[r].reach2) ? 1 : 0;    // unused lanes: far, never
    }
    for (int l = 0; l < LANES; l++) acc[a].x[l] = acc[a].y[l] = acc[a].z[l] = 0.0;
  }
  return nw;
}

// pass 3: each patch a's lane-by-lane force into forces[]
inline void add_row_forces(ForceBlock *__restrict forces, int ib0, int ib1, const ForceBlock *__restrict acc)
{
  const int npa = (ib1 - ib0) * LANES;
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

// Forces between the patches of grain i (blocks ib0..ib1-1) and those of its neighbours
// reach[0..nreach-1], added to forces[] (+F on i's patches, -F on the neighbours'); with EFLAG
// the energy of each grain pair is added to epair[r]. ke: Coulomb's constant; lambinv: 1/lambda.
// Three passes: the (patch a, neighbour) pairs in reach are listed first (branch-free), so the
// vector evaluations that follow have no unpredictable branch between them and overlap.
template <int STYLE, bool SOFT, bool EFLAG>
TRIBODEM_CLONES void grain_patch_forces(const PatchBlock *__restrict blocks, ForceBlock *__restrict forces,
                                        int ib0, int ib1, const ReachTerms *__restrict reach, int nreach,
                                        double ke, double lambinv, double *__restrict epair,
                                        KernelScratch::Work *__restrict work, ForceBlock *__restrict acc)
{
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
        const double s = patch_kernel<STYLE, SOFT>(r2, t.eps2, kqa * pb.q[l], t.shift, lambinv, e);
        const bool inside = r2 < t.rc2;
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
// GCC 12 warns of the undefined source operand inside its own intrinsics (_mm512_undefined_*)
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#define TRIBODEM_AVX512 __attribute__((target("avx512f")))

// AVX-512 lanes of double (8) or float (16): what the laws below need of them, so that one
// formula serves the double kernel (here) and the mixed one (tribo_patch_kernel_mixed.h)
template <class T> struct Lanes;
template <> struct Lanes<double> {
  using V = __m512d;
  using Mask = __mmask8;
  TRIBODEM_AVX512 static __m512d set1(double v) { return _mm512_set1_pd(v); }
  TRIBODEM_AVX512 static __m512d zero() { return _mm512_setzero_pd(); }
  TRIBODEM_AVX512 static __m512d add(__m512d a, __m512d b) { return _mm512_add_pd(a, b); }
  TRIBODEM_AVX512 static __m512d sub(__m512d a, __m512d b) { return _mm512_sub_pd(a, b); }
  TRIBODEM_AVX512 static __m512d mul(__m512d a, __m512d b) { return _mm512_mul_pd(a, b); }
  TRIBODEM_AVX512 static __m512d fmadd(__m512d a, __m512d b, __m512d c) { return _mm512_fmadd_pd(a, b, c); }
  TRIBODEM_AVX512 static __m512d fnmadd(__m512d a, __m512d b, __m512d c) { return _mm512_fnmadd_pd(a, b, c); }
  TRIBODEM_AVX512 static __m512d maskz(Mask m, __m512d a) { return _mm512_maskz_mov_pd(m, a); }
  TRIBODEM_AVX512 static Mask positive(__m512d a) { return _mm512_cmp_pd_mask(a, zero(), _CMP_GT_OQ); }
  // 1/sqrt without the divider: 14-bit estimate and two Newton steps (relative error ~1e-16)
  TRIBODEM_AVX512 static __m512d rsqrt(__m512d s2)
  {
    const __m512d half = set1(0.5), three_halves = set1(1.5);
    __m512d y = _mm512_maskz_rsqrt14_pd(0xFF, s2);    // (the unmasked form warns in GCC 12)
    const __m512d hs = mul(half, s2);
    y = mul(y, fnmadd(hs, mul(y, y), three_halves));
    return mul(y, fnmadd(hs, mul(y, y), three_halves));
  }
};
template <> struct Lanes<float> {
  using V = __m512;
  using Mask = __mmask16;
  TRIBODEM_AVX512 static __m512 set1(double v) { return _mm512_set1_ps(static_cast<float>(v)); }
  TRIBODEM_AVX512 static __m512 zero() { return _mm512_setzero_ps(); }
  TRIBODEM_AVX512 static __m512 add(__m512 a, __m512 b) { return _mm512_add_ps(a, b); }
  TRIBODEM_AVX512 static __m512 sub(__m512 a, __m512 b) { return _mm512_sub_ps(a, b); }
  TRIBODEM_AVX512 static __m512 mul(__m512 a, __m512 b) { return _mm512_mul_ps(a, b); }
  TRIBODEM_AVX512 static __m512 fmadd(__m512 a, __m512 b, __m512 c) { return _mm512_fmadd_ps(a, b, c); }
  TRIBODEM_AVX512 static __m512 fnmadd(__m512 a, __m512 b, __m512 c) { return _mm512_fnmadd_ps(a, b, c); }
  TRIBODEM_AVX512 static __m512 maskz(Mask m, __m512 a) { return _mm512_maskz_mov_ps(m, a); }
  TRIBODEM_AVX512 static Mask positive(__m512 a) { return _mm512_cmp_ps_mask(a, zero(), _CMP_GT_OQ); }
  // float32: 14-bit estimate and one Newton step (relative error ~6e-9, below float rounding)
  TRIBODEM_AVX512 static __m512 rsqrt(__m512 s2)
  {
    const __m512 y = _mm512_rsqrt14_ps(s2);
    return mul(y, fnmadd(mul(set1(0.5), s2), mul(y, y), set1(1.5)));
  }
};

// the shifted-force terms of a grain pair in lanes of T
template <class T> struct ShiftLanes {
  typename Lanes<T>::V fc, uc, rc;
  TRIBODEM_AVX512 explicit ShiftLanes(const ShiftTerms &s) :
      fc(Lanes<T>::set1(s.fc)), uc(Lanes<T>::set1(s.uc)), rc(Lanes<T>::set1(s.rc)) {}
};

// force scale (returned) and energy e of the hard or shifted law (tribo_coulomb.h) in lanes of T,
// for kq = ke qa qb at squared distance r2; eps2 is used only when SOFT
template <int STYLE, bool SOFT, class T>
TRIBODEM_AVX512 inline typename Lanes<T>::V patch_law_lanes(typename Lanes<T>::V r2, typename Lanes<T>::V eps2,
                                                            typename Lanes<T>::V kq, const ShiftLanes<T> &shift,
                                                            typename Lanes<T>::V &e)
{
  static_assert(STYLE == CUT_HARD || STYLE == CUT_SHIFTED, "yukawa: generic code only");
  using L = Lanes<T>;
  using V = typename L::V;
  const V s2 = SOFT ? L::add(r2, eps2) : r2;
  const V sinv = L::rsqrt(s2);
  if (STYLE == CUT_HARD) {
    e = L::mul(kq, sinv);
    return L::mul(e, L::mul(sinv, sinv));
  }
  // shifted: F = kq (1/s^3 - fc/r), U = kq (1/s - uc + (r - rc) fc)
  V rinv, r;
  if (SOFT) {
    // r = 0: the direction is 0, so is the force (finite fscale), as in patch_kernel
    rinv = L::maskz(L::positive(r2), L::rsqrt(r2));
    r = L::mul(r2, rinv);
  } else {
    rinv = sinv;
    r = L::mul(s2, sinv);
  }
  const V s3 = L::mul(sinv, L::mul(sinv, sinv));
  e = L::mul(kq, L::fmadd(L::sub(r, shift.rc), shift.fc, L::sub(sinv, shift.uc)));
  return L::mul(kq, L::fnmadd(shift.fc, rinv, s3));
}

// a grain pair (i, j) as block_pair_forces_avx512 sees it
struct GrainPairTerms {
  double reach_i2, reach_j2;    // (r_cut + R_i)^2, (r_cut + R_j)^2
  double rc2, eps2;             // cut-off^2, softening^2
  ShiftTerms shift;
};

// lanes of a block's patches within sqrt(reach2) of a centre c: a patch of i farther than
// r_cut + R_j from j's centre meets none of j's patches (they sit on j's surface; unused
// lanes are far: never)
TRIBODEM_AVX512 inline __mmask8 lanes_within(__m512d x, __m512d y, __m512d z, const double *c, double reach2)
{
  const __m512d ex = _mm512_sub_pd(x, _mm512_set1_pd(c[0]));
  const __m512d ey = _mm512_sub_pd(y, _mm512_set1_pd(c[1]));
  const __m512d ez = _mm512_sub_pd(z, _mm512_set1_pd(c[2]));
  const __m512d d2 = _mm512_fmadd_pd(ez, ez, _mm512_fmadd_pd(ey, ey, _mm512_mul_pd(ex, ex)));
  return _mm512_cmp_pd_mask(d2, _mm512_set1_pd(reach2), _CMP_LE_OQ);
}

// lanes 0-3 copied into lanes 4-7
TRIBODEM_AVX512 inline __m512d both_halves(__m512d v) { return _mm512_shuffle_f64x2(v, v, 0x44); }

// Forces between block A of grain i (centre ci) and block B of grain j (centre cj), exactly the
// pairs of grain_patch_forces: + on i's patches into acc (a row of LANES lanes per patch of A,
// summed by add_row_forces), - on j's into fb, written once. Only the patches of A within reach
// of j and of B within reach of i meet (lanes_within, both sides); B's are packed into the
// first lanes (compress), and when at most 4 of them reach i, two patches of A meet them at once
// (lanes 0-3 and 4-7), so a typical pair takes one or two vector evaluations. Returns the pair
// energy with EFLAG.
template <int STYLE, bool SOFT, bool EFLAG>
TRIBODEM_AVX512 inline double block_pair_forces_avx512(const PatchBlock &A, ForceBlock *__restrict acc,
                                                       const PatchBlock &B, ForceBlock &fb, const double *ci,
                                                       const double *cj, const GrainPairTerms &t, double ke)
{
  using L = Lanes<double>;
  const __m512d ax = _mm512_load_pd(A.x), ay = _mm512_load_pd(A.y), az = _mm512_load_pd(A.z);
  unsigned ma = lanes_within(ax, ay, az, cj, t.reach_j2);
  if (!ma) return 0.0;
  const __m512d bx0 = _mm512_load_pd(B.x), by0 = _mm512_load_pd(B.y), bz0 = _mm512_load_pd(B.z);
  const __mmask8 mb = lanes_within(bx0, by0, bz0, ci, t.reach_i2);
  if (!mb) return 0.0;
  const int nb = __builtin_popcount(mb);
  const bool two = nb <= LANES / 2;
  __m512d bx = _mm512_maskz_compress_pd(mb, bx0), by = _mm512_maskz_compress_pd(mb, by0),
          bz = _mm512_maskz_compress_pd(mb, bz0), bq = _mm512_maskz_compress_pd(mb, _mm512_load_pd(B.q));
  const unsigned first = (1u << nb) - 1;
  __mmask8 valid = static_cast<__mmask8>(first);
  if (two) {
    bx = both_halves(bx), by = both_halves(by), bz = both_halves(bz), bq = both_halves(bq);
    valid = static_cast<__mmask8>(first | first << 4);
  }
  const __m512d akq = _mm512_mul_pd(_mm512_set1_pd(ke), _mm512_load_pd(A.q));
  const __m512d rc2 = L::set1(t.rc2), eps2 = L::set1(t.eps2);
  const ShiftLanes<double> shift(t.shift);
  const __mmask8 low = two ? 0x0F : 0xFF;
  __m512d fbx = L::zero(), fby = L::zero(), fbz = L::zero(), el = L::zero();
  while (ma) {
    // patch a1 of A in lanes 0-3 and a2 in 4-7 (two), else a1 in all lanes
    const int a1 = __builtin_ctz(ma);
    ma &= ma - 1;
    int a2 = a1;
    __mmask8 lanes = valid;
    if (two) {
      if (ma) {
        a2 = __builtin_ctz(ma);
        ma &= ma - 1;
      } else {
        lanes &= 0x0F;
      }
    }
    const __m512i idx = _mm512_mask_set1_epi64(_mm512_set1_epi64(a1), 0xF0, a2);
    const __m512d dx = L::sub(_mm512_permutexvar_pd(idx, ax), bx);
    const __m512d dy = L::sub(_mm512_permutexvar_pd(idx, ay), by);
    const __m512d dz = L::sub(_mm512_permutexvar_pd(idx, az), bz);
    const __m512d r2 = L::fmadd(dz, dz, L::fmadd(dy, dy, L::mul(dx, dx)));
    const __mmask8 inside = _mm512_mask_cmp_pd_mask(lanes, r2, rc2, _CMP_LT_OQ);
    __m512d e;
    const __m512d fs = patch_law_lanes<STYLE, SOFT>(r2, eps2, L::mul(_mm512_permutexvar_pd(idx, akq), bq), shift, e);
    const __m512d f = L::maskz(inside, fs);
    const __m512d gx = L::mul(f, dx), gy = L::mul(f, dy), gz = L::mul(f, dz);
    fbx = L::sub(fbx, gx), fby = L::sub(fby, gy), fbz = L::sub(fbz, gz);
    ForceBlock &r1 = acc[a1];
    _mm512_store_pd(r1.x, _mm512_mask_add_pd(_mm512_load_pd(r1.x), low, _mm512_load_pd(r1.x), gx));
    _mm512_store_pd(r1.y, _mm512_mask_add_pd(_mm512_load_pd(r1.y), low, _mm512_load_pd(r1.y), gy));
    _mm512_store_pd(r1.z, _mm512_mask_add_pd(_mm512_load_pd(r1.z), low, _mm512_load_pd(r1.z), gz));
    if (two) {
      // (a lone a1: these lanes are masked off, so zero)
      ForceBlock &r2a = acc[a2];
      _mm512_store_pd(r2a.x, _mm512_mask_add_pd(_mm512_load_pd(r2a.x), 0xF0, _mm512_load_pd(r2a.x), gx));
      _mm512_store_pd(r2a.y, _mm512_mask_add_pd(_mm512_load_pd(r2a.y), 0xF0, _mm512_load_pd(r2a.y), gy));
      _mm512_store_pd(r2a.z, _mm512_mask_add_pd(_mm512_load_pd(r2a.z), 0xF0, _mm512_load_pd(r2a.z), gz));
    }
    if (EFLAG) el = L::add(el, L::maskz(inside, e));
  }
  if (two) {
    // lanes 4-7 onto 0-3
    fbx = L::add(fbx, _mm512_shuffle_f64x2(fbx, fbx, 0xEE));
    fby = L::add(fby, _mm512_shuffle_f64x2(fby, fby, 0xEE));
    fbz = L::add(fbz, _mm512_shuffle_f64x2(fbz, fbz, 0xEE));
  }
  // back to the lanes of B's patches
  _mm512_store_pd(fb.x, L::add(_mm512_load_pd(fb.x), _mm512_maskz_expand_pd(mb, fbx)));
  _mm512_store_pd(fb.y, L::add(_mm512_load_pd(fb.y), _mm512_maskz_expand_pd(mb, fby)));
  _mm512_store_pd(fb.z, L::add(_mm512_load_pd(fb.z), _mm512_maskz_expand_pd(mb, fbz)));
  return EFLAG ? _mm512_reduce_add_pd(el) : 0.0;
}

// Forces of grain i (blocks ib0..ib1-1, centre ci) with its neighbours jlist[0..jnum-1] (local
// indices & jmask; x: centres, bstart: blocks per grain) that are within reach (|x_i - x_j| <= r_cut +
// R_i + R_j), into forces[] (+ on i's patches, - on the neighbours', each grain pair visited
// once). terms(j): the GrainPairTerms of (i, j) and the pair's reach^2; tally(j, e): the pair
// energy (EFLAG). acc: (ib1 - ib0) * LANES rows of scratch.
template <int STYLE, bool SOFT, bool EFLAG, class Terms, class Tally>
TRIBODEM_AVX512 void grain_pairs_avx512(const PatchBlock *__restrict blocks, ForceBlock *__restrict forces,
                                        const int *bstart, int i, double *const *x, const int *jlist, int jnum,
                                        int jmask, double ke, Terms &&terms, Tally &&tally, ForceBlock *__restrict acc)
{
  const int ib0 = bstart[i], ib1 = bstart[i + 1];
  const int npa = (ib1 - ib0) * LANES;
  for (int a = 0; a < npa; a++)
    for (int l = 0; l < LANES; l++) acc[a].x[l] = acc[a].y[l] = acc[a].z[l] = 0.0;
  const double *ci = x[i];
  for (int jj = 0; jj < jnum; jj++) {
    const int j = jlist[jj] & jmask;
    const int jb0 = bstart[j], jb1 = bstart[j + 1];
    if (jb0 == jb1) continue;
    const double *cj = x[j];
    const double dx = ci[0] - cj[0], dy = ci[1] - cj[1], dz = ci[2] - cj[2];
    double span2;
    const GrainPairTerms &t = terms(j, span2);
    if (dx * dx + dy * dy + dz * dz > span2) continue;
    double e = 0.0;
    for (int A = ib0; A < ib1; A++)
      for (int B = jb0; B < jb1; B++)
        e += block_pair_forces_avx512<STYLE, SOFT, EFLAG>(blocks[A], acc + (A - ib0) * LANES, blocks[B],
                                                          forces[B], ci, cj, t, ke);
    if (EFLAG) tally(j, e);
  }
  add_row_forces(forces, ib0, ib1, acc);
}
#pragma GCC diagnostic pop
#endif

}    // namespace TriboDEM

#endif
