/* ----------------------------------------------------------------------
   pair_style cohesion/bond: Bond-number cohesion between grains
   (tribodem, docs/model.md, "Cohesion"; doc page docs/pair_cohesion_bond.md).

   A central attraction between grain surfaces, F0 at contact and in overlap, falling to
   zero at a surface separation equal to the range R (CohesionBondLaw in the header).
   It carries no contact mechanics: it is meant to be overlaid on pair granular with
   pair_style hybrid/overlay.
------------------------------------------------------------------------- */

#include "pair_cohesion_bond.h"
#include "tribo_radius_bound.h"

#include "atom.h"
#include "comm.h"
#include "error.h"
#include "fix.h"
#include "force.h"
#include "memory.h"
#include "modify.h"
#include "neigh_list.h"
#include "neighbor.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <vector>

using namespace LAMMPS_NS;

/* ---------------------------------------------------------------------- */

PairCohesionBond::PairCohesionBond(LAMMPS *lmp) :
    Pair(lmp), rmax_user(0.0), F0(nullptr), range(nullptr)
{
  single_enable = 1;
  restartinfo = 1;
  writedata = 1;
}

/* ---------------------------------------------------------------------- */

PairCohesionBond::~PairCohesionBond()
{
  if (copymode) return;
  if (allocated) {
    memory->destroy(setflag);
    memory->destroy(cutsq);
    memory->destroy(F0);
    memory->destroy(range);
  }
}

/* ---------------------------------------------------------------------- */

void PairCohesionBond::allocate()
{
  allocated = 1;
  const int n = atom->ntypes + 1;
  memory->create(setflag, n, n, "pair:setflag");
  for (int i = 1; i < n; i++)
    for (int j = i; j < n; j++) setflag[i][j] = 0;
  memory->create(cutsq, n, n, "pair:cutsq");
  memory->create(F0, n, n, "pair:F0");
  memory->create(range, n, n, "pair:range");
}

/* ----------------------------------------------------------------------
   force on local atoms (and on ghosts when newton_pair) from every pair within reach
------------------------------------------------------------------------- */

void PairCohesionBond::compute(int eflag, int vflag)
{
  ev_init(eflag, vflag);

  double **x = atom->x;
  double **f = atom->f;
  const double *radius = atom->radius;
  const int *type = atom->type;
  const int nlocal = atom->nlocal;
  const int newton_pair = force->newton_pair;
  const double *special_lj = force->special_lj;

  const int inum = list->inum;
  const int *ilist = list->ilist;
  const int *numneigh = list->numneigh;
  int **firstneigh = list->firstneigh;

  double evdwl = 0.0;
  // the cut-off of init_one assumes no grain of a type is larger than maxrad[type]; a grain that
  // grew since (fix adapt, set) would silently miss partners
  TriboDEM::check_radii(lmp, "Pair cohesion/bond", maxrad);

  for (int ii = 0; ii < inum; ii++) {
    const int i = ilist[ii];
    const int itype = type[i];
    const int *jlist = firstneigh[i];
    const int jnum = numneigh[i];

    for (int jj = 0; jj < jnum; jj++) {
      int j = jlist[jj];
      const double factor_lj = special_lj[sbmask(j)];
      j &= NEIGHMASK;
      const int jtype = type[j];

      const double delx = x[i][0] - x[j][0];
      const double dely = x[i][1] - x[j][1];
      const double delz = x[i][2] - x[j][2];
      const double rsq = delx * delx + dely * dely + delz * delz;
      if (rsq >= cutsq[itype][jtype]) continue;

      const double r = sqrt(rsq);
      const double delta = r - radius[i] - radius[j];
      if (delta > range[itype][jtype]) continue;
      // the law needs a direction n; coincident centres only arise from a broken set-up
      if (r == 0.0)
        error->one(FLERR, "Pair cohesion/bond: grains {} and {} have the same position",
                   atom->tag[i], atom->tag[j]);

      const CohesionBondLaw::Result fe = law(itype, jtype).force_energy(delta);
      // fpair multiplies (x_i - x_j): F n = (F / r) del, the LAMMPS convention
      const double fpair = factor_lj * fe.force / r;

      f[i][0] += delx * fpair;
      f[i][1] += dely * fpair;
      f[i][2] += delz * fpair;
      if (newton_pair || j < nlocal) {
        f[j][0] -= delx * fpair;
        f[j][1] -= dely * fpair;
        f[j][2] -= delz * fpair;
      }

      if (eflag) evdwl = factor_lj * fe.energy;
      if (evflag) ev_tally(i, j, nlocal, newton_pair, evdwl, 0.0, fpair, delx, dely, delz);
    }
  }

  if (vflag_fdotr) virial_fdotr_compute();
}

