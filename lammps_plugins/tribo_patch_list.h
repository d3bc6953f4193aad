/* ----------------------------------------------------------------------
   The patch-pair list of pair coul/patch (no LAMMPS dependency): a Verlet
   list of patches, as LAMMPS keeps one of atoms (docs/pair_coul_patch.md,
   "Patch-pair list").

   Every pair of charged patches (a of grain i, b of a neighbour j) closer
   than r_cut + skin is listed once; each step only the listed pairs are
   computed, their cut-off decided by r^2 < r_cut^2 alone, so the forces
   are those of the full sum as long as no two patches of different grains
   have together moved more than the skin since the list was built (they
   then cannot have come from beyond r_cut + skin to within r_cut). The
   caller rebuilds the list when that may no longer hold
   (PairCoulPatch::patch_list_stale).

   The list is kept in rows (a patch a and a pair law) of chunks of CHUNK
   partners, so that the kernel takes a chunk per vector with a's terms in
   registers for the whole row; builders in tribo_patch_list.cpp.

   Patches are named by their index among the step's charged patches
   (those of grain i are start[i] .. start[i+1]-1, tribo_patch_view.h); the
   list is valid while every grain keeps its count of charged patches.
------------------------------------------------------------------------- */

#ifndef TRIBODEM_TRIBO_PATCH_LIST_H
#define TRIBODEM_TRIBO_PATCH_LIST_H

#include "tribo_patch_kernel.h"

#include <vector>

