#include "tribo_radius_bound.h"

#include "atom.h"
#include "error.h"
#include "fix.h"
#include "lammps.h"
#include "modify.h"

#include <algorithm>
#include <mpi.h>

using namespace LAMMPS_NS;

namespace TriboDEM {

std::vector<double> largest_radii(LAMMPS *lmp, double rmax)
{
  Atom *atom = lmp->atom;
  const int ntypes = atom->ntypes;
  std::vector<double> local(ntypes + 1, rmax), global(ntypes + 1, 0.0);
  for (int i = 0; i < atom->nlocal; i++) local[atom->type[i]] = std::max(local[atom->type[i]], atom->radius[i]);
  for (auto *ifix : lmp->modify->get_fix_list())
    for (int t = 1; t <= ntypes; t++) {
      int itype = t;
      const auto *r = static_cast<const double *>(ifix->extract("radius", itype));
      if (r && itype == 0) local[t] = std::max(local[t], *r);    // (itype 0: a scalar for type t)
    }
  MPI_Allreduce(local.data(), global.data(), ntypes + 1, MPI_DOUBLE, MPI_MAX, lmp->world);
  global[0] = 0.0;
  return global;
}

void check_radii(LAMMPS *lmp, const char *style, const std::vector<double> &maxrad)
{
  const Atom *atom = lmp->atom;
  const double *radius = atom->radius;
  const int *type = atom->type;
  for (int i = 0; i < atom->nlocal; i++)
    if (radius[i] > maxrad[type[i]])
      lmp->error->one(FLERR,
                      "{}: grain {} (type {}) has radius {} > {}, the largest radius of its type at the start "
                      "of the run; use the pair_style keyword rmax",
                      style, atom->tag[i], type[i], radius[i], maxrad[type[i]]);
}

}    // namespace TriboDEM
