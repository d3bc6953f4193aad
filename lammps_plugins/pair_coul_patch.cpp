/* ----------------------------------------------------------------------
   pair coul/patch: every charged patch a of grain A and b of grain B
   interact by Coulomb's law at the patch positions (physics.md section 3):
     F_ab = k_e q_a q_b (r_a - r_b) / |r_a - r_b|^3   on a, -F_ab on b,
   with a hard, shifted-force or Yukawa cut-off (tribo_coulomb.h). The
   force acts at the patch, so grain A also feels (r_a - r_A) x F_ab.
   k_e and the charge unit come from LAMMPS (force->qqrd2e).

   Cost: only charged patches are visited (the fix lists them with world
   positions once per step), and patch pairs that cannot be within the
   cut-off are pruned per grain pair: patch a of A can only reach B's patches
   if |r_a - r_B| <= r_cut + R_B, and likewise for B's patches.
------------------------------------------------------------------------- */

#include "pair_coul_patch.h"

#include "fix_tribo_patch.h"

#include "atom.h"
#include "comm.h"
#include "error.h"
#include "force.h"
#include "memory.h"
#include "modify.h"
#include "neigh_list.h"
#include "neighbor.h"
#include "update.h"

#include <cmath>
#include <cstring>
#include <utility>

using namespace LAMMPS_NS;
using namespace TriboDEM;

namespace {
constexpr int MAXPATCH_STACK = 256;    // patches of one grain gathered on the stack
}

/* ---------------------------------------------------------------------- */

PairCoulPatch::PairCoulPatch(LAMMPS *lmp) :
    Pair(lmp), fix(nullptr), rcut(0.0), rcut_factor(1.0), every(1), last_refresh(-1),
    maxheld(0), fnew(nullptr), held_energy(0.0), nstale(0)
{
  single_enable = 1;
  restartinfo = 0;
  one_coeff = 1;
  // svector: force on i (3), torque on i (3), torque on j (3)
  single_extra = 9;
  svector = new double[single_extra];
  // compute pair coul/patch: [1] force change at the last multi-rate refresh, [2] its mean
  nextra = 2;
  pvector = new double[nextra];
  pvector[0] = pvector[1] = 0.0;
  comm_reverse = 6;
}

PairCoulPatch::~PairCoulPatch()
{
  delete[] svector;
  delete[] pvector;
  memory->destroy(fnew);
  if (allocated) {
    memory->destroy(setflag);
    memory->destroy(cutsq);
  }
}

void PairCoulPatch::allocate()
{
  allocated = 1;
  const int n = atom->ntypes + 1;
  memory->create(setflag, n, n, "pair:setflag");
  memory->create(cutsq, n, n, "pair:cutsq");
  for (int i = 0; i < n; i++)
    for (int j = 0; j < n; j++) setflag[i][j] = 0;
}

/* ----------------------------------------------------------------------
   pair_style coul/patch FIXID [cutoff hard|shifted|yukawa LAMBDA]
                               [rcut RC | rcut/diameter F]
------------------------------------------------------------------------- */

