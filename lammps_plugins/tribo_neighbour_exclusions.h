/* ----------------------------------------------------------------------
   LAMMPS' `neigh_modify exclude` for the contact-charging fixes' own contact
   candidates (ContactCandidates, which bins grains itself rather than use a
   LAMMPS neighbour list, tribo_contact_list.h): a pair LAMMPS excludes from
   its neighbour lists never touches in pair granular, so it must not charge
   either (docs/fix_tribo_patch.md, "Clumps and exclusions"). The test is
   that of LAMMPS' NPair::exclusion (npair.cpp), on the settings
   Neighbor::init made for this run (type, group and molecule exclusions).
------------------------------------------------------------------------- */
#ifndef TRIBODEM_TRIBO_NEIGHBOUR_EXCLUSIONS_H
#define TRIBODEM_TRIBO_NEIGHBOUR_EXCLUSIONS_H

#include "atom.h"
#include "neighbor.h"
#include "tribo_contact_list.h"

namespace TriboDEM {

// whether LAMMPS' neighbour lists leave out the pair (i, j) of owned or ghost atoms
inline bool excluded_by_neighbor(const LAMMPS_NS::Neighbor *nb, const LAMMPS_NS::Atom *atom, int i, int j)
{
  const int *type = atom->type, *mask = atom->mask;
  if (nb->nex_type && nb->ex_type[type[i]][type[j]]) return true;
  for (int m = 0; m < nb->nex_group; m++)
    if ((mask[i] & nb->ex1_bit[m] && mask[j] & nb->ex2_bit[m]) ||
        (mask[i] & nb->ex2_bit[m] && mask[j] & nb->ex1_bit[m]))
      return true;
  for (int m = 0; m < nb->nex_mol; m++) {
    if (!(mask[i] & nb->ex_mol_bit[m] && mask[j] & nb->ex_mol_bit[m])) continue;
    const bool same = atom->molecule[i] == atom->molecule[j];
    if (nb->ex_mol_intra[m] ? same : !same) return true;
  }
  return false;
}

// drops from the candidates the pairs LAMMPS' neighbour lists exclude (nothing to do without
// neigh_modify exclude)
inline void drop_excluded_pairs(const LAMMPS_NS::Neighbor *nb, const LAMMPS_NS::Atom *atom, ContactCandidates &cand)
{
  if (!nb->exclude) return;
  cand.drop([nb, atom](int i, int j) { return excluded_by_neighbor(nb, atom, i, j); });
}

}    // namespace TriboDEM
#endif
