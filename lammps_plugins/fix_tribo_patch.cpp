/* ----------------------------------------------------------------------
   fix tribo/patch: patch-model triboelectric charging (docs/model.md, "Patch model")

   Every grain carries n Voronoi surface patches (generators regenerated on
   demand from seed, patch key and n: tribo_patch_geometry.h) and a unit
   quaternion integrated from its angular velocity. Contacts come from the
   fix's own candidate list, rebuilt whenever LAMMPS reneighbours (cells of
   the contact reach, tribo_contact_list.h; like a half list with newton off,
   every owned-ghost pair is listed on both ranks). Per step (post_force):
     1. the owner of the LOWER-KEY grain of each contact (patch keys,
        tribo_grain_keys.h: unchanged by ID renumbering) finds the touching
        patch on each side (nearest generator to the line of centres, in body
        frames), consults its memory of the contact and the transfer rule
        (tribo_transfer.h) and, if a feasible transfer is due, proposes it
        (contacts of two grains that can no longer transfer to each other,
        open_sides(), are only counted: counts move only towards the cap);
     2. conflicts: a patch takes part in at most one transfer per step. Every
        proposal carries a key (lower key, higher key) ordered lexicographically;
        each patch keeps its smallest key (reverse comm with min, then forward
        comm to ghosts) and a proposal wins when it is the smallest on both of
        its patches. Losers keep their memory and retry the next step. The
        smallest proposal always wins, so progress is guaranteed, and the
        outcome does not depend on the domain decomposition;
     3. every rank applies the winning transfers to the patches of the grains
        it owns (a contact won when both grains carry its key), so both sides
        change together and charge is conserved exactly, with no reverse comm
        of increments.
   Patch state is a signed transfer count (charge = count * dq).
------------------------------------------------------------------------- */

#include "fix_tribo_patch.h"

#include "tribo_clump_ids.h"
#include "tribo_neighbour_exclusions.h"
#include "tribo_contact_list.h"
#include "tribo_contact_model.h"
#include "tribo_outputs.h"
#include "tribo_patch_geometry.h"
#include "tribo_transfer.h"

#include "atom.h"
#include "comm.h"
#include "domain.h"
#include "error.h"
#include "force.h"
#include "memory.h"
#include "modify.h"
#include "neighbor.h"
#include "pair.h"
#include "update.h"


#include <cmath>
#include <cstring>
#include <algorithm>
#include <limits>

using namespace LAMMPS_NS;
using namespace FixConst;
using namespace TriboDEM;

namespace {
constexpr int MAX_TRIES = 1000;      // candidates per generator before d_0 is declared infeasible
constexpr int MAXCONTACT_STACK = 64;
constexpr double ELEMENTARY_CHARGE_SI = 1.602176634e-19;
constexpr double DEFAULT_DQ_COULOMB = 4.0e-11;    // docs/fix_tribo_patch.md, "Default"
constexpr double RESTART_FORMAT = -4.0;           // global restart entry 0 (see write_restart)
constexpr double RESTART_FORMAT_V3 = -3.0;        // before grain-wall transfers were counted here
constexpr int RESTART_GLOBAL = 8;
enum { COMM_STATE, COMM_BEST };

// hint that data needed a few iterations ahead will be read (no effect on results)
inline void prefetch(const void *p)
{
#if defined(__GNUC__)
  __builtin_prefetch(p);
#else
  (void) p;
#endif
}
constexpr int PREFETCH_AHEAD = 8;    // contacts ahead (touching patches)
constexpr int MEMORY_AHEAD = 4;      // grains ahead (contact memory rows)

}    // namespace

/* ---------------------------------------------------------------------- */

FixTriboPatch::FixTriboPatch(LAMMPS *lmp, int narg, char **arg) :
    Fix(lmp, narg, arg), logfp(nullptr), quat(nullptr), count(nullptr), contact_memory(0),
    npat(nullptr), genkey(nullptr), gen(nullptr), donor(nullptr), out(nullptr),
    counts_stale(1), comm_counts(1), candidates_built(-1), candidates_every_grain(0), round(1),
    comm_mode(COMM_STATE), ncontact_last(0), vector_step(-1),
    charge_at_creation(0.0)
{
  if (!atom->radius_flag || !atom->omega_flag || !atom->torque_flag)
    error->all(FLERR, "Fix tribo/patch requires atom style sphere (or a hybrid with sphere): "
               "grains need radius, omega and torque");

  parse_args(narg, arg);
  check_feasible();
  contact_memory = ContactMemory(settings.maxcontact);
  round = TransferRound(maxpatch);

  ncol = OUT_PATCH0 + maxpatch;
  restart_global = 1;
  restart_peratom = 1;
  create_attribute = 1;
  peratom_flag = 1;
  size_peratom_cols = ncol;
  peratom_freq = 1;
  vector_flag = 1;
  size_vector = ChargeTotals::size(atom->ntypes);
  global_freq = 1;
  extvector = 0;
  comm_forward = 4 + maxpatch;
  comm_reverse = maxpatch;
  comm_border = 2 + 4 * maxpatch;
  maxexchange = 6 + maxpatch + 2 * settings.maxcontact;

  grow_arrays(atom->nmax);
  atom->add_callback(Atom::GROW);
  atom->add_callback(Atom::RESTART);
  atom->add_callback(Atom::BORDER);

  // grains present now get their state, their grain key is their ID (unique now, and kept
  // through any later renumbering); Modify then overwrites all of it from a restart file
  const int nlocal = atom->nlocal;
  for (int i = 0; i < nlocal; i++) init_atom_state(i);
  keys.adopt_ids(world, nlocal, atom->tag);
  if (settings.presaturate)
    for (int i = 0; i < nlocal; i++)
      if (atom->mask[i] & groupbit) presaturate_atom(i);
  warn_if_redefined();
  charge_at_creation = group_abs_charge();
  update_outputs();
}

