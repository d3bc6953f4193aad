/* ----------------------------------------------------------------------
   pair_style cohesion/bond: Bond-number cohesion between grains
   (tribodem, docs/model.md, "Cohesion"; doc page docs/pair_cohesion_bond.md).
------------------------------------------------------------------------- */

#ifndef LMP_PAIR_COHESION_BOND_H
#define LMP_PAIR_COHESION_BOND_H

#include "pair.h"

#include <vector>

namespace LAMMPS_NS {

/* The force law alone, with plain inputs and outputs, so that it can be read and checked
   without the neighbour loop (same split as GRANULAR's granular_model).
   docs/model.md, "Cohesion", with delta the surface separation and n the unit vector j -> i:
     F(delta) = F0 ((delta/R)^2 - 1)   0 <= delta <= R
              = -F0                    delta < 0 (overlap: constant, maximum attraction)
              = 0                      delta > R
   The energy is the one whose derivative is this force, zero at and beyond the range:
     U(delta) = int_delta^R F(d) dd
              = F0 (delta - delta^3 / (3 R^2) - 2 R / 3)   0 <= delta <= R
              = F0 (delta - 2 R / 3)                       delta < 0 */
struct CohesionBondLaw {
  double F0;       // attraction at contact (force units), >= 0
  double range;    // surface-to-surface reach R (length units), >= 0

  struct Result {
    double force;     // component along n; negative = attraction
    double energy;    // U(delta), <= 0
  };

  Result force_energy(double delta) const
  {
    if (delta > range) return {0.0, 0.0};
    // delta == 0 belongs here too: both branches agree there, and range == 0 needs no division
    if (delta <= 0.0) return {-F0, F0 * (delta - 2.0 * range / 3.0)};
    const double s = delta / range;
    return {F0 * (s * s - 1.0), F0 * (delta * (1.0 - s * s / 3.0) - 2.0 * range / 3.0)};
  }
};

class PairCohesionBond : public Pair {
 public:
  PairCohesionBond(class LAMMPS *);
  ~PairCohesionBond() override;

  void compute(int, int) override;
  void settings(int, char **) override;
  void coeff(int, char **) override;
  void init_style() override;
  double init_one(int, int) override;
  double single(int, int, int, int, double, double, double, double &) override;

  void write_restart(FILE *) override;
  void read_restart(FILE *) override;
  void write_restart_settings(FILE *) override;
  void read_restart_settings(FILE *) override;
  void write_data(FILE *) override;
  void write_data_all(FILE *) override;
  double memory_usage() override;

 protected:
  double rmax_user;    // `rmax` keyword: radius assumed at least for every type
  double **F0;         // per type pair: attraction at contact
  double **range;      // per type pair: cohesion range R
  std::vector<double> maxrad;    // per type: largest grain radius present or announced (init_style)

  void allocate();
  CohesionBondLaw law(int itype, int jtype) const { return {F0[itype][jtype], range[itype][jtype]}; }
};

}    // namespace LAMMPS_NS

#endif
