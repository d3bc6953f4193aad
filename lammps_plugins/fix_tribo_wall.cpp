/* ----------------------------------------------------------------------
   fix tribo/wall: charged container walls (docs/model.md, "Charged walls")

   The wall is a cylinder about a coordinate axis with optional flat end
   caps (the geometry of the `region cylinder` the deck gives to fix
   wall/gran/region, which keeps the contact mechanics), turning about its
   axis by the angle of an equal-style variable. It carries a structured
   patch tessellation fixed in its own frame (tribo_wall_geometry.h), each
   patch a donor with probability p_D (regenerated from the seed).

   Per step (post_force, after fix tribo/patch's grain-grain transfers):
     1. each rank finds the wall contacts of the grains it owns (overlap
        with the side or a cap), the touching wall patch (cell of the
        contact point in the wall frame) and grain patch (nearest generator
        to the direction of the wall in the body frame), and applies the
        transfer rule of tribo_transfer.h against the grain's memory of
        that contact (one remembered patch pair per wall part); a grain
        proposes at most one wall transfer per step;
     2. insulating wall: the wall patch counts are replicated on every
        rank; all proposals (wall patch, grain ID, direction) are gathered
        and on each wall patch the proposal of the smallest grain ID wins
        (one transfer per wall patch and step, independent of the domain
        decomposition); every rank applies the winners to its copy of the
        wall and the owners to their grains, so grain + wall charge is
        conserved exactly in integer counts; losers retry the next step.
        Grounded wall: the wall is re-neutralised, its patches never hold
        charge, so every proposal is applied;
     3. electrostatics: insulating: Coulomb's law between charged wall
        patches (at their centres) and charged grain patches, with the cut-
        off options of pair coul/patch (tribo_coulomb.h); grounded: each
        charged grain patch feels its image -q mirrored across the plane
        tangent to the wall at its nearest wall point, cut off on the
        patch-image distance 2h. Forces act at the patch: torques follow.
------------------------------------------------------------------------- */

#include "fix_tribo_wall.h"
#include "tribo_args.h"

#include "tribo_contact_model.h"
#include "tribo_patch_geometry.h"
#include "tribo_patch_view.h"
#include "tribo_transfer.h"
#include "tribo_virial.h"
#include "tribo_wall_region.h"

#include "atom.h"
#include "comm.h"
#include "domain.h"
#include "error.h"
#include "force.h"
#include "input.h"
#include "memory.h"
#include "modify.h"
#include "region.h"
#include "update.h"
#include "variable.h"

#include <algorithm>
#include <cmath>
#include <cstring>

using namespace LAMMPS_NS;
using namespace FixConst;
using namespace TriboDEM;

namespace {
constexpr int SIZE_VECTOR = 11;
constexpr int MAX_GRID_CELLS = 1 << 20;    // bound on the lookup grid of charged wall patches
constexpr double RESTART_FORMAT = -3.0;      // global restart entry 0 (sparse wall patches)
}    // namespace

/* ---------------------------------------------------------------------- */

FixTriboWall::FixTriboWall(LAMMPS *lmp, int narg, char **arg) :
    Fix(lmp, narg, arg), tribo(nullptr), cylinder(nullptr), nmem(0), theta_index(-1), theta(0.0), mem(nullptr),
    ntransfer_total(0), ncontact_local(0), vector_step(-1)
{
  if (!atom->radius_flag || !atom->torque_flag)
    error->all(FLERR, "Fix tribo/wall requires atom style sphere: grains need radius and torque");
  parse_args(narg, arg);
  if (region_id.empty() && domain->dimension != 3)
    error->all(FLERR, "Fix tribo/wall: cylinder walls are 3D only (dimension 3); in 2D give the wall "
               "as a region (region REGION-ID)");
  if (region_id.empty()) {
    const double count = WallTessellation::patch_count(cyl, patch_area);
    if (!(count <= WallTessellation::MAX_PATCHES))
      error->all(FLERR, "Fix tribo/wall: patch_area {} gives {:.3g} patches on this cylinder, more than {:.0e}: "
                 "use a larger patch_area", patch_area, count, WallTessellation::MAX_PATCHES);
    auto cyl_surface = std::make_unique<CylinderSurface>(cyl, patch_area);
    cylinder = cyl_surface.get();
    surface = std::move(cyl_surface);
  } else {
    surface = std::make_unique<RegionSurface>(domain->get_region_by_id(region_id), patch_area);
  }
  nmem = 2 * surface->nparts();

  restart_global = 1;
  restart_peratom = 1;
  create_attribute = 1;
  vector_flag = 1;
  size_vector = SIZE_VECTOR;
  // the scalar: the wall's electrostatic energy (vector value 11), which fix_modify energy yes
  // adds to pe; fix_modify virial yes adds the wall forces' virial
  scalar_flag = 1;
  extscalar = 1;
  energy_global_flag = 1;
  virial_global_flag = virial_peratom_flag = 1;
  // one row per wall patch where the patches are known in advance (cylinder); a region wall's
  // patches exist where grains touch it (see the vector)
  array_flag = cylinder ? 1 : 0;
  size_array_rows = cylinder ? static_cast<int>(surface->npatch()) : 0;
  size_array_cols = 6;
  extarray = 0;
  global_freq = 1;
  extvector = 0;
  maxexchange = nmem;
  for (double &v : flocal) v = 0.0;

  grow_arrays(atom->nmax);
  atom->add_callback(Atom::GROW);
  atom->add_callback(Atom::RESTART);
  for (int i = 0; i < atom->nlocal; i++) set_arrays(i);
}