/* ---------------------------------------------------------------------- */

FixTriboPatch::~FixTriboPatch()
{
  if (copymode) return;
  atom->delete_callback(id, Atom::GROW);
  atom->delete_callback(id, Atom::RESTART);
  atom->delete_callback(id, Atom::BORDER);
  memory->destroy(quat);
  memory->destroy(count);
  memory->destroy(npat);
  memory->destroy(genkey);
  memory->destroy(gen);
  memory->destroy(donor);
  memory->destroy(out);
  if (logfp) fclose(logfp);
}

/* ----------------------------------------------------------------------
   fix ID group tribo/patch keyword value ...   (docs/fix_tribo_patch.md)
------------------------------------------------------------------------- */

void FixTriboPatch::parse_args(int narg, char **arg)
{
  const std::string message = parse_patch_settings(settings, narg - 3, arg + 3, atom->ntypes);
  if (!message.empty()) error->all(FLERR, "Fix tribo/patch: {}", message);
  if (settings.dq == 0.0) {
    // default quantum 4e-11 C in the deck's charge unit (force->qelectron = e in that unit);
    // reduced units have no charge unit tied to the coulomb, so there it must be given
    if (utils::strmatch(update->unit_style, "^lj$"))
      error->all(FLERR, "Fix tribo/patch: units lj have no charge unit tied to the coulomb: give the "
                 "charge quantum with keyword dq (> 0, in reduced charge units)");
    settings.dq = DEFAULT_DQ_COULOMB / ELEMENTARY_CHARGE_SI * force->qelectron;
  }
  std::string warning;
  const std::string cap_error = resolve_cap(settings, warning);
  if (!cap_error.empty()) error->all(FLERR, "Fix tribo/patch: {}", cap_error);
  if (!warning.empty() && comm->me == 0) error->warning(FLERR, "Fix tribo/patch: {}", warning);
  maxpatch = settings.max_patches();
  if (!settings.logfile.empty()) {
    std::string logfile = settings.logfile;
    if (comm->nprocs > 1) logfile += fmt::format(".{}", comm->me);
    logfp = fopen(logfile.c_str(), "w");
    if (!logfp) error->one(FLERR, "Fix tribo/patch: cannot open log file {}", logfile);
    fprintf(logfp, "# fix tribo/patch log: T step ID_lo ID_hi patch_lo patch_hi q_lo q_hi "
                   "(transfer, charges after); C step ID_lo ID_hi patch_lo patch_hi (contact)\n");
  }
}

/* ----------------------------------------------------------------------
   d_0 feasibility: try the placement for every patch count in use
------------------------------------------------------------------------- */

void FixTriboPatch::check_feasible()
{
  const std::vector<int> counts = settings.counts_in_use();
  const int dim = domain->dimension;
  std::vector<double> g(3 * maxpatch);
  std::vector<int> d(maxpatch);
  for (int n : counts) {
    const double angle = settings.d0 * ideal_angular_spacing(n, dim);
    for (int tag = 1; tag <= 4; tag++)
      if (generate_patches(settings.seed, tag, n, dim, angle, settings.p, MAX_TRIES, PatchSet{g.data(), d.data()}) !=
          GENERATE_OK)
        error->all(FLERR, "Fix tribo/patch: d0 factor {} is infeasible for {} patches per grain "
                   "(no placement after {} restarts of {} tries per generator); use a smaller d0", settings.d0, n,
                   GENERATE_RESTARTS, MAX_TRIES);
  }
}

/* ---------------------------------------------------------------------- */

int FixTriboPatch::setmask()
{
  // MIN_PRE_FORCE: under minimize LAMMPS calls setup_pre_force and min_pre_force only of fixes that
  // ask for it; without them the ghosts' orientations and counts and the patch positions of a line
  // search's points would be stale (minimize moves no orientation and charges nothing)
  return POST_INTEGRATE | PRE_FORCE | MIN_PRE_FORCE | POST_FORCE;
}

/* ---------------------------------------------------------------------- */

void FixTriboPatch::init()
{
  if (!force->pair)
    error->all(FLERR, "Fix tribo/patch requires a pair style (pair_style hybrid/overlay granular "
               "... coul/patch {})", id);
  const int naming = companion_pairs();
  const bool companion = naming > 0;
  if (naming > 1)
    error->all(FLERR, "Fix tribo/patch {}: {} pair coul/patch sub-styles name it, which would count its "
               "Coulomb forces {} times; keep one", id, naming, naming);
  if (settings.electrostatics && !companion)
    error->all(FLERR, "Fix tribo/patch {} needs its companion pair style: pair_style "
               "hybrid/overlay granular ... coul/patch {} (or electrostatics no)", id, id);
  if (!settings.electrostatics && companion)
    error->all(FLERR, "Fix tribo/patch {} has electrostatics no, but pair coul/patch names it: "
               "remove electrostatics no, or drop coul/patch from the pair style", id);
  if (comm->style == Comm::TILED && force->newton_pair && !modify->get_fix_by_style("^NEIGH_HISTORY").empty())
    error->all(FLERR, "Fix tribo/patch with comm_style tiled: LAMMPS' pair granular keeps its contact "
               "history only with newton off under comm_style tiled; add: newton off");
  TriboDEM::check_bonded_grains_supported(lmp, "tribo/patch");
  candidates_built = -1;    // the contact candidates are rebuilt at the next step
  keys.assign(world, atom->nlocal, atom->tag);    // grains created since (tribo_grain_keys.h)
  warn_if_charges_replaced();
}

