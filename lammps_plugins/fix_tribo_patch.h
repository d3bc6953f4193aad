/* -*- c++ -*- ----------------------------------------------------------
   fix tribo/patch: patch-model triboelectric charging of grains
   (docs/model.md, "Patch model"; docs/fix_tribo_patch.md).
------------------------------------------------------------------------- */

#ifndef LMP_FIX_TRIBO_PATCH_H
#define LMP_FIX_TRIBO_PATCH_H

#include "fix.h"
#include "tribo_charge_totals.h"
#include "tribo_contact_list.h"
#include "tribo_contact_memory.h"
#include "tribo_contact_set.h"
#include "tribo_grain_keys.h"
#include "tribo_patch_settings.h"
#include "tribo_patch_view.h"
#include "tribo_transfer_round.h"

#include <cstdio>
#include <vector>

namespace LAMMPS_NS {

class FixTriboPatch : public Fix, public TriboDEM::PatchSource, public TriboDEM::GhostKeys {
 public:
  FixTriboPatch(class LAMMPS *, int, char **);
  ~FixTriboPatch() override;
  int setmask() override;
  void init() override;
  void setup_pre_force(int) override;
  void setup(int) override;
  void post_integrate() override;
  void pre_force(int) override;
  void min_pre_force(int) override;
  void post_force(int) override;

  void grow_arrays(int) override;
  void copy_arrays(int, int, int) override;
  void set_arrays(int) override;
  int pack_exchange(int, double *) override;
  int unpack_exchange(int, double *) override;
  int pack_restart(int, double *) override;
  void unpack_restart(int, int) override;
  int size_restart(int) override;
  int maxsize_restart() override;
  int pack_border(int, int *, double *) override;
  int unpack_border(int, int, double *) override;
  int pack_forward_comm(int, int *, double *, int, int *) override;
  void unpack_forward_comm(int, int, double *) override;
  int pack_reverse_comm(int, int, double *) override;
  void unpack_reverse_comm(int, int *, double *) override;
  void write_restart(FILE *) override;
  void restart(char *) override;
  void post_run() override;
  double compute_vector(int) override;
  double memory_usage() override;

  // ---- PatchSource: what pair coul/patch and fix tribo/wall see (tribo_patch_view.h) ----
  TriboDEM::PatchPoints charged_patches() override;
  TriboDEM::PatchPoints all_patches() override;
  TriboDEM::GrainPatches grain_patches(int i) const override
  {
    return {npat[i], gen[i], donor[i], count[i], quat[i]};
  }
  TriboDEM::ChargingRule charging_rule() const override { return {settings.cap, settings.dq, settings.rule}; }
  void apply_wall_transfer(int i, int patch, int dir) override
  {
    count[i][patch] += dir;
    wall_step[0] += 1.0;
    wall_step[1] += dir;
  }
  void wall_transfers_done() override;

  // ---- GhostKeys: the transfer round's ghost exchange (tribo_transfer_round.h) ----
  void reverse_min_keys() override;
  void forward_keys() override;

 private:
  // ---- parameters (tribo_patch_settings.h; dq, cap, rule, seed resolved there), and what
  // follows from them in this deck ----
  TriboDEM::PatchSettings settings;
  int maxpatch;              // width of the per-patch arrays
  FILE *logfp;

  // ---- per-atom state that migrates and is saved in restarts ----
  double **quat;      // orientation (w,x,y,z), body -> world
  int **count;        // signed transfer counts per patch
  // contacts with higher-key partners remembered by each grain: (partner grain key, the
  // touching patch pair code of the last settled attempt)
  TriboDEM::ContactMemory contact_memory;

  TriboDEM::GrainKeys keys;    // grain keys (tribo_grain_keys.h): patches are generated from
                               // (seed, key); given once, never changed, unchanged by renumbering

  // ---- per-atom derived cache (regenerated from seed and key, never saved) ----
  int *npat;          // patch count of the grain (0 outside the group)
  TriboDEM::GrainKey *genkey;    // key the cache was generated for (0: not generated)
  double **gen;       // unit generators, body frame, 3 per patch
  int **donor;        // donor flag per patch
  double **out;       // per-atom output array
  int ncol;

  // ---- the patch positions for the pair style: the charged patches, and all ----
  struct PatchCache {
    std::vector<int> start;
    std::vector<double> x, y, z, q;
    bigint step = -1;    // the step they are of (-1: stale)
  };
  PatchCache charged_cache, all_cache;
  TriboDEM::PatchPoints patch_points(PatchCache &cache, bool charged_only);

  // ---- what the per-step work may skip ----
  // ghost counts are sent only when some count changed or the ghosts were rebuilt;
  // set collectively (by a global transfer count, reneighbouring, setup, refresh_outputs)
  int counts_stale;
  // open_sides() of every owned and ghost grain (tribo_transfer.h), derived from the counts
  // whenever they are forwarded: contacts between grains that can no longer transfer are
  // skipped (in a saturated bed almost all of them)
  std::vector<int> open;
  int comm_counts;            // the current COMM_STATE forward comm carries the counts
  std::vector<int> changed;   // owned grains whose counts changed in this step's transfers

  TriboDEM::ContactCandidates candidates;    // possible grain-grain contacts (tribo_contact_list.h)
  std::vector<long long> clump;              // molecule ID per grain for them (tribo_clump_ids.h)
  bigint candidates_built;    // neighbor->ncalls when they were built (-1: never)
  int candidates_every_grain; // built for every grain (else only for grains with open sides)
  TriboDEM::ContactSet contacts;     // this step's contacts (tribo_contact_set.h)
  std::vector<int> touching;         // touching patch pair (patch_pair_code) per grouped contact
  TriboDEM::TransferRound round;     // conflicts between attempts (tribo_transfer_round.h)
  TriboDEM::ChargeTotals totals;     // the global vector (tribo_charge_totals.h)
  int comm_mode;
  TriboDEM::TransferCounts transfers;    // since the fix was defined (global): grain-grain, grain-wall, walls' charge
  double wall_step[2] = {0.0, 0.0};      // this rank's wall transfers and the grains' gain (quanta) since the last done
  long long ncontact_last;    // grain-grain contacts when last counted (global)
  bigint vector_step;         // step of the cached global vector
  double charge_at_creation;  // sum |q| of the group when the fix was defined (checked at init)

  void update_open_sides();
  void warn_if_redefined();
  double group_abs_charge() const;
  int companion_pairs() const;
  void warn_if_charges_replaced();
  void update_full_row(int i, double *q);
  void parse_args(int narg, char **arg);
  void check_feasible();
  int patches_for(int i) const;
  void ensure_patches(int i);
  void init_atom_state(int i);
  void presaturate_atom(int i);
  void ensure_candidates(bool every_grain);
  TriboDEM::ContactGrains<TriboDEM::GrainKey> contact_grains() const;
  const int *open_or_all() const { return settings.log_contacts ? nullptr : open.data(); }
  void detect_contacts();
  void find_touching_patches();
  void settle_grain_contacts(int i, int c0, int c1);
  bigint resolve_and_apply(double keybase);
  void build_patch_cache(PatchCache &cache, bool charged_only);
  void update_outputs();
  void update_output_row(int i, double *q);
  void forward_state(int with_counts);
  int pack_state(int i, double *buf) const;
  int unpack_state(int i, const double *buf);
};

}    // namespace LAMMPS_NS

#endif
