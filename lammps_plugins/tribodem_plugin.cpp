/* ----------------------------------------------------------------------
   One plugin file registering every tribodem style (pattern of LAMMPS'
   examples/plugins/morse2plugin.cpp). LAMMPS loads it automatically when the
   folder is on LAMMPS_PLUGIN_PATH (the file name ends in "plugin.so").
------------------------------------------------------------------------- */

#include "lammpsplugin.h"

#include "error.h"
#include "fix.h"
#include "lammps.h"
#include "pair.h"

#include <cstring>
#include <string>

#include "fix_coul_patch_hold.h"
#include "fix_tribo_condenser.h"
#include "fix_tribo_patch.h"
#include "fix_tribo_trapped.h"
#include "fix_tribo_wall.h"
#include "pair_cohesion_bond.h"
#include "pair_coul_patch.h"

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
  // The styles use LAMMPS' classes directly (their layout is the headers' they were compiled
  // with): loaded into another LAMMPS version they could crash, so they refuse to load
  // (docs/cluster.md). LAMMPS' own plugin loader only warns.
  auto *instance = (LAMMPS *) lmp;
  if (std::strcmp(instance->version, LAMMPS_VERSION_STRING) != 0)
    instance->error->all(FLERR,
                         std::string("tribodemplugin.so was built against LAMMPS version ") +
                             LAMMPS_VERSION_STRING + " but this is LAMMPS version " + instance->version +
                             ": rebuild the plugins against this LAMMPS' headers (docs/cluster.md)");
  auto register_plugin = (lammpsplugin_regfunc) regfunc;
  lammpsplugin_t plugin;
  plugin.version = LAMMPS_VERSION_STRING;
  plugin.author = "tribodem developers";
  plugin.handle = handle;
  auto add = [&](const char *style, const char *name, const char *info) {
    plugin.style = style;
    plugin.name = name;
    plugin.info = info;
    (*register_plugin)(&plugin, lmp);
  };

  plugin.creator.v1 = (lammpsplugin_factory1 *) &create_pair<PairCohesionBond>;
  add("pair", "cohesion/bond", "Bond-number cohesion between grains (tribodem)");
  plugin.creator.v1 = (lammpsplugin_factory1 *) &create_pair<PairCoulPatch>;
  add("pair", "coul/patch", "Coulomb forces between charged surface patches of grains (tribodem)");
  plugin.creator.v2 = (lammpsplugin_factory2 *) &create_fix<FixTriboPatch>;
  add("fix", "tribo/patch", "Patch-model triboelectric charging of grains (tribodem)");
  plugin.creator.v2 = (lammpsplugin_factory2 *) &create_fix<FixCoulPatchHold>;
  add("fix", "COUL/PATCH/HOLD", "internal: held forces of pair coul/patch's multi-rate update (tribodem)");
  plugin.creator.v2 = (lammpsplugin_factory2 *) &create_fix<FixTriboCondenser>;
  add("fix", "tribo/condenser", "Condenser (work-function) charging of grains and walls, charges in q (tribodem)");
  plugin.creator.v2 = (lammpsplugin_factory2 *) &create_fix<FixTriboTrapped>;
  add("fix", "tribo/trapped", "Trapped-electron charging of grains, charges in q (tribodem)");
  plugin.creator.v2 = (lammpsplugin_factory2 *) &create_fix<FixTriboWall>;
  add("fix", "tribo/wall", "Charged container walls (wall patches, image charges) for tribo/patch grains (tribodem)");
}
