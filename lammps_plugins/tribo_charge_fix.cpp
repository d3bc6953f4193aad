/* ----------------------------------------------------------------------
   Shared LAMMPS glue of fix tribo/condenser and fix tribo/trapped
   (tribo_charge_fix.h). Per step (post_force):
     1. contacts: the owner of the lower-key grain (grain keys,
        tribo_grain_keys.h: unchanged by ID renumbering) decides each
        grain-grain contact from its memory and the model (decide); a due transfer is
        proposed to the transfer round with one slot per grain, so a grain
        takes part in at most one transfer per step (losers keep their
        memory and retry at the next step) and the outcome does not depend
        on the domain decomposition;
     2. the deciding rank writes the won transfer's increments into the rows
        of both grains (owned or ghost); a reverse comm sums them into the
        owners (one won transfer per grain: the sum is exact) and the owners
        apply them;
     3. grain-wall contacts (the model's wall law) and the image force of the
        centre charge in grounded walls (docs/model.md, "Grounded walls").
   Ghosts get charges and model state in the next pre_force.
------------------------------------------------------------------------- */

#include "tribo_charge_fix.h"

#include "tribo_clump_ids.h"
#include "tribo_neighbour_exclusions.h"
#include "tribo_args.h"
#include "tribo_virial.h"

#include "atom.h"
#include "comm.h"
#include "domain.h"
#include "error.h"
#include "force.h"
#include "memory.h"
#include "neighbor.h"
#include "region.h"
#include "update.h"

#include <algorithm>
#include <cmath>
#include <cstring>

using namespace LAMMPS_NS;
using namespace FixConst;
using namespace TriboDEM;

namespace {
enum { COMM_STATE, COMM_KEYS, COMM_INC };
constexpr double RESTART_FORMAT = -3.0;        // global restart entry 0 (write_restart)
constexpr double RESTART_FORMAT_V2 = -2.0;     // before grain keys (per-atom data without them)
constexpr double RESTART_FORMAT_V1 = -1.0;     // before grain-wall transfers were counted
constexpr int MAXPART = RegionSurface::MAXPART;
}    // namespace

FixTriboCharge::FixTriboCharge(LAMMPS *lmp, int narg, char **arg, const char *style_, int nstate_, int ninc_) :
    Fix(lmp, narg, arg), style(style_), nstate(nstate_), ninc(ninc_), state(nullptr), inc(nullptr),
    ke(force->qqr2e), maxcontact(32), candidates_built(-1), contact_memory(0), round(1),
    comm_mode(COMM_STATE), stale(1), ncontact_last(0), vector_step(-1)
{
  if (!atom->radius_flag || !atom->q_flag)
    error->all(FLERR, "Fix {} requires atom style sphere and charge (atom_style hybrid sphere charge)", style);
  if (utils::strmatch(update->unit_style, "^lj$"))
    error->all(FLERR, "Fix {}: units lj have no charge and energy units tied to the coulomb and the eV; "
               "use units si, cgs, real, metal, micro or nano", style);
}

FixTriboCharge::~FixTriboCharge()
{
  if (copymode) return;
  // a model's constructor may stop (bad keyword) before finish_setup registered them
  if (callbacks) {
    atom->delete_callback(id, Atom::GROW);
    atom->delete_callback(id, Atom::RESTART);
  }
  memory->destroy(state);
  memory->destroy(inc);
}

