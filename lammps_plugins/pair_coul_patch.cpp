/* ----------------------------------------------------------------------
   pair coul/patch: every charged patch a of grain A and b of grain B
   interact by Coulomb's law at the patch positions (docs/model.md, "Electrostatics"):
     F_ab = k_e q_a q_b (r_a - r_b) / |r_a - r_b|^3   on a, -F_ab on b,
   with a hard, shifted-force or Yukawa cut-off (tribo_coulomb.h). The
   force acts at the patch, so grain A also feels (r_a - r_A) x F_ab.
   k_e and the charge unit come from LAMMPS (force->qqrd2e).

   Optional Plummer softening (keyword soften / soften/radius).

   Cost (docs/pair_coul_patch.md, "Cost"; what was measured to matter):
   - only charged patches are visited: the fix lists their world positions
     once per step; they are packed into blocks of 8 lanes (x, y, z, q),
     one block per grain with up to 8 charged patches
     (tribo_patch_kernel.h);
   - per grain i, the neighbours within r_cut + R_i + R_j are listed with
     their pair terms; then each charged patch a of i meets, vectorised, the
     blocks of the neighbours j it can reach (|r_a - r_j| <= r_cut + R_j,
     exact pruning since patches sit on the surface): 8 patch pairs per
     vector instruction, no gather, no scatter, the cut-off as a mask;
     runtime dispatch to AVX-512 / AVX2 / baseline code;
   - forces are added per PATCH (+F on a, -F on b: Newton's third law pair
     by pair); after the loop each grain's patch forces become its force
     and its torque sum_a (r_a - r_A) x F_a, once per patch instead of per
     pair; ghosts' forces and torques go home with LAMMPS' reverse
     communication (atom style sphere communicates f and torque) when newton
     is on.
------------------------------------------------------------------------- */

#include "pair_coul_patch.h"
#include "tribo_args.h"
#include "tribo_radius_bound.h"
#include "tribo_virial.h"

#include "fix_coul_patch_hold.h"

#include "atom.h"
#include "comm.h"
#include "compute.h"
#include "error.h"
#include "force.h"
#include "memory.h"
#include "modify.h"
#include "neigh_list.h"
#include "neighbor.h"
#include "update.h"
#include "utils.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <type_traits>
#include <utility>

using namespace LAMMPS_NS;
using namespace TriboDEM;

namespace {
// the columns of the held values (fix coul/patch/hold)
constexpr int HOLD_ENERGY = FixCoulPatchHold::ENERGY, HOLD_VIRIAL = FixCoulPatchHold::VIRIAL;
constexpr long long MAX_EVERY = 1000000;    // steps a multi-rate update may hold the patch forces
}    // namespace

/* ---------------------------------------------------------------------- */

PairCoulPatch::PairCoulPatch(LAMMPS *lmp) :
    Pair(lmp), patches(nullptr), hold(nullptr), rmax_user(0.0), every(1), last_refresh(-1),
    maxheld(0), fnew(nullptr), held_energy(0.0), held_virial{}, hold_peratom_virial(false), nstale(0), stale_last(0.0), stale_mean{}, kernel_path(KernelPath::generic),
    mixed(false), use_mixed(false), list_wanted(LIST_AUTO), skin_wanted(-1.0), use_list(false), listing(false), list_all(false), list_skin(0.0), nlist_builds(0), changed_since_decision(false),
    charging(false), decision_step(-1), ncharging_steps(0), owned_patches(0)
{
  single_enable = 1;
  restartinfo = 0;
  one_coeff = 1;
  // svector: force on i (3), torque on i (3), torque on j (3)
  single_extra = 9;
  svector = new double[single_extra];
  // compute pair coul/patch [1..5]: the multi-rate update's error, the last force change and then
  // the means (measure_staleness); [6]: the patch-pair list's builds this run, [7]: the steps the
  // direct kernels computed while the grains charged (list_serves_step; both means over the ranks)
  nextra = 1 + NSTALE + 2;
  pvector = new double[nextra];
  std::fill(pvector, pvector + nextra, 0.0);
  comm_reverse = FixCoulPatchHold::NVALUES;    // a multi-rate refresh's force, torque, per-atom energy and virial
}

