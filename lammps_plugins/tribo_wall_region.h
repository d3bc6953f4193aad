/* ----------------------------------------------------------------------
   Any LAMMPS region as the surface of a charged wall (tribo_wall_surface.h):
   the region fix wall/gran/region uses for the contact mechanics, read
   through region->surface(), moving and rotating with the region.

   Patch layout (docs/fix_tribo_wall.md, "Region walls"): patches are the
   cells of a cubic lattice fixed in the region's own frame (before its move
   and rotate), side s = sqrt(1.5 A) for the requested patch area A; a wall
   patch is the part of the surface inside one cell, a donor with
   probability p_D independently of every other cell. So the donor fraction
   of the surface area is p_D everywhere, on any shape; the area of one
   patch depends on how the surface cuts the lattice: s^2 = 1.5 A on a face
   normal to a lattice axis, s^2 / sqrt(3) = 0.87 A across the diagonal, A
   on average over orientations. A patch's charge sits at its anchor: the
   wall point of the contact that first charged it, in the region's frame.
   LAMMPS glue: the region's frame comes from its move/rotate state.
------------------------------------------------------------------------- */

#ifndef TRIBODEM_TRIBO_WALL_REGION_H
#define TRIBODEM_TRIBO_WALL_REGION_H

#include "tribo_wall_geometry.h"
#include "tribo_wall_surface.h"

namespace LAMMPS_NS {
class Region;
}

namespace TriboDEM {

class RegionSurface : public WallSurface {
 public:
  static constexpr int MAXPART = 8;    // region walls (iwall) a grain can be remembered touching
  RegionSurface(LAMMPS_NS::Region *region, double patch_area);
  void set_region(LAMMPS_NS::Region *r) { region = r; }
  int nparts() const override { return MAXPART; }
  int touching(const double *x, double r, WallContact *c) override;
  bool nearest(const double *x, double reach, WallContact &c) override;
  long long patch_at(const WallContact &c, double *anchor) const override;
  void patch_position(long long key, const double *anchor, double *x) const override;
  long long npatch() const override { return -1; }
  double patch_area(long long) const override { return area; }
  double mean_patch_area() const override { return area; }
  // the lattice cell side s (docs: s = sqrt(1.5 A))
  double cell_side() const { return side; }

 private:
  LAMMPS_NS::Region *region;
  double area, side;
  void to_region_frame(double *x) const;
  void to_world(double *x) const;
};

}    // namespace TriboDEM

#endif