// maxcontact N | wall REGION-ID grounded|insulating
int FixTriboCharge::parse_common(int narg, char **arg, int iarg)
{
  if (strcmp(arg[iarg], "maxcontact") == 0) {
    if (iarg + 2 > narg) error->all(FLERR, "Fix {}: maxcontact needs a value (integer, 1 to {})", style, MAX_CONTACTS);
    maxcontact = static_cast<int>(integer_arg(error, fmt::format("Fix {}", style), "maxcontact", arg[iarg + 1], 1,
                                              MAX_CONTACTS));
    return 2;
  }
  if (strcmp(arg[iarg], "wall") == 0) {
    if (iarg + 3 > narg)
      error->all(FLERR, "Fix {}: wall needs REGION-ID and grounded or insulating", style);
    // the region is looked up at init: a deck may define the fix before its wall regions
    const std::string kind = arg[iarg + 2];
    if (kind != "grounded" && kind != "insulating")
      error->all(FLERR, "Fix {}: wall kind must be grounded or insulating, got {}", style, kind);
    for (const auto &wall : walls)    // the same region twice would charge its contacts twice
      if (wall.region_id == arg[iarg + 1]) error->all(FLERR, "Fix {}: wall {} is given twice", style, arg[iarg + 1]);
    walls.push_back({arg[iarg + 1], kind == "grounded", std::make_unique<RegionSurface>(nullptr, 1.0)});
    return 3;
  }
  return 0;
}

void FixTriboCharge::finish_setup()
{
  contact_memory = ContactMemory(maxcontact);
  restart_global = 1;
  restart_peratom = 1;
  create_attribute = 1;
  vector_flag = 1;
  size_vector = ChargeTotals::size(atom->ntypes);
  // the image force of grounded walls: its energy and virial on request (fix_modify energy /
  // virial yes), as LAMMPS' fix wall styles
  scalar_flag = 1;
  extscalar = 1;
  energy_global_flag = 1;
  virial_global_flag = virial_peratom_flag = 1;
  global_freq = 1;
  extvector = 0;
  comm_forward = 2 + nstate;    // q, grain key, state
  comm_reverse = std::max(1, ninc);
  maxexchange = nstate + 1 + contact_memory.packed_max();
  grow_arrays(atom->nmax);
  atom->add_callback(Atom::GROW);
  atom->add_callback(Atom::RESTART);
  callbacks = true;
  for (int i = 0; i < atom->nlocal; i++) set_arrays(i);
  keys.adopt_ids(world, atom->nlocal, atom->tag);    // Modify then restores them from a restart file
}

int FixTriboCharge::setmask()
{
  // MIN_POST_FORCE: the grounded walls' image forces also under minimize (which moves no charge)
  return PRE_FORCE | POST_FORCE | MIN_POST_FORCE;
}

void FixTriboCharge::init()
{
  ke = force->qqrd2e;    // set by Force::init (the dielectric command), not yet when the fix is created
  for (auto &w : walls) {
    Region *region = domain->get_region_by_id(w.region_id);
    if (!region) error->all(FLERR, "Fix {}: wall region {} does not exist", style, w.region_id);
    w.surface->set_region(region);
  }
  keys.assign(world, atom->nlocal, atom->tag);    // grains created since (create_atoms, read_data add)
  TriboDEM::check_bonded_grains_supported(lmp, style);
  candidates_built = -1;
}

void FixTriboCharge::setup_pre_force(int vflag)
{
  settle_new_grains();
  stale = 1;
  pre_force(vflag);
}

void FixTriboCharge::setup(int vflag)
{
  image_forces(vflag);
}

void FixTriboCharge::min_setup(int vflag)
{
  image_forces(vflag);
}

void FixTriboCharge::min_post_force(int vflag)
{
  image_forces(vflag);
}

void FixTriboCharge::pre_force(int)
{
  // reneighbouring is decided collectively, so every rank takes the same branch; grains
  // inserted during a run (fix pour, deposit) arrive at a reneighbouring step
  if (neighbor->ago == 0) {
    settle_new_grains();
    stale = 1;
  }
  if (!stale) return;
  keys.key_all(atom->nlocal, atom->tag);    // grains inserted during the run (fix pour, deposit)
  comm_mode = COMM_STATE;
  comm->forward_comm(this, 2 + nstate);
  stale = 0;
}

void FixTriboCharge::post_force(int vflag)
{
  // both rounds every step (no short-circuit: the wall round is collective and must not be skipped)
  const bigint nwon = contact_round();
  const bool wall_changed = wall_round();
  if (nwon > 0 || wall_changed) {
    stale = 1;
    vector_step = -1;
  }
  image_forces(vflag);
}