FixTriboWall::~FixTriboWall()
{
  if (copymode) return;
  atom->delete_callback(id, Atom::GROW);
  atom->delete_callback(id, Atom::RESTART);
  memory->destroy(mem);
}

/* ----------------------------------------------------------------------
   fix ID group tribo/wall TRIBO-ID cylinder DIM C1 C2 RADIUS LO HI keyword value ...
------------------------------------------------------------------------- */

void FixTriboWall::parse_args(int narg, char **arg)
{
  if (narg < 6)
    error->all(FLERR, "Fix tribo/wall: expected fix ID group tribo/wall TRIBO-FIX-ID cylinder "
               "DIM C1 C2 RADIUS LO HI | region REGION-ID [keyword value ...]");
  tribo_id = arg[3];
  tribo = dynamic_cast<PatchSource *>(modify->get_fix_by_id(tribo_id));
  if (!tribo)
    error->all(FLERR, "Fix tribo/wall: {} is not a fix tribo/patch (define fix tribo/patch "
               "before fix tribo/wall)", tribo_id);

  int iarg = parse_geometry(narg, arg);

  pD = 0.5;
  patch_area = 0.0;
  grounded = 0;
  electrostatics = 1;
  seed = 1;
  coulomb = CoulombSettings();

  auto need = [&](int nvalues, const char *keyword) {
    if (iarg + nvalues >= narg)
      error->all(FLERR, "Fix tribo/wall: keyword {} needs {} value(s)", keyword, nvalues);
  };
  while (iarg < narg) {
    const std::string key = arg[iarg];
    std::string message;
    const int used = parse_coulomb_keyword(coulomb, narg, arg, iarg, message);
    if (used < 0) error->all(FLERR, "Fix tribo/wall: {}", message);
    if (used > 0) {
      iarg += used;
    } else if (key == "pD") {
      need(1, "pD");
      pD = number_arg(error, "Fix tribo/wall", "wall donor density pD", arg[iarg + 1], 0.0, 1.0);
      iarg += 2;
    } else if (key == "patch_area") {
      need(1, "patch_area");
      patch_area = number_arg(error, "Fix tribo/wall", "patch_area", arg[iarg + 1], 0.0, INFINITY, true);
      iarg += 2;
    } else if (key == "type") {
      need(1, "type");
      const std::string value = arg[iarg + 1];
      if (value == "grounded") grounded = 1;
      else if (value == "insulating") grounded = 0;
      else error->all(FLERR, "Fix tribo/wall: type must be grounded or insulating, got {}", value);
      iarg += 2;
    } else if (key == "rotate") {
      need(1, "rotate");
      if (!region_id.empty())
        error->all(FLERR, "Fix tribo/wall: rotate is for cylinder walls; a region wall moves and turns "
                   "with its region (region ... move/rotate)");
      if (!utils::strmatch(arg[iarg + 1], "^v_."))
        error->all(FLERR, "Fix tribo/wall: rotate needs an equal-style variable v_NAME (wall angle "
                   "in radians about +axis), got {}", arg[iarg + 1]);
      theta_name = arg[iarg + 1] + 2;
      iarg += 2;
    } else if (key == "seed") {
      need(1, "seed");
      seed = integer_arg(error, "Fix tribo/wall", "seed", arg[iarg + 1], 1, MAXBIGINT);
      iarg += 2;
    } else if (key == "electrostatics") {
      need(1, "electrostatics");
      electrostatics = utils::logical(FLERR, arg[iarg + 1], false, lmp);
      iarg += 2;
    } else {
      error->all(FLERR, "Fix tribo/wall: unknown keyword {} (allowed: pD, patch_area, type, {}, rotate, "
                 "seed, electrostatics)", key, COULOMB_KEYWORDS);
    }
  }
  if (patch_area <= 0.0)
    error->all(FLERR, "Fix tribo/wall: keyword patch_area (wall patch area, > 0) is required");
  kernel.style = coulomb.law;
  kernel.lambda = coulomb.lambda;
}

