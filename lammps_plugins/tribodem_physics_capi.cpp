/* ----------------------------------------------------------------------
   Thin C API over the patch-model physics (tribo_patch_geometry.h,
   tribo_transfer.h, tribo_coulomb.h, tribo_contact_list.h, tribo_patch_list.h) for unit tests through ctypes. Built
   into tribodem_physics.so (no LAMMPS dependency) and, harmlessly, into the
   plugin as well (the plugin's CMake target globs every .cpp file here).
------------------------------------------------------------------------- */

#include "tribo_condenser.h"
#include "tribo_contact_list.h"
#include "tribo_contact_model.h"
#include "tribo_coulomb.h"
#include "tribo_coulomb_settings.h"
#include "tribo_outputs.h"
#include "tribo_patch_geometry.h"
#include "tribo_patch_list.h"
#include "tribo_transfer.h"
#include "tribo_trapped.h"
#include "tribo_wall_geometry.h"

#include <algorithm>
#include <cmath>
#include <utility>
#include <cstdint>
#include <string>
#include <vector>

using namespace TriboDEM;

extern "C" {

// The patch-pair list's builders (tribo_patch_list.h) on ngrains grains (centres, radii; grain g's
// patches start[g] .. start[g+1]-1 at px, py, pz): each grain against the later grains whose centres
// are within r_cut + skin + R_i + R_j (a half list), one law per radius of the later grain (r_cut
// absolute). Writes the listed pairs (a, b) to pairs[2k], pairs[2k+1] in the list's order; returns
// their count, -1 if more than max_pairs, -2 if vector (the AVX2 builder) is asked on a CPU
// without AVX2 and FMA.
int tribodem_patch_list(const double *px, const double *py, const double *pz, const int *start, int ngrains,
                        const double *centre, const double *radius, double rc, double skin, int vector, int *pairs,
                        int max_pairs)
{
#if TRIBODEM_VECTOR_PATHS
  if (vector && !(__builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma"))) return -2;
#else
  if (vector) return -2;
#endif
  const int npatch = start[ngrains];
  std::vector<double> x(px, px + npatch), y(py, py + npatch), z(pz, pz + npatch);
  for (int k = 0; k < 3; k++) x.push_back(FAR_LANE), y.push_back(FAR_LANE), z.push_back(FAR_LANE);
  std::vector<double> radii;    // a law per distinct radius of j
  std::vector<ListReach> far;
  PatchList list;
  for (int i = 0; i < ngrains; i++) {
    std::vector<ListNeighbour> nbr;
    for (int j = i + 1; j < ngrains; j++) {
      const double dx = centre[3 * i] - centre[3 * j], dy = centre[3 * i + 1] - centre[3 * j + 1],
                   dz = centre[3 * i + 2] - centre[3 * j + 2];
      const double span = rc + skin + radius[i] + radius[j];
      if (dx * dx + dy * dy + dz * dz > span * span || start[j + 1] == start[j]) continue;
      int law = static_cast<int>(std::find(radii.begin(), radii.end(), radius[j]) - radii.begin());
      if (law == static_cast<int>(radii.size())) {
        radii.push_back(radius[j]);
        far.push_back({(rc + skin) * (rc + skin), (rc + radius[j] + skin) * (rc + radius[j] + skin)});
      }
      nbr.push_back({start[j], start[j + 1], centre[3 * j], centre[3 * j + 1], centre[3 * j + 2], law});
    }
    order_by_law(nbr.data(), static_cast<int>(nbr.size()));
#if TRIBODEM_VECTOR_PATHS
    if (vector) {
      list_patch_rows_avx2(x.data(), y.data(), z.data(), start[i], start[i + 1], nbr.data(),
                           static_cast<int>(nbr.size()), far.data(), npatch, list);
      continue;
    }
#endif
    list_patch_rows(x.data(), y.data(), z.data(), start[i], start[i + 1], nbr.data(), static_cast<int>(nbr.size()),
                    far.data(), npatch, list);
  }
  int n = 0;
  for (const PatchRow &row : list.rows)
    for (int c = row.c0; c < row.c1; c++)
      for (int l = 0; l < CHUNK; l++) {
        const int b = list.chunks[c].b[l];
        if (b == npatch) continue;
        if (n == max_pairs) return -1;
        pairs[2 * n] = row.a;
        pairs[2 * n + 1] = b;
        n++;
      }
  return n;
}

// the condenser law (tribo_condenser.h)
double tribodem_condenser_area(double ri, double rj, double overlap)
{
  return condenser_area(ri, rj, overlap);
}

double tribodem_condenser_transfer(double ds, double z0, double ke, double dphi, double qi, double ri, double qj,
                                   double rj)
{
  return condenser_transfer(ds, z0, ke, dphi, qi, ri, qj, rj);
}

double tribodem_condenser_wall_saturation(double r, double dphi, double ke)
{
  return condenser_wall_saturation(r, dphi, ke);
}

// the trapped-electron law (tribo_trapped.h)
long long tribodem_trapped_reservoir(double rho_h, double r)
{
  return trapped_reservoir(rho_h, r);
}

void tribodem_trapped_onset(long long nh_a, long long nh_b, int *give_a, int *give_b)
{
  const TrappedOnset o = trapped_onset(nh_a, nh_b);
  *give_a = o.give_a;
  *give_b = o.give_b;
}

// the contact rule for any contact type (tribo_contact_model.h): touching pair (now_a, now_b),
// remembered pair (mem_a, mem_b) if has_memory; returns whether an attempt is due, its direction
// in *dir
int tribodem_contact_attempt(int rule, int has_memory, long long mem_a, long long mem_b, long long now_a,
                             long long now_b, int donor_a, int count_a, int donor_b, int count_b, int cap,
                             int *dir)
{
  return contact_attempt(rule, has_memory != 0, std::make_pair(mem_a, mem_b), std::make_pair(now_a, now_b),
                         PatchState{donor_a, count_a}, PatchState{donor_b, count_b}, cap, *dir)
      ? 1 : 0;
}

// region-wall patches (tribo_wall_geometry.h): lattice cell key of point p, cell side s
long long tribodem_lattice_cell_key(const double *p, double s)
{
  return lattice_cell_key(p, s);
}

int tribodem_wall_patch_donor(long long seed, long long key, double pD)
{
  return wall_patch_donor(seed, key, pD);
}

// the cylinder wall as a WallSurface: contacts of the sphere (x, r) with the cylinder (axis,
// centre c, radius R, lo, hi, caps) turned by theta; fills per contact: part, h, patch key
int tribodem_cylinder_touching(int axis, const double *c, double R, double lo, double hi, int cap_lo, int cap_hi,
                               double area, double theta, const double *x, double r, int *part, double *h,
                               long long *key)
{
  WallCylinder cyl;
  cyl.axis = axis;
  for (int d = 0; d < 3; d++) cyl.centre[d] = c[d];
  cyl.radius = R;
  cyl.lo = lo;
  cyl.hi = hi;
  cyl.cap[0] = cap_lo != 0;
  cyl.cap[1] = cap_hi != 0;
  CylinderSurface surface(cyl, area);
  surface.set_angle(theta);
  WallContact contacts[NPART];
  const int n = surface.touching(x, r, contacts);
  for (int k = 0; k < n; k++) {
    double anchor[3];
    part[k] = contacts[k].part;
    h[k] = contacts[k].h;
    key[k] = surface.patch_at(contacts[k], anchor);
  }
  return n;
}

// per-atom output layout of fix tribo/patch (tribo_outputs.h): net charge, first quaternion
// column, patch count, patch key, first patch charge (0-based)
void tribodem_output_columns(int *columns)
{
  columns[0] = OUT_NET_CHARGE;
  columns[1] = OUT_QUAT;
  columns[2] = OUT_NPATCH;
  columns[3] = OUT_PATCH_KEY;
  columns[4] = OUT_PATCH0;
}

// parse a Coulomb keyword as pair coul/patch and fix tribo/wall do (tribo_coulomb_settings.h):
// returns words used (0: not a Coulomb keyword, -1: error, text in message); values in out[6] =
// law, lambda, rcut, rcut_factor, soften, soften_factor
int tribodem_parse_coulomb(int narg, const char *const *arg, int iarg, double *out, char *message, int len)
{
  CoulombSettings s;
  std::string error;
  const int used = parse_coulomb_keyword(s, narg, arg, iarg, error);
  const double values[6] = {static_cast<double>(s.law), s.lambda, s.rcut, s.rcut_factor, s.soften, s.soften_factor};
  for (int k = 0; k < 6; k++) out[k] = values[k];
  if (len > 0) {
    const size_t n = std::min(error.size(), static_cast<size_t>(len - 1));
    error.copy(message, n);
    message[n] = '\0';
  }
  return used;
}

int tribodem_generate_patches(int64_t seed, int64_t tag, int n, int dimension,
                              double min_angle, double p, int max_tries, double *gen,
                              int *donor)
{
  return generate_patches(seed, tag, n, dimension, min_angle, p, max_tries, PatchSet{gen, donor});
}

double tribodem_ideal_angular_spacing(int n, int dimension)
{
  return ideal_angular_spacing(n, dimension);
}

int tribodem_nearest_patch(const double *gen, int n, const double *dir)
{
  return nearest_patch(gen, n, dir);
}

void tribodem_quat_rotate(const double *q, const double *v, double *out)
{
  quat_rotate(q, v, out);
}

void tribodem_quat_integrate(double *q, const double *w, double dt, int nsteps)
{
  for (int k = 0; k < nsteps; k++) quat_integrate(q, w, dt);
}

int tribodem_transfer_direction(int donorA, int cA, int donorB, int cB, int cap)
{
  return transfer_direction(donorA, cA, donorB, cB, cap);
}

int tribodem_open_sides(const int *donor, const int *count, int n, int cap)
{
  return open_sides(donor, count, n, cap);
}

int tribodem_can_transfer(int open_a, int open_b)
{
  return can_transfer(open_a, open_b) ? 1 : 0;
}

// candidate contact pairs (ContactCandidates; wanted, body may be NULL: every grain, no
// bodies); returns their number, the first `room` of them written to pairs as (i, j)
int tribodem_contact_candidates(const double *x, const double *radius, int nlocal, int nall, double skin,
                                const int *wanted, const long long *body, int *pairs, int room)
{
  ContactCandidates candidates;
  candidates.build(x, radius, nlocal, nall, skin, wanted, body);
  int m = 0;
  for (int i = 0; i < nlocal; i++)
    for (int k = candidates.begin(i); k < candidates.end(i); k++, m++)
      if (m < room) {
        pairs[2 * m] = i;
        pairs[2 * m + 1] = candidates.partners()[k];
      }
  return m;
}

int tribodem_attempt_due(int rule, int remembered, int code)
{
  return attempt_due(rule, remembered, code) ? 1 : 0;
}

// force on a (3 values) and energy for one patch pair, Plummer softening eps (0: pure
// Coulomb); returns 0 beyond the cut-off
int tribodem_patch_force_soft(int style, double ke, double lambda, double eps, double rc,
                              const double *ra, const double *rb, double qa, double qb,
                              double *force, double *energy)
{
  CoulombKernel kernel;
  kernel.style = style;
  kernel.ke = ke;
  kernel.lambda = lambda;
  kernel.eps = eps;
  const double d[3] = {ra[0] - rb[0], ra[1] - rb[1], ra[2] - rb[2]};
  const double r2 = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
  force[0] = force[1] = force[2] = 0.0;
  *energy = 0.0;
  if (r2 >= rc * rc) return 0;
  const double fscale = kernel.force_scale(r2, qa * qb, rc, *energy);
  for (int k = 0; k < 3; k++) force[k] = fscale * d[k];
  return 1;
}

// the same without softening
int tribodem_patch_force(int style, double ke, double lambda, double rc, const double *ra,
                         const double *rb, double qa, double qb, double *force, double *energy)
{
  return tribodem_patch_force_soft(style, ke, lambda, 0.0, rc, ra, rb, qa, qb, force, energy);
}
}