ContactGrains<GrainKey> FixTriboCharge::contact_grains()
{
  const int nall = atom->nlocal + atom->nghost;
  eligible.resize(nall);
  for (int i = 0; i < nall; i++) eligible[i] = (atom->mask[i] & groupbit) ? 1 : 0;
  return {atom->x[0], atom->radius, keys.data(), atom->mask, groupbit, eligible.data(), atom->nlocal};
}

void FixTriboCharge::ensure_candidates()
{
  if (candidates_built == neighbor->ncalls) return;
  candidates.build(atom->x[0], atom->radius, atom->nlocal, atom->nlocal + atom->nghost, neighbor->skin,
                   nullptr, TriboDEM::clump_ids(atom, clump));
  TriboDEM::drop_excluded_pairs(lmp, candidates);
  candidates_built = neighbor->ncalls;
}

// phase 1 and 2 of the file header; returns the transfers of this step (global)
bigint FixTriboCharge::contact_round()
{
  const int nlocal = atom->nlocal, nall = nlocal + atom->nghost;
  const tagint *tag = atom->tag;
  ensure_candidates();
  round.attempts.clear();
  proposed.clear();
  contacts.detect(candidates, contact_grains(), nullptr);
  contacts.group(nlocal);
  const int stride = 2 * ninc + 1;
  std::vector<double> partners, values, ai(ninc), aj(ninc);
  for (int i = 0; i < nlocal; i++) {
    const int c0 = contacts.begin(i), c1 = contacts.end(i);
    if (c1 - c0 > maxcontact)
      error->one(FLERR, "Fix {}: grain {} has {} contacts, more than maxcontact = {}; increase maxcontact",
                 style, tag[i], c1 - c0, maxcontact);
    partners.clear();
    values.clear();
    for (int c = c0; c < c1; c++) {
      const int j = contacts.grouped(c).hi;
      const double key = static_cast<double>(keys[j]);    // the partner's grain key: unchanged by renumbering
      const double remembered = contact_memory.recall(i, key, NO_MEMORY);
      double keep = remembered;
      partners.push_back(key);
      if (decide(i, j, remembered, keep, ai.data(), aj.data())) {
        round.attempts.push_back({i, 0, j, 0, c - c0, 0.0, 1});
        proposed.insert(proposed.end(), ai.begin(), ai.end());
        proposed.insert(proposed.end(), aj.begin(), aj.end());
        proposed.push_back(keep);
        values.push_back(remembered);    // kept unless the transfer wins
      } else {
        values.push_back(keep);
      }
    }
    contact_memory.store(i, c1 - c0, partners.data(), values.data());
  }

  std::string id_error;
  const double keybase = round.key_base(world, nlocal, keys.data(), id_error);
  if (!id_error.empty()) error->all(FLERR, "Fix {} {}", style, id_error);
  if (keybase <= 0.0) return 0;
  round.post_keys(keys.data(), keybase, *this);
  bigint nwon = 0;
  for (size_t k = 0; k < round.attempts.size(); k++) {
    const Attempt &t = round.attempts[k];
    if (!round.won(t)) continue;    // retry next step
    const double *p = &proposed[stride * k];
    contact_memory.set_value(t.i, t.slot, p[2 * ninc]);
    for (int m = 0; m < ninc; m++) {
      inc[t.i][m] += p[m];
      inc[t.j][m] += p[ninc + m];
    }
    nwon++;
  }
  round.clear_keys();
  bigint nwon_all = 0;
  MPI_Allreduce(&nwon, &nwon_all, 1, MPI_LMP_BIGINT, MPI_SUM, world);
  transfers.grain_grain += nwon_all;
  if (nwon_all == 0) return 0;
  comm_mode = COMM_INC;
  comm->reverse_comm(this);
  for (int i = 0; i < nlocal; i++) {
    bool any = false;
    for (int m = 0; m < ninc; m++) any = any || inc[i][m] != 0.0;
    if (any) apply(i, inc[i]);
  }
  for (int i = 0; i < nall; i++)
    for (int m = 0; m < ninc; m++) inc[i][m] = 0.0;
  return nwon_all;
}

