/* ----------------------------------------------------------------------
   fix COUL/PATCH/HOLD (fix_coul_patch_hold.h)
------------------------------------------------------------------------- */

#include "fix_coul_patch_hold.h"

#include "atom.h"
#include "memory.h"

using namespace LAMMPS_NS;

FixCoulPatchHold::FixCoulPatchHold(LAMMPS *lmp, int narg, char **arg) : Fix(lmp, narg, arg), held(nullptr)
{
  create_attribute = 1;
  maxexchange = NVALUES;
  grow_arrays(atom->nmax);
  atom->add_callback(Atom::GROW);
  for (int i = 0; i < atom->nlocal; i++) set_arrays(i);
}

FixCoulPatchHold::~FixCoulPatchHold()
{
  if (copymode) return;
  atom->delete_callback(id, Atom::GROW);
  memory->destroy(held);
}

void FixCoulPatchHold::grow_arrays(int nmax)
{
  memory->grow(held, nmax, NVALUES, "coul/patch/hold:held");
}

void FixCoulPatchHold::copy_arrays(int i, int j, int)
{
  for (int k = 0; k < NVALUES; k++) held[j][k] = held[i][k];
}

// a grain created during the run holds no force until the next refresh
void FixCoulPatchHold::set_arrays(int i)
{
  for (int k = 0; k < NVALUES; k++) held[i][k] = 0.0;
}

int FixCoulPatchHold::pack_exchange(int i, double *buf)
{
  for (int k = 0; k < NVALUES; k++) buf[k] = held[i][k];
  return NVALUES;
}

int FixCoulPatchHold::unpack_exchange(int i, double *buf)
{
  for (int k = 0; k < NVALUES; k++) held[i][k] = buf[k];
  return NVALUES;
}

double FixCoulPatchHold::memory_usage()
{
  return static_cast<double>(atom->nmax) * NVALUES * sizeof(double);
}