// how many pair coul/patch styles name this fix: each names its fix through extract() (no style
// includes another's header); under hybrid/overlay there may be several, one per fix
int FixTriboPatch::companion_pairs() const
{
  // pair_match's nsub-th instance; with a single instance it returns that one for any nsub (and a
  // plain pair style for any word matching it), so the walk stops at a repeat
  int naming = 0;
  Pair *previous = nullptr;
  for (int nsub = 1;; nsub++) {
    Pair *coul = force->pair_match("coul/patch", 1, nsub);
    if (!coul || coul == previous) break;
    previous = coul;
    int dim = 0;
    const auto *named = static_cast<const char *>(coul->extract("tribo_patch_fix", dim));
    if (named && strcmp(named, id) == 0) naming++;
  }
  return naming;
}

// sum of |q| over the grains of the group (0 without atom->q)
double FixTriboPatch::group_abs_charge() const
{
  double local = 0.0, global = 0.0;
  if (atom->q_flag)
    for (int i = 0; i < atom->nlocal; i++)
      if (atom->mask[i] & groupbit) local += std::fabs(atom->q[i]);
  MPI_Allreduce(&local, &global, 1, MPI_DOUBLE, MPI_SUM, world);
  return global;
}

// grains that carried charges q when the fix was defined (read_data of a write_data file)
// but whose patch state did not come from a restart: their charges are gone, say so once
void FixTriboPatch::warn_if_charges_replaced()
{
  if (charge_at_creation <= 0.0) return;
  const double now = group_abs_charge();
  if (now < 0.5 * charge_at_creation && comm->me == 0)
    error->warning(FLERR, "Fix tribo/patch {}: the grains carried charges (sum |q| = {:.6g}) when the fix "
                   "was defined, but no patch state: the fix starts from uncharged patches and sets q "
                   "to their charge (write_data keeps no patch charges; use write_restart)", id,
                   charge_at_creation);
  charge_at_creation = 0.0;
}

// a fix defined again with the same ID starts from uncharged patches: say so (LAMMPS deletes
// the old instance, and its per-atom state, before it creates this one)
void FixTriboPatch::warn_if_redefined()
{
  bool replacing = false;
  for (int k = 0; k < modify->nfix; k++) replacing = replacing || modify->fix[k] == nullptr;
  if (replacing && comm->me == 0)
    error->warning(FLERR, "Fix tribo/patch {}: a fix with this ID was replaced: every grain's "
                   "orientation and patch charges start again from zero (define it once, or use "
                   "write_restart/read_restart to keep them)", id);
}

// the contact candidates of the current neighbour lists (rebuilt when LAMMPS reneighboured:
// atom indices and ghosts change only then), for every grain (counting contacts, the contact
// log) or only between grains with open sides (transfers: open sides only close between
// reneighbourings, see update_open_sides, so that list stays a superset of what can transfer)
void FixTriboPatch::ensure_candidates(bool every_grain)
{
  if (candidates_built == neighbor->ncalls && (candidates_every_grain || !every_grain)) return;
  candidates.build(atom->x[0], atom->radius, atom->nlocal, atom->nlocal + atom->nghost, neighbor->skin,
                   every_grain ? nullptr : open.data(), TriboDEM::clump_ids(atom, clump));
  TriboDEM::drop_excluded_pairs(lmp, candidates);
  candidates_built = neighbor->ncalls;
  candidates_every_grain = every_grain;
}

/* ---------------------------------------------------------------------- */

void FixTriboPatch::setup_pre_force(int vflag)
{
  counts_stale = 1;    // new ghosts, or counts read from a restart or changed between runs
  pre_force(vflag);
}

void FixTriboPatch::setup(int)
{
  update_outputs();
}

/* ----------------------------------------------------------------------
   orientation: exact rotation by the half-step angular velocity; the
   orientation columns of the per-atom output follow at once (the other
   columns change only with the counts, see post_force)
------------------------------------------------------------------------- */

void FixTriboPatch::post_integrate()
{
  const double dt = update->dt;
  double **omega = atom->omega;
  const int *mask = atom->mask;
  const int nlocal = atom->nlocal;
  const bool two_d = domain->dimension == 2;
  for (int i = 0; i < nlocal; i++) {
    if (!(mask[i] & groupbit)) continue;
    const double w[3] = {two_d ? 0.0 : omega[i][0], two_d ? 0.0 : omega[i][1], omega[i][2]};
    quat_integrate(quat[i], w, dt);
    for (int k = 0; k < 4; k++) out[i][OUT_QUAT + k] = quat[i][k];
  }
}

/* ----------------------------------------------------------------------
   before forces: ghosts get orientations (every step) and counts (when some
   count changed or the ghosts were rebuilt); charged patch positions
------------------------------------------------------------------------- */

void FixTriboPatch::pre_force(int)
{
  // derived caches go stale only for grains that arrived or were created
  const int nlocal = atom->nlocal;
  for (int i = 0; i < nlocal; i++)
    if (genkey[i] != keys[i] || keys[i] <= 0) ensure_patches(i);
  // reneighbouring is decided collectively, so every rank takes the same branch
  if (neighbor->ago == 0) counts_stale = 1;
  forward_state(counts_stale);
  if (counts_stale) update_open_sides();
  counts_stale = 0;
  // the pair's patch positions of this step are built on demand (patch_points): with a
  // multi-rate pair (every K) only on the steps it computes forces
  charged_cache.step = all_cache.step = -1;
}

// minimize: every force evaluation of the line search (the same step, other positions) gets the
// patch positions of its configuration
void FixTriboPatch::min_pre_force(int vflag)
{
  pre_force(vflag);
}

PatchPoints FixTriboPatch::charged_patches()
{
  return patch_points(charged_cache, true);
}

