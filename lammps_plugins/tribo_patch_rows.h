/* ----------------------------------------------------------------------
   The vector rows of the patch kernels, written once over the operations
   of a vector type V (VecDouble, VecDouble4, VecFloat8, VecFloat8Avx2 in
   tribo_patch_kernel.h) and compiled once per instruction set:
   tribo_patch_kernel.h includes this file in namespace avx512 and in
   namespace avx2, with TRIBODEM_VEC_TARGET the target attribute of each
   (as Google Highway re-includes a file per target). So it has no include
   guard, includes nothing, and uses the types of the enclosing namespace.

   A block of LANES patches is taken V::WIDTH lanes at a time (the 8-lane
   types: the whole block; VecDouble4: two halves, each with its own
   registers). Every lane receives its terms in the same order whatever
   the width, so the forces do not depend on it (only the law's 1/sqrt
   does: docs/pair_coul_patch.md, "Kernels").
------------------------------------------------------------------------- */

// The hard and shifted laws of tribo_coulomb.h on a vector of patch pairs: from r^2 and ke q_a q_b,
// the force per unit separation fs (F = fs d) and the energy e, lanes outside the cut-off
// included (the caller masks them). shift: the grain pair's shifted-force terms.
template <class V, int STYLE, bool SOFT>
TRIBODEM_VEC_TARGET inline void vector_law(typename V::reg r2, typename V::reg eps2, typename V::reg kq,
                                           const ShiftTerms &shift, typename V::reg &fs, typename V::reg &e)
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

// which of V::WIDTH patches (ax, ay, az) lie within reach (reach2: its square) of a centre
// (cx, cy, cz), one bit per lane; unused lanes are far: never
template <class V>
TRIBODEM_VEC_TARGET inline unsigned reach_mask(typename V::reg ax, typename V::reg ay, typename V::reg az,
                                               typename V::reg cx, typename V::reg cy, typename V::reg cz,
                                               typename V::reg reach2)
{
  const typename V::reg ex = V::sub(ax, cx), ey = V::sub(ay, cy), ez = V::sub(az, cz);
  return V::bits(V::not_greater(V::fmadd(ez, ez, V::fmadd(ey, ey, V::mul(ex, ex))), reach2));
}

// sum plus a vector's lanes, in double and in lane order
template <class V>
TRIBODEM_VEC_TARGET inline double lane_sum(typename V::reg v, double sum = 0.0)
{
  alignas(64) typename V::scalar lanes[V::WIDTH];
  V::store(lanes, v);
  for (int l = 0; l < V::WIDTH; l++) sum += lanes[l];
  return sum;
}

// One row: patch a (position ax, ay, az; kq = k_e q_a) against V::WIDTH patches of a block of j
// (positions bx, by, bz, charges bq). The force on j's patches is subtracted from fbx, fby, fbz,
// the force on a added lane by lane to acc[0..2] (V::WIDTH values each), with EFLAG the energies
// inside the cut-off added to el. For the double and the mixed kernels.
template <class V, int STYLE, bool SOFT, bool EFLAG>
TRIBODEM_VEC_TARGET inline void patch_row(typename V::scalar ax, typename V::scalar ay, typename V::scalar az,
                                          typename V::scalar kq, typename V::reg bx, typename V::reg by,
                                          typename V::reg bz, typename V::reg bq, typename V::reg rc2,
                                          typename V::reg eps2, const ShiftTerms &shift, typename V::reg &fbx,
                                          typename V::reg &fby, typename V::reg &fbz,
                                          typename V::scalar *const (&acc)[3], typename V::reg &el)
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

// zeroes the lane-by-lane force sums acc[0..LANES-1] of a block's patches (Acc: ForceBlock, or
// the mixed kernel's LaneForceF; its scalars those of V) by vector stores: the compiler's memset
// of each (rep stos) cost ~10 % of the AVX2 kernel
template <class V, class Acc>
TRIBODEM_VEC_TARGET inline void zero_lane_sums(Acc *acc)
{
  for (int la = 0; la < LANES; la++)
    for (int o = 0; o < LANES; o += V::WIDTH) {
      V::store(acc[la].x + o, V::zero());
      V::store(acc[la].y + o, V::zero());
      V::store(acc[la].z + o, V::zero());
    }
}