// grain-wall transfers of this step (collective); returns whether any grain's charge changed
bool FixTriboCharge::wall_round()
{
  if (walls.empty()) return false;
  double local[2] = {0.0, 0.0}, global[2];    // transfers, the grains' gain
  double **x = atom->x;
  const double *radius = atom->radius;
  WallContact c[MAXPART];
  for (size_t w = 0; w < walls.size(); w++) {
    domain->get_region_by_id(walls[w].region_id)->prematch();
    for (int i = 0; i < atom->nlocal; i++) {
      if (!(atom->mask[i] & groupbit)) continue;
      int n = 0;
      try {
        n = walls[w].surface->touching(x[i], radius[i], c);
      } catch (const std::exception &e) {
        error->one(FLERR, "Fix {}: wall {}: {}", style, walls[w].region_id, e.what());
      }
      local[0] += wall_contacts(i, static_cast<int>(w), c, n, local[1]);
    }
  }
  MPI_Allreduce(local, global, 2, MPI_DOUBLE, MPI_SUM, world);
  transfers.grain_wall += static_cast<bigint>(global[0]);
  transfers.wall_charge -= global[1];
  return global[0] > 0.0;
}

// a grounded wall: the image -q of the centre charge mirrored in the wall's tangent plane at
// the nearest wall point, F = k_e q^2 / (2h)^2 towards the wall, for grains within four radii of
// the wall; its energy U = -k_e q^2 / 4 (1/h - 1/(4R)), zero at that reach, and its virial
// F (x) (x - wall point) (docs/model.md, "Grounded walls")
void FixTriboCharge::image_forces(int vflag)
{
  double **x = atom->x, **f = atom->f;
  const double *q = atom->q, *radius = atom->radius;
  v_init(vflag);
  image_energy = 0.0;
  image_energy_step = -1;
  for (auto &w : walls) {
    if (!w.grounded) continue;
    domain->get_region_by_id(w.region_id)->prematch();
    for (int i = 0; i < atom->nlocal; i++) {
      if (!(atom->mask[i] & groupbit) || q[i] == 0.0) continue;
      const double reach = 4.0 * radius[i];
      WallContact c;
      if (!w.surface->nearest(x[i], reach, c) || c.h <= 0.0) continue;
      const double kq2 = ke * q[i] * q[i] / 4.0;
      const double fmag = kq2 / (c.h * c.h);
      double fi[3];
      for (int d = 0; d < 3; d++) {
        fi[d] = -fmag * c.n[d];
        f[i][d] += fi[d];
      }
      image_energy -= kq2 * (1.0 / c.h - 1.0 / reach);
      if (evflag) {
        const double del[3] = {c.h * c.n[0], c.h * c.n[1], c.h * c.n[2]};
        double v[6];
        virial_term(fi, del, v);    // (force, separation), as LAMMPS' wall fixes
        v_tally(i, v);
      }
    }
  }
}

// the image energy of grounded walls (0 without them)
double FixTriboCharge::compute_scalar()
{
  if (image_energy_step != update->ntimestep) {
    MPI_Allreduce(&image_energy, &image_energy_all, 1, MPI_DOUBLE, MPI_SUM, world);
    image_energy_step = update->ntimestep;
  }
  return image_energy_all;
}

/* ---------------------------------------------------------------------- */

void FixTriboCharge::post_run()
{
  compute_vector(0);
}

double FixTriboCharge::compute_vector(int n)
{
  if (vector_step != update->ntimestep) {
    const bool in_run = update->whichflag != 0;
    totals.begin(atom->ntypes);
    if (in_run) {
      ensure_candidates();
      totals.set_contacts(static_cast<double>(scan_touching<false>(candidates, contact_grains(), nullptr, nullptr)));
    }
    for (int i = 0; i < atom->nlocal; i++) {
      if (!(atom->mask[i] & groupbit)) continue;
      const double qi = grain_charge(i);
      totals.add(atom->type[i], qi, std::fabs(qi));
    }
    totals.reduce(world, charge_unit(), transfers, in_run, ncontact_last);
    vector_step = update->ntimestep;
  }
  return totals[n];
}