PatchPoints FixTriboPatch::all_patches()
{
  return patch_points(all_cache, false);
}

PatchPoints FixTriboPatch::patch_points(PatchCache &cache, bool charged_only)
{
  if (cache.step != update->ntimestep) {
    build_patch_cache(cache, charged_only);
    cache.step = update->ntimestep;
  }
  return {cache.start.data(), cache.x.data(), cache.y.data(), cache.z.data(), cache.q.data()};
}

void FixTriboPatch::update_open_sides()
{
  const int nall = atom->nlocal + atom->nghost;
  // transfers only close sides; a side that opened (counts set from outside) makes the
  // open-grain contact candidates stale (after reneighbouring they are rebuilt anyway)
  const int nkept = std::min(nall, static_cast<int>(open.size()));
  int opened = nall > nkept;
  open.resize(nall);
  for (int i = 0; i < nall; i++) {
    const int sides = open_sides(donor[i], count[i], npat[i], settings.cap);
    if (i < nkept) opened |= (sides & ~open[i]) != 0;
    open[i] = sides;
  }
  if (opened) candidates_built = -1;
}

void FixTriboPatch::forward_state(int with_counts)
{
  comm_mode = COMM_STATE;
  comm_counts = with_counts;
  comm->forward_comm(this, 4 + (with_counts ? maxpatch : 0));
}

/* ---------------------------------------------------------------------- */

void FixTriboPatch::build_patch_cache(PatchCache &cache, bool charged_only)
{
  const int nall = atom->nlocal + atom->nghost;
  double **x = atom->x;
  const double *radius = atom->radius;
  cache.start.resize(nall + 1);
  cache.x.resize(static_cast<size_t>(nall) * maxpatch);
  cache.y.resize(cache.x.size());
  cache.z.resize(cache.x.size());
  cache.q.resize(cache.x.size());
  int m = 0;
  for (int i = 0; i < nall; i++) {
    cache.start[i] = m;
    const int n = npat[i];
    const int *ci = count[i];
    for (int k = 0; k < n; k++) {
      if (charged_only && ci[k] == 0) continue;
      double v[3];
      quat_rotate(quat[i], &gen[i][3 * k], v);
      cache.x[m] = x[i][0] + radius[i] * v[0];
      cache.y[m] = x[i][1] + radius[i] * v[1];
      cache.z[m] = x[i][2] + radius[i] * v[2];
      cache.q[m] = ci[k] * settings.dq;
      m++;
    }
  }
  cache.start[nall] = m;
}

/* ----------------------------------------------------------------------
   transfers (see the file header for the parallel algorithm)
------------------------------------------------------------------------- */

void FixTriboPatch::post_force(int)
{
  detect_contacts();

  // one reduction per step: are there proposals anywhere, and the largest ID (key base);
  // the contact count is reduced only when output asks for it (compute_vector)
  std::string id_error;
  const double keybase = round.key_base(world, atom->nlocal, keys.data(), id_error);
  if (!id_error.empty()) error->all(FLERR, "Fix tribo/patch {}", id_error);
  changed.clear();
  const bigint nwon_all = keybase > 0.0 ? resolve_and_apply(keybase) : 0;
  if (nwon_all > 0) counts_stale = 1;    // global count: every rank agrees

  // outputs: all rows after reneighbouring (grains that arrived carry no output row),
  // else only the rows whose counts changed (orientations: post_integrate)
  if (neighbor->ago == 0) update_outputs();
  else {
    double *q = atom->q_flag ? atom->q : nullptr;
    for (int i : changed) update_output_row(i, q);
    vector_step = -1;
  }
}

// the grains as the contact scan sees them (tribo_contact_set.h)
ContactGrains<GrainKey> FixTriboPatch::contact_grains() const
{
  return {atom->x[0], atom->radius, keys.data(), atom->mask, groupbit, npat, atom->nlocal};
}

/* ----------------------------------------------------------------------
   phase 1: contacts, decided by the owner of the lower-key grain.
   The candidates hold every owned-owned pair once and every owned-ghost pair
   on both ranks, so the owner of the lower key always sees the contact; a
   contact whose lower-key grain is a ghost here is only recorded (its side is
   updated in phase 3).
------------------------------------------------------------------------- */

void FixTriboPatch::detect_contacts()
{
  const int nlocal = atom->nlocal;
  round.attempts.clear();
  ensure_candidates(settings.log_contacts);
  if (contacts.detect(candidates, contact_grains(), open_or_all()) == 0) {
    // e.g. a saturated bed: no contact memory left anywhere
    for (int i = 0; i < nlocal; i++) contact_memory.forget(i);
    return;
  }
  contacts.group(nlocal);
  find_touching_patches();
  for (int i = 0; i < nlocal; i++) {
    // the memory rows are read in grain order but are too large for the caches
    if (i + MEMORY_AHEAD < nlocal) {
      prefetch(contact_memory.row(i + MEMORY_AHEAD));
      prefetch(contact_memory.row(i + MEMORY_AHEAD) + 8);
    }
    if (contacts.end(i) > contacts.begin(i)) settle_grain_contacts(i, contacts.begin(i), contacts.end(i));
    else contact_memory.forget(i);    // all its contacts ended
  }
}
/* ----------------------------------------------------------------------
   touching patch pair of every decided contact: the generator nearest to the
   line of centres on each side, in body frames. One flat loop over all
   contacts, apart from the memory logic, so that consecutive contacts overlap
   in the processor and the partner's data can be requested ahead of use.
------------------------------------------------------------------------- */

