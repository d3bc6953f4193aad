/* -*- c++ -*- ----------------------------------------------------------
   fix tribo/condenser: work-function (condenser) charging of grains and
   walls (docs/model.md, "Condenser model"; docs/fix_tribo_condenser.md).
------------------------------------------------------------------------- */

#ifndef LMP_FIX_TRIBO_CONDENSER_H
#define LMP_FIX_TRIBO_CONDENSER_H

#include "tribo_charge_fix.h"

namespace LAMMPS_NS {

class FixTriboCondenser : public FixTriboCharge {
 public:
  FixTriboCondenser(class LAMMPS *, int, char **);

 protected:
  void init_grain(int i) override;
  bool decide(int i, int j, double remembered, double &keep, double *inc_i, double *inc_j) override;
  void apply(int i, const double *d) override;
  int wall_contacts(int i, int w, const TriboDEM::WallContact *c, int n, double &gained) override;
  double grain_charge(int i) const override;
  double charge_unit() const override { return 1.0; }
  std::vector<double> restart_values() const override;

 private:
  std::vector<double> phi;    // work function per type (eV), index 0 unused
  double phi_wall;            // work function of the walls (eV)
  bool phi_wall_set;
  double z0;                  // tunnelling gap (deck distance units)
  double volt;                // 1 V in the deck's energy / charge units
};

}    // namespace LAMMPS_NS

#endif
