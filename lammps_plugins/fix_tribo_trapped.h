/* -*- c++ -*- ----------------------------------------------------------
   fix tribo/trapped: trapped-electron charging of grains (docs/model.md,
   "Trapped-electron model"; docs/fix_tribo_trapped.md).
------------------------------------------------------------------------- */

#ifndef LMP_FIX_TRIBO_TRAPPED_H
#define LMP_FIX_TRIBO_TRAPPED_H

#include "tribo_charge_fix.h"

namespace LAMMPS_NS {

class FixTriboTrapped : public FixTriboCharge {
 public:
  FixTriboTrapped(class LAMMPS *, int, char **);

 protected:
  void init_grain(int i) override;
  void settle_new_grains() override;
  bool decide(int i, int j, double remembered, double &keep, double *inc_i, double *inc_j) override;
  void apply(int i, const double *d) override;
  void restored(int i) override;
  double grain_charge(int i) const override;
  double charge_unit() const override { return e_q; }
  std::vector<double> restart_values() const override;

 private:
  std::vector<double> rho_h;    // high-energy electrons per area, per type (index 0 unused)
  double e_q;                   // charge of one packet (deck charge units)
};

}    // namespace LAMMPS_NS

#endif