// the wall geometry after TRIBO-ID: `cylinder DIM C1 C2 RADIUS LO HI` or `region ID`;
// returns the index of the first keyword
int FixTriboWall::parse_geometry(int narg, char **arg)
{
  const std::string kind = arg[4];
  if (kind == "region") {
    region_id = arg[5];
    if (!domain->get_region_by_id(region_id))
      error->all(FLERR, "Fix tribo/wall: region {} does not exist", region_id);
    return 6;
  }
  if (kind != "cylinder" || narg < 11)
    error->all(FLERR, "Fix tribo/wall: expected fix ID group tribo/wall TRIBO-FIX-ID cylinder "
               "DIM C1 C2 RADIUS LO HI | region REGION-ID [keyword value ...], got {}", kind);
  const std::string dim = arg[5];
  if (dim != "x" && dim != "y" && dim != "z")
    error->all(FLERR, "Fix tribo/wall: cylinder axis must be x, y or z, got {}", dim);
  cyl.axis = dim[0] - 'x';
  // C1 C2 as in region cylinder: the first and second of the other coordinates in x, y, z order
  const int other[3][2] = {{1, 2}, {0, 2}, {0, 1}};
  cyl.centre[other[cyl.axis][0]] = number_arg(error, "Fix tribo/wall", "cylinder C1", arg[6], -INFINITY, INFINITY);
  cyl.centre[other[cyl.axis][1]] = number_arg(error, "Fix tribo/wall", "cylinder C2", arg[7], -INFINITY, INFINITY);
  cyl.radius = number_arg(error, "Fix tribo/wall", "cylinder RADIUS", arg[8], 0.0, INFINITY, true);
  parse_bound(arg[9], 0);
  parse_bound(arg[10], 1);
  if (cyl.hi <= cyl.lo)
    error->all(FLERR, "Fix tribo/wall: cylinder LO {} must be below HI {}", cyl.lo, cyl.hi);
  return 11;
}

// LO/HI: a number (a flat cap there) or INF/EDGE (open end at the box bound)
void FixTriboWall::parse_bound(const char *arg, int end)
{
  double &value = end ? cyl.hi : cyl.lo;
  if (strcmp(arg, "INF") == 0 || strcmp(arg, "EDGE") == 0) {
    value = end ? domain->boxhi[cyl.axis] : domain->boxlo[cyl.axis];
    cyl.cap[end] = false;
  } else {
    if (!finite_number(arg, value))
      error->all(FLERR, "Fix tribo/wall: cylinder {} must be a finite number, INF or EDGE, got '{}'",
                 end ? "HI" : "LO", arg);
    cyl.cap[end] = true;
  }
}

/* ---------------------------------------------------------------------- */

int FixTriboWall::setmask()
{
  // MIN_POST_FORCE: the wall's Coulomb forces also under minimize (no transfers there)
  return POST_FORCE | MIN_POST_FORCE;
}

void FixTriboWall::init()
{
  tribo = dynamic_cast<PatchSource *>(modify->get_fix_by_id(tribo_id));
  if (!tribo) error->all(FLERR, "Fix tribo/wall: fix tribo/patch {} no longer exists", tribo_id);
  // the grain-grain transfers of a step must be settled before the wall's (counts of
  // owned grains are current, ghost counts are refreshed by tribo/patch next step)
  if (modify->find_fix(tribo_id) > modify->find_fix(id))
    error->all(FLERR, "Fix tribo/wall {} must be defined after its fix tribo/patch {}", id, tribo_id);
  if (!theta_name.empty()) {
    theta_index = input->variable->find(theta_name.c_str());
    if (theta_index < 0)
      error->all(FLERR, "Fix tribo/wall: rotate variable {} does not exist", theta_name);
    if (!input->variable->equalstyle(theta_index))
      error->all(FLERR, "Fix tribo/wall: rotate variable {} must be equal-style", theta_name);
  }
  kernel.ke = force->qqrd2e;
  if (!region_id.empty()) {
    Region *region = domain->get_region_by_id(region_id);
    if (!region) error->all(FLERR, "Fix tribo/wall: region {} no longer exists", region_id);
    static_cast<RegionSurface *>(surface.get())->set_region(region);
  }
}

void FixTriboWall::setup(int vflag)
{
  update_theta();
  compute_forces(vflag);
  vector_step = -1;
}

// minimize: the forces of the wall as it is, at every evaluation of the line search; minimize
// moves no charge
void FixTriboWall::min_setup(int vflag)
{
  setup(vflag);
}

void FixTriboWall::min_post_force(int vflag)
{
  setup(vflag);
}

void FixTriboWall::update_theta()
{
  // the wall's pose of this step: the cylinder's angle, or the region's move/rotate state
  if (cylinder) {
    theta = theta_index >= 0 ? input->variable->compute_equal(theta_index) : 0.0;
    cylinder->set_angle(theta);
  } else {
    domain->get_region_by_id(region_id)->prematch();
  }
}

