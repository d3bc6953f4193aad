/* ----------------------------------------------------------------------
   fix tribo/trapped (docs/fix_tribo_trapped.md): the trapped-electron law
   (tribo_trapped.h) on the shared contact machinery (tribo_charge_fix.h).
   Model state per grain: [0] high-energy electrons left, [1] packets given
   minus received (charge = [1] e_q), [2] the reservoir it started with.
   Memory of a contact: 1 once its onset was settled.
------------------------------------------------------------------------- */

#include "fix_tribo_trapped.h"
#include "tribo_args.h"

#include "tribo_trapped.h"

#include "atom.h"
#include "error.h"
#include "force.h"

#include <cmath>
#include <cstring>

using namespace LAMMPS_NS;
using namespace TriboDEM;

namespace {
constexpr double ELEMENTARY_CHARGE_SI = 1.602176634e-19;
constexpr double DEFAULT_EQ_COULOMB = 4.0e-11;
enum { LEFT, PACKETS, START };
constexpr double PENDING = -1.0;    // START of a grain whose reservoir is not set yet
}    // namespace

FixTriboTrapped::FixTriboTrapped(LAMMPS *lmp, int narg, char **arg) :
    FixTriboCharge(lmp, narg, arg, "tribo/trapped", 3, 2), rho_h(atom->ntypes + 1, 0.0),
    e_q(DEFAULT_EQ_COULOMB / ELEMENTARY_CHARGE_SI * force->qelectron)
{
  const int ntypes = atom->ntypes;
  bool rho_set = false;
  int iarg = 3;
  while (iarg < narg) {
    if (const int used = parse_common(narg, arg, iarg)) {
      iarg += used;
    } else if (strcmp(arg[iarg], "rho_H") == 0) {
      if (iarg + 1 + ntypes > narg)
        error->all(FLERR, "Fix tribo/trapped: rho_H needs one value (>= 0, per area) per atom type ({})", ntypes);
      for (int t = 1; t <= ntypes; t++) {
        rho_h[t] = number_arg(error, "Fix tribo/trapped", "rho_H (per area)", arg[iarg + t], 0.0, INFINITY);
      }
      rho_set = true;
      iarg += 1 + ntypes;
    } else if (strcmp(arg[iarg], "e_q") == 0) {
      if (iarg + 2 > narg) error->all(FLERR, "Fix tribo/trapped: e_q needs a value (charge > 0)");
      e_q = number_arg(error, "Fix tribo/trapped", "e_q (charge units)", arg[iarg + 1], 0.0, INFINITY, true);
      iarg += 2;
    } else {
      error->all(FLERR, "Fix tribo/trapped: unknown keyword {} (allowed: rho_H, e_q, wall, maxcontact)", arg[iarg]);
    }
  }
  if (!rho_set)
    error->all(FLERR, "Fix tribo/trapped: rho_H RHO_1 .. RHO_{} (electrons per area, one per atom type) is required",
               ntypes);
  peratom_flag = 1;
  size_peratom_cols = 3;
  peratom_freq = 1;
  finish_setup();
  array_atom = state;
}

// the reservoir waits for the grain's radius and type: create_atoms, fix pour and fix deposit
// set them after the grain is created (settle_new_grains)
void FixTriboTrapped::init_grain(int i)
{
  state[i][LEFT] = state[i][START] = PENDING;
  state[i][PACKETS] = 0.0;
  atom->q[i] = 0.0;
}

void FixTriboTrapped::settle_new_grains()
{
  for (int i = 0; i < atom->nlocal; i++) {
    if (state[i][START] != PENDING || !(atom->mask[i] & groupbit)) continue;
    const double rho = rho_h[atom->type[i]], size = trapped_reservoir_size(rho, atom->radius[i]);
    if (!(size <= MAX_TRAPPED_ELECTRONS))
      error->one(FLERR, "Fix tribo/trapped: rho_H {} of type {} gives grain {} (radius {}) {:.3g} high-energy "
                 "electrons, more than {:.0e} (counted exactly only that far): use a smaller rho_H", rho,
                 atom->type[i], atom->tag[i], atom->radius[i], size, MAX_TRAPPED_ELECTRONS);
    state[i][LEFT] = state[i][START] = static_cast<double>(trapped_reservoir(rho, atom->radius[i]));
  }
}

bool FixTriboTrapped::decide(int i, int j, double remembered, double &keep, double *inc_i, double *inc_j)
{
  keep = 1.0;
  if (remembered != NO_MEMORY) return false;    // onset already settled
  const TrappedOnset o = trapped_onset(static_cast<long long>(state[i][LEFT]), static_cast<long long>(state[j][LEFT]));
  if (o.give_a == 0 && o.give_b == 0) return false;
  inc_i[0] = o.give_a - o.give_b;
  inc_i[1] = -o.give_a;
  inc_j[0] = o.give_b - o.give_a;
  inc_j[1] = -o.give_b;
  return true;
}

void FixTriboTrapped::apply(int i, const double *d)
{
  state[i][PACKETS] += d[0];
  state[i][LEFT] += d[1];
  atom->q[i] = state[i][PACKETS] * e_q;
}

// the charge follows the packet count (a restart of a run with another e_q rescales it)
void FixTriboTrapped::restored(int i)
{
  atom->q[i] = state[i][PACKETS] * e_q;
}

double FixTriboTrapped::grain_charge(int i) const
{
  return state[i][PACKETS];
}

std::vector<double> FixTriboTrapped::restart_values() const
{
  std::vector<double> v(rho_h.begin() + 1, rho_h.end());
  v.push_back(e_q);
  return v;
}
