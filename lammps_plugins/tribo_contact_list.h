/* ----------------------------------------------------------------------
   Candidate grain-grain contacts of the owned grains, found in cells of the
   contact reach (used by fix tribo/patch; no LAMMPS dependency, unit-tested
   through tribodem_physics.so against a brute-force search).

   Why not a LAMMPS neighbour list: LAMMPS bins every perpetual list with the
   bins and stencil of the largest pair cut-off, here that of the patch
   forces (two diameters), and (22 Jul 2025) drops a requested cut-off below
   the smallest pair cut-off. Its contact list (half, newton off, by size)
   therefore cost 3x the plain drum's granular list (0.84 s of a 12 s
   benchmark window, 8000 grains); these cells cost about a third of it.
------------------------------------------------------------------------- */
#ifndef TRIBODEM_TRIBO_CONTACT_LIST_H
#define TRIBODEM_TRIBO_CONTACT_LIST_H

#include <vector>

namespace TriboDEM {

class ContactCandidates {
 public:
  // Pairs (i, j) with i < nlocal (owned), j < nall, j != i and
  // |x_i - x_j| <= r_i + r_j + skin: every owned-owned pair once (j > i) and every
  // owned-ghost pair (j >= nlocal), as a LAMMPS half list with newton off.
  // x holds nall rows of 3 coordinates, contiguous. With `wanted` (nall flags), only pairs
  // of two wanted grains: the others are neither binned nor listed (fix tribo/patch passes
  // open_sides, so a saturated bed lists nothing). With `body` (nall body IDs, e.g. LAMMPS
  // molecule IDs), no pair of two grains with the same nonzero ID: the spheres of one rigid
  // clump never touch each other (docs/fix_tribo_patch.md, "Clumps and exclusions").
  void build(const double *x, const double *radius, int nlocal, int nall, double skin,
             const int *wanted = nullptr, const long long *body = nullptr);

  // removes the pairs (i, j) for which excluded(i, j) holds (e.g. LAMMPS' neigh_modify exclude:
  // tribo_neighbour_exclusions.h), keeping the order of the others
  template <class Excluded> void drop(Excluded excluded)
  {
    int kept = 0;
    for (int i = 0; i + 1 < static_cast<int>(start.size()); i++) {
      const int b = start[i], e = start[i + 1];
      start[i] = kept;
      for (int k = b; k < e; k++)
        if (!excluded(i, partner[k])) partner[kept++] = partner[k];
    }
    if (!start.empty()) start.back() = kept;
    partner.resize(kept);
  }

  // partners of owned grain i: partners()[begin(i) .. end(i))
  int begin(int i) const { return start[i]; }
  int end(int i) const { return start[i + 1]; }
  const int *partners() const { return partner.data(); }
  int size() const { return static_cast<int>(partner.size()); }

 private:
  std::vector<int> start, partner;
  std::vector<int> binned, cell_start, cell_atoms, cell_of;
};

}    // namespace TriboDEM
#endif
