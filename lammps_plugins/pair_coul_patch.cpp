/* ----------------------------------------------------------------------
   pair coul/patch: every charged patch a of grain A and b of grain B
   interact by Coulomb's law at the patch positions (physics.md section 3):
     F_ab = k_e q_a q_b (r_a - r_b) / |r_a - r_b|^3   on a, -F_ab on b,
   with a hard, shifted-force or Yukawa cut-off (tribo_coulomb.h). The
   force acts at the patch, so grain A also feels (r_a - r_A) x F_ab.
   k_e and the charge unit come from LAMMPS (force->qqrd2e).

   Optional Plummer softening (keyword soften / soften/radius).

   Cost (docs/pair_coul_patch.md, "Cost"; what was measured to matter):
   - only charged patches are visited: the fix lists their world positions
     once per step (cp_start, cp_x, ...); they are packed per patch
     (x, y, z, q) so that one grain's patches are adjacent cache lines;
   - per grain i, pass 1 finds the neighbours within r_cut + R_i + R_j and
     prefetches their patches; pass 2, per grain pair, keeps as candidates
     only patches a of i with |r_a - r_j| <= r_cut + R_j and b of j with
     |r_b - r_i| <= r_cut + R_i (exact pruning: patches sit on the surface);
   - candidate pairs (about 4 per pair within r_cut) are compacted,
     branch-free, into a batch storing only b and r^2, in rows of one a;
     the kernel (square root and division, the expensive part) then runs
     over the batch in a loop without branches or scatter (vectorised;
     evaluating it masked on every candidate instead was 1.7x slower);
   - forces are added per PATCH (fpx, fpy, fpz): a row's force on a is
     summed in registers, -F on each b (Newton's third law pair by pair);
   - after the pair loop each grain's patch forces become its force and its
     torque sum_a (r_a - r_A) x F_a, once per patch instead of per pair;
     ghosts' forces and torques go home with LAMMPS' reverse communication
     (atom style sphere communicates f and torque) when newton is on.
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

#include <algorithm>
#include <cmath>
#include <cstring>
#include <type_traits>
#include <utility>

using namespace LAMMPS_NS;
using namespace TriboDEM;

namespace {
constexpr int BATCH_ENTRIES = 1024;    // patch pairs per batch (several grains' worth, in L1)
}

/* ---------------------------------------------------------------------- */