PairCoulPatch::~PairCoulPatch()
{
  if (hold && modify->get_fix_by_id(hold_id)) modify->delete_fix(hold_id);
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
   pair_style coul/patch FIXID [cutoff hard|shifted|screened LAMBDA]
                               [rcut RC | rcut/diameter F] [every K]
                               [soften EPS | soften/radius F]
                               [precision double | mixed]
------------------------------------------------------------------------- */

void PairCoulPatch::settings(int narg, char **arg)
{
  if (narg < 1)
    error->all(FLERR, "Pair coul/patch needs the ID of its fix tribo/patch: pair_style coul/patch FIXID ...");
  fixid = arg[0];
  coulomb = CoulombSettings();
  every = 1;
  mixed = false;
  list_wanted = LIST_AUTO;
  skin_wanted = -1.0;
  rmax_user = 0.0;
  int iarg = 1;
  while (iarg < narg) {
    std::string message;
    const int used = parse_coulomb_keyword(coulomb, narg, arg, iarg, message);
    if (used < 0) error->all(FLERR, "Pair coul/patch: {}", message);
    if (used > 0) {
      iarg += used;
    } else if (strcmp(arg[iarg], "every") == 0) {
      if (iarg + 1 >= narg) error->all(FLERR, "Pair coul/patch: every needs a step count");
      every = static_cast<int>(integer_arg(error, "Pair coul/patch", "every", arg[iarg + 1], 1, MAX_EVERY));
      iarg += 2;
    } else if (strcmp(arg[iarg], "precision") == 0) {
      const std::string value = iarg + 1 < narg ? arg[iarg + 1] : "nothing";
      if (value != "double" && value != "mixed")
        error->all(FLERR, "Pair coul/patch: precision must be double or mixed, got {}", value);
      mixed = value == "mixed";
      iarg += 2;
    } else if (strcmp(arg[iarg], "patchlist") == 0) {
      // (not `list`: hybrid/overlay would take that for pair style list)
      const std::string value = iarg + 1 < narg ? arg[iarg + 1] : "nothing";
      if (value != "yes" && value != "no")
        error->all(FLERR, "Pair coul/patch: patchlist must be yes or no, got {}", value);
      list_wanted = value == "yes" ? LIST_YES : LIST_NO;
      iarg += 2;
    } else if (strcmp(arg[iarg], "rmax") == 0) {
      rmax_user = number_arg(error, "Pair coul/patch", "rmax (distance units)", iarg + 1 < narg ? arg[iarg + 1] : nullptr,
                             0.0, 1e100, true);
      iarg += 2;
    } else if (strcmp(arg[iarg], "patchlist/skin") == 0) {
      skin_wanted = number_arg(error, "Pair coul/patch", "patchlist/skin (distance units)",
                               iarg + 1 < narg ? arg[iarg + 1] : nullptr, 0.0, 1e100);
      iarg += 2;
    } else {
      error->all(FLERR, "Pair coul/patch: unknown keyword {} (allowed: {}, every, precision, patchlist, patchlist/skin, rmax)",
                 arg[iarg], COULOMB_KEYWORDS);
    }
  }
  kernel.style = coulomb.law;
  kernel.lambda = coulomb.lambda;
  // held forces are not the forces of the current positions, so F dot r over them (this style's
  // or hybrid's) is no virial: with every K the style adds the held virial itself (hybrid reads
  // this flag from its sub-styles after their settings)
  no_virial_fdotr_compute = every > 1 ? 1 : 0;
}

// the fix tribo/patch this pair takes its charges from, for that fix's check of its companion
void *PairCoulPatch::extract(const char *name, int &dim)
{
  dim = 0;
  if (strcmp(name, "tribo_patch_fix") == 0) return const_cast<char *>(fixid.c_str());
  return nullptr;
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
  patches = dynamic_cast<PatchSource *>(modify->get_fix_by_id(fixid));
  if (!patches)
    error->all(FLERR, "Pair coul/patch: {} is not the ID of a fix tribo/patch (its companion fix)", fixid);
  // the multi-rate update keeps its held forces in an internal per-atom fix that migrates with
  // the atoms (created once, kept across runs: held forces are refreshed at every run start)
  if (every > 1 && !hold) {
    hold_id = std::string("COUL_PATCH_HOLD_") + fixid;
    hold = dynamic_cast<FixCoulPatchHold *>(modify->get_fix_by_id(hold_id));
    if (!hold) hold = dynamic_cast<FixCoulPatchHold *>(modify->add_fix(hold_id + " all COUL/PATCH/HOLD"));
  }
  // the widest vector code the CPU has (AVX-512, AVX2, else the generic code), at most the one
  // named by TRIBODEM_KERNEL (generic, avx2 or avx512; the tests compare them); laws without a
  // vector form have the generic code only. kernel_for() and the log line below read kernel_path.
  bool vector_law = false;
  with_law(coulomb.law, [&](auto law) { vector_law = LawOf<decltype(law)::value>::type::vector; });
  const KernelPath widest = choose_kernel_path(std::getenv("TRIBODEM_KERNEL"));
  if (std::getenv("TRIBODEM_GENERIC_KERNEL") && comm->me == 0)
    error->warning(FLERR, "Pair coul/patch: environment variable TRIBODEM_GENERIC_KERNEL is no longer read; "
                   "TRIBODEM_KERNEL=generic forces the generic kernel");
  kernel_path = vector_law ? widest : KernelPath::generic;
  // the mixed kernel is vector code (AVX-512 or AVX2) for the hard and shifted laws; elsewhere the
  // double kernel
  use_mixed = mixed && kernel_path != KernelPath::generic;
  if (mixed && !use_mixed && comm->me == 0)
    error->warning(FLERR, "Pair coul/patch: precision mixed needs AVX2 or AVX-512 and the hard or shifted "
                   "cut-off; using the double kernel");
  // the patch-pair list (docs/pair_coul_patch.md, "Patch-pair list") serves the double kernels, by
  // default only every step (with every K > 1 it would be rebuilt at nearly every refresh); its
  // skin is LAMMPS' neighbour skin unless patchlist/skin sets it
  use_list = !use_mixed && (list_wanted == LIST_YES || list_by_default());
  list_skin = skin_wanted >= 0.0 ? skin_wanted : neighbor->skin;
  // which code computes the patch forces, in the log once (and again if it changes); the list's
  // vector code is AVX2 (also on AVX-512 CPUs)
  const std::string code = use_mixed  ? std::string(kernel_name(kernel_path)) + " mixed-precision"
                           : use_list ? std::string(kernel_path == KernelPath::generic ? "generic" : "avx2") +
                                            " patch-pair list"
                                      : std::string(kernel_name(kernel_path));
  const std::string note = "Pair coul/patch: patch forces by the " + code + " kernel\n";
  if (comm->me == 0 && note != kernel_note) utils::logmesg(lmp, note);
  kernel_note = note;
  last_refresh = -1;    // a run starts with fresh patch forces
  hold_peratom_virial = every > 1 && peratom_virial_computed();
  list_built = {};    // and a new patch-pair list, of the charged patches
  list_all = false;
  charged_prev.clear();    // and no sign yet of charging
  changed_since_decision = charging = false;
  decision_step = -1;
  ncharging_steps = 0;
  nlist_builds = 0;
  nstale = 0;           // and new means of their change (pvector[1..])
  stale_last = 0.0;
  std::fill(stale_mean, stale_mean + NSTALE, 0.0);
  std::fill(pvector, pvector + nextra, 0.0);
  kernel.ke = force->qqrd2e;
  neighbor->add_request(this);

  // the neighbour cut-off is sized for the largest radius per type: the grains present, those
  // insertion fixes announce (as pair granular), at least rmax
  maxrad = largest_radii(lmp, rmax_user);
}

double PairCoulPatch::init_one(int i, int j)
{
  const double radsum = maxrad[i] + maxrad[j];
  const double cut = coulomb.cutoff(maxrad[i], maxrad[j]) + radsum;
  if (cut <= 0.0)
    error->all(FLERR, "Pair coul/patch: no grains of types {} and {} and no insertion fix: cannot "
               "derive the neighbour cut-off (use rcut or rmax)", i, j);
  return cut;
}

/* ----------------------------------------------------------------------
   terms of a grain pair: cut-off, softening, shifted-force constants
------------------------------------------------------------------------- */

// special_bonds coul, LAMMPS' factor for the Coulomb forces of bonded pairs (read at every compute:
// hybrid's pair_modify special sets it for its sub-style then): the patch forces of a bonded grain
// pair are whole (1) or off (0), so the kernels need no factor per pair
void PairCoulPatch::read_special_coul()
{
  for (int k = 1; k < 4; k++) {
    const double factor = force->special_coul[k];
    if (factor != 0.0 && factor != 1.0 && atom->molecular != Atom::ATOMIC)
      error->all(FLERR, "Pair coul/patch: special_bonds coul factors must be 0 or 1, got {:g} for 1-{} "
                 "neighbours (the patch forces of a bonded grain pair are either whole or off)", factor, k + 1);
    coul_off[k] = factor == 0.0;
  }
}

// a compute of per-atom stress (stress/atom, centroid/stress/atom) is defined: with every K each
// refresh then computes the per-atom virials for its held steps
bool PairCoulPatch::peratom_virial_computed() const
{
  for (const Compute *c : modify->get_compute_list())
    if (c->pressatomflag) return true;
  return false;
}

PairCoulPatch::PairTerms PairCoulPatch::pair_terms(double radi, double radj) const
{
  PairTerms t;
  t.rc = coulomb.cutoff(radi, radj);
  const double eps = coulomb.softening(radi, radj);
  t.eps2 = eps * eps;
  if (kernel.style == CUT_SHIFTED) t.shift = shift_terms(t.rc, t.eps2);
  return t;
}

/* ----------------------------------------------------------------------
   the charged patches of this step in blocks of LANES (tribo_patch_kernel.h)
------------------------------------------------------------------------- */

void PairCoulPatch::gather_blocks()
{
  const int nall = atom->nlocal + atom->nghost;
  const PatchPoints cp = patches->charged_patches();
  const int *start = cp.start;
  const double *px = cp.x, *py = cp.y, *pz = cp.z;
  const double *pq = cp.q;
  bstart.resize(nall + 1);
  int nb = 0;
  for (int i = 0; i < nall; i++) {
    bstart[i] = nb;
    nb += (start[i + 1] - start[i] + LANES - 1) / LANES;
  }
  bstart[nall] = nb;
  blocks.resize(nb);
  for (int i = 0; i < nall; i++) {
    for (int b = bstart[i]; b < bstart[i + 1]; b++) {
      PatchBlock &blk = blocks[b];
      const int m0 = start[i] + (b - bstart[i]) * LANES;
      const int n = std::min(LANES, start[i + 1] - m0);
      for (int l = 0; l < LANES; l++) {
        const bool used = l < n;
        blk.x[l] = used ? px[m0 + l] : FAR_LANE;
        blk.y[l] = used ? py[m0 + l] : FAR_LANE;
        blk.z[l] = used ? pz[m0 + l] : FAR_LANE;
        blk.q[l] = used ? pq[m0 + l] : 0.0;
      }
    }
  }
  if (use_mixed) gather_offsets();
}

// the mixed kernel's blocks: the same patches as float offsets from their grain's centre
void PairCoulPatch::gather_offsets()
{
  const int nall = atom->nlocal + atom->nghost;
  double **x = atom->x;
  blocks_f.resize(blocks.size());
  for (int i = 0; i < nall; i++)
    for (int b = bstart[i]; b < bstart[i + 1]; b++) {
      const PatchBlock &blk = blocks[b];
      PatchBlockF &bf = blocks_f[b];
      for (int l = 0; l < LANES; l++) {
        const bool used = blk.q[l] != 0.0;
        bf.x[l] = used ? static_cast<float>(blk.x[l] - x[i][0]) : FAR_LANE_F;
        bf.y[l] = used ? static_cast<float>(blk.y[l] - x[i][1]) : FAR_LANE_F;
        bf.z[l] = used ? static_cast<float>(blk.z[l] - x[i][2]) : FAR_LANE_F;
        bf.q[l] = static_cast<float>(blk.q[l]);
      }
    }
}

/* ----------------------------------------------------------------------
   neighbours of grain i within reach (r_cut + R_i + R_j) that carry charge,
   with their pair terms, into reach[] (branch-free: each neighbour is
   written, the count advances for those that qualify; the terms of equal
   radii shared in laws[]); returns their number
------------------------------------------------------------------------- */

int PairCoulPatch::reach_of(int i, const int *start, double extra)
{
  double **x = atom->x;
  const double *radius = atom->radius;
  const int *jlist = list->firstneigh[i];
  const int jnum = list->numneigh[i];
  if (static_cast<int>(reach.size()) < jnum + 1) {
    reach.resize(jnum + 1);
    laws.resize(jnum + 1);
    epair.resize(jnum + 1);
    jreach.resize(jnum + 1);
  }
  const double xi = x[i][0], yi = x[i][1], zi = x[i][2], radi = radius[i];
  const int *bs = start;
  int nreach = 0;
  // the terms depend only on the two radii: a new entry of laws only when the radius changes
  // (once per grain in a mono-disperse bed)
  double memo_radj = -1.0, span2 = 0.0;
  PairLaw *law = laws.data() - 1;
  for (int jj = 0; jj < jnum; jj++) {
    const int raw = jlist[jj], j = raw & NEIGHMASK;
    const double *xj = x[j];
    const double dx = xi - xj[0], dy = yi - xj[1], dz = zi - xj[2];
    const double radj = radius[j];
    if (radj != memo_radj) {
      const PairTerms p = pair_terms(radi, radj);
      *++law = PairLaw{(p.rc + radj) * (p.rc + radj), p.rc * p.rc, p.eps2, p.shift};
      span2 = (p.rc + radi + radj + extra) * (p.rc + radi + radj + extra);
      memo_radj = radj;
    }
    reach[nreach] = ReachTerms{bs[j], bs[j + 1], xj[0], xj[1], xj[2], law};
    jreach[nreach] = j;
    // (& not &&: no branch to mispredict)
    nreach += static_cast<int>(dx * dx + dy * dy + dz * dz <= span2) & static_cast<int>(bs[j + 1] > bs[j]) &
        static_cast<int>(!coul_off[sbmask(raw)]);
  }
  for (int r = 0; r < nreach; r++) epair[r] = 0.0;
  return nreach;
}

/* ----------------------------------------------------------------------
   energy of grain i's pairs (pairs with a ghost count half with newton off,
   as LAMMPS does)
------------------------------------------------------------------------- */

double PairCoulPatch::pair_energies(int i, int nreach, int newton_pair)
{
  double energy = 0.0;
  for (int r = 0; r < nreach; r++) energy += pair_energy(i, jreach[r], epair[r], newton_pair);
  return energy;
}

// one pair's share of this rank's energy, and its per-atom energies
double PairCoulPatch::pair_energy(int i, int j, double e, int newton_pair)
{
  const bool full = newton_pair || j < atom->nlocal;
  if (atom_energy) {
    atom_energy[i] += 0.5 * e;
    if (full) atom_energy[j] += 0.5 * e;
  }
  return full ? e : 0.5 * e;
}

const char *PairCoulPatch::kernel_name(KernelPath path)
{
  return path == KernelPath::avx512 ? "avx512" : path == KernelPath::avx2 ? "avx2" : "generic";
}

// the widest vector code this CPU runs, but no wider than widest_allowed (the environment
// variable TRIBODEM_KERNEL: generic, avx2 or avx512; null or empty: no limit)
PairCoulPatch::KernelPath PairCoulPatch::choose_kernel_path(const char *widest_allowed) const
{
  KernelPath widest = KernelPath::generic;
#if TRIBODEM_VECTOR_PATHS
  if (__builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma")) widest = KernelPath::avx2;
  if (__builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512vl") && __builtin_cpu_supports("avx512dq"))
    widest = KernelPath::avx512;
#endif
  if (!widest_allowed || !*widest_allowed) return widest;
  const std::string word(widest_allowed);
  KernelPath allowed;
  if (word == "generic")
    allowed = KernelPath::generic;
  else if (word == "avx2")
    allowed = KernelPath::avx2;
  else if (word == "avx512")
    allowed = KernelPath::avx512;
  else
    error->all(FLERR, "Pair coul/patch: environment variable TRIBODEM_KERNEL must be generic, avx2 or avx512, "
               "got '{}'", word);
  return std::min(allowed, widest);
}

/* ----------------------------------------------------------------------
   all grains of the neighbour list into the patch forces; returns the
   energy of this rank's pairs
------------------------------------------------------------------------- */

// the vectorised kernel of one grain: AVX-512 or AVX2 intrinsics where the CPU has them (laws
// with `vector`, tribo_coulomb.h), else the generic code (tribo_patch_kernel.h)
template <int STYLE, bool SOFT, bool EFLAG>
PairCoulPatch::GrainKernel PairCoulPatch::kernel_for() const
{
#if TRIBODEM_VECTOR_PATHS
  if constexpr (LawOf<STYLE>::type::vector) {
    if (kernel_path == KernelPath::avx512)
      return &avx512::grain_patch_forces_vec<VecDouble, STYLE, SOFT, EFLAG>;
    if (kernel_path == KernelPath::avx2) return &avx2::grain_patch_forces_vec<VecDouble4, STYLE, SOFT, EFLAG>;
  }
#endif
  return &grain_patch_forces<STYLE, SOFT, EFLAG>;
}

// grain_forces(i, nreach) for every charged grain i of the neighbour list with neighbours in
// reach (reach_of); returns the energy of this rank's pairs
template <class Fn>
double PairCoulPatch::for_grains_in_reach(int newton_pair, Fn &&grain_forces)
{
  const int inum = list->inum;
  const int *ilist = list->ilist;
  double energy = 0.0;
  for (int ii = 0; ii < inum; ii++) {
    const int i = ilist[ii];
    if (bstart[i] == bstart[i + 1]) continue;    // only charged grains cost work
    const int nreach = reach_of(i, bstart.data());
    if (nreach == 0) continue;
    grain_forces(i, nreach);
    if (eflag_either) energy += pair_energies(i, nreach, newton_pair);
  }
  return energy;
}

template <int STYLE, bool SOFT>
double PairCoulPatch::loop_grains(int newton_pair)
{
  const double ke = kernel.ke;
  const double lambinv = kernel.lambda > 0.0 ? 1.0 / kernel.lambda : 0.0;
  // chosen once per step: with or without the pair energies
  const GrainKernel grain_forces = eflag_either ? kernel_for<STYLE, SOFT, true>() : kernel_for<STYLE, SOFT, false>();
  return for_grains_in_reach(newton_pair, [&](int i, int nreach) {
    scratch.reserve(bstart[i + 1] - bstart[i], nreach);
    grain_forces(blocks.data(), fblocks.data(), bstart[i], bstart[i + 1], reach.data(), nreach, ke, lambinv,
                 epair.data(), scratch);
  });
}

// the mixed-precision kernel of one grain (tribo_patch_rows.h; hard and shifted only; null where
// there is none: use_mixed is then false)
template <int STYLE, bool SOFT, bool EFLAG>
PairCoulPatch::MixedKernel PairCoulPatch::mixed_kernel_for() const
{
#if TRIBODEM_VECTOR_PATHS
  if constexpr (LawOf<STYLE>::type::vector) {
    if (kernel_path == KernelPath::avx512) return &avx512::grain_patch_forces_mixed<VecFloat8, STYLE, SOFT, EFLAG>;
    if (kernel_path == KernelPath::avx2) return &avx2::grain_patch_forces_mixed<VecFloat8Avx2, STYLE, SOFT, EFLAG>;
  }
#endif
  return nullptr;
}

// the same with the mixed-precision kernel
template <int STYLE, bool SOFT>
double PairCoulPatch::loop_grains_mixed(int newton_pair)
{
  const MixedKernel grain_forces =
      eflag_either ? mixed_kernel_for<STYLE, SOFT, true>() : mixed_kernel_for<STYLE, SOFT, false>();
  if (!grain_forces) return 0.0;
  double **x = atom->x;
  return for_grains_in_reach(newton_pair, [&](int i, int nreach) {
    grain_forces(blocks_f.data(), fblocks.data(), bstart[i], bstart[i + 1], x[i], reach.data(), nreach, kernel.ke,
                 epair.data());
  });
}

// calls fn(style, soft) with compile-time constants for the deck's kernel (the laws of
// TRIBODEM_COULOMB_LAWS, tribo_coulomb.h)
template <class Fn>
void PairCoulPatch::with_kernel(Fn &&fn) const
{
  const bool soft = coulomb.softened();
  with_law(kernel.style, [&](auto law) { soft ? fn(law, std::true_type()) : fn(law, std::false_type()); });
}

// patch forces of this step (slots with the list, else fblocks); returns the energy
double PairCoulPatch::patch_forces(int newton_pair)
{
  // (list_serves_step is collective with patchlist not given and every 1: asked on every rank)
  const bool list_step_ok = !list_by_default() || list_serves_step();
  listing = use_list && list_step_ok;
  if (listing)
    gather_slots();
  else {
    gather_blocks();
    fblocks.assign(blocks.size(), ForceBlock{});
  }
  double energy = 0.0;
  with_kernel([&](auto style, auto soft) {
    constexpr int STYLE = decltype(style)::value;
    constexpr bool SOFT = decltype(soft)::value;
    energy = use_mixed  ? loop_grains_mixed<STYLE, SOFT>(newton_pair)
             : listing  ? listed_forces<STYLE, SOFT>(newton_pair)
                        : loop_grains<STYLE, SOFT>(newton_pair);
  });
  return energy;
}

/* ----------------------------------------------------------------------
   the patch-pair list (tribo_patch_list.h, docs/pair_coul_patch.md,
   "Patch-pair list"): rebuilt on this rank when LAMMPS has rebuilt its
   neighbour list (the ghosts and the atoms' order may have changed), when
   a grain's count of the patches it names changed (the patches' numbering:
   the charged ones, or all) or a radius (the pair laws), or when the
   patches of two grains may together have moved more than the skin since
   the build (the two largest displacements)
------------------------------------------------------------------------- */

// this step's patches the list names (list_points) as slots (position, charge, force 0), and the
// idle patch after them
void PairCoulPatch::gather_slots()
{
  const int nall = atom->nlocal + atom->nghost;
  const PatchPoints cp = list_points();
  const int n = cp.start[nall];
  slot_start.assign(cp.start, cp.start + nall + 1);
  slots.resize(n + 1);
  for (int m = 0; m < n; m++) slots[m] = PatchSlot{{cp.x[m], cp.y[m], cp.z[m], cp.q[m]}, {}};
  slots[n] = PatchSlot{{FAR_LANE, FAR_LANE, FAR_LANE, 0.0}, {}};
}

// With the list allowed, whether it computes this step's forces (docs/pair_coul_patch.md,
// "Patch-pair list"), with patchlist not given: the list unless the grains are charging; while they
// charge, the list only if at least half of all patches are charged (it is then made to name all:
// the kernel skips uncharged rows, so its cost follows the charged share, plus the builds), else
// the direct kernels, whose cost follows the charged share alone. Decided by all ranks together
// at each of LAMMPS' neighbour builds (themselves collective), for the steps until the next: the
// grains are charging if the charged patches changed on some rank since the previous build
// (compared step by step in between). One reduction per build, none on the other steps.
bool PairCoulPatch::list_serves_step()
{
  if (list_all) return true;    // (set on all ranks at once)
  const bool changed = charges_changed_here();    // (also recounts owned_patches after a build)
  changed_since_decision = changed_since_decision || changed;
  const bigint step = update->ntimestep;
  if (decision_step < 0 || (neighbor->ago == 0 && decision_step != step)) {
    double local[3] = {changed_since_decision ? 1.0 : 0.0,
                       static_cast<double>(patches->charged_patches().start[atom->nlocal]),
                       static_cast<double>(owned_patches)},
           global[3];
    MPI_Allreduce(local, global, 3, MPI_DOUBLE, MPI_SUM, world);
    charging = global[0] > 0.0;
    list_all = charging && 2.0 * global[1] >= global[2];
    changed_since_decision = false;
    decision_step = step;
  }
  if (list_all || !charging) return true;
  ncharging_steps++;
  pvector[2 + NSTALE] = static_cast<double>(ncharging_steps) / comm->nprocs;
  return false;
}

// whether this rank's charged patches changed since the previous force step (compared when LAMMPS
// has not rebuilt its neighbour list in between: the atoms kept their order; else the owned
// grains' patches are counted again, owned_patches)
bool PairCoulPatch::charges_changed_here()
{
  const int nall = atom->nlocal + atom->nghost;
  const PatchPoints cp = patches->charged_patches();
  const bool comparable = static_cast<int>(charged_prev.size()) == nall + 1 && !rebuilt_since(charged_seen);
  if (!comparable) {
    owned_patches = 0;
    for (int i = 0; i < atom->nlocal; i++) owned_patches += patches->grain_patches(i).n;
  }
  const bool changed = comparable && !std::equal(charged_prev.begin(), charged_prev.end(), cp.start);
  charged_prev.assign(cp.start, cp.start + nall + 1);
  charged_seen = neighbour_stamp();
  return changed;
}

// the patches the list names: the charged ones until the grains charge (list_serves_step, or with
// patchlist yes a change of the charged patches between LAMMPS' neighbour builds), then all,
// charged or not, so that charging does not rebuild it
PatchPoints PairCoulPatch::list_points() const
{
  return list_all ? patches->all_patches() : patches->charged_patches();
}

// LAMMPS' neighbour list as this style sees it now
PairCoulPatch::NeighbourStamp PairCoulPatch::neighbour_stamp() const
{
  return {neighbor->ncalls, neighbor->lastcall, update->ntimestep};
}

// LAMMPS built its neighbour list since `seen` (a run's setup resets ncalls to 0 after its build,
// so its timestep too; and a build this step, e.g. rerun's frames, if `seen` is older)
bool PairCoulPatch::rebuilt_since(const NeighbourStamp &seen) const
{
  return seen.ncalls != neighbor->ncalls || seen.lastcall != neighbor->lastcall ||
         (neighbor->ago == 0 && seen.step != update->ntimestep);
}

// patchlist not given and every 1: the list by default, its use decided step by step by the
// charging test (list_serves_step, collective)
bool PairCoulPatch::list_by_default() const
{
  return list_wanted == LIST_AUTO && every == 1;
}

bool PairCoulPatch::patch_list_stale() const
{
  if (rebuilt_since(list_built) || slot_start != list_start) return true;
  // the pair laws follow the radii (fix adapt may change them)
  const double *radius = atom->radius;
  const int nall = static_cast<int>(slot_start.size()) - 1;
  for (int i = 0; i < nall; i++)
    if (radius[i] != list_radius[i]) return true;
  return largest_shift_pair(slots.data(), list_x.data(), list_y.data(), list_z.data(), slot_start.data(), nall) >
         list_skin;
}

// the index of a pair law in list_laws (added if new; a mono-disperse bed has one)
int PairCoulPatch::law_index(const PairLaw &law)
{
  for (size_t k = 0; k < list_laws.size(); k++) {
    const PairLaw &o = list_laws[k];
    if (o.reach2 == law.reach2 && o.rc2 == law.rc2 && o.eps2 == law.eps2 && o.shift.rc == law.shift.rc &&
        o.shift.uc == law.shift.uc && o.shift.fc == law.shift.fc)
      return static_cast<int>(k);
  }
  list_laws.push_back(law);
  const double cut = std::sqrt(law.rc2) + list_skin, reach = std::sqrt(law.reach2) + list_skin;
  list_reach.push_back({cut * cut, reach * reach});
  return static_cast<int>(list_laws.size()) - 1;
}

// grain i's neighbours within reach + skin (reach_of), with their law indices, ordered by law (a
// row per law; a mono-disperse bed: already in order); returns their number
int PairCoulPatch::list_neighbours_of(int i)
{
  const int nreach = reach_of(i, slot_start.data(), list_skin);
  list_nbr.resize(nreach);
  const PairLaw *memo = nullptr;
  int law = -1;
  for (int r = 0; r < nreach; r++) {
    const ReachTerms &t = reach[r];
    if (t.law != memo) law = law_index(*t.law), memo = t.law;
    list_nbr[r] = ListNeighbour{t.b0, t.b1, t.cx, t.cy, t.cz, law};
  }
  order_by_law(list_nbr.data(), nreach);
  return nreach;
}

void PairCoulPatch::build_patch_list()
{
  plist.clear();
  list_laws.clear();
  list_reach.clear();
  const int nall = atom->nlocal + atom->nghost;
  const int npatch = slot_start[nall];
  // the positions of the build (the staleness test's reference), with 3 far entries for the
  // builder's vector loads
  const PatchPoints cp = list_points();
  list_x.assign(cp.x, cp.x + npatch);
  list_y.assign(cp.y, cp.y + npatch);
  list_z.assign(cp.z, cp.z + npatch);
  for (int k = 0; k < 3; k++) list_x.push_back(FAR_LANE), list_y.push_back(FAR_LANE), list_z.push_back(FAR_LANE);
  const int inum = list->inum;
  const int *ilist = list->ilist;
  for (int ii = 0; ii < inum; ii++) {
    const int i = ilist[ii];
    if (slot_start[i] == slot_start[i + 1]) continue;
    const int n = list_neighbours_of(i);
#if TRIBODEM_VECTOR_PATHS
    if (kernel_path != KernelPath::generic) {
      list_patch_rows_avx2(list_x.data(), list_y.data(), list_z.data(), slot_start[i], slot_start[i + 1],
                           list_nbr.data(), n, list_reach.data(), npatch, plist);
      continue;
    }
#endif
    list_patch_rows(list_x.data(), list_y.data(), list_z.data(), slot_start[i], slot_start[i + 1], list_nbr.data(), n,
                    list_reach.data(), npatch, plist);
  }
  list_start = slot_start;
  list_radius.assign(atom->radius, atom->radius + nall);
  list_built = neighbour_stamp();
  nlist_builds++;
  // (compute pair sums pvector over the ranks: each adds its share of the mean)
  pvector[1 + NSTALE] = static_cast<double>(nlist_builds) / comm->nprocs;
}

template <int STYLE, bool SOFT>
double PairCoulPatch::listed_forces(int newton_pair)
{
  if (patch_list_stale()) {
    // patchlist yes: the charged patches changed with no neighbour build: from now on the list
    // names all patches
    if (list_wanted == LIST_YES && !list_all && !rebuilt_since(list_built) && slot_start != list_start) {
      list_all = true;
      gather_slots();
    }
    build_patch_list();
  }
  const int n = static_cast<int>(plist.chunks.size()), nrows = static_cast<int>(plist.rows.size());
  const PatchRow *rows = plist.rows.data();
  const PatchChunk *chunks = plist.chunks.data();
  if (eflag_either) elane.resize(static_cast<size_t>(n) * CHUNK);
  const double lambinv = kernel.lambda > 0.0 ? 1.0 / kernel.lambda : 0.0;
  auto run = [&](auto eflag) {
    constexpr bool EFLAG = decltype(eflag)::value;
#if TRIBODEM_VECTOR_PATHS
    if constexpr (LawOf<STYLE>::type::vector) {
      if (kernel_path != KernelPath::generic)
        return listed_patch_forces_avx2<STYLE, SOFT, EFLAG>(slots.data(), rows, nrows, chunks, list_laws.data(),
                                                            kernel.ke, elane.data());
    }
#endif
    listed_patch_forces<STYLE, SOFT, EFLAG>(slots.data(), rows, nrows, chunks, list_laws.data(), kernel.ke, lambinv,
                                            elane.data());
  };
  if (eflag_either)
    run(std::true_type());
  else
    run(std::false_type());
  return eflag_either ? listed_energy(newton_pair) : 0.0;
}

// the energy of the listed pairs (elane), pair by pair to their grains
double PairCoulPatch::listed_energy(int newton_pair)
{
  const int nall = static_cast<int>(slot_start.size()) - 1, idle = slot_start.back();
  patch_grain.resize(idle);
  for (int i = 0; i < nall; i++)
    for (int m = slot_start[i]; m < slot_start[i + 1]; m++) patch_grain[m] = i;
  double energy = 0.0;
  for (const PatchRow &row : plist.rows) {
    if (slots[row.a].p.q == 0.0) continue;    // (the kernel skips the row: no energies)
    for (int c = row.c0; c < row.c1; c++)
      for (int l = 0; l < CHUNK; l++) {
        const int b = plist.chunks[c].b[l];
        if (b != idle) energy += pair_energy(patch_grain[row.a], patch_grain[b], elane[CHUNK * c + l], newton_pair);
      }
  }
  return energy;
}

/* ----------------------------------------------------------------------
   add each of the first ngrains grains' patch forces to its force f[i][0..2]
   and torque t[i][toff..toff+2] = sum over its patches of (r_a - r_i) x F_a;
   with virial, also x_i (x) F_i to it: over the owned grains and the ghosts
   with newton on, that is the virial of this rank's pairs (LAMMPS' F dot r)
------------------------------------------------------------------------- */

void PairCoulPatch::patch_forces_to_grains(int ngrains, double **f, double **t, int toff, double *virial_of) const
{
  double **x = atom->x;
  for (int i = 0; i < ngrains; i++) {
    double fti[6] = {0.0, 0.0, 0.0, 0.0, 0.0, 0.0};
    if (listing)
      add_slots_to_grain(slots.data(), slot_start[i], slot_start[i + 1], x[i], fti);
    else
      for (int b = bstart[i]; b < bstart[i + 1]; b++) add_block_to_grain(blocks[b], fblocks[b], x[i], fti);
    for (int k = 0; k < 3; k++) {
      f[i][k] += fti[k];
      t[i][toff + k] += fti[3 + k];
    }
    if (virial_of) {
      double v[6];
      virial_term(x[i], fti, v);
      for (int k = 0; k < 6; k++) virial_of[k] += v[k];
    }
  }
}

/* ---------------------------------------------------------------------- */

void PairCoulPatch::compute(int eflag, int vflag)
{
  ev_init(eflag, vflag);
  // a grain grown past the radius the neighbour cut-off was sized for would lose patch pairs
  check_radii(lmp, "Pair coul/patch", maxrad);
  read_special_coul();
  // a minimizer's line search moves the grains between calls and needs the forces of each of its
  // points (held forces would stop it at once): minimize computes fresh forces whatever every is
  if (every == 1 || update->whichflag == 2) {
    const int newton_pair = force->newton_pair;
    atom_energy = eflag_atom ? eatom : nullptr;
    const double e = patch_forces(newton_pair);
    // newton on: ghosts' shares go home with the reverse communication of f and torque;
    // off: the owner of every ghost computes the same pairs itself
    patch_forces_to_grains(newton_pair ? atom->nlocal + atom->nghost : atom->nlocal, atom->f,
                           atom->torque, 0, vflag_global && newton_pair ? virial : nullptr);
    if (eflag_global) eng_coul += e;
    if (vflag_fdotr) virial_fdotr_compute();
    // (vflag_global is unset where F dot r gives the virial)
    if (vflag_atom || (vflag_global && !newton_pair))
      tally_pair_virials(newton_pair, newton_pair ? nullptr : virial, vflag_atom ? vatom : nullptr);
    return;
  }
  multirate_compute();
}

/* ----------------------------------------------------------------------
   multi-rate update (keyword every K): patch forces and torques are
   recomputed every K steps and held constant in between. The owners' totals
   (own reverse comm) are kept in a per-atom array of the fix, which migrates
   with the atoms, and added to owned grains only. At each refresh the change
   since the previous one is measured (measure_staleness): pvector[0] =
   |F_new - F_held| / |F_new| (RMS over grains), pvector[1] its running mean
   over the run, pvector[2..4] the means of the torque's and of the largest
   grain's changes.
------------------------------------------------------------------------- */

void PairCoulPatch::multirate_compute()
{
  const int nlocal = atom->nlocal;
  const bigint step = update->ntimestep;
  double **held = hold->values();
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
    held_energy = energy_of_held_forces(newton_pair);
    held_virials(newton_pair);
    if (newton_pair) comm->reverse_comm(this);
    if (last_refresh >= 0) measure_staleness(nlocal, held);
    for (int i = 0; i < nlocal; i++) {
      for (int k = 0; k < 6; k++) held[i][k] = fnew[i][k];
      held[i][HOLD_ENERGY] = enew[i];
      for (int k = 0; k < 6; k++) held[i][HOLD_VIRIAL + k] = hold_peratom_virial ? vnew[6 * i + k] : 0.0;
    }
    last_refresh = step;
  }
  double **f = atom->f;
  double **torque = atom->torque;
  for (int i = 0; i < nlocal; i++)
    for (int k = 0; k < 3; k++) {
      f[i][k] += held[i][k];
      torque[i][k] += held[i][3 + k];
    }
  if (eflag_global) eng_coul += held_energy;
  if (vflag_global)
    for (int k = 0; k < 6; k++) virial[k] += held_virial[k];
  // the owners' per-atom energies and virials of the held forces (the ghosts' shares were summed
  // home at the refresh, so the ghosts get none here)
  if (eflag_atom)
    for (int i = 0; i < nlocal; i++) eatom[i] += held[i][HOLD_ENERGY];
  if (vflag_atom) {
    if (!hold_peratom_virial)
      error->all(FLERR, "Pair coul/patch: a per-atom virial (compute stress/atom) with every {} needs the "
                 "compute defined before the run, so that each refresh computes it for the held steps", every);
    for (int i = 0; i < nlocal; i++)
      for (int k = 0; k < 6; k++) vatom[i][k] += held[i][HOLD_VIRIAL + k];
  }
}

// the held forces' virial (global, this rank's part) and, when a per-atom virial is wanted
// (hold_peratom_virial), the per-atom virials in vnew; also adds the refresh's grain sums to fnew
void PairCoulPatch::held_virials(int newton_pair)
{
  const int nall = atom->nlocal + atom->nghost;
  std::fill(held_virial, held_virial + 6, 0.0);
  patch_forces_to_grains(newton_pair ? nall : atom->nlocal, fnew, fnew, 3, newton_pair ? held_virial : nullptr);
  if (!hold_peratom_virial) {
    if (!newton_pair) tally_pair_virials(newton_pair, held_virial, nullptr);
    return;
  }
  vnew.assign(6 * static_cast<size_t>(nall), 0.0);
  std::vector<double *> rows(nall);
  for (int i = 0; i < nall; i++) rows[i] = &vnew[6 * static_cast<size_t>(i)];
  tally_pair_virials(newton_pair, newton_pair ? nullptr : held_virial, rows.data());
}

// the patch forces of a refresh and their energy, the per-atom energies in enew, computed whether
// or not this step asked for them: the held steps until the next refresh report them (an output
// step need not be a refresh step)
double PairCoulPatch::energy_of_held_forces(int newton_pair)
{
  const int asked = eflag_either;
  eflag_either = 1;
  enew.assign(atom->nlocal + atom->nghost, 0.0);
  atom_energy = enew.data();
  const double energy = patch_forces(newton_pair);
  atom_energy = nullptr;
  eflag_either = asked;
  return energy;
}

void PairCoulPatch::measure_staleness(int nlocal, double **held)
{
  // sums of |change|^2 and |new|^2 of force and torque; largest |change|^2 of force and torque
  double sums[4] = {0.0, 0.0, 0.0, 0.0}, largest[2] = {0.0, 0.0};
  for (int i = 0; i < nlocal; i++)
    for (int part = 0; part < 2; part++) {
      double d2 = 0.0, n2 = 0.0;
      for (int k = 3 * part; k < 3 * part + 3; k++) {
        const double d = fnew[i][k] - held[i][k];
        d2 += d * d;
        n2 += fnew[i][k] * fnew[i][k];
      }
      sums[2 * part] += d2;
      sums[2 * part + 1] += n2;
      largest[part] = std::max(largest[part], d2);
    }
  double gsums[4], glargest[2];
  MPI_Allreduce(sums, gsums, 4, MPI_DOUBLE, MPI_SUM, world);
  MPI_Allreduce(largest, glargest, 2, MPI_DOUBLE, MPI_MAX, world);
  if (gsums[1] <= 0.0) return;
  const double ngrains = static_cast<double>(atom->natoms);
  // relative to the RMS force (torque) over the grains, as the mixed kernel's error (docs)
  const double rms_force = std::sqrt(gsums[1] / ngrains), rms_torque = std::sqrt(gsums[3] / ngrains);
  const double now[NSTALE] = {std::sqrt(gsums[0] / gsums[1]), gsums[3] > 0.0 ? std::sqrt(gsums[2] / gsums[3]) : 0.0,
                              std::sqrt(glargest[0]) / rms_force,
                              rms_torque > 0.0 ? std::sqrt(glargest[1]) / rms_torque : 0.0};
  stale_last = now[STALE_FORCE];
  nstale++;
  for (int m = 0; m < NSTALE; m++) stale_mean[m] += (now[m] - stale_mean[m]) / nstale;
  // compute pair sums pvector over the ranks (it expects per-rank parts): rank 0 holds the values
  pvector[0] = comm->me == 0 ? stale_last : 0.0;
  for (int m = 0; m < NSTALE; m++) pvector[1 + m] = comm->me == 0 ? stale_mean[m] : 0.0;
}

int PairCoulPatch::pack_reverse_comm(int n, int first, double *buf)
{
  int m = 0;
  for (int i = first; i < first + n; i++) {
    for (int k = 0; k < 6; k++) buf[m++] = fnew[i][k];
    buf[m++] = enew[i];
    if (hold_peratom_virial)
      for (int k = 0; k < 6; k++) buf[m++] = vnew[6 * static_cast<size_t>(i) + k];
  }
  return m;
}

void PairCoulPatch::unpack_reverse_comm(int n, int *list_recv, double *buf)
{
  int m = 0;
  for (int ii = 0; ii < n; ii++) {
    const int i = list_recv[ii];
    for (int k = 0; k < 6; k++) fnew[i][k] += buf[m++];
    enew[i] += buf[m++];
    if (hold_peratom_virial)
      for (int k = 0; k < 6; k++) vnew[6 * static_cast<size_t>(i) + k] += buf[m++];
  }
}

/* ----------------------------------------------------------------------
   the patch forces of grains i and j on each other, pair by pair in double
   (the reference the kernels are tested against): adds the force on i to
   fi, the torques on i and j to ti and tj; returns the pair's energy
------------------------------------------------------------------------- */

double PairCoulPatch::grain_pair_forces(int i, int j, double *fi, double *ti, double *tj) const
{
  const PatchPoints cp = patches->charged_patches();
  const int *start = cp.start;
  const double *px = cp.x, *py = cp.y, *pz = cp.z;
  const double *pq = cp.q;
  double **x = atom->x;
  const PairTerms t = pair_terms(atom->radius[i], atom->radius[j]);
  const double rc2 = t.rc * t.rc;
  double e = 0.0;
  with_kernel([&](auto style, auto soft) {
    constexpr int STYLE = decltype(style)::value;
    const double lambinv = kernel.lambda > 0.0 ? 1.0 / kernel.lambda : 0.0;
    for (int a = start[i]; a < start[i + 1]; a++)
      for (int b = start[j]; b < start[j + 1]; b++) {
        const double d[3] = {px[a] - px[b], py[a] - py[b], pz[a] - pz[b]};
        const double r2 = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
        if (r2 >= rc2) continue;
        double eab;
        const double f = patch_kernel<STYLE, decltype(soft)::value>(r2, t.eps2, kernel.ke * pq[a] * pq[b],
                                                                    t.shift, lambinv, eab);
        const double g[3] = {f * d[0], f * d[1], f * d[2]};
        const double la[3] = {px[a] - x[i][0], py[a] - x[i][1], pz[a] - x[i][2]};
        const double lb[3] = {px[b] - x[j][0], py[b] - x[j][1], pz[b] - x[j][2]};
        for (int c = 0; c < 3; c++) fi[c] += g[c];
        ti[0] += la[1] * g[2] - la[2] * g[1];
        ti[1] += la[2] * g[0] - la[0] * g[2];
        ti[2] += la[0] * g[1] - la[1] * g[0];
        tj[0] -= lb[1] * g[2] - lb[2] * g[1];
        tj[1] -= lb[2] * g[0] - lb[0] * g[2];
        tj[2] -= lb[0] * g[1] - lb[1] * g[0];
        e += eab;
      }
  });
  return e;
}

/* ----------------------------------------------------------------------
   the virial of the patch forces pair by pair (docs/pair_coul_patch.md,
   "Output info"): each grain pair of the half neighbour list within reach
   adds del (x) F_ij, del = x_i - x_j, as LAMMPS' ev_tally does: to global
   (whole with newton on or an owned j, else half) and half to each grain's
   peratom entry (j's with newton on or an owned j). Scalar; used where the
   forces' grain sums cannot give it (newton off, per-atom virial)
------------------------------------------------------------------------- */

void PairCoulPatch::tally_pair_virials(int newton_pair, double *global, double **peratom) const
{
  double **x = atom->x;
  const double *radius = atom->radius;
  const int nlocal = atom->nlocal;
  const int *start = patches->charged_patches().start;
  for (int ii = 0; ii < list->inum; ii++) {
    const int i = list->ilist[ii];
    if (start[i] == start[i + 1]) continue;
    const int *jlist = list->firstneigh[i];
    for (int jj = 0; jj < list->numneigh[i]; jj++) {
      const int j = jlist[jj] & NEIGHMASK;
      if (start[j] == start[j + 1] || coul_off[sbmask(jlist[jj])]) continue;
      const double del[3] = {x[i][0] - x[j][0], x[i][1] - x[j][1], x[i][2] - x[j][2]};
      const double span = pair_terms(radius[i], radius[j]).rc + radius[i] + radius[j];
      if (del[0] * del[0] + del[1] * del[1] + del[2] * del[2] > span * span) continue;
      double fij[3] = {0.0, 0.0, 0.0}, ti[3] = {0.0, 0.0, 0.0}, tj[3] = {0.0, 0.0, 0.0};
      grain_pair_forces(i, j, fij, ti, tj);
      double v[6];
      virial_term(del, fij, v);
      const bool j_counts = newton_pair || j < nlocal;
      const double share = j_counts ? 1.0 : 0.5;
      for (int k = 0; k < 6; k++) {
        if (global) global[k] += share * v[k];
        if (peratom) {
          peratom[i][k] += 0.5 * v[k];
          if (j_counts) peratom[j][k] += 0.5 * v[k];
        }
      }
    }
  }
}

/* ----------------------------------------------------------------------
   single(): energy of grains i and j; fforce is the central part of the
   force on i (F_i . del / r^2, del = x_i - x_j); svector holds the full
   force on i and the torques on i and j. Pair by pair with the kernel of
   compute() (patch_kernel).
------------------------------------------------------------------------- */

double PairCoulPatch::single(int i, int j, int, int, double rsq, double factor_coul, double, double &fforce)
{
  std::fill(svector, svector + single_extra, 0.0);
  fforce = 0.0;
  if (factor_coul == 0.0) return 0.0;    // a bonded pair whose Coulomb forces are off (special_bonds)
  // the patch forces depend on where grains i and j are and how they are turned, not on r alone:
  // only a call for the actual pair (compute pair/local) has a meaning; pair_write asks for
  // distances the pair does not have (docs/pair_coul_patch.md, "Restrictions")
  double **xa = atom->x;
  const double dx = xa[i][0] - xa[j][0], dy = xa[i][1] - xa[j][1], dz = xa[i][2] - xa[j][2];
  const double actual = dx * dx + dy * dy + dz * dz;
  if (std::fabs(actual - rsq) > 1.0e-8 * std::max(actual, rsq))
    error->one(FLERR, "Pair coul/patch: single() was asked for a distance grains {} and {} do not have "
               "(pair_write is not supported: the patch forces depend on the grains' orientations, not on r)",
               atom->tag[i], atom->tag[j]);
  double fi[3] = {0.0, 0.0, 0.0}, ti[3] = {0.0, 0.0, 0.0}, tj[3] = {0.0, 0.0, 0.0};
  const double e = grain_pair_forces(i, j, fi, ti, tj);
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

double PairCoulPatch::memory_usage()
{
  double bytes = Pair::memory_usage();
  bytes += static_cast<double>(blocks.capacity()) * sizeof(PatchBlock);
  bytes += static_cast<double>(fblocks.capacity()) * sizeof(ForceBlock);
  bytes += static_cast<double>(blocks_f.capacity()) * sizeof(PatchBlockF);
  bytes += static_cast<double>(maxheld) * 6 * sizeof(double);
  // the patch-pair list and the slots it works on
  bytes += static_cast<double>(plist.rows.capacity()) * sizeof(PatchRow);
  bytes += static_cast<double>(plist.chunks.capacity()) * sizeof(PatchChunk);
  bytes += static_cast<double>(plist.partners.capacity() + plist.counts.capacity()) * sizeof(int);
  bytes += static_cast<double>(slots.capacity()) * sizeof(PatchSlot);
  bytes += static_cast<double>(list_x.capacity() + list_y.capacity() + list_z.capacity() + elane.capacity()) *
      sizeof(double);
  bytes += static_cast<double>(slot_start.capacity() + list_start.capacity() + patch_grain.capacity() +
                               charged_prev.capacity()) * sizeof(int);
  bytes += static_cast<double>(list_radius.capacity() + enew.capacity() + vnew.capacity()) * sizeof(double);
  return bytes;
}
