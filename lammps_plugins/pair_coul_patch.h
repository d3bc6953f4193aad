/* -*- c++ -*- ----------------------------------------------------------
   pair coul/patch: Coulomb forces between charged surface patches of
   grains (physics.md section 3, "Electrostatics"; docs/pair_coul_patch.md).
   Patch positions and charges come from fix tribo/patch.
------------------------------------------------------------------------- */

#ifndef LMP_PAIR_COUL_PATCH_H
#define LMP_PAIR_COUL_PATCH_H

#include "pair.h"

#include "tribo_coulomb.h"

#include <string>
#include <vector>

namespace LAMMPS_NS {

class PairCoulPatch : public Pair {
 public:
  PairCoulPatch(class LAMMPS *);
  ~PairCoulPatch() override;
  void compute(int, int) override;
  void settings(int, char **) override;
  void coeff(int, char **) override;
  void init_style() override;
  double init_one(int, int) override;
  double single(int, int, int, int, double, double, double, double &) override;
  int pack_reverse_comm(int, int, double *) override;
  void unpack_reverse_comm(int, int *, double *) override;
  const std::string &fix_id() const { return fixid; }

 private:
  std::string fixid;
  class FixTriboPatch *fix;
  TriboDEM::CoulombKernel kernel;
  double rcut;           // absolute patch cut-off (rcut), or
  double rcut_factor;    // cut-off per grain pair = factor * (R_i + R_j) (rcut/diameter)
  std::vector<double> maxrad;    // largest radius per type (neighbour cut-off)

  // multi-rate update (every K)
  int every;
  bigint last_refresh;
  int maxheld;
  double **fnew;              // force (3) and torque (3) per atom being computed
  double held_energy;
  bigint nstale;
  void multirate_compute();
  void measure_staleness(int nlocal, double **held);
  template <class Sink> double loop_pairs(int newton_pair, Sink &&sink);
  double accumulate(double **f, double **torque, int newton_pair);
  double accumulate_rows(int newton_pair);

  void allocate();
  double pair_cutoff(double radi, double radj) const
  {
    return rcut_factor > 0.0 ? rcut_factor * (radi + radj) : rcut;
  }
  // sum of all patch-pair interactions of grains i and j: force on i, torques, energy
  template <int STYLE>
  double grain_pair(int i, int j, double rc, double *fi, double *ti, double *tj) const;
  double grain_pair_dispatch(int i, int j, double rc, double *fi, double *ti, double *tj) const;
};

}    // namespace LAMMPS_NS

#endif