void FixTriboPatch::find_touching_patches()
{
  const int ntotal = contacts.ngrouped();
  touching.resize(ntotal);
  if (ntotal == 0) return;
  // per-atom rows are contiguous blocks: index them directly (partners are scattered
  // in memory, and direct indexing needs no row-pointer load before the prefetch)
  const double *x = atom->x[0];
  const double *q0 = quat[0];
  const double *g0 = gen[0];
  const size_t gstride = 3 * maxpatch;
  for (int c = 0; c < ntotal; c++) {
    if (c + PREFETCH_AHEAD < ntotal) {
      const int jn = contacts.grouped(c + PREFETCH_AHEAD).hi;
      const double *gn = &g0[gstride * jn];
      prefetch(gn);
      prefetch(gn + 8);
      prefetch(gn + 16);
      prefetch(&q0[4 * jn]);
      prefetch(&x[3 * jn]);
    }
    const int i = contacts.grouped(c).lo, j = contacts.grouped(c).hi;
    // contact point on the line of centres: direction n from i, -n from j
    const double *xi = &x[3 * i], *xj = &x[3 * j];
    const double d[3] = {xj[0] - xi[0], xj[1] - xi[1], xj[2] - xi[2]};
    const double rinv = 1.0 / std::sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
    const double n[3] = {d[0] * rinv, d[1] * rinv, d[2] * rinv};
    const double nj[3] = {-n[0], -n[1], -n[2]};
    double bi[3], bj[3];
    quat_rotate_inverse(&q0[4 * i], n, bi);
    quat_rotate_inverse(&q0[4 * j], nj, bj);
    const int a = nearest_patch(&g0[gstride * i], npat[i], bi);
    const int b = nearest_patch(&g0[gstride * j], npat[j], bj);
    touching[c] = patch_pair_code(a, b, maxpatch);
  }
}

/* ----------------------------------------------------------------------
   contacts grouped[c0..c1) of owned grain i (the lower key): rule, proposals,
   and the new contact memory of i
------------------------------------------------------------------------- */

void FixTriboPatch::settle_grain_contacts(int i, int c0, int c1)
{
  const tagint *tag = atom->tag;
  const int nnew = c1 - c0;
  if (nnew > settings.maxcontact)
    error->one(FLERR, "Fix tribo/patch: grain {} has {} contacts, more than maxcontact = {}; "
               "increase maxcontact", tag[i], nnew, settings.maxcontact);
  double newkey[MAXCONTACT_STACK], newcode[MAXCONTACT_STACK];
  std::vector<double> heap;
  if (nnew > MAXCONTACT_STACK) heap.resize(2 * nnew);
  double *nkey = nnew <= MAXCONTACT_STACK ? newkey : heap.data();
  double *ncode = nnew <= MAXCONTACT_STACK ? newcode : heap.data() + nnew;

  for (int c = c0; c < c1; c++) {
    const int j = contacts.grouped(c).hi;
    const int slot = c - c0;
    const int code = touching[c];
    const double tj = static_cast<double>(keys[j]);    // memory by grain key: unchanged by ID renumbering
    const int remembered = static_cast<int>(contact_memory.recall(i, tj, NO_PAIR));
    nkey[slot] = tj;
    ncode[slot] = remembered;
    if (logfp && settings.log_contacts)
      fprintf(logfp, "C " BIGINT_FORMAT " " TAGINT_FORMAT " " TAGINT_FORMAT " %d %d\n",
              update->ntimestep, tag[i], tag[j], code / maxpatch, code % maxpatch);
    const int a = code / maxpatch, b = code % maxpatch;
    int dir;
    if (contact_attempt(settings.rule, remembered != NO_PAIR, remembered, code, {donor[i][a], count[i][a]},
                        {donor[j][b], count[j][b]}, settings.cap, dir)) {
      if (dir != 0) round.attempts.push_back({i, a, j, b, slot, 0.0, dir});
      else ncode[slot] = code;    // settled without transfer
    }
  }
  contact_memory.store(i, nnew, nkey, ncode);
}
/* ----------------------------------------------------------------------
   phases 2 and 3: at most one transfer per patch and step, smallest key wins;
   returns the number of transfers (global)
------------------------------------------------------------------------- */

bigint FixTriboPatch::resolve_and_apply(double keybase)
{
  const int nlocal = atom->nlocal;
  const tagint *tag = atom->tag;
  const double dq = settings.dq;
  round.post_keys(keys.data(), keybase, *this);

  // the deciding rank settles the memory and logs its winning proposals
  bigint nwon = 0;
  for (const auto &t : round.attempts) {
    if (!round.won(t)) continue;    // retry next step
    contact_memory.set_value(t.i, t.slot, patch_pair_code(t.a, t.b, maxpatch));
    nwon++;
    if (logfp)
      fprintf(logfp, "T " BIGINT_FORMAT " " TAGINT_FORMAT " " TAGINT_FORMAT " %d %d %.17g %.17g\n",
              update->ntimestep, tag[t.i], tag[t.j], t.a, t.b, (count[t.i][t.a] + t.dir) * dq,
              (count[t.j][t.b] - t.dir) * dq);
  }
  bigint nwon_all = 0;
  MPI_Allreduce(&nwon, &nwon_all, 1, MPI_LMP_BIGINT, MPI_SUM, world);
  transfers.grain_grain += nwon_all;

  // every rank applies the winning transfers to the patches of its own grains
  if (nwon_all > 0) {
    round.set_slots(npat);
    round.for_each_won(contacts, nlocal + atom->nghost, keys.data(), keybase, [&](const Contact &ct, int a, int b) {
      if (ct.lo < nlocal) {
        count[ct.lo][a] += donor[ct.lo][a] ? 1 : -1;
        changed.push_back(ct.lo);
      }
      if (ct.hi < nlocal) {
        count[ct.hi][b] += donor[ct.hi][b] ? 1 : -1;
        changed.push_back(ct.hi);
      }
    });
  }
  if (logfp) fflush(logfp);
  round.clear_keys();
  return nwon_all;
}

