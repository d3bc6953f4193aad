/* ----------------------------------------------------------------------
   The clump (rigid body) of each owned and ghost grain for ContactCandidates:
   LAMMPS' molecule IDs, as fix rigid/small molecule uses them. Grains of one
   nonzero molecule ID never charge each other (docs/fix_tribo_patch.md,
   "Clumps and exclusions"); without molecule IDs there are no clumps (nullptr).
------------------------------------------------------------------------- */
#ifndef TRIBODEM_TRIBO_CLUMP_IDS_H
#define TRIBODEM_TRIBO_CLUMP_IDS_H

#include "atom.h"

#include <vector>

namespace TriboDEM {

inline const long long *clump_ids(const LAMMPS_NS::Atom *atom, std::vector<long long> &ids)
{
  if (!atom->molecule_flag || !atom->molecule) return nullptr;
  const int nall = atom->nlocal + atom->nghost;
  ids.assign(atom->molecule, atom->molecule + nall);
  return ids.data();
}

}    // namespace TriboDEM
#endif