void PairCoulPatch::settings(int narg, char **arg)
{
  if (narg < 1)
    error->all(FLERR, "Pair coul/patch needs the ID of its fix tribo/patch: pair_style coul/patch FIXID ...");
  fixid = arg[0];
  kernel.style = CUT_HARD;
  kernel.lambda = 0.0;
  rcut = 0.0;
  rcut_factor = 1.0;
  every = 1;
  int iarg = 1;
  while (iarg < narg) {
    const std::string key = arg[iarg];
    if (key == "cutoff") {
      if (iarg + 1 >= narg) error->all(FLERR, "Pair coul/patch: cutoff needs hard, shifted or yukawa LAMBDA");
      const std::string value = arg[iarg + 1];
      if (value == "hard") {
        kernel.style = CUT_HARD;
        iarg += 2;
      } else if (value == "shifted") {
        kernel.style = CUT_SHIFTED;
        iarg += 2;
      } else if (value == "yukawa") {
        if (iarg + 2 >= narg) error->all(FLERR, "Pair coul/patch: cutoff yukawa needs the screening length LAMBDA");
        kernel.style = CUT_YUKAWA;
        kernel.lambda = utils::numeric(FLERR, arg[iarg + 2], false, lmp);
        if (kernel.lambda <= 0.0)
          error->all(FLERR, "Pair coul/patch: yukawa screening length must be > 0, got {}", kernel.lambda);
        iarg += 3;
      } else {
        error->all(FLERR, "Pair coul/patch: cutoff must be hard, shifted or yukawa, got {}", value);
      }
    } else if (key == "rcut") {
      if (iarg + 1 >= narg) error->all(FLERR, "Pair coul/patch: rcut needs a distance");
      rcut = utils::numeric(FLERR, arg[iarg + 1], false, lmp);
      rcut_factor = 0.0;
      if (rcut <= 0.0) error->all(FLERR, "Pair coul/patch: rcut must be > 0, got {}", rcut);
      iarg += 2;
    } else if (key == "rcut/diameter") {
      if (iarg + 1 >= narg) error->all(FLERR, "Pair coul/patch: rcut/diameter needs a factor");
      rcut_factor = utils::numeric(FLERR, arg[iarg + 1], false, lmp);
      rcut = 0.0;
      if (rcut_factor <= 0.0) error->all(FLERR, "Pair coul/patch: rcut/diameter must be > 0, got {}", rcut_factor);
      iarg += 2;
    } else if (key == "every") {
      if (iarg + 1 >= narg) error->all(FLERR, "Pair coul/patch: every needs a step count");
      every = utils::inumeric(FLERR, arg[iarg + 1], false, lmp);
      if (every < 1) error->all(FLERR, "Pair coul/patch: every must be >= 1, got {}", every);
      iarg += 2;
    } else {
      error->all(FLERR, "Pair coul/patch: unknown keyword {} (allowed: cutoff, rcut, rcut/diameter, every)", key);
    }
  }
}

void PairCoulPatch::coeff(int narg, char **arg)
{
  if (narg != 2) error->all(FLERR, "Pair coul/patch: pair_coeff takes only the two types (pair_coeff * *)");
  if (!allocated) allocate();
  int ilo, ihi, jlo, jhi;
  utils::bounds(FLERR, arg[0], 1, atom->ntypes, ilo, ihi, error);
  utils::bounds(FLERR, arg[1], 1, atom->ntypes, jlo, jhi, error);
  for (int i = ilo; i <= ihi; i++)
    for (int j = std::max(jlo, i); j <= jhi; j++) setflag[i][j] = 1;
}

/* ---------------------------------------------------------------------- */

void PairCoulPatch::init_style()
{
  if (!atom->radius_flag || !atom->torque_flag)
    error->all(FLERR, "Pair coul/patch requires atom style sphere (radius and torque per atom)");
  fix = dynamic_cast<FixTriboPatch *>(modify->get_fix_by_id(fixid));
  if (!fix)
    error->all(FLERR, "Pair coul/patch: {} is not the ID of a fix tribo/patch (its companion fix)", fixid);
  fix->request_patch_positions();
  last_refresh = -1;    // a run starts with fresh patch forces
  kernel.ke = force->qqrd2e;
  neighbor->add_request(this);

  // largest radius per type, from the grains present and from fixes that insert grains
  // later (fix pour reports it through extract("radius")), as pair granular does
  const int ntypes = atom->ntypes;
  std::vector<double> local(ntypes + 1, 0.0);
  maxrad.assign(ntypes + 1, 0.0);
  for (int i = 0; i < atom->nlocal; i++)
    local[atom->type[i]] = std::max(local[atom->type[i]], atom->radius[i]);
  MPI_Allreduce(local.data(), maxrad.data(), ntypes + 1, MPI_DOUBLE, MPI_MAX, world);
  for (auto *ifix : modify->get_fix_list())
    for (int t = 1; t <= ntypes; t++) {
      int itype = t;
      auto *r = static_cast<double *>(ifix->extract("radius", itype));
      if (r && itype == 0) maxrad[t] = std::max(maxrad[t], *r);
    }
}

double PairCoulPatch::init_one(int i, int j)
{
  const double radsum = maxrad[i] + maxrad[j];
  const double cut = pair_cutoff(maxrad[i], maxrad[j]) + radsum;
  if (cut <= 0.0)
    error->all(FLERR, "Pair coul/patch: no grains of types {} and {} and no insertion fix: cannot "
               "derive the neighbour cut-off (use rcut)", i, j);
  return cut;
}

/* ----------------------------------------------------------------------
   all patch pairs of grains i and j; returns the energy
------------------------------------------------------------------------- */