/* ---------------------------------------------------------------------- */

void FixTriboCharge::grow_arrays(int nmax)
{
  memory->grow(state, nmax, std::max(1, nstate), "tribo/charge:state");
  memory->grow(inc, nmax, std::max(1, ninc), "tribo/charge:inc");
  for (int i = 0; i < nmax; i++)
    for (int m = 0; m < ninc; m++) inc[i][m] = 0.0;
  contact_memory.grow(nmax);
  keys.grow(nmax);
  round.grow(nmax);
}

void FixTriboCharge::copy_arrays(int i, int j, int)
{
  for (int m = 0; m < nstate; m++) state[j][m] = state[i][m];
  keys.copy(i, j);
  contact_memory.copy(i, j);
}

void FixTriboCharge::set_arrays(int i)
{
  for (int m = 0; m < nstate; m++) state[i][m] = 0.0;
  contact_memory.forget(i);
  keys.forget(i);    // keyed at the next init or reneighbouring (tribo_grain_keys.h)
  if (atom->mask[i] & groupbit) init_grain(i);
}

// model state, grain key, contact memory
int FixTriboCharge::pack_state(int i, double *buf) const
{
  for (int m = 0; m < nstate; m++) buf[m] = state[i][m];
  buf[nstate] = keys.pack(i);
  return nstate + 1 + contact_memory.pack(i, buf + nstate + 1);
}

// with_key false: restart files before grain keys (the grain keeps the key it has, its ID)
int FixTriboCharge::unpack_state(int i, const double *buf, bool with_key)
{
  for (int m = 0; m < nstate; m++) state[i][m] = buf[m];
  if (with_key) keys.unpack(i, buf[nstate]);
  const int m = nstate + (with_key ? 1 : 0);
  return m + contact_memory.unpack(i, buf + m);
}

int FixTriboCharge::pack_exchange(int i, double *buf)
{
  return pack_state(i, buf);
}

int FixTriboCharge::unpack_exchange(int i, double *buf)
{
  return unpack_state(i, buf);
}

int FixTriboCharge::pack_restart(int i, double *buf)
{
  const int m = pack_state(i, &buf[1]);
  buf[0] = m + 1;
  return m + 1;
}

void FixTriboCharge::unpack_restart(int nlocal, int nth)
{
  double **extra = atom->extra;
  int m = 0;
  for (int k = 0; k < nth; k++) m += static_cast<int>(extra[nlocal][m]);
  unpack_state(nlocal, &extra[nlocal][m + 1], restart_keys);
  restored(nlocal);
}

int FixTriboCharge::size_restart(int i)
{
  return 1 + nstate + 1 + 1 + 2 * contact_memory.size(i);
}

int FixTriboCharge::maxsize_restart()
{
  return 1 + nstate + 1 + contact_memory.packed_max();
}

/* ---------------------------------------------------------------------- */

int FixTriboCharge::pack_forward_comm(int n, int *list, double *buf, int, int *)
{
  int m = 0;
  for (int ii = 0; ii < n; ii++) {
    const int i = list[ii];
    if (comm_mode == COMM_STATE) {
      buf[m++] = atom->q[i];
      buf[m++] = keys.pack(i);
      for (int k = 0; k < nstate; k++) buf[m++] = state[i][k];
    } else {
      m += round.pack_keys(i, &buf[m]);
    }
  }
  return m;
}

void FixTriboCharge::unpack_forward_comm(int n, int first, double *buf)
{
  int m = 0;
  for (int i = first; i < first + n; i++) {
    if (comm_mode == COMM_STATE) {
      atom->q[i] = buf[m++];
      keys.unpack(i, buf[m++]);
      for (int k = 0; k < nstate; k++) state[i][k] = buf[m++];
    } else {
      round.unpack_keys(i, &buf[m]);
      m += 1;
    }
  }
}

