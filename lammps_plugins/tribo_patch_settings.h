/* ----------------------------------------------------------------------
   Keywords of fix tribo/patch (docs/fix_tribo_patch.md, "Syntax"), parsed
   into plain settings in one LAMMPS-free place; the fix adds only what
   needs LAMMPS (the default charge quantum in the deck's units, files).
------------------------------------------------------------------------- */

#ifndef TRIBODEM_TRIBO_PATCH_SETTINGS_H
#define TRIBODEM_TRIBO_PATCH_SETTINGS_H

#include "tribo_contact_memory.h"    // MAX_CONTACTS
#include "tribo_transfer.h"

#include <string>
#include <vector>

namespace TriboDEM {

// Bounds of the per-grain counts (docs/fix_tribo_patch.md, "Syntax"): every per-atom array is this
// wide and patch placement costs ~n^2 per grain, so an input cannot make either unbounded.
constexpr int MAX_PATCHES = 4096;        // patches of one grain (npatch, npatch/type, npatch/area nmax)
constexpr int MAX_QUANTA = 1000000000;   // quanta of a saturated patch (qmax_count, qmax / dq)

struct PatchSettings {
  int npatch = 8;                  // patches of a grain of a type without npatch/type
  std::vector<int> npatch_type;    // per atom type 1..ntypes (index 0 unused; 0: npatch)
  double patch_area = 0.0;         // > 0: patches from the grain's area (npatch/area)
  int area_nmax = 0;               // most patches per grain with npatch/area
  double p = 0.5;                  // donor probability
  double dq = 0.0;                 // charge quantum (0: not given, the fix's default applies)
  int cap = 10;                    // saturation as a transfer count (qmax_count)
  double qmax = 0.0;               // saturation as a charge (qmax; 0: given as a count)
  double d0 = 0.5;                 // minimum generator distance / ideal spacing
  int rule = RULE_ONSET;
  long long seed = 1;
  bool presaturate = false;
  bool electrostatics = true;
  int maxcontact = 32;
  std::string logfile;
  bool log_contacts = false;

  // width of the per-patch arrays: the largest patch count a grain can have
  int max_patches() const;
  // patch count of a grain of this type (npatch/type, npatch)
  int patches_of_type(int type) const { return npatch_type[type] > 0 ? npatch_type[type] : npatch; }
  // the distinct patch counts in use, sampled for npatch/area (for the d0 feasibility check)
  std::vector<int> counts_in_use() const;
};

// Parses the keywords arg[0 .. narg) for ntypes atom types. Returns "" or one line naming the
// keyword and its allowed values.
std::string parse_patch_settings(PatchSettings &s, int narg, const char *const *arg, int ntypes);

// The cap once dq is known: qmax (if given) as a whole number of quanta. Returns "" or an error;
// warning: set when qmax / dq is not a whole number.
std::string resolve_cap(PatchSettings &s, std::string &warning);

}    // namespace TriboDEM

#endif
