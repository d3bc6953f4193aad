/* ----------------------------------------------------------------------
   Coulomb settings of the patch charges (docs/model.md, "Electrostatics"):
   the law (hard, shifted or screened cut-off), the cut-off radius and the
   Plummer softening, parsed in ONE place for every style that applies
   patch Coulomb forces (pair coul/patch, fix tribo/wall). No LAMMPS
   dependency: the caller turns an error text into its own error call.

   Keywords (docs/pair_coul_patch.md):
     cutoff hard | shifted | screened LAMBDA
     rcut RC | rcut/diameter F        (RC distance, or F x (R_i + R_j))
     soften EPS | soften/radius F     (EPS distance, or F x (R_i + R_j)/2)
   `screened` replaces the earlier `yukawa`, which LAMMPS' pair hybrid
   parser takes for the name of pair style yukawa.
------------------------------------------------------------------------- */

#ifndef TRIBODEM_TRIBO_COULOMB_SETTINGS_H
#define TRIBODEM_TRIBO_COULOMB_SETTINGS_H

#include "tribo_coulomb.h"

#include <string>

namespace TriboDEM {

struct CoulombSettings {
  int law = CUT_HARD;          // CoulombCutoff
  double lambda = 0.0;         // screening length (CUT_YUKAWA)
  double rcut = 0.0;           // absolute cut-off, or
  double rcut_factor = 1.0;    // cut-off = factor x (R_i + R_j)
  double soften = 0.0;         // absolute softening length, or
  double soften_factor = 0.0;  // softening = factor x (R_i + R_j) / 2
  // which keyword set the cut-off and the softening (0: none yet): the other of each pair is then
  // refused, where the later would silently win
  int rcut_keyword = 0, soften_keyword = 0;

  double cutoff(double radi, double radj) const
  {
    return rcut_factor > 0.0 ? rcut_factor * (radi + radj) : rcut;
  }
  double softening(double radi, double radj) const
  {
    return soften_factor > 0.0 ? 0.5 * soften_factor * (radi + radj) : soften;
  }
  bool softened() const { return soften > 0.0 || soften_factor > 0.0; }
};

// the keywords parse_coulomb_keyword() understands, for "allowed: ..." messages
extern const char *const COULOMB_KEYWORDS;

// Parses the Coulomb keyword at arg[iarg] into s. Returns the number of words consumed,
// 0 when arg[iarg] is not a Coulomb keyword, -1 on a bad value (error then holds one line
// naming the keyword and the allowed values).
int parse_coulomb_keyword(CoulombSettings &s, int narg, const char *const *arg, int iarg,
                          std::string &error);

}    // namespace TriboDEM

#endif
