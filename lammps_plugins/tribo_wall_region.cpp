/* ----------------------------------------------------------------------
   Region walls (tribo_wall_region.h)
------------------------------------------------------------------------- */

#include "tribo_wall_region.h"

#include "region.h"

#include <cmath>
#include <cstdio>
#include <stdexcept>

using LAMMPS_NS::Region;

namespace TriboDEM {

namespace {
// read access to the region's rotation axis (protected in Region): a pointer to member formed
// in a derived class may be applied to any Region
struct RegionFrame : public Region {
  static const double *axis_point(const Region *r) { return r->*(&RegionFrame::point); }
  static const double *axis_unit(const Region *r) { return r->*(&RegionFrame::runit); }
};

// rotation of x by angle about the axis through p with unit direction u (as Region::rotate)
void rotate_about(double *x, const double *p, const double *u, double angle)
{
  const double d[3] = {x[0] - p[0], x[1] - p[1], x[2] - p[2]};
  const double along = d[0] * u[0] + d[1] * u[1] + d[2] * u[2];
  const double c[3] = {along * u[0], along * u[1], along * u[2]};
  const double a[3] = {d[0] - c[0], d[1] - c[1], d[2] - c[2]};
  const double b[3] = {u[1] * a[2] - u[2] * a[1], u[2] * a[0] - u[0] * a[2], u[0] * a[1] - u[1] * a[0]};
  const double cs = std::cos(angle), sn = std::sin(angle);
  for (int k = 0; k < 3; k++) x[k] = p[k] + c[k] + a[k] * cs + b[k] * sn;
}

void fill(const Region::Contact &rc, const double *x, WallContact &c)
{
  c.h = rc.r;
  c.part = rc.iwall;
  const double del[3] = {rc.delx, rc.dely, rc.delz};
  for (int d = 0; d < 3; d++) {
    c.n[d] = rc.r > 0.0 ? del[d] / rc.r : 0.0;
    c.at[d] = x[d] - del[d];
  }
}
}    // namespace

RegionSurface::RegionSurface(Region *r, double patch_area) :
    region(r), area(patch_area), side(std::sqrt(1.5 * patch_area))
{
}

int RegionSurface::touching(const double *x, double r, WallContact *c)
{
  const int n = region->surface(x[0], x[1], x[2], r);
  int kept = 0;
  for (int m = 0; m < n; m++) {
    if (region->contact[m].r >= r) continue;
    if (region->contact[m].iwall < 0 || region->contact[m].iwall >= MAXPART)
      throw std::runtime_error("region has more than 8 walls");
    fill(region->contact[m], x, c[kept++]);
  }
  return kept;
}

bool RegionSurface::nearest(const double *x, double reach, WallContact &c)
{
  const int n = region->surface(x[0], x[1], x[2], reach);
  int best = -1;
  for (int m = 0; m < n; m++)
    if (best < 0 || region->contact[m].r < region->contact[best].r) best = m;
  if (best < 0) return false;
  fill(region->contact[best], x, c);
  return true;
}

long long RegionSurface::patch_at(const WallContact &c, double *anchor) const
{
  for (int d = 0; d < 3; d++) anchor[d] = c.at[d];
  to_region_frame(anchor);
  const long long key = lattice_cell_key(anchor, side);
  if (key < 0) {    // beyond the key range: charging would silently stop there
    char text[160];
    std::snprintf(text, sizeof text, "a wall contact lies more than 2^20 patch sides (side %g) from the origin; "
                  "use a larger patch_area", side);
    throw std::runtime_error(text);
  }
  return key;
}

void RegionSurface::patch_position(long long, const double *anchor, double *x) const
{
  for (int d = 0; d < 3; d++) x[d] = anchor[d];
  to_world(x);
}

// inverse of LAMMPS' forward transform of a region: rotate by theta about its axis, then move
void RegionSurface::to_region_frame(double *x) const
{
  if (region->moveflag) {
    x[0] -= region->dx;
    x[1] -= region->dy;
    x[2] -= region->dz;
  }
  if (region->rotateflag)
    rotate_about(x, RegionFrame::axis_point(region), RegionFrame::axis_unit(region), -region->theta);
}

void RegionSurface::to_world(double *x) const
{
  if (region->rotateflag)
    rotate_about(x, RegionFrame::axis_point(region), RegionFrame::axis_unit(region), region->theta);
  if (region->moveflag) {
    x[0] += region->dx;
    x[1] += region->dy;
    x[2] += region->dz;
  }
}

}    // namespace TriboDEM
