/* ----------------------------------------------------------------------
   fix tribo/condenser (docs/fix_tribo_condenser.md): the condenser law
   (tribo_condenser.h) on the shared contact machinery (tribo_charge_fix.h).
   Memory of a grain-grain contact: its area at the last settled step; per
   grain and wall part (model state): the area of that grain-wall contact
   at the last step (0: not touching).
------------------------------------------------------------------------- */

#include "fix_tribo_condenser.h"
#include "tribo_args.h"

#include "tribo_condenser.h"

#include "atom.h"
#include "error.h"
#include "force.h"

#include <cmath>
#include <cstring>

using namespace LAMMPS_NS;
using namespace TriboDEM;

namespace {
constexpr double EV_PER_KELVIN = 8.617333262e-5;    // Boltzmann's constant in eV/K
constexpr double Z0_DEFAULT_ANGSTROM = 5000.0;      // 500 nm
constexpr int MAXPART = RegionSurface::MAXPART;
constexpr double MAX_WORK_FUNCTION = 100.0;    // eV: every real one is below 10
}    // namespace

FixTriboCondenser::FixTriboCondenser(LAMMPS *lmp, int narg, char **arg) :
    FixTriboCharge(lmp, narg, arg, "tribo/condenser", 0, 1), phi(atom->ntypes + 1, 0.0), phi_wall(0.0),
    phi_wall_set(false), z0(Z0_DEFAULT_ANGSTROM * force->angstrom)
{
  const int ntypes = atom->ntypes;
  bool phi_set = false;
  int iarg = 3;
  while (iarg < narg) {
    if (const int used = parse_common(narg, arg, iarg)) {
      iarg += used;
    } else if (strcmp(arg[iarg], "work_function") == 0) {
      if (iarg + 1 + ntypes > narg)
        error->all(FLERR, "Fix tribo/condenser: work_function needs one value (eV) per atom type ({})", ntypes);
      for (int t = 1; t <= ntypes; t++)
        phi[t] = number_arg(error, "Fix tribo/condenser", "work_function (eV)", arg[iarg + t], 0.0, MAX_WORK_FUNCTION);
      phi_set = true;
      iarg += 1 + ntypes;
    } else if (strcmp(arg[iarg], "wall_work_function") == 0) {
      if (iarg + 2 > narg) error->all(FLERR, "Fix tribo/condenser: wall_work_function needs a value (eV)");
      phi_wall = number_arg(error, "Fix tribo/condenser", "wall_work_function (eV)", arg[iarg + 1], 0.0,
                            MAX_WORK_FUNCTION);
      phi_wall_set = true;
      iarg += 2;
    } else if (strcmp(arg[iarg], "z0") == 0) {
      if (iarg + 2 > narg) error->all(FLERR, "Fix tribo/condenser: z0 needs a value (distance > 0)");
      z0 = number_arg(error, "Fix tribo/condenser", "z0 (distance units)", arg[iarg + 1], 0.0, INFINITY, true);
      iarg += 2;
    } else {
      error->all(FLERR, "Fix tribo/condenser: unknown keyword {} (allowed: work_function, wall_work_function, "
                 "z0, wall, maxcontact)", arg[iarg]);
    }
  }
  if (!phi_set)
    error->all(FLERR, "Fix tribo/condenser: work_function PHI_1 .. PHI_{} (eV, one per atom type) is required",
               ntypes);
  if (!walls.empty() && !phi_wall_set)
    error->all(FLERR, "Fix tribo/condenser: a wall needs wall_work_function PHI (eV)");
  if (walls.empty() && phi_wall_set)
    error->all(FLERR, "Fix tribo/condenser: wall_work_function without a wall (keyword wall REGION-ID "
               "grounded|insulating) has no effect");
  // 1 eV in the deck's energy units over e in its charge units
  volt = force->boltz / EV_PER_KELVIN / force->qelectron;
  nstate = static_cast<int>(walls.size()) * MAXPART;
  peratom_flag = 0;
  finish_setup();
}

void FixTriboCondenser::init_grain(int i)
{
  for (int m = 0; m < nstate; m++) state[i][m] = 0.0;
}

bool FixTriboCondenser::decide(int i, int j, double remembered, double &keep, double *inc_i, double *inc_j)
{
  double **x = atom->x;
  const double *r = atom->radius, *q = atom->q;
  const double d[3] = {x[j][0] - x[i][0], x[j][1] - x[i][1], x[j][2] - x[i][2]};
  const double overlap = r[i] + r[j] - std::sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
  const double area = condenser_area(r[i], r[j], overlap);
  const double before = remembered > 0.0 ? remembered : 0.0;
  keep = area;    // a shrinking contact moves nothing and remembers its smaller area
  if (area <= before) return false;
  const double dphi = (phi[atom->type[j]] - phi[atom->type[i]]) * volt;
  const double dq = condenser_transfer(area - before, z0, ke, dphi, q[i], r[i], q[j], r[j]);
  if (dq == 0.0) return false;
  inc_i[0] = dq;
  inc_j[0] = -dq;
  return true;
}

void FixTriboCondenser::apply(int i, const double *d)
{
  atom->q[i] += d[0];
}

int FixTriboCondenser::wall_contacts(int i, int w, const WallContact *c, int n, double &gained)
{
  const double r = atom->radius[i];
  double *area_before = &state[i][w * MAXPART];
  double now[MAXPART] = {0.0};
  for (int k = 0; k < n; k++) now[c[k].part] = condenser_area(r, 0.0, r - c[k].h);
  int made = 0;
  const double dphi = (phi_wall - phi[atom->type[i]]) * volt;
  for (int p = 0; p < MAXPART; p++) {
    if (now[p] > area_before[p]) {
      const double dq = condenser_transfer(now[p] - area_before[p], z0, ke, dphi, atom->q[i], r, 0.0, 0.0);
      atom->q[i] += dq;
      gained += dq;
      made += dq != 0.0;
    }
    area_before[p] = now[p];
  }
  return made;
}

double FixTriboCondenser::grain_charge(int i) const
{
  return atom->q[i];
}

std::vector<double> FixTriboCondenser::restart_values() const
{
  std::vector<double> v(phi.begin() + 1, phi.end());
  v.push_back(phi_wall);
  v.push_back(z0);
  return v;
}
