/* ----------------------------------------------------------------------
   One plugin file registering every tribodem style (pattern of LAMMPS'
   examples/plugins/morse2plugin.cpp). LAMMPS loads it automatically when the
   folder is on LAMMPS_PLUGIN_PATH (the file name ends in "plugin.so").
------------------------------------------------------------------------- */

#include "lammpsplugin.h"

#include "fix.h"
#include "lammps.h"
#include "pair.h"

#include "pair_cohesion_bond.h"
#if __has_include("pair_coul_patch.h")
#include "pair_coul_patch.h"
#define TRIBODEM_HAVE_COUL_PATCH
#endif
#if __has_include("fix_tribo_patch.h")
#include "fix_tribo_patch.h"
#define TRIBODEM_HAVE_TRIBO_PATCH
#endif
#if __has_include("fix_tribo_wall.h")
#include "fix_tribo_wall.h"
#define TRIBODEM_HAVE_TRIBO_WALL
#endif

using namespace LAMMPS_NS;

namespace {
template <class PairStyle> Pair *create_pair(LAMMPS *lmp)
{
  return new PairStyle(lmp);
}
template <class FixStyle> Fix *create_fix(LAMMPS *lmp, int narg, char **arg)
{
  return new FixStyle(lmp, narg, arg);
}
}    // namespace

extern "C" void lammpsplugin_init(void *lmp, void *handle, void *regfunc)
{
  auto register_plugin = (lammpsplugin_regfunc) regfunc;
  lammpsplugin_t plugin;
  plugin.version = LAMMPS_VERSION_STRING;
  plugin.author = "tribodem developers";
  plugin.handle = handle;

  plugin.style = "pair";
  plugin.name = "cohesion/bond";
  plugin.info = "Bond-number cohesion between grains (tribodem)";
  plugin.creator.v1 = (lammpsplugin_factory1 *) &create_pair<PairCohesionBond>;
  (*register_plugin)(&plugin, lmp);

#ifdef TRIBODEM_HAVE_COUL_PATCH
  plugin.style = "pair";
  plugin.name = "coul/patch";
  plugin.info = "Coulomb forces between charged surface patches of grains (tribodem)";
  plugin.creator.v1 = (lammpsplugin_factory1 *) &create_pair<PairCoulPatch>;
  (*register_plugin)(&plugin, lmp);
#endif
#ifdef TRIBODEM_HAVE_TRIBO_PATCH
  plugin.style = "fix";
  plugin.name = "tribo/patch";
  plugin.info = "Patch-model triboelectric charging of grains (tribodem)";
  plugin.creator.v2 = (lammpsplugin_factory2 *) &create_fix<FixTriboPatch>;
  (*register_plugin)(&plugin, lmp);
#endif
#ifdef TRIBODEM_HAVE_TRIBO_WALL
  plugin.style = "fix";
  plugin.name = "tribo/wall";
  plugin.info = "Charged container walls (wall patches, image charges) for tribo/patch grains (tribodem)";
  plugin.creator.v2 = (lammpsplugin_factory2 *) &create_fix<FixTriboWall>;
  (*register_plugin)(&plugin, lmp);
#endif
}
