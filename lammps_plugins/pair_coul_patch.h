/* -*- c++ -*- ----------------------------------------------------------
   pair coul/patch: Coulomb forces between charged surface patches of
   grains (docs/model.md, "Electrostatics"; docs/pair_coul_patch.md).
   Patch positions and charges come from fix tribo/patch.
------------------------------------------------------------------------- */

#ifndef LMP_PAIR_COUL_PATCH_H
#define LMP_PAIR_COUL_PATCH_H

#include "pair.h"

#include "tribo_coulomb.h"
#include "tribo_coulomb_settings.h"
#include "tribo_patch_kernel.h"
#include "tribo_patch_list.h"
#include "tribo_patch_view.h"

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
  void *extract(const char *, int &) override;

 private:
  std::string fixid;
  TriboDEM::PatchSource *patches;    // the charges (fix tribo/patch, tribo_patch_view.h)
  class FixCoulPatchHold *hold;       // held forces of the multi-rate update (internal fix)
  std::string hold_id;
  TriboDEM::CoulombKernel kernel;
  TriboDEM::CoulombSettings coulomb;    // law, cut-off and softening (tribo_coulomb_settings.h)
  double *atom_energy = nullptr;    // where pair_energy adds per-atom energies (eatom, enew or none)
  bool coul_off[4] = {false, false, false, false};    // by special bits: bonded pairs without patch forces
  void read_special_coul();
  std::vector<double> maxrad;    // largest radius per type (neighbour cut-off; tribo_radius_bound.h)
  double rmax_user;              // keyword rmax: the cut-off is sized for grains up to this radius

  // multi-rate update (every K)
  int every;
  bigint last_refresh;
  int maxheld;
  double **fnew;              // force (3) and torque (3) per atom being computed
  std::vector<double> enew;    // per-atom energy being computed (column 6 of the hold)
  double held_energy;    // the held forces' energy (on this rank), computed at every refresh
  double held_virial[6];    // and their virial (this rank's part)
  bool hold_peratom_virial;    // each refresh also holds per-atom virials (a compute asks for them)
  std::vector<double> vnew;    // per-atom virial being computed (6 per atom; columns HOLD_VIRIAL..)
  bool peratom_virial_computed() const;
  void held_virials(int newton_pair);
  // change of the held forces at a refresh (docs/pair_coul_patch.md, "Multi-rate update"):
  // RMS force change, at the last refresh and its mean over the run; means over the run of the
  // RMS torque change and of the largest grain's force and torque change
  enum { STALE_FORCE, STALE_TORQUE, STALE_FORCE_MAX, STALE_TORQUE_MAX, NSTALE };
  bigint nstale;
  double stale_last, stale_mean[NSTALE];
  void multirate_compute();
  double energy_of_held_forces(int newton_pair);
  void measure_staleness(int nlocal, double **held);

  // per-step patch data in blocks of LANES (tribo_patch_kernel.h): the charged patches of
  // grain i are blocks bstart[i] .. bstart[i+1]-1; the force on each patch in the same layout
  struct PairTerms {
    double rc, eps2;
    TriboDEM::ShiftTerms shift;
  };
  std::vector<TriboDEM::PatchBlock> blocks;
  std::vector<TriboDEM::ForceBlock> fblocks;
  std::vector<int> bstart;
  // the double kernel's code (init_style()): the widest vectors the CPU has, at most TRIBODEM_KERNEL
  enum class KernelPath { generic, avx2, avx512 };
  KernelPath kernel_path;
  KernelPath choose_kernel_path(const char *widest_allowed) const;
  static const char *kernel_name(KernelPath path);
  std::string kernel_note;    // the kernel line last written to the log
  bool mixed;         // keyword precision: mixed (float32 lanes, tribo_patch_rows.h) or double
  bool use_mixed;     // mixed asked for and possible here (init_style())
  std::vector<TriboDEM::PatchBlockF> blocks_f;    // the same patches as offsets from their centres
  std::vector<TriboDEM::ReachTerms> reach;    // neighbours of one grain within reach
  std::vector<TriboDEM::PairLaw> laws;        // their pair terms (reach[].law)
  std::vector<double> epair;                  // their pair energies
  std::vector<int> jreach;                    // their local indices
  TriboDEM::KernelScratch scratch;            // the portable kernel's work lists
  void gather_blocks();
  void gather_offsets();

  // the patch-pair list (tribo_patch_list.h): the pairs closer than r_cut + list_skin among the
  // charged patches numbered list_start (cp.start), at the positions list_x, list_y, list_z, of
  // grains of radii list_radius, built when LAMMPS' neighbour list was list_built
  enum ListChoice { LIST_AUTO, LIST_YES, LIST_NO };
  ListChoice list_wanted;    // keyword patchlist (not given: LIST_AUTO, the list with every 1)
  double skin_wanted;    // keyword patchlist/skin (< 0: the neighbour skin)
  bool use_list;         // the list may compute this run's forces (init_style())
  bool listing;          // it computes this step's (list_serves_step())
  bool list_all;         // the list names all patches, charged or not (list_points())
  double list_skin;
  // LAMMPS' neighbour list as seen: its build count, the step of its last build, the step seen
  struct NeighbourStamp {
    bigint ncalls = -1, lastcall = -1, step = -1;
  };
  NeighbourStamp list_built;
  std::vector<double> list_radius;
  bigint nlist_builds;
  // patchlist not given: whether the grains are charging (list_serves_step()); the charged
  // patches' starts at the previous force step, when LAMMPS' neighbour list was charged_seen;
  // whether they changed here since the last decision,
  // the decision (charging) and its step; the force steps computed without the list for it
  std::vector<int> charged_prev;
  NeighbourStamp charged_seen;
  bool changed_since_decision, charging;
  bigint decision_step, ncharging_steps;
  bigint owned_patches;    // the patches of the owned grains (counted after each neighbour build)
  bool charges_changed_here();
  bool list_serves_step();
  TriboDEM::PatchList plist;
  std::vector<TriboDEM::PairLaw> list_laws;     // the pair laws of the rows
  std::vector<TriboDEM::ListReach> list_reach;  // their list distances
  std::vector<int> list_start;
  std::vector<double> list_x, list_y, list_z;   // the patches' positions at the build (3 far entries after them)
  std::vector<int> patch_grain;                 // the grain of each patch (listed_energy)
  std::vector<TriboDEM::ListNeighbour> list_nbr;    // the build's neighbours of one grain
  std::vector<TriboDEM::PatchSlot> slots;       // this step's charged patches and their forces, then the idle one
  std::vector<int> slot_start;                  // grain i's: slots[slot_start[i] .. slot_start[i+1]-1]
  std::vector<double> elane;                    // the energy of each chunk lane (eflag)
  void gather_slots();
  int law_index(const TriboDEM::PairLaw &law);
  TriboDEM::PatchPoints list_points() const;
  NeighbourStamp neighbour_stamp() const;
  bool rebuilt_since(const NeighbourStamp &seen) const;
  bool list_by_default() const;
  bool patch_list_stale() const;
  void build_patch_list();
  int list_neighbours_of(int i);
  double listed_energy(int newton_pair);
  template <int STYLE, bool SOFT> double listed_forces(int newton_pair);

  PairTerms pair_terms(double radi, double radj) const;
  int reach_of(int i, const int *start, double extra = 0.0);
  using GrainKernel = void (*)(const TriboDEM::PatchBlock *, TriboDEM::ForceBlock *, int, int,
                              const TriboDEM::ReachTerms *, int, double, double, double *,
                              TriboDEM::KernelScratch &);
  template <int STYLE, bool SOFT, bool EFLAG> GrainKernel kernel_for() const;
  using MixedKernel = void (*)(const TriboDEM::PatchBlockF *, TriboDEM::ForceBlock *, int, int, const double *,
                               const TriboDEM::ReachTerms *, int, double, double *);
  template <int STYLE, bool SOFT, bool EFLAG> MixedKernel mixed_kernel_for() const;
  template <class Fn> double for_grains_in_reach(int newton_pair, Fn &&grain_forces);
  template <int STYLE, bool SOFT> double loop_grains(int newton_pair);
  template <int STYLE, bool SOFT> double loop_grains_mixed(int newton_pair);
  double pair_energies(int i, int nreach, int newton_pair);
  double pair_energy(int i, int j, double e, int newton_pair);
  template <class Fn> void with_kernel(Fn &&fn) const;
  double patch_forces(int newton_pair);
  void patch_forces_to_grains(int ngrains, double **f, double **t, int toff, double *virial_of = nullptr) const;
  double grain_pair_forces(int i, int j, double *fi, double *ti, double *tj) const;
  void tally_pair_virials(int newton_pair, double *global, double **peratom) const;

  void allocate();
};

}    // namespace LAMMPS_NS

#endif