PairCoulPatch::PairCoulPatch(LAMMPS *lmp) :
    Pair(lmp), fix(nullptr), rcut(0.0), rcut_factor(1.0), soften_eps(0.0), soften_factor(0.0), every(1), last_refresh(-1),
    maxheld(0), fnew(nullptr), held_energy(0.0), nstale(0), pp_step(-1)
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
                               [rcut RC | rcut/diameter F] [every K]
                               [soften EPS | soften/radius F]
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
  soften_eps = 0.0;
  soften_factor = 0.0;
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
    } else if (key == "soften") {
      if (iarg + 1 >= narg) error->all(FLERR, "Pair coul/patch: soften needs a length (0: pure Coulomb)");
      soften_eps = utils::numeric(FLERR, arg[iarg + 1], false, lmp);
      soften_factor = 0.0;
      if (soften_eps < 0.0) error->all(FLERR, "Pair coul/patch: soften must be >= 0, got {}", soften_eps);
      iarg += 2;
    } else if (key == "soften/radius") {
      if (iarg + 1 >= narg) error->all(FLERR, "Pair coul/patch: soften/radius needs a factor");
      soften_factor = utils::numeric(FLERR, arg[iarg + 1], false, lmp);
      soften_eps = 0.0;
      if (soften_factor < 0.0)
        error->all(FLERR, "Pair coul/patch: soften/radius must be >= 0, got {}", soften_factor);
      iarg += 2;
    } else {
      error->all(FLERR, "Pair coul/patch: unknown keyword {} (allowed: cutoff, rcut, rcut/diameter, every, "
                 "soften, soften/radius)", key);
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
  const int maxpatch = fix->max_patches();
  batch.reserve(std::max(BATCH_ENTRIES, maxpatch * maxpatch), maxpatch);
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
   patch-pair batches
------------------------------------------------------------------------- */

void PairCoulPatch::Batch::reserve(int entries, int maxpatch)
{
  cap = entries;
  const int dstride = entries + 8, istride = entries + 16;    // + one cache line per array
  dstore.assign(3 * static_cast<size_t>(dstride), 0.0);
  istore.assign(4 * static_cast<size_t>(istride), 0);
  r2 = dstore.data();
  fs = r2 + dstride;
  e = fs + dstride;
  ib = istore.data();
  ra = ib + istride;
  rj = ra + istride;
  rfirst = rj + istride;    // a row has at least one entry: at most entries + 1 rows bounds
  // a grain pair in the batch has at least one entry
  first.resize(entries + 1);
  eps2.resize(entries);
  shift.resize(entries);
  ca.resize(maxpatch);
  cb.resize(maxpatch);
}

PairCoulPatch::PairTerms PairCoulPatch::pair_terms(double radi, double radj) const
{
  PairTerms t;
  t.rc = pair_cutoff(radi, radj);
  const double eps = soften_factor > 0.0 ? 0.5 * soften_factor * (radi + radj) : soften_eps;
  t.eps2 = eps * eps;
  if (kernel.style == CUT_SHIFTED) t.shift = shift_terms(t.rc, t.eps2);
  return t;
}

/* ----------------------------------------------------------------------
   append to the batch, from entry n on, the patch pairs of grains i and j
   within the cut-off, as grain pair number g; returns the new entry count.
   Branch-free compaction: every candidate is written at slot n, and n only
   advances for those inside (the caller guarantees room for all of them).
   Only b and r^2 are stored (about 3 candidates in 4 fall outside); the
   entries of one patch a form a row (nr rows so far).
------------------------------------------------------------------------- */

int PairCoulPatch::collect(int i, int j, const PairTerms &t, int n, int g, int &nr)
{
  const int *start = fix->cp_start_ptr();
  const Patch *p = pp.data();
  const double *xi = atom->x[i], *xj = atom->x[j];
  const double *radius = atom->radius;
  int *ca = batch.ca.data(), *cb = batch.cb.data();

  // j's patches that can reach grain i, and i's that can reach grain j
  const double reach_i = (t.rc + radius[i]) * (t.rc + radius[i]);
  int nb = 0;
  for (int m = start[j]; m < start[j + 1]; m++) {
    const double dx = p[m].x - xi[0], dy = p[m].y - xi[1], dz = p[m].z - xi[2];
    cb[nb] = m;
    nb += (dx * dx + dy * dy + dz * dz <= reach_i) ? 1 : 0;
  }
  if (nb == 0) return n;
  const double reach_j = (t.rc + radius[j]) * (t.rc + radius[j]);
  int na = 0;
  for (int m = start[i]; m < start[i + 1]; m++) {
    const double dx = p[m].x - xj[0], dy = p[m].y - xj[1], dz = p[m].z - xj[2];
    ca[na] = m;
    na += (dx * dx + dy * dy + dz * dz <= reach_j) ? 1 : 0;
  }

  const int n0 = n;
  const double rc2 = t.rc * t.rc;
  int *__restrict ib = batch.ib;
  double *__restrict br2 = batch.r2;
  for (int u = 0; u < na; u++) {
    const int a = ca[u];
    const double ax = p[a].x, ay = p[a].y, az = p[a].z;
    const int row = n;
    for (int v = 0; v < nb; v++) {
      const int b = cb[v];
      const double dx = ax - p[b].x, dy = ay - p[b].y, dz = az - p[b].z;
      const double r2 = dx * dx + dy * dy + dz * dz;
      ib[n] = b;
      br2[n] = r2;
      n += (r2 < rc2) ? 1 : 0;
    }
    batch.ra[nr] = a;
    batch.rj[nr] = j;
    batch.rfirst[nr] = row;
    nr += (n > row) ? 1 : 0;
  }
  if (n > n0) {
    batch.first[g] = n0;
    batch.eps2[g] = t.eps2;
    batch.shift[g] = t.shift;
  }
  return n;
}

// the kernel over the batch's ng grain pairs (n entries), per unit k_e q_a q_b: no branches,
// no scatter; vectorised (this file is compiled with -fno-math-errno, see CMakeLists.txt)
template <int STYLE, bool SOFT>
void PairCoulPatch::evaluate(int ng, int n)
{
  const double *__restrict r2 = batch.r2;
  double *__restrict fs = batch.fs;
  double *__restrict en = batch.e;
  const double lambinv = (STYLE == CUT_YUKAWA) ? 1.0 / kernel.lambda : 0.0;
  int *first = batch.first.data();
  first[ng] = n;
  if (STYLE != CUT_SHIFTED && soften_factor == 0.0) {
    // the same terms for every grain pair: one flat loop over the batch
    const double eps2 = soften_eps * soften_eps;
    const ShiftTerms none;
    for (int k = 0; k < n; k++) {
      double e;
      fs[k] = patch_kernel<STYLE, SOFT>(r2[k], eps2, 1.0, none, lambinv, e);
      en[k] = e;
    }
    return;
  }
  for (int g = 0; g < ng; g++) {
    const double eps2 = batch.eps2[g];
    const ShiftTerms shift = batch.shift[g];
    for (int k = first[g]; k < first[g + 1]; k++) {
      double e;
      fs[k] = patch_kernel<STYLE, SOFT>(r2[k], eps2, 1.0, shift, lambinv, e);
      en[k] = e;
    }
  }
}

/* ----------------------------------------------------------------------
   add the batch's forces to the patches (+F on a, -F on b) and tally the
   energy of grain i's pairs (pairs with a ghost count half with newton off,
   as LAMMPS does)
------------------------------------------------------------------------- */

double PairCoulPatch::scatter(int i, int nr, int n, int newton_pair)
{
  const int *ib = batch.ib, *ra = batch.ra, *rj = batch.rj, *rfirst = batch.rfirst;
  const double *fs = batch.fs, *en = batch.e;
  const Patch *p = pp.data();
  double *fx = fpx.data(), *fy = fpy.data(), *fz = fpz.data();
  const int nlocal = atom->nlocal;
  batch.rfirst[nr] = n;
  double energy = 0.0;
  for (int r = 0; r < nr; r++) {
    // the row's force on a is summed in registers, b's are all different within a row
    const int a = ra[r];
    const double ax = p[a].x, ay = p[a].y, az = p[a].z, kqa = kernel.ke * p[a].q;
    double fax = 0.0, fay = 0.0, faz = 0.0, erow = 0.0;
    for (int k = rfirst[r]; k < rfirst[r + 1]; k++) {
      const int b = ib[k];
      const double kq = kqa * p[b].q;
      const double f = kq * fs[k];
      const double gx = f * (ax - p[b].x), gy = f * (ay - p[b].y), gz = f * (az - p[b].z);
      fax += gx;
      fay += gy;
      faz += gz;
      fx[b] -= gx;
      fy[b] -= gy;
      fz[b] -= gz;
      erow += kq * en[k];
    }
    fx[a] += fax;
    fy[a] += fay;
    fz[a] += faz;
    if (eflag_either) {
      const int j = rj[r];
      const bool full = newton_pair || j < nlocal;
      energy += full ? erow : 0.5 * erow;
      if (eflag_atom) {
        eatom[i] += 0.5 * erow;
        if (full) eatom[j] += 0.5 * erow;
      }
    }
  }
  return energy;
}

/* ----------------------------------------------------------------------
   all grain pairs of the neighbour list into the patch forces; returns the
   energy of this rank's pairs
------------------------------------------------------------------------- */

template <int STYLE, bool SOFT>
double PairCoulPatch::loop_pairs(int newton_pair)
{
  double **x = atom->x;
  const double *radius = atom->radius;
  const int *start = fix->cp_start_ptr();
  const int inum = list->inum;
  const int *ilist = list->ilist;
  const int *numneigh = list->numneigh;
  int **firstneigh = list->firstneigh;
  const int cap = batch.cap;
  double energy = 0.0;

  for (int ii = 0; ii < inum; ii++) {
    const int i = ilist[ii];
    const int ni = start[i + 1] - start[i];
    if (ni == 0) continue;    // only charged grains cost work
    // pass 1, neighbours in reach: short iterations whose (cache-missing) loads the CPU
    // overlaps; their patches are prefetched for pass 2
    const int *jlist = firstneigh[i];
    if (static_cast<int>(jreach.size()) < numneigh[i]) jreach.resize(numneigh[i]);
    int *jr = jreach.data();
    int nreach = 0;
    for (int jj = 0; jj < numneigh[i]; jj++) {
      const int j = jlist[jj] & NEIGHMASK;
      const double dx = x[i][0] - x[j][0], dy = x[i][1] - x[j][1], dz = x[i][2] - x[j][2];
      const double reach = pair_cutoff(radius[i], radius[j]) + radius[i] + radius[j];
      if (dx * dx + dy * dy + dz * dz > reach * reach || start[j] == start[j + 1]) continue;
      jr[nreach++] = j;
      const char *first = reinterpret_cast<const char *>(pp.data() + start[j]);
      const char *last = reinterpret_cast<const char *>(pp.data() + start[j + 1]);
      for (const char *c = first; c < last; c += 64) __builtin_prefetch(c);
    }
    // pass 2: patch pairs into batches
    int n = 0, g = 0, nr = 0;
    for (int r = 0; r < nreach; r++) {
      const int j = jr[r];
      const int nj = start[j + 1] - start[j];
      const PairTerms t = pair_terms(radius[i], radius[j]);
      if (n + ni * nj > cap) {    // full: evaluate what is there (cap >= maxpatch^2)
        evaluate<STYLE, SOFT>(g, n);
        energy += scatter(i, nr, n, newton_pair);
        n = g = nr = 0;
      }
      const int n0 = n;
      n = collect(i, j, t, n, g, nr);
      g += (n > n0) ? 1 : 0;
    }
    evaluate<STYLE, SOFT>(g, n);
    energy += scatter(i, nr, n, newton_pair);
  }
  return energy;
}

// calls fn(style, soft) with compile-time constants for the deck's kernel
template <class Fn>
void PairCoulPatch::with_kernel(Fn &&fn) const
{
  using H = std::integral_constant<int, CUT_HARD>;
  using S = std::integral_constant<int, CUT_SHIFTED>;
  using Y = std::integral_constant<int, CUT_YUKAWA>;
  using On = std::true_type;
  using Off = std::false_type;
  const bool soft = soften_eps > 0.0 || soften_factor > 0.0;
  if (kernel.style == CUT_HARD) soft ? fn(H(), On()) : fn(H(), Off());
  else if (kernel.style == CUT_SHIFTED) soft ? fn(S(), On()) : fn(S(), Off());
  else soft ? fn(Y(), On()) : fn(Y(), Off());
}

void PairCoulPatch::gather_patches()
{
  const int nall = atom->nlocal + atom->nghost;
  const int npatch = fix->cp_start_ptr()[nall];
  const double *px = fix->cp_x_ptr(), *py = fix->cp_y_ptr(), *pz = fix->cp_z_ptr();
  const double *pq = fix->cp_q_ptr();
  pp.resize(npatch);
  for (int m = 0; m < npatch; m++) pp[m] = Patch{px[m], py[m], pz[m], pq[m]};
  pp_step = update->ntimestep;
}

// patch forces of this step (fpx, fpy, fpz); returns the energy
double PairCoulPatch::patch_forces(int newton_pair)
{
  const int nall = atom->nlocal + atom->nghost;
  const size_t npatch = fix->cp_start_ptr()[nall];
  for (auto *v : {&fpx, &fpy, &fpz}) v->assign(npatch, 0.0);
  gather_patches();
  double energy = 0.0;
  with_kernel([&](auto style, auto soft) {
    energy = loop_pairs<decltype(style)::value, decltype(soft)::value>(newton_pair);
  });
  return energy;
}

/* ----------------------------------------------------------------------
   add each of the first ngrains grains' patch forces to its force f[i][0..2]
   and torque t[i][toff..toff+2] = sum over its patches of (r_a - r_i) x F_a
------------------------------------------------------------------------- */

void PairCoulPatch::patch_forces_to_grains(int ngrains, double **f, double **t, int toff) const
{
  const int *start = fix->cp_start_ptr();
  const double *px = fix->cp_x_ptr(), *py = fix->cp_y_ptr(), *pz = fix->cp_z_ptr();
  double **x = atom->x;
  for (int i = 0; i < ngrains; i++) {
    if (start[i] == start[i + 1]) continue;
    double fsum[3] = {0.0, 0.0, 0.0}, tsum[3] = {0.0, 0.0, 0.0};
    for (int a = start[i]; a < start[i + 1]; a++) {
      const double lx = px[a] - x[i][0], ly = py[a] - x[i][1], lz = pz[a] - x[i][2];
      fsum[0] += fpx[a];
      fsum[1] += fpy[a];
      fsum[2] += fpz[a];
      tsum[0] += ly * fpz[a] - lz * fpy[a];
      tsum[1] += lz * fpx[a] - lx * fpz[a];
      tsum[2] += lx * fpy[a] - ly * fpx[a];
    }
    for (int k = 0; k < 3; k++) {
      f[i][k] += fsum[k];
      t[i][toff + k] += tsum[k];
    }
  }
}

/* ---------------------------------------------------------------------- */

void PairCoulPatch::compute(int eflag, int vflag)
{
  ev_init(eflag, vflag);
  if (every == 1) {
    const int newton_pair = force->newton_pair;
    const double e = patch_forces(newton_pair);
    // newton on: ghosts' shares go home with the reverse communication of f and torque;
    // off: the owner of every ghost computes the same pairs itself
    patch_forces_to_grains(newton_pair ? atom->nlocal + atom->nghost : atom->nlocal, atom->f,
                           atom->torque, 0);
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
    const int newton_pair = force->newton_pair;
    held_energy = patch_forces(newton_pair);
    patch_forces_to_grains(newton_pair ? nall : nlocal, fnew, fnew, 3);
    if (newton_pair) comm->reverse_comm(this);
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
   single(): energy of grains i and j; fforce is the central part of the
   force on i (F_i . del / r^2, del = x_i - x_j); svector holds the full
   force on i and the torques on i and j. The same batch code as compute().
------------------------------------------------------------------------- */

double PairCoulPatch::single(int i, int j, int, int, double rsq, double, double, double &fforce)
{
  double fi[3] = {0.0, 0.0, 0.0}, ti[3] = {0.0, 0.0, 0.0}, tj[3] = {0.0, 0.0, 0.0};
  const double *radius = atom->radius;
  const int *start = fix->cp_start_ptr();
  double **x = atom->x;
  double e = 0.0;
  if (start[i] != start[i + 1] && start[j] != start[j + 1]) {
    // the packed patches are those of the last compute(); refreshed for a new step
    if (pp_step != update->ntimestep) gather_patches();
    int nr = 0;
    const int n = collect(i, j, pair_terms(radius[i], radius[j]), 0, 0, nr);
    const int ng = n > 0 ? 1 : 0;
    with_kernel([&](auto style, auto soft) { evaluate<decltype(style)::value, decltype(soft)::value>(ng, n); });
    batch.rfirst[nr] = n;
    const Patch *p = pp.data();
    for (int r = 0; r < nr; r++) {
      const int a = batch.ra[r];
      const double la[3] = {p[a].x - x[i][0], p[a].y - x[i][1], p[a].z - x[i][2]};
      for (int k = batch.rfirst[r]; k < batch.rfirst[r + 1]; k++) {
        const int b = batch.ib[k];
        const double kq = kernel.ke * p[a].q * p[b].q;
        const double f = kq * batch.fs[k];
        const double g[3] = {f * (p[a].x - p[b].x), f * (p[a].y - p[b].y), f * (p[a].z - p[b].z)};
        const double lb[3] = {p[b].x - x[j][0], p[b].y - x[j][1], p[b].z - x[j][2]};
        for (int c = 0; c < 3; c++) fi[c] += g[c];
        ti[0] += la[1] * g[2] - la[2] * g[1];
        ti[1] += la[2] * g[0] - la[0] * g[2];
        ti[2] += la[0] * g[1] - la[1] * g[0];
        tj[0] -= lb[1] * g[2] - lb[2] * g[1];
        tj[1] -= lb[2] * g[0] - lb[0] * g[2];
        tj[2] -= lb[0] * g[1] - lb[1] * g[0];
        e += kq * batch.e[k];
      }
    }
  }
  const double del[3] = {x[i][0] - x[j][0], x[i][1] - x[j][1], x[i][2] - x[j][2]};
  fforce = (rsq > 0.0) ? (fi[0] * del[0] + fi[1] * del[1] + fi[2] * del[2]) / rsq : 0.0;
  for (int k = 0; k < 3; k++) {
    svector[k] = fi[k];
    svector[3 + k] = ti[k];
    svector[6 + k] = tj[k];
  }
  return e;
}

double PairCoulPatch::memory_usage()
{
  double bytes = Pair::memory_usage();
  bytes += static_cast<double>(batch.cap) * (4 * sizeof(int) + 4 * sizeof(double) + sizeof(ShiftTerms));
  bytes += static_cast<double>(fpx.capacity()) * 3 * sizeof(double);
  bytes += static_cast<double>(maxheld) * 6 * sizeof(double);
  return bytes;
}