// both reverse comms send comm_reverse values per grain (CommTiled takes no variable size)
int FixTriboCharge::pack_reverse_comm(int n, int first, double *buf)
{
  int m = 0;
  for (int i = first; i < first + n; i++) {
    if (comm_mode == COMM_KEYS) round.pack_keys(i, &buf[m]);
    for (int k = comm_mode == COMM_KEYS ? 1 : 0; k < comm_reverse; k++) buf[m + k] = comm_mode == COMM_INC ? inc[i][k] : 0.0;
    m += comm_reverse;
  }
  return m;
}

void FixTriboCharge::unpack_reverse_comm(int n, int *list, double *buf)
{
  int m = 0;
  for (int ii = 0; ii < n; ii++) {
    const int i = list[ii];
    if (comm_mode == COMM_KEYS) round.unpack_keys_min(i, &buf[m]);
    else
      for (int k = 0; k < ninc; k++) inc[i][k] += buf[m + k];
    m += comm_reverse;
  }
}

void FixTriboCharge::reverse_min_keys()
{
  comm_mode = COMM_KEYS;
  comm->reverse_comm(this);
}

void FixTriboCharge::forward_keys()
{
  comm_mode = COMM_KEYS;
  comm->forward_comm(this, 1);
}

/* ---------------------------------------------------------------------- */

void FixTriboCharge::write_restart(FILE *fp)
{
  const GrainKey largest_key = keys.largest(world);    // collective
  if (comm->me != 0) return;
  std::vector<double> list = {RESTART_FORMAT, static_cast<double>(transfers.grain_grain), static_cast<double>(nstate),
                              static_cast<double>(maxcontact), static_cast<double>(transfers.grain_wall),
                              transfers.wall_charge, static_cast<double>(largest_key)};
  for (double v : restart_values()) list.push_back(v);
  int size = static_cast<int>(list.size() * sizeof(double));
  fwrite(&size, sizeof(int), 1, fp);
  fwrite(list.data(), sizeof(double), list.size(), fp);
}

void FixTriboCharge::restart(char *buf)
{
  auto *list = reinterpret_cast<double *>(buf);
  if (list[0] != RESTART_FORMAT && list[0] != RESTART_FORMAT_V2 && list[0] != RESTART_FORMAT_V1)
    error->all(FLERR, "Fix {}: the restart file is not of this fix's format", style);
  transfers.grain_grain = static_cast<bigint>(list[1]);
  // the first format had no wall counts (its grain-wall transfers were not counted), the
  // first two no grain keys (the grains keep their IDs as keys, which their memory used)
  restart_keys = list[0] == RESTART_FORMAT;
  const int first_model = restart_keys ? 7 : (list[0] == RESTART_FORMAT_V2 ? 6 : 4);
  if (first_model >= 6) {
    transfers.grain_wall = static_cast<bigint>(list[4]);
    transfers.wall_charge = list[5];
  }
  if (restart_keys) keys.restore_largest(static_cast<GrainKey>(list[6]));
  if (static_cast<int>(list[2]) != nstate || static_cast<int>(list[3]) != maxcontact)
    error->all(FLERR, "Fix {}: the restart file has {} state values and maxcontact {} per grain, this fix {} "
               "and {}: use the same walls and maxcontact", style, static_cast<int>(list[2]),
               static_cast<int>(list[3]), nstate, maxcontact);
  const std::vector<double> mine = restart_values();
  for (size_t k = 0; k < mine.size(); k++)
    if (list[first_model + k] != mine[k] && comm->me == 0)
      error->warning(FLERR, "Fix {}: its parameters differ from the restart file's", style);
}

double FixTriboCharge::memory_usage()
{
  const double nmax = atom->nmax;
  return nmax * (nstate + ninc + 1) * sizeof(double) + nmax * sizeof(GrainKey) + contact_memory.bytes();
}
