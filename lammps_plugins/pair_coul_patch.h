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
  double memory_usage() override;
  void unpack_reverse_comm(int, int *, double *) override;
  const std::string &fix_id() const { return fixid; }

 private:
  std::string fixid;
  class FixTriboPatch *fix;
  TriboDEM::CoulombKernel kernel;
  double rcut;           // absolute patch cut-off (rcut), or
  double rcut_factor;    // cut-off per grain pair = factor * (R_i + R_j) (rcut/diameter)
  double soften_eps;     // Plummer softening length (soften), or
  double soften_factor;  // softening per grain pair = factor * (R_i + R_j) / 2 (soften/radius)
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

  // Patch-pair batch of one grain i (see the .cpp header): candidate patch pairs of i with
  // its neighbours, compacted to those within r_cut, then one branch-free kernel loop.
  struct PairTerms {
    double rc, eps2;
    TriboDEM::ShiftTerms shift;
  };
  struct Batch {
    int cap = 0;                         // entries
    std::vector<double> dstore;          // the double arrays below, staggered by a cache line
    std::vector<int> istore;             // (same-set conflicts in L1 otherwise)
    int *ib;                             // per entry: patch b (fix's charged-patch index)
    double *r2, *fs, *e;                 // squared distance; kernel per unit k_e q_a q_b
    // per row (one patch a of grain i, entries rfirst[r] .. rfirst[r+1]-1): a, partner grain
    int *ra, *rj, *rfirst;
    // per grain pair (entries first[g] .. first[g+1]-1): softening^2, shift terms
    std::vector<int> first;
    std::vector<double> eps2;
    std::vector<TriboDEM::ShiftTerms> shift;
    std::vector<int> ca, cb;             // candidate patches of one grain pair
    void reserve(int entries, int maxpatch);
  } batch;
  std::vector<double> fpx, fpy, fpz;     // force per charged patch (owned + ghost grains)
  // the fix's charged patches packed per patch (x, y, z, q): one grain's patches are adjacent
  // cache lines, which the pair loop prefetches for the neighbours in reach
  struct Patch {
    double x, y, z, q;
  };
  std::vector<Patch> pp;
  bigint pp_step;
  std::vector<int> jreach;    // neighbours of one grain within reach
  void gather_patches();

  PairTerms pair_terms(double radi, double radj) const;
  int collect(int i, int j, const PairTerms &t, int n, int g, int &nr);
  template <int STYLE, bool SOFT> void evaluate(int ng, int n);
  template <int STYLE, bool SOFT> double loop_pairs(int newton_pair);
  double scatter(int i, int nr, int n, int newton_pair);
  template <class Fn> void with_kernel(Fn &&fn) const;
  double patch_forces(int newton_pair);
  void patch_forces_to_grains(int ngrains, double **f, double **t, int toff) const;

  void allocate();
  double pair_cutoff(double radi, double radj) const
  {
    return rcut_factor > 0.0 ? rcut_factor * (radi + radj) : rcut;
  }
};

}    // namespace LAMMPS_NS

#endif