/* ---------------------------------------------------------------------- */

void FixTriboWall::post_force(int vflag)
{
  update_theta();
  find_proposals();
  const bigint nwon = apply_transfers();
  ntransfer_total += nwon;
  // collective: every rank refreshes, so tribo/patch's outputs stay consistent everywhere
  if (nwon > 0) tribo->wall_transfers_done();
  compute_forces(vflag);
  vector_step = -1;
}

/* ----------------------------------------------------------------------
   phase 1: wall contacts of owned grains, transfer rule, proposals
------------------------------------------------------------------------- */

void FixTriboWall::find_proposals()
{
  proposals.clear();
  ncontact_local = 0;
  double **x = atom->x;
  const double *radius = atom->radius;
  const int *mask = atom->mask;
  const ChargingRule charging = tribo->charging_rule();
  const int nparts = surface->nparts();
  std::vector<WallContact> touch(nparts);
  std::vector<char> touched(nparts);

  for (int i = 0; i < atom->nlocal; i++) {
    const GrainPatches grain = tribo->grain_patches(i);
    const bool active = (mask[i] & groupbit) && grain.n > 0;
    int ntouch = 0;
    if (active) {
      try {
        ntouch = surface->touching(x[i], radius[i], touch.data());
      } catch (std::exception &e) {
        error->one(FLERR, "Fix tribo/wall: {} (grain {})", e.what(), atom->tag[i]);
      }
    }
    std::fill(touched.begin(), touched.end(), 0);
    bool proposed = false;
    for (int k = 0; k < ntouch; k++) {
      const WallContact &c = touch[k];
      bigint *m = &mem[i][2 * c.part];
      touched[c.part] = 1;
      ncontact_local++;
      double anchor[3];
      long long w = -1;
      try {
        w = surface->patch_at(c, anchor);
      } catch (std::exception &e) {
        error->one(FLERR, "Fix tribo/wall: {} (grain {})", e.what(), atom->tag[i]);
      }
      if (w < 0 || proposed) continue;    // one wall transfer per grain and step: the others retry
      // touching grain patch: direction from the centre to the wall, in the body frame
      const double out[3] = {-c.n[0], -c.n[1], -c.n[2]};
      double body[3];
      quat_rotate_inverse(grain.quat, out, body);
      const int a = nearest_patch(grain.generators, grain.n, body);
      int dir;
      using Touching = std::pair<long long, long long>;
      if (!contact_attempt(charging.rule, m[0] >= 0, Touching(m[0], m[1]), Touching(w, a),
                           {grain.donor[a], grain.count[a]}, {wall_donor(w), grounded ? 0 : wall_count(w)},
                           charging.cap, dir))
        continue;
      if (dir == 0) {    // settled without transfer
        m[0] = w;
        m[1] = a;
        continue;
      }
      Proposal p{i, c.part, w, a, dir, {anchor[0], anchor[1], anchor[2]}};
      proposals.push_back(p);
      proposed = true;
    }
    // no contact with a part: the next touch there is an onset
    for (int part = 0; part < nparts; part++)
      if (!touched[part]) mem[i][2 * part] = mem[i][2 * part + 1] = -1;
  }
}

int FixTriboWall::wall_count(long long key) const
{
  const auto it = charged.find(key);
  return it == charged.end() ? 0 : it->second.count;
}

int FixTriboWall::wall_donor(long long key) const
{
  return wall_patch_donor(seed, key, pD);
}

// change wall patch `key` by delta (its anchor set when it first holds charge)
void FixTriboWall::add_to_wall(long long key, int delta, const double *anchor)
{
  auto it = charged.find(key);
  if (it == charged.end()) it = charged.emplace(key, WallPatch{0, {anchor[0], anchor[1], anchor[2]}}).first;
  it->second.count += delta;
  if (it->second.count == 0) charged.erase(it);
}

/* ----------------------------------------------------------------------
   phase 2: resolve and apply; returns the number of transfers (global)
------------------------------------------------------------------------- */