/* ----------------------------------------------------------------------
   pair_style cohesion/bond [rmax R]
------------------------------------------------------------------------- */

void PairCohesionBond::settings(int narg, char **arg)
{
  rmax_user = 0.0;
  int iarg = 0;
  while (iarg < narg) {
    if (strcmp(arg[iarg], "rmax") == 0) {
      if (iarg + 2 > narg) utils::missing_cmd_args(FLERR, "pair_style cohesion/bond rmax", error);
      rmax_user = utils::numeric(FLERR, arg[iarg + 1], false, lmp);
      if (rmax_user < 0.0)
        error->all(FLERR, "Pair style cohesion/bond: rmax must be >= 0 (got {})", rmax_user);
      iarg += 2;
    } else
      error->all(FLERR, "Pair style cohesion/bond: unknown keyword {} (allowed: rmax)", arg[iarg]);
  }
}

/* ----------------------------------------------------------------------
   pair_coeff I J F0 range
------------------------------------------------------------------------- */

void PairCohesionBond::coeff(int narg, char **arg)
{
  if (narg != 4)
    error->all(FLERR, "Pair coeff cohesion/bond takes 4 arguments: I J F0 range (got {})", narg);
  if (!allocated) allocate();

  int ilo, ihi, jlo, jhi;
  utils::bounds(FLERR, arg[0], 1, atom->ntypes, ilo, ihi, error);
  utils::bounds(FLERR, arg[1], 1, atom->ntypes, jlo, jhi, error);

  const double F0_one = utils::numeric(FLERR, arg[2], false, lmp);
  const double range_one = utils::numeric(FLERR, arg[3], false, lmp);
  if (F0_one < 0.0)
    error->all(FLERR, "Pair coeff cohesion/bond: F0 (force at contact) must be >= 0 (got {})",
               F0_one);
  if (range_one < 0.0)
    error->all(FLERR, "Pair coeff cohesion/bond: range (cohesion range) must be >= 0 (got {})",
               range_one);

  int count = 0;
  for (int i = ilo; i <= ihi; i++) {
    for (int j = std::max(jlo, i); j <= jhi; j++) {
      F0[i][j] = F0_one;
      range[i][j] = range_one;
      setflag[i][j] = 1;
      count++;
    }
  }
  if (count == 0) error->all(FLERR, "Incorrect args for pair coefficients (no type pair set)");
}

/* ---------------------------------------------------------------------- */

void PairCohesionBond::init_style()
{
  if (!atom->radius_flag)
    error->all(FLERR,
               "Pair style cohesion/bond requires atom attribute radius (use atom_style sphere)");
  // a regular half list: the reach extends past contact, so a size list (radsum + skin)
  // would miss the pairs between contact and R_i + R_j + range
  neighbor->add_request(this);
  maxrad = TriboDEM::largest_radii(lmp, rmax_user);
}

/* ----------------------------------------------------------------------
   mixing for I,J not set: F0 geometric, range by pair_modify mix (default geometric);
   cut-off = range + the two largest radii, so every pair within reach is listed
------------------------------------------------------------------------- */

double PairCohesionBond::init_one(int i, int j)
{
  if (setflag[i][j] == 0) {
    F0[i][j] = sqrt(F0[i][i] * F0[j][j]);
    range[i][j] = mix_distance(range[i][i], range[j][j]);
  }
  F0[j][i] = F0[i][j];
  range[j][i] = range[i][j];
  return range[i][j] + maxrad[i] + maxrad[j];
}

