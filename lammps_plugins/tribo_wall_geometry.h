/* ----------------------------------------------------------------------
   Container wall of fix tribo/wall (docs/model.md, "Charged walls"): a cylinder of
   radius R about a coordinate axis, with optional flat end caps, and its
   structured patch tessellation in the wall's own (rotating) frame.
   No LAMMPS dependency.

   Local coordinates: axis a in {0,1,2}; (u, v, axis) right-handed, i.e.
   u = coordinate (a+1)%3, v = coordinate (a+2)%3; azimuth phi = atan2(v, u)
   about the axis, so a wall turned by theta about +axis maps wall azimuth
   phi_w to world azimuth phi_w + theta.

   Tessellation (docs/fix_tribo_wall.md): the side is cut into n_ax rings
   of equal height times n_sec sectors of equal angle (all cells of equal
   area, about the requested patch area); a cap into n_ring annuli of equal
   width, annulus k split into round(area_k / A) equal sectors. Lookup is
   O(1): a patch is the cell holding the contact point.
------------------------------------------------------------------------- */

#ifndef TRIBODEM_TRIBO_WALL_GEOMETRY_H
#define TRIBODEM_TRIBO_WALL_GEOMETRY_H

#include "tribo_wall_surface.h"

#include <vector>

namespace TriboDEM {

enum WallPart { PART_SIDE = 0, PART_LO = 1, PART_HI = 2, NPART = 3 };

struct WallCylinder {
  int axis = 0;                  // 0 x, 1 y, 2 z
  double centre[3] = {0, 0, 0};  // a point of the axis (the axial component is unused)
  double radius = 1.0;
  double lo = 0.0, hi = 1.0;     // axial extent of the side
  bool cap[2] = {true, true};    // flat end caps at lo and hi

  int iu() const { return (axis + 1) % 3; }
  int iv() const { return (axis + 2) % 3; }
};

// Nearest point of one part of the wall to the point x inside the container:
// distance h (> 0 inside), unit normal n from the wall towards x, local coordinates
// of the wall point (axial w, radial rho, world azimuth phi).
struct WallPoint {
  double h;
  double n[3];
  double w, rho, phi;
};

// part of the wall the point x faces: fills p and returns true when the part exists and x
// is inside its range (the side for lo <= w <= hi, a cap for rho <= R)
bool wall_point(const WallCylinder &cyl, int part, const double *x, WallPoint &p);

// the part nearest to x (smallest h) among the existing ones; -1 if x is outside
int nearest_wall_point(const WallCylinder &cyl, const double *x, WallPoint &p);

class WallTessellation {
 public:
  // most patches a wall may have (they are numbered in an int; the caps' annuli are arrays)
  static constexpr double MAX_PATCHES = 1.0e8;
  // about how many patches of this area the wall has (before build: its sizes are ints)
  static double patch_count(const WallCylinder &cyl, double area);
  // area: requested patch area (> 0), with patch_count(cyl, area) <= MAX_PATCHES
  void build(const WallCylinder &cyl, double area);
  int npatch() const { return ntotal; }
  // patch holding the wall point (part, axial w, radial rho, wall-frame azimuth phi_w)
  int patch_at(int part, double w, double rho, double phi_w) const;
  // centre of patch k: part, axial w, radial rho, wall-frame azimuth
  void centre(int k, int &part, double &w, double &rho, double &phi_w) const;
  double area(int k) const;
  double mean_area() const;
  // world position of the centre of patch k with the wall turned by theta
  void world_position(const WallCylinder &cyl, int k, double theta, double *x) const;

 private:
  double lo = 0, height = 1, radius = 1;
  int n_ax = 1, n_sec = 1;       // side: rings x sectors
  int n_ring = 1;                // caps: annuli
  std::vector<int> ring_sec;     // sectors of annulus k
  std::vector<int> ring_first;   // first index of annulus k within a cap
  int cap_cells = 0;             // patches per cap
  int cap_first[2] = {0, 0};     // first patch index of cap lo / hi (-1: no cap)
  int ntotal = 0;
  double side_area_cell = 0;
};

// donor flag of wall patch k: independent draw < p_D from the SplitMix64 stream of
// (seed, k), so any rank regenerates the same wall
int wall_patch_donor(long long seed, long long k, double pD);

// key (>= 0) of the cubic lattice cell of side s holding point p (region walls,
// tribo_wall_region.h); -1 outside the key range (2^20 cells from the origin on each axis)
long long lattice_cell_key(const double *p, double s);

// the cylinder as a WallSurface, turned by angle() about its axis; keys are the
// tessellation's patch indices, anchors are not needed (patch centres are known)
class CylinderSurface : public WallSurface {
 public:
  CylinderSurface(const WallCylinder &cylinder, double area);
  void set_angle(double theta) { angle = theta; }
  const WallCylinder &cylinder() const { return cyl; }
  int nparts() const override { return NPART; }
  int touching(const double *x, double r, WallContact *c) override;
  bool nearest(const double *x, double reach, WallContact &c) override;
  long long patch_at(const WallContact &c, double *anchor) const override;
  void patch_position(long long key, const double *anchor, double *x) const override;
  long long npatch() const override { return tess.npatch(); }
  double patch_area(long long key) const override { return tess.area(static_cast<int>(key)); }
  double mean_patch_area() const override { return tess.mean_area(); }

 private:
  WallCylinder cyl;
  WallTessellation tess;
  double angle = 0.0;
};

}    // namespace TriboDEM

#endif