bigint FixTriboWall::apply_transfers()
{
  if (grounded) {
    for (const auto &p : proposals) apply_won(p);
    bigint nlocal_won = proposals.size(), nall = 0;
    MPI_Allreduce(&nlocal_won, &nall, 1, MPI_LMP_BIGINT, MPI_SUM, world);
    return nall;
  }

  // insulating: gather (wall patch, grain ID, direction) and the anchor of every proposal
  const tagint *tag = atom->tag;
  std::vector<long long> mine;
  std::vector<double> mine_anchor;
  mine.reserve(3 * proposals.size());
  for (const auto &p : proposals) {
    mine.push_back(p.w);
    mine.push_back(tag[p.i]);
    mine.push_back(p.dir);
    mine_anchor.insert(mine_anchor.end(), p.anchor, p.anchor + 3);
  }
  const int nmine = static_cast<int>(proposals.size());
  std::vector<int> counts(comm->nprocs), displs(comm->nprocs, 0);
  MPI_Allgather(&nmine, 1, MPI_INT, counts.data(), 1, MPI_INT, world);
  int nprop = 0;
  for (int r = 0; r < comm->nprocs; r++) {
    displs[r] = nprop;
    nprop += counts[r];
  }
  if (nprop == 0) return 0;
  std::vector<long long> all(3 * nprop);
  std::vector<double> all_anchor(3 * nprop);
  {
    std::vector<int> counts3(counts), displs3(displs);
    for (int r = 0; r < comm->nprocs; r++) {
      counts3[r] *= 3;
      displs3[r] *= 3;
    }
    MPI_Allgatherv(mine.data(), 3 * nmine, MPI_LONG_LONG, all.data(), counts3.data(), displs3.data(),
                   MPI_LONG_LONG, world);
    MPI_Allgatherv(mine_anchor.data(), 3 * nmine, MPI_DOUBLE, all_anchor.data(), counts3.data(),
                   displs3.data(), MPI_DOUBLE, world);
  }

  // on each wall patch the smallest grain ID wins (same answer on every rank)
  std::vector<int> order(nprop);
  for (int k = 0; k < nprop; k++) order[k] = k;
  std::sort(order.begin(), order.end(), [&](int u, int v) {
    if (all[3 * u] != all[3 * v]) return all[3 * u] < all[3 * v];
    return all[3 * u + 1] < all[3 * v + 1];
  });
  std::vector<std::pair<long long, long long>> winners;    // (wall patch, grain ID), sorted
  for (int k = 0; k < nprop; k++) {
    const int u = order[k];
    if (k > 0 && all[3 * order[k - 1]] == all[3 * u]) continue;
    add_to_wall(all[3 * u], -static_cast<int>(all[3 * u + 2]), &all_anchor[3 * u]);
    winners.emplace_back(all[3 * u], all[3 * u + 1]);
  }
  for (const auto &p : proposals)
    if (std::binary_search(winners.begin(), winners.end(), std::make_pair(p.w, static_cast<long long>(tag[p.i]))))
      apply_won(p);
  return static_cast<bigint>(winners.size());
}

// the grain side of a won transfer (dir +1: the grain patch donates) and the contact memory
void FixTriboWall::apply_won(const Proposal &p)
{
  tribo->apply_wall_transfer(p.i, p.a, p.dir);
  mem[p.i][2 * p.part] = p.w;
  mem[p.i][2 * p.part + 1] = p.a;
}

/* ----------------------------------------------------------------------
   phase 3: wall electrostatics on owned grains
------------------------------------------------------------------------- */

void FixTriboWall::compute_forces(int vflag)
{
  v_init(vflag);
  for (double &v : flocal) v = 0.0;
  if (!electrostatics) return;
  if (grounded) image_forces();
  else wall_patch_forces();
}

double FixTriboWall::cutoff_of(double radius) const
{
  return coulomb.cutoff(radius, radius);
}

// Plummer softening length^2 of grain i's patches (tribo_coulomb.h: the same softened laws as
// pair coul/patch, hard: F = k_e q q' r / (r^2 + eps^2)^(3/2))
double FixTriboWall::soften2_of(double radius) const
{
  const double eps = coulomb.softening(radius, radius);
  return eps * eps;
}

// the force f on grain i's patch at xa from the wall point source (the image's midpoint, or a
// wall patch): to the grain's force and torque and, with fix_modify virial yes, f (x) (x_i - source)
// to the virial (the grain as a rigid body, as pair coul/patch's virial; docs/fix_tribo_wall.md)
void FixTriboWall::add_patch_force(int i, const double *xa, const double *f, const double *source)
{
  double **x = atom->x;
  double **fa = atom->f;
  double **torque = atom->torque;
  const double r[3] = {xa[0] - x[i][0], xa[1] - x[i][1], xa[2] - x[i][2]};
  for (int d = 0; d < 3; d++) {
    fa[i][d] += f[d];
    flocal[d] += f[d];
  }
  torque[i][0] += r[1] * f[2] - r[2] * f[1];
  torque[i][1] += r[2] * f[0] - r[0] * f[2];
  torque[i][2] += r[0] * f[1] - r[1] * f[0];
  if (vflag_either) {
    const double del[3] = {x[i][0] - source[0], x[i][1] - source[1], x[i][2] - source[2]};
    double v[6];
    virial_term(f, del, v);    // (force, separation), as LAMMPS' wall fixes
    v_tally(i, v);
  }
}