/* ---------------------------------------------------------------------- */

double PairCohesionBond::single(int i, int j, int itype, int jtype, double rsq,
                                double /*factor_coul*/, double factor_lj, double &fforce)
{
  const double r = sqrt(rsq);
  const CohesionBondLaw::Result fe =
      law(itype, jtype).force_energy(r - atom->radius[i] - atom->radius[j]);
  fforce = (r > 0.0) ? factor_lj * fe.force / r : 0.0;
  return factor_lj * fe.energy;
}

/* ---------------------------------------------------------------------- */

void PairCohesionBond::write_restart(FILE *fp)
{
  write_restart_settings(fp);
  for (int i = 1; i <= atom->ntypes; i++)
    for (int j = i; j <= atom->ntypes; j++) {
      fwrite(&setflag[i][j], sizeof(int), 1, fp);
      if (setflag[i][j]) {
        fwrite(&F0[i][j], sizeof(double), 1, fp);
        fwrite(&range[i][j], sizeof(double), 1, fp);
      }
    }
}

/* ---------------------------------------------------------------------- */

void PairCohesionBond::read_restart(FILE *fp)
{
  read_restart_settings(fp);
  allocate();
  const int me = comm->me;
  for (int i = 1; i <= atom->ntypes; i++)
    for (int j = i; j <= atom->ntypes; j++) {
      if (me == 0) utils::sfread(FLERR, &setflag[i][j], sizeof(int), 1, fp, nullptr, error);
      MPI_Bcast(&setflag[i][j], 1, MPI_INT, 0, world);
      if (setflag[i][j]) {
        if (me == 0) {
          utils::sfread(FLERR, &F0[i][j], sizeof(double), 1, fp, nullptr, error);
          utils::sfread(FLERR, &range[i][j], sizeof(double), 1, fp, nullptr, error);
        }
        MPI_Bcast(&F0[i][j], 1, MPI_DOUBLE, 0, world);
        MPI_Bcast(&range[i][j], 1, MPI_DOUBLE, 0, world);
      }
    }
}

/* ---------------------------------------------------------------------- */

void PairCohesionBond::write_restart_settings(FILE *fp)
{
  fwrite(&rmax_user, sizeof(double), 1, fp);
  fwrite(&mix_flag, sizeof(int), 1, fp);
}

/* ---------------------------------------------------------------------- */

void PairCohesionBond::read_restart_settings(FILE *fp)
{
  if (comm->me == 0) {
    utils::sfread(FLERR, &rmax_user, sizeof(double), 1, fp, nullptr, error);
    utils::sfread(FLERR, &mix_flag, sizeof(int), 1, fp, nullptr, error);
  }
  MPI_Bcast(&rmax_user, 1, MPI_DOUBLE, 0, world);
  MPI_Bcast(&mix_flag, 1, MPI_INT, 0, world);
}

/* ---------------------------------------------------------------------- */

void PairCohesionBond::write_data(FILE *fp)
{
  for (int i = 1; i <= atom->ntypes; i++)
    fprintf(fp, "%d %.15g %.15g\n", i, F0[i][i], range[i][i]);
}

/* ---------------------------------------------------------------------- */

void PairCohesionBond::write_data_all(FILE *fp)
{
  for (int i = 1; i <= atom->ntypes; i++)
    for (int j = i; j <= atom->ntypes; j++)
      fprintf(fp, "%d %d %.15g %.15g\n", i, j, F0[i][j], range[i][j]);
}

/* ---------------------------------------------------------------------- */

double PairCohesionBond::memory_usage()
{
  double bytes = Pair::memory_usage();
  const double n = atom->ntypes + 1;
  bytes += n * n * (2 * sizeof(double) + sizeof(int) + sizeof(double));    // F0 range setflag cutsq
  bytes += n * sizeof(double);                                              // maxrad
  return bytes;
}