// the rows of the double kernel for one neighbour (terms t): the patches la of block pa in
// in_reach (kq[la]: their ke q) against each block of the neighbour, V::WIDTH of its patches per
// vector (a block in PARTS vectors). The force on la adds up lane by lane in acc[la]; that on the
// block's patches in registers, from and back to forces[] once per block (the same sums, term by
// term, as one read-modify-write per row); with EFLAG each row's energy is added to *epair_r
template <class V, int STYLE, bool SOFT, bool EFLAG>
TRIBODEM_VEC_TARGET inline void neighbour_rows(const PatchBlock *__restrict blocks, ForceBlock *__restrict forces,
                                               const PatchBlock &pa, unsigned in_reach, const double *kq,
                                               const ReachTerms &t, ForceBlock *__restrict acc, double *epair_r)
{
  using reg = typename V::reg;
  constexpr int PARTS = LANES / V::WIDTH;
  const PairLaw &law = *t.law;
  const reg rc2 = V::set1(law.rc2), eps2 = V::set1(law.eps2);
  reg el[LANES][PARTS];    // per patch of i and part: its energies, lane by lane (as the block's 8 lanes)
  if (EFLAG)
    for (int la = 0; la < LANES; la++)
      for (int p = 0; p < PARTS; p++) el[la][p] = V::zero();
  for (int B = t.b0; B < t.b1; B++) {
    const PatchBlock &pb = blocks[B];
    ForceBlock &fb = forces[B];
    reg bx[PARTS], by[PARTS], bz[PARTS], bq[PARTS], fbx[PARTS], fby[PARTS], fbz[PARTS];
    for (int p = 0; p < PARTS; p++) {
      const int o = p * V::WIDTH;
      bx[p] = V::load(pb.x + o), by[p] = V::load(pb.y + o), bz[p] = V::load(pb.z + o), bq[p] = V::load(pb.q + o);
      fbx[p] = V::load(fb.x + o), fby[p] = V::load(fb.y + o), fbz[p] = V::load(fb.z + o);
    }
    for (unsigned m = in_reach; m; m &= m - 1) {
      const int la = __builtin_ctz(m);
      for (int p = 0; p < PARTS; p++) {
        const int o = p * V::WIDTH;
        double *const fa[3] = {acc[la].x + o, acc[la].y + o, acc[la].z + o};
        patch_row<V, STYLE, SOFT, EFLAG>(pa.x[la], pa.y[la], pa.z[la], kq[la], bx[p], by[p], bz[p], bq[p], rc2,
                                         eps2, law.shift, fbx[p], fby[p], fbz[p], fa, el[la][p]);
      }
    }
    for (int p = 0; p < PARTS; p++) {
      const int o = p * V::WIDTH;
      V::store(fb.x + o, fbx[p]);
      V::store(fb.y + o, fby[p]);
      V::store(fb.z + o, fbz[p]);
    }
  }
  if (EFLAG)
    for (unsigned m = in_reach; m; m &= m - 1) {
      double sum = 0.0;    // the row's 8 lanes in order, part by part
      for (int p = 0; p < PARTS; p++) sum = lane_sum<V>(el[__builtin_ctz(m)][p], sum);
      *epair_r += sum;
    }
}

// The same forces as grain_patch_forces for the hard and shifted cut-offs, in the vectors of V,
// with V::rsqrt for the square root and division. The patches of a block of i in reach of a
// neighbour are found as one mask (V::WIDTH patches per vector operation), and every force and
// energy receives its terms in the generic code's order. The caller checks the CPU.
template <class V, int STYLE, bool SOFT, bool EFLAG>
TRIBODEM_VEC_TARGET void grain_patch_forces_vec(const PatchBlock *__restrict blocks, ForceBlock *__restrict forces,
                                                int ib0, int ib1, const ReachTerms *__restrict reach, int nreach,
                                                double ke, double, double *__restrict epair, KernelScratch &)
{
  static_assert(STYLE == CUT_HARD || STYLE == CUT_SHIFTED, "yukawa: generic code only");
  using reg = typename V::reg;
  constexpr int PARTS = LANES / V::WIDTH;
  for (int A = ib0; A < ib1; A++) {
    const PatchBlock &pa = blocks[A];
    reg ax[PARTS], ay[PARTS], az[PARTS];
    for (int p = 0; p < PARTS; p++) {
      ax[p] = V::load(pa.x + p * V::WIDTH);
      ay[p] = V::load(pa.y + p * V::WIDTH);
      az[p] = V::load(pa.z + p * V::WIDTH);
    }
    ForceBlock acc[LANES];
    zero_lane_sums<V>(acc);
    alignas(64) double kq[LANES];
    for (int la = 0; la < LANES; la++) kq[la] = ke * pa.q[la];
    for (int r = 0; r < nreach; r++) {
      const ReachTerms &t = reach[r];
      const reg cx = V::set1(t.cx), cy = V::set1(t.cy), cz = V::set1(t.cz), reach2 = V::set1(t.law->reach2);
      unsigned in_reach = 0;
      for (int p = 0; p < PARTS; p++)
        in_reach |= reach_mask<V>(ax[p], ay[p], az[p], cx, cy, cz, reach2) << (p * V::WIDTH);
      if (in_reach) neighbour_rows<V, STYLE, SOFT, EFLAG>(blocks, forces, pa, in_reach, kq, t, acc, epair + r);
    }
    add_patch_sums(acc, forces[A]);
  }
}