// no errno from sqrt: lets the compiler emit the bare instruction in the kernel
#pragma GCC push_options
#pragma GCC optimize("no-math-errno")
template <int STYLE>
double PairCoulPatch::grain_pair(int i, int j, double rc, double *fi, double *ti, double *tj) const
{
  const int *start = fix->cp_start_ptr();
  const double *px = fix->cp_x_ptr(), *py = fix->cp_y_ptr(), *pz = fix->cp_z_ptr();
  const double *pq = fix->cp_q_ptr();
  double **x = atom->x;
  const double *radius = atom->radius;
  const double rc2 = rc * rc;

  // j's patches that can reach grain i at all
  double bx[MAXPATCH_STACK], by[MAXPATCH_STACK], bz[MAXPATCH_STACK], bq[MAXPATCH_STACK];
  double fbx[MAXPATCH_STACK], fby[MAXPATCH_STACK], fbz[MAXPATCH_STACK];
  const double reach_i = (rc + radius[i]) * (rc + radius[i]);
  int nb = 0;
  for (int m = start[j]; m < start[j + 1]; m++) {
    const double dx = px[m] - x[i][0], dy = py[m] - x[i][1], dz = pz[m] - x[i][2];
    if (dx * dx + dy * dy + dz * dz > reach_i) continue;
    bx[nb] = px[m];
    by[nb] = py[m];
    bz[nb] = pz[m];
    bq[nb] = pq[m];
    fbx[nb] = fby[nb] = fbz[nb] = 0.0;
    nb++;
  }
  if (nb == 0) return 0.0;

  const double reach_j = (rc + radius[j]) * (rc + radius[j]);
  const double ke = kernel.ke;
  const double rcinv = 1.0 / rc;
  const double lambinv = (STYLE == CUT_YUKAWA) ? 1.0 / kernel.lambda : 0.0;
  double energy = 0.0;
  for (int m = start[i]; m < start[i + 1]; m++) {
    const double ax = px[m], ay = py[m], az = pz[m];
    {
      const double dx = ax - x[j][0], dy = ay - x[j][1], dz = az - x[j][2];
      if (dx * dx + dy * dy + dz * dz > reach_j) continue;
    }
    const double kqa = ke * pq[m];
    double fax = 0.0, fay = 0.0, faz = 0.0;
    // two passes over j's patches: a branch-free compaction of those within r_cut (about a
    // third of the candidates in a dense packing), then the Coulomb kernel (square root and
    // division, the expensive part) on those only
    int sel[MAXPATCH_STACK];
    double r2s[MAXPATCH_STACK];
    int nin = 0;
    for (int b = 0; b < nb; b++) {
      const double dx = ax - bx[b], dy = ay - by[b], dz = az - bz[b];
      const double r2 = dx * dx + dy * dy + dz * dz;
      sel[nin] = b;
      r2s[nin] = r2;
      nin += (r2 < rc2) ? 1 : 0;
    }
    for (int k = 0; k < nin; k++) {
      const int b = sel[k];
      const double dx = ax - bx[b], dy = ay - by[b], dz = az - bz[b];
      const double r2 = r2s[k];
      const double rinv = 1.0 / std::sqrt(r2);
      const double kq = kqa * bq[b];
      double fscale, e;
      if (STYLE == CUT_HARD) {
        e = kq * rinv;
        fscale = e * rinv * rinv;
      } else if (STYLE == CUT_SHIFTED) {
        const double r = r2 * rinv;
        e = kq * (rinv - rcinv + (r - rc) * rcinv * rcinv);
        fscale = kq * (rinv * rinv - rcinv * rcinv) * rinv;
      } else {
        const double screen = std::exp(-r2 * rinv * lambinv);
        e = kq * screen * rinv;
        fscale = e * (rinv + lambinv) * rinv;
      }
      energy += e;
      fax += fscale * dx;
      fay += fscale * dy;
      faz += fscale * dz;
      fbx[b] -= fscale * dx;
      fby[b] -= fscale * dy;
      fbz[b] -= fscale * dz;
    }
    fi[0] += fax;
    fi[1] += fay;
    fi[2] += faz;
    const double lx = ax - x[i][0], ly = ay - x[i][1], lz = az - x[i][2];
    ti[0] += ly * faz - lz * fay;
    ti[1] += lz * fax - lx * faz;
    ti[2] += lx * fay - ly * fax;
  }
  for (int b = 0; b < nb; b++) {
    const double lx = bx[b] - x[j][0], ly = by[b] - x[j][1], lz = bz[b] - x[j][2];
    tj[0] += ly * fbz[b] - lz * fby[b];
    tj[1] += lz * fbx[b] - lx * fbz[b];
    tj[2] += lx * fby[b] - ly * fbx[b];
  }
  return energy;
}