// grounded wall (docs/model.md, "Charged walls"): image -q across the tangent plane at the nearest wall
// point, at distance 2h; force k_e q (-q) / (2h)^2 along the normal, i.e. towards the wall
void FixTriboWall::image_forces()
{
  double **x = atom->x;
  const double *radius = atom->radius;
  const int *mask = atom->mask;
  std::vector<double> xa, qa;
  for (int i = 0; i < atom->nlocal; i++) {
    if (!(mask[i] & groupbit)) continue;
    const GrainPatches grain = tribo->grain_patches(i);    // one view per grain (a virtual call)
    if (grain.n == 0) continue;
    const double rc = cutoff_of(radius[i]), eps2 = soften2_of(radius[i]);
    kernel.eps = std::sqrt(eps2);
    WallContact pc;
    // every patch is at least h_centre - R from the wall: skip grains whose images are all beyond r_cut
    if (!surface->nearest(x[i], 0.5 * rc + radius[i], pc)) continue;
    charged_patches(i, grain, xa, qa);
    for (size_t a = 0; a < qa.size(); a++) {
      WallContact p;
      // point charges: a patch at or beyond the wall (overlap) has no image outside the metal
      // and is skipped; softened charges pass continuously through h = 0 (where the geometry
      // gives distances beyond the wall: the cylinder; a region wall ends at h = 0)
      if (!surface->nearest(&xa[3 * a], 0.5 * rc, p) || (eps2 == 0.0 && p.h <= 0.0)) continue;
      const double dist = 2.0 * p.h;
      if (std::fabs(dist) >= rc) continue;
      const double q = qa[a];
      double energy;
      const double fs = kernel.force_scale(dist * dist, -q * q, rc, energy);
      const double f[3] = {fs * dist * p.n[0], fs * dist * p.n[1], fs * dist * p.n[2]};
      add_patch_force(i, &xa[3 * a], f, p.at);    // (the wall point: midway to the image)
      flocal[3] += 0.5 * energy;    // the image moves with the charge: half the pair energy
    }
  }
}

// world positions (xa, 3 per patch) and charges (qa) of the charged patches of grain i, whose
// view is `grain`
void FixTriboWall::charged_patches(int i, const GrainPatches &grain, std::vector<double> &xa,
                                   std::vector<double> &qa) const
{
  double **x = atom->x;
  const double ri = atom->radius[i];
  const double dq = tribo->charging_rule().dq;
  xa.clear();
  qa.clear();
  for (int k = 0; k < grain.n; k++) {
    if (grain.count[k] == 0) continue;
    double g[3];
    quat_rotate(grain.quat, &grain.generators[3 * k], g);
    for (int d = 0; d < 3; d++) xa.push_back(x[i][d] + ri * g[d]);
    qa.push_back(grain.count[k] * dq);
  }
}

