/* ----------------------------------------------------------------------
   Container wall geometry and tessellation (tribo_wall_geometry.h)
------------------------------------------------------------------------- */

#include "tribo_wall_geometry.h"

#include "tribo_patch_geometry.h"

#include <algorithm>
#include <cmath>

namespace TriboDEM {

namespace {
constexpr double TWO_PI = 6.283185307179586;

double wrap_angle(double phi)
{
  phi = std::fmod(phi, TWO_PI);
  return phi < 0.0 ? phi + TWO_PI : phi;
}

int cell_of(double value, double width, int ncell)
{
  const int k = static_cast<int>(std::floor(value / width));
  return std::min(std::max(k, 0), ncell - 1);
}
}    // namespace

bool wall_point(const WallCylinder &cyl, int part, const double *x, WallPoint &p)
{
  const int a = cyl.axis, iu = cyl.iu(), iv = cyl.iv();
  const double u = x[iu] - cyl.centre[iu], v = x[iv] - cyl.centre[iv];
  const double rho = std::sqrt(u * u + v * v);
  const double w = x[a];
  p.w = w;
  p.rho = rho;
  p.phi = std::atan2(v, u);
  p.n[0] = p.n[1] = p.n[2] = 0.0;
  if (part == PART_SIDE) {
    if (w < cyl.lo || w > cyl.hi || rho <= 0.0) return false;
    // nearest wall point: radially outwards; normal towards the axis
    p.h = cyl.radius - rho;
    p.n[iu] = -u / rho;
    p.n[iv] = -v / rho;
    p.rho = cyl.radius;
    return true;
  }
  const int c = part - PART_LO;
  if (!cyl.cap[c] || rho > cyl.radius) return false;
  if (part == PART_LO) {
    p.h = w - cyl.lo;
    p.n[a] = 1.0;
    p.w = cyl.lo;
  } else {
    p.h = cyl.hi - w;
    p.n[a] = -1.0;
    p.w = cyl.hi;
  }
  return true;
}

int nearest_wall_point(const WallCylinder &cyl, const double *x, WallPoint &p)
{
  int best = -1;
  WallPoint q;
  for (int part = 0; part < NPART; part++) {
    if (!wall_point(cyl, part, x, q)) continue;
    if (best < 0 || q.h < p.h) {
      p = q;
      best = part;
    }
  }
  return best;
}

/* ---------------------------------------------------------------------- */

double WallTessellation::patch_count(const WallCylinder &cyl, double area)
{
  const double caps = (cyl.cap[0] ? 1.0 : 0.0) + (cyl.cap[1] ? 1.0 : 0.0);
  return (TWO_PI * cyl.radius * (cyl.hi - cyl.lo) + caps * M_PI * cyl.radius * cyl.radius) / area;
}

void WallTessellation::build(const WallCylinder &cyl, double area)
{
  lo = cyl.lo;
  height = cyl.hi - cyl.lo;
  radius = cyl.radius;
  const double side = std::sqrt(area);
  n_ax = std::max(1, static_cast<int>(std::lround(height / side)));
  n_sec = std::max(1, static_cast<int>(std::lround(TWO_PI * radius / side)));
  side_area_cell = TWO_PI * radius * height / (static_cast<double>(n_ax) * n_sec);
  ntotal = n_ax * n_sec;

  n_ring = std::max(1, static_cast<int>(std::lround(radius / side)));
  ring_sec.assign(n_ring, 1);
  ring_first.assign(n_ring, 0);
  cap_cells = 0;
  const double dr = radius / n_ring;
  for (int k = 0; k < n_ring; k++) {
    const double ring_area = M_PI * dr * dr * (2.0 * k + 1.0);
    ring_sec[k] = std::max(1, static_cast<int>(std::lround(ring_area / area)));
    ring_first[k] = cap_cells;
    cap_cells += ring_sec[k];
  }
  for (int c = 0; c < 2; c++) {
    if (cyl.cap[c]) {
      cap_first[c] = ntotal;
      ntotal += cap_cells;
    } else
      cap_first[c] = -1;
  }
}

int WallTessellation::patch_at(int part, double w, double rho, double phi_w) const
{
  const double phi = wrap_angle(phi_w);
  if (part == PART_SIDE) {
    const int j = cell_of(w - lo, height / n_ax, n_ax);
    const int s = cell_of(phi, TWO_PI / n_sec, n_sec);
    return j * n_sec + s;
  }
  const int first = cap_first[part - PART_LO];
  if (first < 0) return -1;
  const int k = cell_of(rho, radius / n_ring, n_ring);
  const int s = cell_of(phi, TWO_PI / ring_sec[k], ring_sec[k]);
  return first + ring_first[k] + s;
}

void WallTessellation::centre(int k, int &part, double &w, double &rho, double &phi_w) const
{
  if (k < n_ax * n_sec) {
    part = PART_SIDE;
    w = lo + (k / n_sec + 0.5) * height / n_ax;
    rho = radius;
    phi_w = (k % n_sec + 0.5) * TWO_PI / n_sec;
    return;
  }
  const int c = (cap_first[1] >= 0 && k >= cap_first[1]) ? 1 : 0;
  part = PART_LO + c;
  w = c ? lo + height : lo;
  const int m = k - cap_first[c];
  const int ring = static_cast<int>(std::upper_bound(ring_first.begin(), ring_first.end(), m) -
                                    ring_first.begin()) - 1;
  const double dr = radius / n_ring;
  // the central disk's charge sits at the centre; annuli at their mid radius
  rho = (ring == 0 && ring_sec[0] == 1) ? 0.0 : (ring + 0.5) * dr;
  phi_w = (m - ring_first[ring] + 0.5) * TWO_PI / ring_sec[ring];
}

double WallTessellation::area(int k) const
{
  if (k < n_ax * n_sec) return side_area_cell;
  const int c = (cap_first[1] >= 0 && k >= cap_first[1]) ? 1 : 0;
  const int m = k - cap_first[c];
  const int ring = static_cast<int>(std::upper_bound(ring_first.begin(), ring_first.end(), m) -
                                    ring_first.begin()) - 1;
  const double dr = radius / n_ring;
  return M_PI * dr * dr * (2.0 * ring + 1.0) / ring_sec[ring];
}

double WallTessellation::mean_area() const
{
  double sum = 0.0;
  for (int k = 0; k < ntotal; k++) sum += area(k);
  return ntotal ? sum / ntotal : 0.0;
}

void WallTessellation::world_position(const WallCylinder &cyl, int k, double theta, double *x) const
{
  int part;
  double w, rho, phi;
  centre(k, part, w, rho, phi);
  const double phiw = phi + theta;
  x[cyl.axis] = w;
  x[cyl.iu()] = cyl.centre[cyl.iu()] + rho * std::cos(phiw);
  x[cyl.iv()] = cyl.centre[cyl.iv()] + rho * std::sin(phiw);
}

int wall_patch_donor(long long seed, long long k, double pD)
{
  // negative stream IDs: wall patches never share a stream with a grain (keys > 0)
  SplitMix64 rng(grain_stream_seed(seed, -1 - k));
  return rng.uniform() < pD ? 1 : 0;
}

long long lattice_cell_key(const double *p, double s)
{
  constexpr int KEY_BITS = 21;
  constexpr long long KEY_OFFSET = 1LL << (KEY_BITS - 1);
  long long key = 0;
  for (int d = 0; d < 3; d++) {
    const long long k = static_cast<long long>(std::floor(p[d] / s)) + KEY_OFFSET;
    if (k < 0 || k >= (1LL << KEY_BITS)) return -1;
    key = (key << KEY_BITS) | k;
  }
  return key;
}

/* ---------------------------------------------------------------------- */

namespace {
void fill_contact(const double *x, int part, const WallPoint &p, WallContact &c)
{
  c.h = p.h;
  c.part = part;
  for (int d = 0; d < 3; d++) {
    c.n[d] = p.n[d];
    c.at[d] = x[d] - p.h * p.n[d];
  }
}
}    // namespace

CylinderSurface::CylinderSurface(const WallCylinder &cylinder, double area) : cyl(cylinder)
{
  tess.build(cyl, area);
}

int CylinderSurface::touching(const double *x, double r, WallContact *c)
{
  int n = 0;
  for (int part = 0; part < NPART; part++) {
    WallPoint p;
    if (!wall_point(cyl, part, x, p) || p.h >= r) continue;
    fill_contact(x, part, p, c[n++]);
  }
  return n;
}

bool CylinderSurface::nearest(const double *x, double reach, WallContact &c)
{
  WallPoint p;
  const int part = nearest_wall_point(cyl, x, p);
  if (part < 0 || p.h >= reach) return false;
  fill_contact(x, part, p, c);
  return true;
}

long long CylinderSurface::patch_at(const WallContact &c, double *anchor) const
{
  const double u = c.at[cyl.iu()] - cyl.centre[cyl.iu()], v = c.at[cyl.iv()] - cyl.centre[cyl.iv()];
  const double rho = c.part == PART_SIDE ? cyl.radius : std::sqrt(u * u + v * v);
  const double w = c.part == PART_SIDE ? c.at[cyl.axis] : (c.part == PART_LO ? cyl.lo : cyl.hi);
  for (int d = 0; d < 3; d++) anchor[d] = 0.0;
  return tess.patch_at(c.part, w, rho, std::atan2(v, u) - angle);
}

void CylinderSurface::patch_position(long long key, const double *, double *x) const
{
  tess.world_position(cyl, static_cast<int>(key), angle, x);
}

}    // namespace TriboDEM
