/* ----------------------------------------------------------------------
   The patch-pair list (tribo_patch_list.h; no LAMMPS dependency): its
   rows, the builders of one grain's rows (portable and AVX2), and the
   displacement measure of its staleness test.
------------------------------------------------------------------------- */

#include "tribo_patch_list.h"

#include <algorithm>
#include <cmath>
#include <cstring>

namespace TriboDEM {

void PatchList::add_row(int a, int law, int *p, int n, int idle)
{
  if (n == 0) return;
  const int nchunks = (n + CHUNK - 1) / CHUNK;
  for (int k = n; k < nchunks * CHUNK; k++) p[k] = idle;
  const size_t c0 = chunks.size();
  chunks.resize(c0 + nchunks);
  std::memcpy(chunks[c0].b, p, sizeof(int) * CHUNK * nchunks);
  rows.push_back({a, law, static_cast<int>(c0), static_cast<int>(c0) + nchunks});
}

void order_by_law(ListNeighbour *nbr, int n)
{
  const auto by_law = [](const ListNeighbour &u, const ListNeighbour &v) { return u.law < v.law; };
  if (!std::is_sorted(nbr, nbr + n, by_law)) std::stable_sort(nbr, nbr + n, by_law);
}

// room for every patch of every neighbour, and the idle entries of a last chunk
static int *partner_room(PatchList &list, const ListNeighbour *nbr, int n, int rows)
{
  int all = 0;
  for (int r = 0; r < n; r++) all += nbr[r].p1 - nbr[r].p0;
  const size_t need = static_cast<size_t>(rows) * (all + CHUNK);
  if (list.partners.size() < need) list.partners.resize(need);
  return list.partners.data();
}

TRIBODEM_CLONES void list_patch_rows(const double *px, const double *py, const double *pz, int a0, int a1,
                                     const ListNeighbour *nbr, int n, const ListReach *far, int idle, PatchList &list)
{
  int *partners = partner_room(list, nbr, n, 1);
  for (int a = a0; a < a1; a++) {
    const double ax = px[a], ay = py[a], az = pz[a];
    int np = 0, law = n ? nbr[0].law : -1;
    for (int r = 0; r < n; r++) {
      const ListNeighbour &t = nbr[r];
      if (t.law != law) {
        list.add_row(a, law, partners, np, idle);
        np = 0;
        law = t.law;
      }
      const ListReach &d = far[law];
      // j's patches sit on its surface: none within r_cut + skin of a farther than this from its centre
      const double cx = ax - t.cx, cy = ay - t.cy, cz = az - t.cz;
      if (cx * cx + cy * cy + cz * cz > d.reach2) continue;
      for (int b = t.p0; b < t.p1; b++) {
        const double dx = ax - px[b], dy = ay - py[b], dz = az - pz[b];
        partners[np] = b;    // kept only if close enough (no branch)
        np += dx * dx + dy * dy + dz * dz <= d.cut2 ? 1 : 0;
      }
    }
    list.add_row(a, law, partners, np, idle);
  }
}

#if TRIBODEM_VECTOR_PATHS
// the byte shuffles that pack the int32 lanes chosen by a 4-bit mask to the front (AVX2 has no
// compress instruction)
static const unsigned char *pack_shuffles()
{
  static const std::vector<unsigned char> table = [] {
    std::vector<unsigned char> t(16 * 16, 0x80);
    for (int m = 0; m < 16; m++)
      for (int l = 0, o = 0; l < 4; l++)
        if (m >> l & 1) {
          for (int k = 0; k < 4; k++) t[16 * m + 4 * o + k] = static_cast<unsigned char>(4 * l + k);
          o++;
        }
    return t;
  }();
  return table.data();
}

// the first n of 4 lanes (all for n >= 4)
static inline unsigned first_lanes(int n) { return n >= 4 ? 0xFu : (1u << n) - 1u; }

// the patches of i within reach of a neighbour's centre found 4 at a time, then for each of them
// the neighbour's patches tested 4 at a time and packed by a shuffle into that patch's partners
TRIBODEM_AVX2 void list_patch_rows_avx2(const double *px, const double *py, const double *pz, int a0, int a1,
                                        const ListNeighbour *nbr, int n, const ListReach *far, int idle,
                                        PatchList &list)
{
  const int na = a1 - a0;
  int *buf = partner_room(list, nbr, n, na);
  const int stride = static_cast<int>(list.partners.size() / (na > 0 ? na : 1));
  list.counts.assign(na, 0);
  int *np = list.counts.data();
  const unsigned char *shuffles = pack_shuffles();
  const __m128i lane = _mm_setr_epi32(0, 1, 2, 3);
  auto flush = [&](int law) {
    for (int a = 0; a < na; a++) {
      list.add_row(a0 + a, law, buf + a * stride, np[a], idle);
      np[a] = 0;
    }
  };
  int law = n ? nbr[0].law : -1;
  for (int r = 0; r < n; r++) {
    const ListNeighbour &t = nbr[r];
    if (t.law != law) {
      flush(law);
      law = t.law;
    }
    const ListReach &d = far[law];
    const __m256d reach2 = _mm256_set1_pd(d.reach2), cut2 = _mm256_set1_pd(d.cut2);
    const __m256d cx = _mm256_set1_pd(t.cx), cy = _mm256_set1_pd(t.cy), cz = _mm256_set1_pd(t.cz);
    const int nb = t.p1 - t.p0;
    for (int a4 = 0; a4 < na; a4 += 4) {
      const __m256d ex = _mm256_sub_pd(_mm256_loadu_pd(px + a0 + a4), cx);
      const __m256d ey = _mm256_sub_pd(_mm256_loadu_pd(py + a0 + a4), cy);
      const __m256d ez = _mm256_sub_pd(_mm256_loadu_pd(pz + a0 + a4), cz);
      const __m256d e2 = _mm256_fmadd_pd(ez, ez, _mm256_fmadd_pd(ey, ey, _mm256_mul_pd(ex, ex)));
      unsigned in_reach = _mm256_movemask_pd(_mm256_cmp_pd(e2, reach2, _CMP_LE_OQ)) & first_lanes(na - a4);
      for (; in_reach; in_reach &= in_reach - 1) {
        const int a = a4 + __builtin_ctz(in_reach);
        const __m256d ax = _mm256_set1_pd(px[a0 + a]), ay = _mm256_set1_pd(py[a0 + a]);
        const __m256d az = _mm256_set1_pd(pz[a0 + a]);
        int *out = buf + a * stride;
        int count = np[a];    // (in a register: the packed stores may alias np)
        for (int k = 0; k < nb; k += 4) {
          const __m256d dx = _mm256_sub_pd(ax, _mm256_loadu_pd(px + t.p0 + k));
          const __m256d dy = _mm256_sub_pd(ay, _mm256_loadu_pd(py + t.p0 + k));
          const __m256d dz = _mm256_sub_pd(az, _mm256_loadu_pd(pz + t.p0 + k));
          const __m256d d2 = _mm256_fmadd_pd(dz, dz, _mm256_fmadd_pd(dy, dy, _mm256_mul_pd(dx, dx)));
          const unsigned close = _mm256_movemask_pd(_mm256_cmp_pd(d2, cut2, _CMP_LE_OQ)) & first_lanes(nb - k);
          const __m128i ids = _mm_add_epi32(_mm_set1_epi32(t.p0 + k), lane);
          const __m128i packed =
              _mm_shuffle_epi8(ids, _mm_loadu_si128(reinterpret_cast<const __m128i *>(shuffles + 16 * close)));
          _mm_storeu_si128(reinterpret_cast<__m128i *>(out + count), packed);
          count += __builtin_popcount(close);
        }
        np[a] = count;
      }
    }
  }
  flush(law);
}
#endif

TRIBODEM_CLONES double largest_shift_pair(const PatchSlot *S, const double *x0, const double *y0, const double *z0,
                                          const int *start, int ngrains)
{
  double first = 0.0, second = 0.0;    // squared, of two different grains
  for (int g = 0; g < ngrains; g++) {
    double worst = 0.0;
    for (int m = start[g]; m < start[g + 1]; m++) {
      const double dx = S[m].p.x - x0[m], dy = S[m].p.y - y0[m], dz = S[m].p.z - z0[m];
      const double d2 = dx * dx + dy * dy + dz * dz;
      worst = d2 > worst ? d2 : worst;
    }
    if (worst > second) {
      second = worst > first ? first : worst;
      first = worst > first ? worst : first;
    }
  }
  return std::sqrt(first) + std::sqrt(second);
}

}    // namespace TriboDEM