/* ----------------------------------------------------------------------
   Mixed-precision patch forces (pair coul/patch `precision mixed`), for V
   a float type of LANES lanes (VecFloat8, VecFloat8Avx2). The same forces
   as grain_patch_forces, computed as LAMMPS' INTEL and GPU packages do in
   mixed mode:
   - patch positions are offsets from their grain's centre in float32
     (|offset| = R, so their rounding is ~6e-8 R whatever the box size);
     the centre distance of a grain pair is taken in double, then rounded:
     a patch pair's separation is exact to ~1e-7 of the grain radius;
   - distances and forces in float32, 8 lanes (a patch a of grain i
     against the 8 patches of a block of j), 1/sqrt by V::rsqrt (an
     estimate and Newton steps, to float rounding);
   - sums in float32 only over a few terms (one grain pair's patches, or
     one lane's few neighbours), then accumulated per patch in double.
   The error against the double kernel is measured and tested
   (docs/pair_coul_patch.md, "Precision").
------------------------------------------------------------------------- */

// Forces between the patches of grain i (float blocks ib0..ib1-1, centre xi) and those of its
// neighbours reach[0..nreach-1] (their centres in double), added in double to forces[] (+F on
// i's patches, -F on the neighbours'); with EFLAG the grain-pair energies go to epair[r]. Hard and
// shifted cut-offs. The double kernel's structure and order in 8 float lanes.
template <class V, int STYLE, bool SOFT, bool EFLAG>
TRIBODEM_VEC_TARGET void grain_patch_forces_mixed(const PatchBlockF *__restrict blocks,
                                                  ForceBlock *__restrict forces, int ib0, int ib1, const double *xi,
                                                  const ReachTerms *__restrict reach, int nreach, double ke,
                                                  double *__restrict epair)
{
  static_assert(STYLE == CUT_HARD || STYLE == CUT_SHIFTED, "mixed precision: hard and shifted cut-offs");
  static_assert(V::WIDTH == LANES, "a block per vector");
  using reg = typename V::reg;
  for (int A = ib0; A < ib1; A++) {
    const PatchBlockF &pa = blocks[A];
    const reg ax = V::load(pa.x), ay = V::load(pa.y), az = V::load(pa.z);
    alignas(32) float kq[LANES];
    V::store(kq, V::mul(V::set1(ke), V::load(pa.q)));
    LaneForceF acc[LANES];    // acc[la]: the force on patch la, lane by lane of its partners' blocks
    zero_lane_sums<V>(acc);
    for (int r = 0; r < nreach; r++) {
      const ReachTerms &t = reach[r];
      const PairLaw &law = *t.law;
      // j's centre relative to i's, in double, then rounded: the patch separations keep ~1e-7 R
      const reg cx = V::set1(t.cx - xi[0]), cy = V::set1(t.cy - xi[1]), cz = V::set1(t.cz - xi[2]);
      const unsigned in_reach = reach_mask<V>(ax, ay, az, cx, cy, cz, V::set1(law.reach2));
      if (!in_reach) continue;
      const reg rc2 = V::set1(law.rc2), eps2 = V::set1(law.eps2);
      reg el = V::zero();
      for (int B = t.b0; B < t.b1; B++) {
        const PatchBlockF &pb = blocks[B];
        // j's patches relative to i's centre
        const reg bx = V::add(V::load(pb.x), cx), by = V::add(V::load(pb.y), cy), bz = V::add(V::load(pb.z), cz);
        const reg bq = V::load(pb.q);
        // the force on the block's patches: a float sum over this grain pair's few rows
        reg fbx = V::zero(), fby = V::zero(), fbz = V::zero();
        for (unsigned m = in_reach; m; m &= m - 1) {
          const int la = __builtin_ctz(m);
          float *const fa[3] = {acc[la].x, acc[la].y, acc[la].z};
          patch_row<V, STYLE, SOFT, EFLAG>(pa.x[la], pa.y[la], pa.z[la], kq[la], bx, by, bz, bq, rc2, eps2,
                                           law.shift, fbx, fby, fbz, fa, el);
        }
        ForceBlock &fb = forces[B];
        V::add_to_doubles(fb.x, fbx);
        V::add_to_doubles(fb.y, fby);
        V::add_to_doubles(fb.z, fbz);
      }
      if (EFLAG) epair[r] += lane_sum<V>(el);
    }
    // each patch of i: its lanes summed in double
    add_patch_sums(acc, forces[A]);
  }
}
