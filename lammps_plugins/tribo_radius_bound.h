/* ----------------------------------------------------------------------
   The largest grain radius per type a pair style's neighbour cut-off is
   sized for, and the check that no grain outgrew it (fix adapt, set): LAMMPS
   glue shared by pair cohesion/bond and pair coul/patch, whose cut-offs
   reach past contact and would otherwise silently miss partners.
------------------------------------------------------------------------- */

#ifndef TRIBODEM_TRIBO_RADIUS_BOUND_H
#define TRIBODEM_TRIBO_RADIUS_BOUND_H

#include <vector>

namespace LAMMPS_NS {
class LAMMPS;
}

namespace TriboDEM {

// per type (index 1..ntypes; 0 unused), over all ranks: the largest radius of the grains present
// and of those fixes will insert (fix pour, fix deposit report it through extract("radius"), as
// pair granular reads it), at least rmax (the pair style's keyword; 0: none)
std::vector<double> largest_radii(LAMMPS_NS::LAMMPS *lmp, double rmax);

// an error naming the first owned grain larger than its type's bound and the keyword rmax (error->one,
// as LAMMPS' per-atom checks: it stops all ranks; no reduction each step)
void check_radii(LAMMPS_NS::LAMMPS *lmp, const char *style, const std::vector<double> &maxrad);

}    // namespace TriboDEM

#endif