#pragma GCC pop_options

double PairCoulPatch::grain_pair_dispatch(int i, int j, double rc, double *fi, double *ti,
                                          double *tj) const
{
  if (kernel.style == CUT_HARD) return grain_pair<CUT_HARD>(i, j, rc, fi, ti, tj);
  if (kernel.style == CUT_SHIFTED) return grain_pair<CUT_SHIFTED>(i, j, rc, fi, ti, tj);
  return grain_pair<CUT_YUKAWA>(i, j, rc, fi, ti, tj);
}

/* ---------------------------------------------------------------------- */

void PairCoulPatch::compute(int eflag, int vflag)
{
  ev_init(eflag, vflag);
  if (fix->max_patches() > MAXPATCH_STACK)
    error->all(FLERR, "Pair coul/patch supports at most {} patches per grain", MAXPATCH_STACK);

  if (every == 1) {
    const double e = accumulate(atom->f, atom->torque, force->newton_pair);
    if (eflag_global) eng_coul += e;
    if (vflag_fdotr) virial_fdotr_compute();
    return;
  }
  multirate_compute();
}

/* ----------------------------------------------------------------------
   multi-rate update (keyword every K): patch forces and torques are
   recomputed every K steps and held constant in between. The owners' totals
   (own reverse comm) are kept in a per-atom array of the fix, which migrates
   with the atoms, and added to owned grains only. At each refresh the change
   since the previous one is measured: pvector[0] = |F_new - F_held| / |F_new|
   (RMS over grains), pvector[1] its running mean over the run.
------------------------------------------------------------------------- */

void PairCoulPatch::multirate_compute()
{
  const int nlocal = atom->nlocal;
  const bigint step = update->ntimestep;
  double **hold = fix->held_forces();
  if (last_refresh < 0 || step - last_refresh >= every) {
    const int nall = nlocal + atom->nghost;
    if (atom->nmax > maxheld) {
      maxheld = atom->nmax;
      memory->destroy(fnew);
      memory->create(fnew, maxheld, 6, "pair:fnew");
    }
    for (int i = 0; i < nall; i++)
      for (int k = 0; k < 6; k++) fnew[i][k] = 0.0;
    held_energy = accumulate_rows(force->newton_pair);
    if (force->newton_pair) comm->reverse_comm(this);
    if (last_refresh >= 0) measure_staleness(nlocal, hold);
    for (int i = 0; i < nlocal; i++)
      for (int k = 0; k < 6; k++) hold[i][k] = fnew[i][k];
    last_refresh = step;
  }
  double **f = atom->f;
  double **torque = atom->torque;
  for (int i = 0; i < nlocal; i++)
    for (int k = 0; k < 3; k++) {
      f[i][k] += hold[i][k];
      torque[i][k] += hold[i][3 + k];
    }
  if (eflag_global) eng_coul += held_energy;
}

void PairCoulPatch::measure_staleness(int nlocal, double **held)
{
  double local[2] = {0.0, 0.0}, global[2];
  for (int i = 0; i < nlocal; i++)
    for (int k = 0; k < 3; k++) {
      const double d = fnew[i][k] - held[i][k];
      local[0] += d * d;
      local[1] += fnew[i][k] * fnew[i][k];
    }
  MPI_Allreduce(local, global, 2, MPI_DOUBLE, MPI_SUM, world);
  if (global[1] <= 0.0) return;
  pvector[0] = std::sqrt(global[0] / global[1]);
  nstale++;
  pvector[1] += (pvector[0] - pvector[1]) / nstale;
}

int PairCoulPatch::pack_reverse_comm(int n, int first, double *buf)
{
  int m = 0;
  for (int i = first; i < first + n; i++)
    for (int k = 0; k < 6; k++) buf[m++] = fnew[i][k];
  return m;
}

void PairCoulPatch::unpack_reverse_comm(int n, int *list_recv, double *buf)
{
  int m = 0;
  for (int ii = 0; ii < n; ii++) {
    const int i = list_recv[ii];
    for (int k = 0; k < 6; k++) fnew[i][k] += buf[m++];
  }
}