// the round's ghost exchange (tribo_transfer_round.h): comm_reverse = maxpatch
// (CommTiled takes no variable size)
void FixTriboPatch::reverse_min_keys()
{
  comm_mode = COMM_BEST;
  comm->reverse_comm(this);
}

void FixTriboPatch::forward_keys()
{
  comm_mode = COMM_BEST;
  comm->forward_comm(this, maxpatch);
}
/* ----------------------------------------------------------------------
   patch count of grain i: per type, or from its area (npatch/area)
------------------------------------------------------------------------- */

int FixTriboPatch::patches_for(int i) const
{
  if (!(atom->mask[i] & groupbit)) return 0;
  if (settings.patch_area > 0.0) {
    const double r = atom->radius[i];
    const double area = (domain->dimension == 2) ? 2.0 * M_PI * r : 4.0 * M_PI * r * r;
    const double ratio = area / settings.patch_area;    // compared as a double: an int would wrap
    if (!(ratio < maxpatch + 0.5))
      error->one(FLERR, "Fix tribo/patch: grain {} of radius {} needs {:.6g} patches, more than the "
                 "npatch/area nmax {}", atom->tag[i], r, ratio, maxpatch);
    return std::max(1, static_cast<int>(std::lround(ratio)));
  }
  const int t = atom->type[i];
  return settings.patches_of_type(t);
}

/* ----------------------------------------------------------------------
   (re)generate the derived patch cache of atom i if it is missing or stale
------------------------------------------------------------------------- */

void FixTriboPatch::ensure_patches(int i)
{
  const GrainKey key = keys.key_of(i, atom->tag);
  if (genkey[i] == key) return;
  const int n = patches_for(i);
  npat[i] = n;
  genkey[i] = key;
  if (n == 0) return;
  const double angle = settings.d0 * ideal_angular_spacing(n, domain->dimension);
  if (generate_patches(settings.seed, key, n, domain->dimension, angle, settings.p, MAX_TRIES,
                       PatchSet{gen[i], donor[i]}) != GENERATE_OK)
    error->one(FLERR, "Fix tribo/patch: d0 factor {} is infeasible for {} patches (grain {})",
               settings.d0, n, atom->tag[i]);
}

void FixTriboPatch::init_atom_state(int i)
{
  quat[i][0] = 1.0;
  quat[i][1] = quat[i][2] = quat[i][3] = 0.0;
  for (int k = 0; k < maxpatch; k++) count[i][k] = 0;
  contact_memory.forget(i);
  keys.forget(i);
  genkey[i] = 0;
  npat[i] = 0;
}

void FixTriboPatch::presaturate_atom(int i)
{
  ensure_patches(i);
  for (int k = 0; k < npat[i]; k++) count[i][k] = donor[i][k] ? settings.cap : -settings.cap;
}

/* ----------------------------------------------------------------------
   per-atom output array and atom->q mirror
------------------------------------------------------------------------- */

void FixTriboPatch::update_outputs()
{
  const int nlocal = atom->nlocal;
  double *q = atom->q_flag ? atom->q : nullptr;
  for (int i = 0; i < nlocal; i++) update_full_row(i, q);
  vector_step = -1;
}

// every output column of owned grain i (its state is complete: arrival, creation, restart)
void FixTriboPatch::update_full_row(int i, double *q)
{
  if (genkey[i] != keys[i] || keys[i] <= 0) ensure_patches(i);
  for (int k = 0; k < 4; k++) out[i][OUT_QUAT + k] = quat[i][k];
  out[i][OUT_NPATCH] = npat[i];
  out[i][OUT_PATCH_KEY] = static_cast<double>(keys[i]);
  update_output_row(i, q);
}

// the columns of owned grain i that follow its counts: net charge, patch charges, atom->q
void FixTriboPatch::update_output_row(int i, double *q)
{
  const double dq = settings.dq;
  long long sum = 0;
  for (int k = 0; k < maxpatch; k++) {
    sum += count[i][k];
    out[i][OUT_PATCH0 + k] = count[i][k] * dq;
  }
  out[i][OUT_NET_CHARGE] = sum * dq;
  if (q && (atom->mask[i] & groupbit)) q[i] = sum * dq;
}

/* ----------------------------------------------------------------------
   global vector (tribo_charge_totals.h): 1 |Q|, 2 net Q, 3 transfers, 4 contacts,
   5..4+ntypes net Q per type, 5+ntypes..4+2 ntypes |Q| per type, then grain-grain
   and grain-wall transfers and the charge the walls took
------------------------------------------------------------------------- */

// the global vector of the run's last step, while the contact candidates are still current
// (a no-op when output already asked for it at that step); it keeps the contact count
void FixTriboPatch::post_run()
{
  compute_vector(0);
}