// insulating wall: charged wall patches (at their centres, turning with the wall) act on the
// charged grain patches within r_cut; the charged wall patches are binned on a grid of cell
// size max(r_cut + R) over this rank's grains, so each grain visits only nearby cells
void FixTriboWall::wall_patch_forces()
{
  const double dq = tribo->charging_rule().dq;
  std::vector<double> wx, wq;
  for (const auto &[key, patch] : charged) {
    double p[3];
    surface->patch_position(key, patch.anchor, p);
    wx.insert(wx.end(), p, p + 3);
    wq.push_back(patch.count * dq);
  }
  const int nw = static_cast<int>(wq.size());
  if (nw == 0) return;

  double **x = atom->x;
  const double *radius = atom->radius;
  const int *mask = atom->mask;
  // the grains' patch views, taken once per grain (a virtual call each): n = 0 outside the group
  const int nlocal = atom->nlocal;
  std::vector<GrainPatches> grains(nlocal);
  double reach = 0.0;
  for (int i = 0; i < nlocal; i++) {
    grains[i] = (mask[i] & groupbit) ? tribo->grain_patches(i) : GrainPatches{0, nullptr, nullptr, nullptr, nullptr};
    if (grains[i].n > 0) reach = std::max(reach, cutoff_of(radius[i]) + radius[i]);
  }
  if (reach == 0.0) return;

  // grid over the bounding box of the charged wall patches
  double lo[3], hi[3];
  for (int d = 0; d < 3; d++) lo[d] = hi[d] = wx[d];
  for (int k = 1; k < nw; k++)
    for (int d = 0; d < 3; d++) {
      lo[d] = std::min(lo[d], wx[3 * k + d]);
      hi[d] = std::max(hi[d], wx[3 * k + d]);
    }
  double cell = reach;
  int nc[3];
  for (;;) {
    for (int d = 0; d < 3; d++) nc[d] = 1 + static_cast<int>((hi[d] - lo[d]) / cell);
    if (static_cast<double>(nc[0]) * nc[1] * nc[2] <= MAX_GRID_CELLS) break;
    cell *= 2.0;
  }
  auto cell_index = [&](const double *p, int d) {
    return std::min(nc[d] - 1, std::max(0, static_cast<int>((p[d] - lo[d]) / cell)));
  };
  std::vector<int> start(nc[0] * nc[1] * nc[2] + 1, 0), sorted(nw);
  std::vector<int> home(nw);
  for (int k = 0; k < nw; k++) {
    const double *p = &wx[3 * k];
    home[k] = (cell_index(p, 2) * nc[1] + cell_index(p, 1)) * nc[0] + cell_index(p, 0);
    start[home[k] + 1]++;
  }
  for (size_t c = 1; c < start.size(); c++) start[c] += start[c - 1];
  {
    std::vector<int> fill(start.begin(), start.end() - 1);
    for (int k = 0; k < nw; k++) sorted[fill[home[k]]++] = k;
  }

  std::vector<double> xa, qa;
  for (int i = 0; i < nlocal; i++) {
    if (grains[i].n == 0) continue;
    const double rc = cutoff_of(radius[i]), rc2 = rc * rc, eps2 = soften2_of(radius[i]);
    kernel.eps = std::sqrt(eps2);
    const double ri = rc + radius[i];
    int clo[3], chi[3];
    bool outside = false;
    for (int d = 0; d < 3; d++) {
      clo[d] = static_cast<int>(std::floor((x[i][d] - ri - lo[d]) / cell));
      chi[d] = static_cast<int>(std::floor((x[i][d] + ri - lo[d]) / cell));
      if (chi[d] < 0 || clo[d] >= nc[d]) outside = true;
      clo[d] = std::max(clo[d], 0);
      chi[d] = std::min(chi[d], nc[d] - 1);
    }
    if (outside) continue;
    charged_patches(i, grains[i], xa, qa);
    if (qa.empty()) continue;
    for (int cz = clo[2]; cz <= chi[2]; cz++)
      for (int cy = clo[1]; cy <= chi[1]; cy++)
        for (int cx = clo[0]; cx <= chi[0]; cx++) {
          const int c = (cz * nc[1] + cy) * nc[0] + cx;
          for (int s = start[c]; s < start[c + 1]; s++) {
            const int k = sorted[s];
            const double *pw = &wx[3 * k];
            for (size_t a = 0; a < qa.size(); a++) {
              const double r[3] = {xa[3 * a] - pw[0], xa[3 * a + 1] - pw[1], xa[3 * a + 2] - pw[2]};
              const double r2 = r[0] * r[0] + r[1] * r[1] + r[2] * r[2];
              if (r2 >= rc2 || r2 + eps2 == 0.0) continue;
              double energy;
              const double fs = kernel.force_scale(r2, qa[a] * wq[k], rc, energy);
              const double f[3] = {fs * r[0], fs * r[1], fs * r[2]};
              add_patch_force(i, &xa[3 * a], f, pw);
              flocal[3] += energy;
            }
          }
        }
  }
}

/* ----------------------------------------------------------------------
   global vector (docs/fix_tribo_wall.md):
   1 wall net charge, 2 grain net charge (group), 3 their sum, 4 grain-wall
   transfers, 5 grain-wall contacts, 6 wall patches, 7 mean wall patch area,
   8-10 wall electrostatic force on the grains, 11 its energy
------------------------------------------------------------------------- */

double FixTriboWall::compute_vector(int n)
{
  if (vector_step != update->ntimestep) {
    const double dq = tribo->charging_rule().dq;
    // integer counts summed in doubles are exact (< 2^53): grain + wall is exactly 0
    double local[6] = {0.0, static_cast<double>(ncontact_local), flocal[0], flocal[1], flocal[2], flocal[3]};
    for (int i = 0; i < atom->nlocal; i++) {
      if (!(atom->mask[i] & groupbit)) continue;
      const GrainPatches grain = tribo->grain_patches(i);
      for (int k = 0; k < grain.n; k++) local[0] += grain.count[k];
    }
    double global[6];
    MPI_Allreduce(local, global, 6, MPI_DOUBLE, MPI_SUM, world);
    double wall = 0.0;
    for (const auto &entry : charged) wall += entry.second.count;
    vector_cache = {wall * dq,
                    global[0] * dq,
                    (wall + global[0]) * dq,
                    static_cast<double>(ntransfer_total),
                    global[1],
                    static_cast<double>(cylinder ? surface->npatch() : static_cast<long long>(charged.size())),
                    surface->mean_patch_area(),
                    global[2],
                    global[3],
                    global[4],
                    global[5]};
    vector_step = update->ntimestep;
  }
  return vector_cache[n];
}

double FixTriboWall::compute_scalar()
{
  return compute_vector(SIZE_VECTOR - 1);
}

