#include "tribo_contact_list.h"

#include <algorithm>
#include <cmath>

namespace TriboDEM {

void ContactCandidates::build(const double *x, const double *radius, int nlocal, int nall, double skin,
                              const int *wanted, const long long *body)
{
  start.assign(nlocal + 1, 0);
  partner.clear();
  binned.clear();
  for (int a = 0; a < nall; a++)
    if (!wanted || wanted[a]) binned.push_back(a);
  if (nlocal == 0 || binned.empty()) return;

  // cells at least as wide as the largest reach r_i + r_j + skin: partners lie in the 27
  // cells around a grain's own
  double lo[3], hi[3], rmax = 0.0;
  for (int d = 0; d < 3; d++) lo[d] = hi[d] = x[3 * binned[0] + d];
  for (int a : binned) {
    for (int d = 0; d < 3; d++) {
      lo[d] = std::min(lo[d], x[3 * a + d]);
      hi[d] = std::max(hi[d], x[3 * a + d]);
    }
    rmax = std::max(rmax, radius[a]);
  }
  const long nbinned = static_cast<long>(binned.size());
  const double reach = std::max(2.0 * rmax + skin, 1e-300);
  long n[3];
  for (int d = 0; d < 3; d++) n[d] = std::max(1L, static_cast<long>((hi[d] - lo[d]) / reach));
  // a dilute system in a large box: fewer, larger cells (at most ~2 per grain)
  const long most = 2L * nbinned + 27;
  while (n[0] * n[1] * n[2] > most) {
    const double shrink = std::cbrt(static_cast<double>(n[0] * n[1] * n[2]) / most) * 1.01;
    for (int d = 0; d < 3; d++) n[d] = std::max(1L, static_cast<long>(n[d] / shrink));
  }
  double inv[3];
  for (int d = 0; d < 3; d++) inv[d] = hi[d] > lo[d] ? n[d] / (hi[d] - lo[d]) : 0.0;
  const long ncell = n[0] * n[1] * n[2];

  // counting sort of the binned grains into cells (cell_of: per grain, -1 if not binned)
  cell_of.assign(nall, -1);
  cell_start.assign(ncell + 1, 0);
  for (int a : binned) {
    long c[3];
    for (int d = 0; d < 3; d++) c[d] = std::min(n[d] - 1, static_cast<long>((x[3 * a + d] - lo[d]) * inv[d]));
    cell_of[a] = static_cast<int>(c[0] + n[0] * (c[1] + n[1] * c[2]));
    cell_start[cell_of[a] + 1]++;
  }
  for (long c = 0; c < ncell; c++) cell_start[c + 1] += cell_start[c];
  cell_atoms.resize(nbinned);
  std::vector<int> fill(cell_start.begin(), cell_start.end() - 1);
  for (int a : binned) cell_atoms[fill[cell_of[a]]++] = a;

  for (int i = 0; i < nlocal; i++) {
    const long ci = cell_of[i];
    if (ci < 0) {    // not wanted: no partners
      start[i + 1] = static_cast<int>(partner.size());
      continue;
    }
    const long cx = ci % n[0], cy = (ci / n[0]) % n[1], cz = ci / (n[0] * n[1]);
    const double xi = x[3 * i], yi = x[3 * i + 1], zi = x[3 * i + 2], ri = radius[i] + skin;
    for (long z = std::max(0L, cz - 1); z <= std::min(n[2] - 1, cz + 1); z++)
      for (long y = std::max(0L, cy - 1); y <= std::min(n[1] - 1, cy + 1); y++)
        for (long xc = std::max(0L, cx - 1); xc <= std::min(n[0] - 1, cx + 1); xc++) {
          const long c = xc + n[0] * (y + n[1] * z);
          for (int k = cell_start[c]; k < cell_start[c + 1]; k++) {
            const int j = cell_atoms[k];
            if (j < nlocal && j <= i) continue;    // owned pairs once
            if (body && body[i] != 0 && body[j] == body[i]) continue;    // one clump
            const double dx = x[3 * j] - xi, dy = x[3 * j + 1] - yi, dz = x[3 * j + 2] - zi;
            const double cut = ri + radius[j];
            if (dx * dx + dy * dy + dz * dz <= cut * cut) partner.push_back(j);
          }
        }
    start[i + 1] = static_cast<int>(partner.size());
  }
}

}    // namespace TriboDEM