double FixTriboPatch::compute_vector(int n)
{
  if (vector_step != update->ntimestep) {
    // contacts at the current positions (those of the last transfer step), counted only when
    // asked for (the transfer step skips the contacts of closed grains); between runs the
    // list may be stale: the count taken at the end of the run (post_run) stands
    const bool in_run = update->whichflag != 0;
    totals.begin(atom->ntypes);
    if (in_run) {
      ensure_candidates(true);
      totals.set_contacts(static_cast<double>(scan_touching<false>(candidates, contact_grains(), nullptr, nullptr)));
    }
    const int *type = atom->type;
    for (int i = 0; i < atom->nlocal; i++) {
      if (!(atom->mask[i] & groupbit)) continue;
      // sums of integer counts are exact in doubles (< 2^53): the net charge of a
      // conserving run is exactly 0, not just to round-off
      double net = 0.0, mag = 0.0;
      for (int k = 0; k < maxpatch; k++) {
        net += count[i][k];
        mag += std::abs(count[i][k]);
      }
      totals.add(type[i], net, mag);
    }
    totals.reduce(world, settings.dq, transfers, in_run, ncontact_last);
    vector_step = update->ntimestep;
  }
  return totals[n];
}
// collective, after a wall's transfers (fix tribo/wall): the global counts, then outputs and q;
// ghosts get the new counts at the next pre_force
void FixTriboPatch::wall_transfers_done()
{
  double global[2];
  MPI_Allreduce(wall_step, global, 2, MPI_DOUBLE, MPI_SUM, world);
  transfers.grain_wall += static_cast<bigint>(global[0]);
  transfers.wall_charge -= global[1];    // the wall took what the grains gave
  wall_step[0] = wall_step[1] = 0.0;
  update_outputs();
  counts_stale = 1;
}

/* ----------------------------------------------------------------------
   per-atom arrays
------------------------------------------------------------------------- */

void FixTriboPatch::grow_arrays(int nmax)
{
  memory->grow(quat, nmax, 4, "tribo/patch:quat");
  memory->grow(count, nmax, maxpatch, "tribo/patch:count");
  contact_memory.grow(nmax);
  memory->grow(npat, nmax, "tribo/patch:npat");
  keys.grow(nmax);
  memory->grow(genkey, nmax, "tribo/patch:genkey");
  memory->grow(gen, nmax, 3 * maxpatch, "tribo/patch:gen");
  memory->grow(donor, nmax, maxpatch, "tribo/patch:donor");
  round.grow(nmax);
  memory->grow(out, nmax, ncol, "tribo/patch:out");
  array_atom = out;
}

void FixTriboPatch::copy_arrays(int i, int j, int)
{
  for (int k = 0; k < 4; k++) quat[j][k] = quat[i][k];
  for (int k = 0; k < maxpatch; k++) {
    count[j][k] = count[i][k];
    donor[j][k] = donor[i][k];
  }
  contact_memory.copy(i, j);
  npat[j] = npat[i];
  keys.copy(i, j);
  genkey[j] = genkey[i];
  for (int k = 0; k < 3 * maxpatch; k++) gen[j][k] = gen[i][k];
  for (int k = 0; k < ncol; k++) out[j][k] = out[i][k];
}

// a grain created during the run (fix pour, create_atoms): identity orientation, no charge;
// its patches are generated once its ID is known
void FixTriboPatch::set_arrays(int i)
{
  init_atom_state(i);
  for (int k = 0; k < ncol; k++) out[i][k] = 0.0;
}

/* ---------------------------------------------------------------------- */

// the state that cannot be derived: orientation, counts, contact memory
int FixTriboPatch::pack_state(int i, double *buf) const
{
  int m = 0;
  for (int k = 0; k < 4; k++) buf[m++] = quat[i][k];
  buf[m++] = keys.pack(i);
  for (int k = 0; k < maxpatch; k++) buf[m++] = ubuf(count[i][k]).d;
  m += contact_memory.pack(i, &buf[m]);
  return m;
}

int FixTriboPatch::unpack_state(int i, const double *buf)
{
  int m = 0;
  for (int k = 0; k < 4; k++) quat[i][k] = buf[m++];
  keys.unpack(i, buf[m++]);
  for (int k = 0; k < maxpatch; k++) count[i][k] = (int) ubuf(buf[m++]).i;
  m += contact_memory.unpack(i, &buf[m]);
  genkey[i] = 0;    // regenerate the derived cache where the atom lands
  return m;
}

int FixTriboPatch::pack_exchange(int i, double *buf)
{
  return pack_state(i, buf);
}

int FixTriboPatch::unpack_exchange(int i, double *buf)
{
  const int m = unpack_state(i, buf);
  // the output row travels as state: rebuilt here, so per-atom output read between runs
  // (write_dump after balance) is right for grains that moved
  update_full_row(i, atom->q_flag ? atom->q : nullptr);
  return m;
}

/* ----------------------------------------------------------------------
   restart: same values as exchange, size first so other fixes can skip them
------------------------------------------------------------------------- */

int FixTriboPatch::pack_restart(int i, double *buf)
{
  const int m = pack_state(i, &buf[1]);
  buf[0] = m + 1;
  return m + 1;
}

void FixTriboPatch::unpack_restart(int nlocal, int nth)
{
  double **extra = atom->extra;
  int m = 0;
  for (int k = 0; k < nth; k++) m += static_cast<int>(extra[nlocal][m]);
  m++;
  unpack_state(nlocal, &extra[nlocal][m]);
  update_full_row(nlocal, atom->q_flag ? atom->q : nullptr);
}

int FixTriboPatch::size_restart(int i)
{
  return 6 + maxpatch + 1 + 2 * contact_memory.size(i);
}

int FixTriboPatch::maxsize_restart()
{
  return 6 + maxpatch + contact_memory.packed_max();
}

/* ----------------------------------------------------------------------
   borders: ghosts receive the derived patch cache once per reneighbouring
------------------------------------------------------------------------- */

int FixTriboPatch::pack_border(int n, int *list_send, double *buf)
{
  int m = 0;
  for (int ii = 0; ii < n; ii++) {
    const int i = list_send[ii];
    if (i < atom->nlocal) ensure_patches(i);
    buf[m++] = keys.pack(i);
    buf[m++] = ubuf(npat[i]).d;
    for (int k = 0; k < npat[i]; k++) {
      buf[m++] = gen[i][3 * k];
      buf[m++] = gen[i][3 * k + 1];
      buf[m++] = gen[i][3 * k + 2];
      buf[m++] = ubuf(donor[i][k]).d;
    }
  }
  return m;
}