/* ----------------------------------------------------------------------
   loop over grain pairs, adding forces to f and torques to t (3 per atom);
   returns the energy of this rank's pairs (pairs with a ghost count half
   when newton is off, as LAMMPS does)
------------------------------------------------------------------------- */

template <class Sink>
double PairCoulPatch::loop_pairs(int newton_pair, Sink &&sink)
{
  double **x = atom->x;
  const double *radius = atom->radius;
  const int nlocal = atom->nlocal;
  const int *start = fix->cp_start_ptr();
  const int inum = list->inum;
  const int *ilist = list->ilist;
  const int *numneigh = list->numneigh;
  int **firstneigh = list->firstneigh;
  double energy = 0.0;

  for (int ii = 0; ii < inum; ii++) {
    const int i = ilist[ii];
    if (start[i] == start[i + 1]) continue;    // only charged grains cost work
    const int *jlist = firstneigh[i];
    for (int jj = 0; jj < numneigh[i]; jj++) {
      const int j = jlist[jj] & NEIGHMASK;
      if (start[j] == start[j + 1]) continue;
      const double rc = pair_cutoff(radius[i], radius[j]);
      const double dx = x[i][0] - x[j][0], dy = x[i][1] - x[j][1], dz = x[i][2] - x[j][2];
      const double reach = rc + radius[i] + radius[j];
      if (dx * dx + dy * dy + dz * dz > reach * reach) continue;

      double fi[3] = {0.0, 0.0, 0.0}, ti[3] = {0.0, 0.0, 0.0}, tj[3] = {0.0, 0.0, 0.0};
      const double e = grain_pair_dispatch(i, j, rc, fi, ti, tj);
      const bool apply_j = newton_pair || j < nlocal;
      sink(i, j, apply_j, fi, ti, tj);
      energy += apply_j ? e : 0.5 * e;
      if (eflag_atom) {
        eatom[i] += 0.5 * e;
        if (apply_j) eatom[j] += 0.5 * e;
      }
    }
  }
  return energy;
}

double PairCoulPatch::accumulate(double **f, double **torque, int newton_pair)
{
  return loop_pairs(newton_pair, [&](int i, int j, bool apply_j, const double *fi,
                                     const double *ti, const double *tj) {
    for (int k = 0; k < 3; k++) {
      f[i][k] += fi[k];
      torque[i][k] += ti[k];
    }
    if (apply_j)
      for (int k = 0; k < 3; k++) {
        f[j][k] -= fi[k];
        torque[j][k] += tj[k];
      }
  });
}

double PairCoulPatch::accumulate_rows(int newton_pair)
{
  return loop_pairs(newton_pair, [&](int i, int j, bool apply_j, const double *fi,
                                     const double *ti, const double *tj) {
    for (int k = 0; k < 3; k++) {
      fnew[i][k] += fi[k];
      fnew[i][3 + k] += ti[k];
    }
    if (apply_j)
      for (int k = 0; k < 3; k++) {
        fnew[j][k] -= fi[k];
        fnew[j][3 + k] += tj[k];
      }
  });
}

/* ----------------------------------------------------------------------
   single(): energy of grains i and j; fforce is the central part of the
   force on i (F_i . del / r^2, del = x_i - x_j); svector holds the full
   force on i and the torques on i and j
------------------------------------------------------------------------- */

double PairCoulPatch::single(int i, int j, int, int, double rsq, double, double, double &fforce)
{
  double fi[3] = {0.0, 0.0, 0.0}, ti[3] = {0.0, 0.0, 0.0}, tj[3] = {0.0, 0.0, 0.0};
  const double *radius = atom->radius;
  const double rc = pair_cutoff(radius[i], radius[j]);
  const int *start = fix->cp_start_ptr();
  double e = 0.0;
  if (start[i] != start[i + 1] && start[j] != start[j + 1])
    e = grain_pair_dispatch(i, j, rc, fi, ti, tj);
  double **x = atom->x;
  const double del[3] = {x[i][0] - x[j][0], x[i][1] - x[j][1], x[i][2] - x[j][2]};
  fforce = (rsq > 0.0) ? (fi[0] * del[0] + fi[1] * del[1] + fi[2] * del[2]) / rsq : 0.0;
  for (int k = 0; k < 3; k++) {
    svector[k] = fi[k];
    svector[3 + k] = ti[k];
    svector[6 + k] = tj[k];
  }
  return e;
}
