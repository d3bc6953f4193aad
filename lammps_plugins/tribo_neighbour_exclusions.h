/* ----------------------------------------------------------------------
   The pairs LAMMPS leaves out of its contacts, for the contact-charging
   fixes' own contact candidates (ContactCandidates, which bins grains itself
   rather than use a LAMMPS neighbour list, tribo_contact_list.h): a pair that
   never touches in pair granular must not charge either (docs/fix_tribo_patch.md,
   "Clumps and exclusions"). Three ways, each tested as LAMMPS does:
     - neigh_modify exclude (type, group and molecule): NPair::exclusion, on the
       settings Neighbor::init made for this run;
     - neigh_modify include: only grains of the include group are binned;
     - bonded grains whose special_bonds lj factor is 0 (1-2, 1-3, 1-4
       neighbours, NPair::find_special; the wheel's headers do not declare
       molecule templates, so bonded systems from templates are refused):
       pair granular skips them (factor_lj == 0), whether the list holds them
       with their special bits or, with coul 0 as well, not at all; a pair
       farther apart than half a periodic box is no special pair
       (Domain::minimum_image_check).
------------------------------------------------------------------------- */
#ifndef TRIBODEM_TRIBO_NEIGHBOUR_EXCLUSIONS_H
#define TRIBODEM_TRIBO_NEIGHBOUR_EXCLUSIONS_H

#include "atom.h"
#include "domain.h"
#include "error.h"
#include "force.h"
#include "group.h"
#include "lammps.h"
#include "neighbor.h"
#include "tribo_contact_list.h"

namespace TriboDEM {

// whether LAMMPS' neigh_modify exclude leaves out the pair (i, j) of owned or ghost atoms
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

// j's special-neighbour degree for owned atom i (per-atom bond topology): 1, 2 or 3 (1-2, 1-3,
// 1-4), 0 if none
inline int special_degree(const LAMMPS_NS::Atom *atom, int i, int j)
{
  const int *nspecial = atom->nspecial[i];
  const LAMMPS_NS::tagint *special = atom->special[i], tj = atom->tag[j];
  for (int k = 0; k < nspecial[2]; k++)
    if (special[k] == tj) return k < nspecial[0] ? 1 : (k < nspecial[1] ? 2 : 3);
  return 0;
}

inline bool special_lj_zero(const LAMMPS_NS::Force *force)
{
  return force->special_lj[1] == 0.0 || force->special_lj[2] == 0.0 || force->special_lj[3] == 0.0;
}

// at init (collective): bonded grains from molecule templates cannot be checked (above)
inline void check_bonded_grains_supported(LAMMPS_NS::LAMMPS *lmp, const char *style)
{
  const LAMMPS_NS::Atom *atom = lmp->atom;
  if (atom->molecular == LAMMPS_NS::Atom::TEMPLATE && atom->nbonds > 0 && special_lj_zero(lmp->force))
    lmp->error->all(FLERR, "Fix {}: bonded grains from molecule templates (atom_style template) with a "
                    "special_bonds lj factor 0 are not supported (their contacts could not be left out as "
                    "pair granular leaves them out); use per-atom bonds (atom_style bond) or special_bonds lj 1 1 1",
                    style);
}

// whether pair granular leaves the bonded pair (owned i, j) out: special_bonds lj factor 0
inline bool bonded_without_contact(LAMMPS_NS::LAMMPS *lmp, int i, int j)
{
  const int degree = special_degree(lmp->atom, i, j);
  if (degree == 0 || lmp->force->special_lj[degree] != 0.0) return false;
  double **x = lmp->atom->x;
  double d[3] = {x[i][0] - x[j][0], x[i][1] - x[j][1], x[i][2] - x[j][2]};
  return !lmp->domain->minimum_image_check(d[0], d[1], d[2]);
}

// drops from the candidates (i owned) the pairs LAMMPS leaves out of pair granular's contacts
inline void drop_excluded_pairs(LAMMPS_NS::LAMMPS *lmp, ContactCandidates &cand)
{
  const LAMMPS_NS::Neighbor *nb = lmp->neighbor;
  const LAMMPS_NS::Atom *atom = lmp->atom;
  const bool bonded = atom->molecular == LAMMPS_NS::Atom::MOLECULAR && special_lj_zero(lmp->force);
  const int include = nb->includegroup ? lmp->group->bitmask[nb->includegroup] : 0;
  if (!nb->exclude && !bonded && !include) return;
  const int *mask = atom->mask;
  cand.drop([=](int i, int j) {
    return (include && !(mask[i] & include && mask[j] & include)) ||
        (nb->exclude && excluded_by_neighbor(nb, atom, i, j)) || (bonded && bonded_without_contact(lmp, i, j));
  });
}

}    // namespace TriboDEM
#endif