int FixTriboPatch::unpack_border(int n, int first, double *buf)
{
  int m = 0;
  for (int i = first; i < first + n; i++) {
    keys.unpack(i, buf[m++]);
    npat[i] = (int) ubuf(buf[m++]).i;
    for (int k = 0; k < npat[i]; k++) {
      gen[i][3 * k] = buf[m++];
      gen[i][3 * k + 1] = buf[m++];
      gen[i][3 * k + 2] = buf[m++];
      donor[i][k] = (int) ubuf(buf[m++]).i;
    }
    genkey[i] = keys[i];
    contact_memory.forget(i);
  }
  return m;
}

/* ----------------------------------------------------------------------
   forward comm: orientation + counts (COMM_STATE) or resolved keys (COMM_BEST)
------------------------------------------------------------------------- */

int FixTriboPatch::pack_forward_comm(int n, int *list_send, double *buf, int, int *)
{
  int m = 0;
  for (int ii = 0; ii < n; ii++) {
    const int i = list_send[ii];
    if (comm_mode == COMM_STATE) {
      for (int k = 0; k < 4; k++) buf[m++] = quat[i][k];
      if (comm_counts)
        for (int k = 0; k < maxpatch; k++) buf[m++] = count[i][k];
    } else {
      m += round.pack_keys(i, &buf[m]);
    }
  }
  return m;
}

void FixTriboPatch::unpack_forward_comm(int n, int first, double *buf)
{
  int m = 0;
  for (int i = first; i < first + n; i++) {
    if (comm_mode == COMM_STATE) {
      for (int k = 0; k < 4; k++) quat[i][k] = buf[m++];
      if (comm_counts)
        for (int k = 0; k < maxpatch; k++) count[i][k] = static_cast<int>(buf[m++]);
    } else {
      round.unpack_keys(i, &buf[m]);
      m += maxpatch;
    }
  }
}

/* ----------------------------------------------------------------------
   reverse comm of proposal keys: the owner keeps the smallest
------------------------------------------------------------------------- */

int FixTriboPatch::pack_reverse_comm(int n, int first, double *buf)
{
  int m = 0;
  for (int i = first; i < first + n; i++) m += round.pack_keys(i, &buf[m]);
  return m;
}

void FixTriboPatch::unpack_reverse_comm(int n, int *list_recv, double *buf)
{
  int m = 0;
  for (int ii = 0; ii < n; ii++) {
    round.unpack_keys_min(list_recv[ii], &buf[m]);
    m += maxpatch;
  }
}

/* ----------------------------------------------------------------------
   global restart: transfer total and the parameters the per-atom data depend on
------------------------------------------------------------------------- */

void FixTriboPatch::write_restart(FILE *fp)
{
  const GrainKey largest_key = keys.largest(world);    // collective
  if (comm->me != 0) return;
  // first entry: the format (negative, where files before patch keys held the transfer count)
  double list[RESTART_GLOBAL] = {RESTART_FORMAT, static_cast<double>(transfers.grain_grain),
                                 static_cast<double>(maxpatch), static_cast<double>(settings.seed),
                                 static_cast<double>(settings.maxcontact), static_cast<double>(largest_key),
                                 static_cast<double>(transfers.grain_wall), transfers.wall_charge};
  int size = RESTART_GLOBAL * sizeof(double);
  fwrite(&size, sizeof(int), 1, fp);
  fwrite(list, sizeof(double), RESTART_GLOBAL, fp);
}

void FixTriboPatch::restart(char *buf)
{
  auto *list_in = reinterpret_cast<double *>(buf);
  const bool v3 = list_in[0] == RESTART_FORMAT_V3;    // its grain-wall counts start at 0
  if (list_in[0] != RESTART_FORMAT && !v3)
    error->all(FLERR, "Fix tribo/patch: the restart file was written by an earlier version of the "
               "fix (restart format {:g}, this one {:g}) and cannot be read by this one", list_in[0], RESTART_FORMAT);
  list_in++;
  transfers.grain_grain = static_cast<bigint>(list_in[0]);
  if (!v3) {
    transfers.grain_wall = static_cast<bigint>(list_in[5]);
    transfers.wall_charge = list_in[6];
  }
  keys.restore_largest(static_cast<GrainKey>(list_in[4]));
  if (static_cast<int>(list_in[1]) != maxpatch || static_cast<int>(list_in[3]) != settings.maxcontact)
    error->all(FLERR, "Fix tribo/patch: restart file has {} patches and maxcontact {} per "
               "grain, this fix {} and {}: use the same npatch and maxcontact settings",
               static_cast<int>(list_in[1]), static_cast<int>(list_in[3]), maxpatch, settings.maxcontact);
  if (static_cast<bigint>(list_in[2]) != settings.seed && comm->me == 0)
    error->warning(FLERR, "Fix tribo/patch: seed differs from the restart file; patches change");
}

/* ---------------------------------------------------------------------- */

double FixTriboPatch::memory_usage()
{
  const double nmax = atom->nmax;
  double bytes = nmax * 4 * sizeof(double);                          // quat
  bytes += nmax * maxpatch * (2 * sizeof(int) + 5 * sizeof(double));  // count, donor, gen, round keys
  bytes += nmax * (sizeof(int) + 2 * sizeof(GrainKey));               // npat, keys, genkey
  bytes += contact_memory.bytes();                                            // contact memory
  bytes += nmax * ncol * sizeof(double);                              // output
  for (const PatchCache *c : {&charged_cache, &all_cache})
    bytes += c->x.capacity() * 4 * sizeof(double) + c->start.capacity() * sizeof(int);
  return bytes;
}
