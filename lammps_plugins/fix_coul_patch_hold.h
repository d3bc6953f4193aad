/* -*- c++ -*- ----------------------------------------------------------
   fix COUL/PATCH/HOLD: internal per-atom store of pair coul/patch's held
   patch forces, torques, per-atom energies and virials (multi-rate update, docs/pair_coul_patch.md),
   created and deleted by the pair, migrating with the atoms (as pair
   granular keeps its history in an internal fix). Not for input decks.
------------------------------------------------------------------------- */

#ifndef LMP_FIX_COUL_PATCH_HOLD_H
#define LMP_FIX_COUL_PATCH_HOLD_H

#include "fix.h"

namespace LAMMPS_NS {

class FixCoulPatchHold : public Fix {
 public:
  // per grain: force (3), torque (3), per-atom energy, per-atom virial (6)
  static constexpr int ENERGY = 6, VIRIAL = 7, NVALUES = 13;
  FixCoulPatchHold(class LAMMPS *, int, char **);
  ~FixCoulPatchHold() override;
  int setmask() override { return 0; }
  void grow_arrays(int) override;
  void copy_arrays(int, int, int) override;
  void set_arrays(int) override;
  int pack_exchange(int, double *) override;
  int unpack_exchange(int, double *) override;
  double memory_usage() override;
  double **values() { return held; }

 private:
  double **held;
};

}    // namespace LAMMPS_NS

#endif
