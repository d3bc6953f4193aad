/* ----------------------------------------------------------------------
   The surface of a charged wall, as fix tribo/wall sees it (docs/model.md,
   "Charged walls"): where a grain touches it, the nearest wall point of a
   charge (for its image on a grounded wall), which wall patch holds a wall
   point, and where a wall patch is now. Patches are fixed in the wall's own
   frame and named by a key (>= 0). No LAMMPS dependency in the interface;
   the cylinder (tribo_wall_geometry.h) is LAMMPS-free, the region wall
   (tribo_wall_region.h) reads a LAMMPS region through region->surface().
------------------------------------------------------------------------- */

#ifndef TRIBODEM_TRIBO_WALL_SURFACE_H
#define TRIBODEM_TRIBO_WALL_SURFACE_H

namespace TriboDEM {

// a wall point near a point x inside the container
struct WallContact {
  double h;        // distance from x to the wall point (> 0 inside; <= 0 beyond, where known)
  double n[3];     // unit normal from the wall point towards x
  double at[3];    // the wall point (world frame)
  int part;        // which wall of the surface (cylinder side or cap, a region's wall index)
};

class WallSurface {
 public:
  virtual ~WallSurface() = default;
  // the walls a grain can touch at once (size of the per-grain contact memory)
  virtual int nparts() const = 0;
  // wall points of the sphere (x, r) closer than r: at most one per part, into c[0..nparts)
  virtual int touching(const double *x, double r, WallContact *c) = 0;
  // the nearest wall point of x within reach; false when there is none
  virtual bool nearest(const double *x, double reach, WallContact &c) = 0;
  // key of the wall patch holding wall point c; anchor: the point in the wall's own frame
  virtual long long patch_at(const WallContact &c, double *anchor) const = 0;
  // current world position of wall patch key whose anchor (wall frame) is given
  virtual void patch_position(long long key, const double *anchor, double *x) const = 0;
  // number of patches (keys 0 .. npatch-1), or -1 when patches exist only where touched
  virtual long long npatch() const = 0;
  virtual double patch_area(long long key) const = 0;
  virtual double mean_patch_area() const = 0;
};

}    // namespace TriboDEM

#endif