namespace TriboDEM {

// a patch's position and charge, and the force on it: 256 bits each, a patch loaded with one
// vector instruction, both in one cache line
struct alignas(32) PatchPoint {
  double x, y, z, q;
};
struct alignas(32) PatchForce {
  double x, y, z, unused;
};
struct alignas(64) PatchSlot {
  PatchPoint p;
  PatchForce f;
};

// The list: rows of one patch a (of grain i) and one pair law (laws[law]), each with the chunks
// [c0, c1) of CHUNK partner patches b of a's neighbours; a row's last chunk is filled up with the
// list's idle patch (far, uncharged: the index after the last patch).
constexpr int CHUNK = 4;
struct PatchChunk {
  int b[CHUNK];
};
struct PatchRow {
  int a, law, c0, c1;
};
struct PatchList {
  std::vector<PatchRow> rows;
  std::vector<PatchChunk> chunks;
  std::vector<int> partners;    // the builders' scratch: partners of the patches of one grain
  std::vector<int> counts;      // (the AVX2 builder: the partners found so far per patch of i)
  void clear()
  {
    rows.clear();
    chunks.clear();
  }
  // partners p[0..n-1] as a row of patch a and law `law` (nothing if n = 0); p has room for the
  // idle entries that fill its last chunk
  void add_row(int a, int law, int *p, int n, int idle);
};

// a law's list distances: (r_cut + skin)^2 between patches, (r_cut + R_j + skin)^2 from a patch of
// i to j's centre
struct ListReach {
  double cut2, reach2;
};

// a neighbour of grain i for the list: its patches p0 .. p1-1, its centre, its law's index
struct ListNeighbour {
  int p0, p1;
  double cx, cy, cz;
  int law;
};

// the neighbours nbr[0..n-1] by law index, ascending, the order of their list kept within a law (a
// row per law; a mono-disperse bed: already in order, nothing moved)
void order_by_law(ListNeighbour *nbr, int n);

// Appends to the list the patch pairs of grain i (patches a0 .. a1-1 at px, py, pz) with its
// neighbours nbr[0..n-1] closer than r_cut + skin: a row per patch of i and law, the partners in
// the order of the neighbours, then of their patches. The neighbours come with their law indices
// ascending; far[law]: the law's list distances; idle: the idle patch's index.
void list_patch_rows(const double *px, const double *py, const double *pz, int a0, int a1, const ListNeighbour *nbr,
                     int n, const ListReach *far, int idle, PatchList &list);
#if TRIBODEM_VECTOR_PATHS
// the same rows in AVX2 vectors (px, py, pz readable 3 entries past the last patch), law by law
// (with several laws the rows of one patch are not consecutive); the caller checks the CPU
void list_patch_rows_avx2(const double *px, const double *py, const double *pz, int a0, int a1,
                          const ListNeighbour *nbr, int n, const ListReach *far, int idle, PatchList &list);
#endif

// the largest sum of two patches' displacements over pairs of patches of different grains: S
// against the positions x0, y0, z0, grain g's patches start[g] .. start[g+1]-1 (the two largest
// displacements of different grains)
double largest_shift_pair(const PatchSlot *S, const double *x0, const double *y0, const double *z0, const int *start,
                          int ngrains);

// a grain's force (0-2) and torque about its centre c (3-5) from the forces on its patches
// S[m0..m1-1], added to fti in patch order
inline void add_slots_to_grain(const PatchSlot *S, int m0, int m1, const double *c, double *fti)
{
  for (int m = m0; m < m1; m++) add_patch_to_grain(S[m].p.x, S[m].p.y, S[m].p.z, S[m].f.x, S[m].f.y, S[m].f.z, c, fti);
}

// The forces of the listed pairs (patches and their forces: S; laws), added to S[].f (+F on a, -F
// on b); with EFLAG each lane's energy (0 outside the cut-off) to elane[CHUNK * chunk + lane]. The
// same law and cut-off test per pair as grain_patch_forces; the portable form.
template <int STYLE, bool SOFT, bool EFLAG>
TRIBODEM_CLONES void listed_patch_forces(PatchSlot *__restrict S, const PatchRow *__restrict rows, int nrows,
                                         const PatchChunk *__restrict chunks, const PairLaw *__restrict laws,
                                         double ke, double lambinv, double *__restrict elane)
{
  for (int w = 0; w < nrows; w++) {
    const PatchRow &row = rows[w];
    const PatchPoint &pa = S[row.a].p;
    if (pa.q == 0.0) continue;    // an uncharged patch (a list of all patches)
    const PairLaw &law = laws[row.law];
    const double kqa = ke * pa.q;
    double fx = 0.0, fy = 0.0, fz = 0.0;
    for (int c = row.c0; c < row.c1; c++)
      for (int l = 0; l < CHUNK; l++) {
        const int b = chunks[c].b[l];
        const PatchPoint &pb = S[b].p;
        const double dx = pa.x - pb.x, dy = pa.y - pb.y, dz = pa.z - pb.z;
        const double r2 = dx * dx + dy * dy + dz * dz;
        double e;
        const double s = patch_kernel<STYLE, SOFT>(r2, law.eps2, kqa * pb.q, law.shift, lambinv, e);
        const bool inside = r2 < law.rc2;
        const double f = inside ? s : 0.0;
        const double gx = f * dx, gy = f * dy, gz = f * dz;
        fx += gx;
        fy += gy;
        fz += gz;
        S[b].f.x -= gx;
        S[b].f.y -= gy;
        S[b].f.z -= gz;
        if (EFLAG) elane[CHUNK * c + l] = inside ? e : 0.0;
      }
    S[row.a].f.x += fx;
    S[row.a].f.y += fy;
    S[row.a].f.z += fz;
  }
}

#if TRIBODEM_VECTOR_PATHS
// The same in AVX2 vectors, a chunk per vector (the hard and shifted laws: avx2::vector_law). The
// caller checks the CPU.
template <int STYLE, bool SOFT, bool EFLAG>
TRIBODEM_AVX2 void listed_patch_forces_avx2(PatchSlot *__restrict S, const PatchRow *__restrict rows, int nrows,
                                            const PatchChunk *__restrict chunks, const PairLaw *__restrict laws,
                                            double ke, double *__restrict elane)
{
  using V = VecDouble4;
  static_assert(V::WIDTH == CHUNK, "a chunk per vector");
  for (int w = 0; w < nrows; w++) {
    const PatchRow &row = rows[w];
    const PatchPoint &pa = S[row.a].p;
    if (pa.q == 0.0) continue;    // an uncharged patch (a list of all patches)
    const PairLaw &law = laws[row.law];
    const __m256d ax = V::set1(pa.x), ay = V::set1(pa.y), az = V::set1(pa.z), kqa = V::set1(ke * pa.q);
    const __m256d rc2 = V::set1(law.rc2), eps2 = V::set1(law.eps2);
    __m256d fa = V::zero();    // the force on a: (x, y, z, 0)
    for (int c = row.c0; c < row.c1; c++) {
      const int *b = chunks[c].b;
      // the chunk's 4 patches (x, y, z, q each), transposed into x, y, z, q vectors
      const __m256d p0 = _mm256_load_pd(&S[b[0]].p.x), p1 = _mm256_load_pd(&S[b[1]].p.x);
      const __m256d p2 = _mm256_load_pd(&S[b[2]].p.x), p3 = _mm256_load_pd(&S[b[3]].p.x);
      const __m256d t0 = _mm256_unpacklo_pd(p0, p1), t1 = _mm256_unpackhi_pd(p0, p1);
      const __m256d t2 = _mm256_unpacklo_pd(p2, p3), t3 = _mm256_unpackhi_pd(p2, p3);
      const __m256d bx = _mm256_permute2f128_pd(t0, t2, 0x20), bz = _mm256_permute2f128_pd(t0, t2, 0x31);
      const __m256d by = _mm256_permute2f128_pd(t1, t3, 0x20), bq = _mm256_permute2f128_pd(t1, t3, 0x31);
      const __m256d dx = V::sub(ax, bx), dy = V::sub(ay, by), dz = V::sub(az, bz);
      const __m256d r2 = V::fmadd(dz, dz, V::fmadd(dy, dy, V::mul(dx, dx)));
      const V::mask inside = V::less(r2, rc2);
      __m256d fs, e;
      avx2::vector_law<V, STYLE, SOFT>(r2, eps2, V::mul(kqa, bq), law.shift, fs, e);
      const __m256d f = V::maskz(inside, fs);
      const __m256d gx = V::mul(f, dx), gy = V::mul(f, dy), gz = V::mul(f, dz);
      // back to one (x, y, z, 0) vector per patch
      const __m256d u0 = _mm256_unpacklo_pd(gx, gy), u1 = _mm256_unpackhi_pd(gx, gy);
      const __m256d u2 = _mm256_unpacklo_pd(gz, V::zero()), u3 = _mm256_unpackhi_pd(gz, V::zero());
      const __m256d g0 = _mm256_permute2f128_pd(u0, u2, 0x20), g1 = _mm256_permute2f128_pd(u1, u3, 0x20);
      const __m256d g2 = _mm256_permute2f128_pd(u0, u2, 0x31), g3 = _mm256_permute2f128_pd(u1, u3, 0x31);
      double *fb0 = &S[b[0]].f.x, *fb1 = &S[b[1]].f.x, *fb2 = &S[b[2]].f.x, *fb3 = &S[b[3]].f.x;
      _mm256_store_pd(fb0, V::sub(_mm256_load_pd(fb0), g0));
      _mm256_store_pd(fb1, V::sub(_mm256_load_pd(fb1), g1));
      _mm256_store_pd(fb2, V::sub(_mm256_load_pd(fb2), g2));
      _mm256_store_pd(fb3, V::sub(_mm256_load_pd(fb3), g3));
      fa = V::add(fa, V::add(V::add(g0, g1), V::add(g2, g3)));
      if (EFLAG) _mm256_storeu_pd(elane + CHUNK * c, V::maskz(inside, e));
    }
    double *fpa = &S[row.a].f.x;
    _mm256_store_pd(fpa, V::add(_mm256_load_pd(fpa), fa));
  }
}
#endif

}    // namespace TriboDEM

#endif