/* ----------------------------------------------------------------------
   global array, one row per wall patch: 1 charge, 2 donor flag, 3-5 world position of its
   centre (turning with the wall), 6 area
------------------------------------------------------------------------- */

double FixTriboWall::compute_array(int row, int col)
{
  if (col == 0) return wall_count(row) * tribo->charging_rule().dq;
  if (col == 1) return wall_donor(row);
  if (col == 5) return surface->patch_area(row);
  const double no_anchor[3] = {0.0, 0.0, 0.0};
  double x[3];
  surface->patch_position(row, no_anchor, x);
  return x[col - 2];
}

/* ----------------------------------------------------------------------
   per-atom contact memory: migrates and is saved in restarts
------------------------------------------------------------------------- */

void FixTriboWall::grow_arrays(int nmax)
{
  memory->grow(mem, nmax, nmem, "tribo/wall:mem");
}

void FixTriboWall::copy_arrays(int i, int j, int)
{
  for (int k = 0; k < nmem; k++) mem[j][k] = mem[i][k];
}

void FixTriboWall::set_arrays(int i)
{
  for (int k = 0; k < nmem; k++) mem[i][k] = -1;
}

int FixTriboWall::pack_exchange(int i, double *buf)
{
  for (int k = 0; k < nmem; k++) buf[k] = ubuf(mem[i][k]).d;
  return nmem;
}

int FixTriboWall::unpack_exchange(int i, double *buf)
{
  for (int k = 0; k < nmem; k++) mem[i][k] = (bigint) ubuf(buf[k]).i;
  return nmem;
}

int FixTriboWall::pack_restart(int i, double *buf)
{
  buf[0] = nmem + 1;
  for (int k = 0; k < nmem; k++) buf[1 + k] = ubuf(mem[i][k]).d;
  return nmem + 1;
}

void FixTriboWall::unpack_restart(int nlocal, int nth)
{
  double **extra = atom->extra;
  int m = 0;
  for (int k = 0; k < nth; k++) m += static_cast<int>(extra[nlocal][m]);
  m++;
  for (int k = 0; k < nmem; k++) mem[nlocal][k] = (bigint) ubuf(extra[nlocal][m + k]).i;
}

int FixTriboWall::size_restart(int)
{
  return nmem + 1;
}

int FixTriboWall::maxsize_restart()
{
  return nmem + 1;
}

/* ----------------------------------------------------------------------
   global restart: transfer total, wall size and seed, wall patch counts
------------------------------------------------------------------------- */

void FixTriboWall::write_restart(FILE *fp)
{
  if (comm->me != 0) return;
  // format, transfers, patch count (-1: region), seed, charged patches, then per charged
  // patch: key, count, anchor (3); keys < 2^63 travel as two exact halves
  std::vector<double> list = {RESTART_FORMAT, static_cast<double>(ntransfer_total),
                              static_cast<double>(surface->npatch()), static_cast<double>(seed),
                              static_cast<double>(charged.size())};
  for (const auto &[key, patch] : charged) {
    list.push_back(static_cast<double>(key >> 32));
    list.push_back(static_cast<double>(key & 0xffffffffLL));
    list.push_back(patch.count);
    list.insert(list.end(), patch.anchor, patch.anchor + 3);
  }
  int size = static_cast<int>(list.size() * sizeof(double));
  fwrite(&size, sizeof(int), 1, fp);
  fwrite(list.data(), sizeof(double), list.size(), fp);
}

void FixTriboWall::restart(char *buf)
{
  auto *list = reinterpret_cast<double *>(buf);
  if (list[0] != RESTART_FORMAT)
    error->all(FLERR, "Fix tribo/wall: the restart file was written by an earlier version of the fix "
               "and cannot be read by this one");
  const long long n = static_cast<long long>(list[2]);
  if (n != surface->npatch())
    error->all(FLERR, "Fix tribo/wall: restart file has {} wall patches, this fix {}: use the same "
               "wall geometry and patch_area", n, surface->npatch());
  if (static_cast<bigint>(list[3]) != seed && comm->me == 0)
    error->warning(FLERR, "Fix tribo/wall: seed differs from the restart file; wall donors change");
  ntransfer_total = static_cast<bigint>(list[1]);
  charged.clear();
  const long long ncharged = static_cast<long long>(list[4]);
  const double *entry = list + 5;
  for (long long k = 0; k < ncharged; k++, entry += 6) {
    const long long key = (static_cast<long long>(entry[0]) << 32) | static_cast<long long>(entry[1]);
    charged[key] = WallPatch{static_cast<int>(entry[2]), {entry[3], entry[4], entry[5]}};
  }
}

double FixTriboWall::memory_usage()
{
  return static_cast<double>(atom->nmax) * nmem * sizeof(bigint) +
      static_cast<double>(charged.size()) * (sizeof(WallPatch) + 4 * sizeof(void *));
}
