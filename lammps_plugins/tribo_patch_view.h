/* ----------------------------------------------------------------------
   What fix tribo/patch shows the styles that use its patches (pair
   coul/patch, fix tribo/wall): read-only views of the grains' patches and
   one write path, for grain-wall transfers. The styles find the fix by ID
   and see it only through this interface (no style includes another
   style's header). docs/architecture.md, "Who calls whom".
------------------------------------------------------------------------- */

#ifndef TRIBODEM_TRIBO_PATCH_VIEW_H
#define TRIBODEM_TRIBO_PATCH_VIEW_H

namespace TriboDEM {

// world positions and charges of patches of every owned and ghost grain this step (the charged
// ones, or all): the patches of atom i are entries [start[i], start[i+1]) of x, y, z, q
struct PatchPoints {
  const int *start;
  const double *x, *y, *z, *q;
};

// the patches of one grain (owned, or a ghost after the fix's pre_force), body frame
struct GrainPatches {
  int n;                        // patch count (0 outside the fix group)
  const double *generators;     // 3 per patch, unit vectors
  const int *donor;             // donor flag per patch
  const int *count;             // signed transfer count per patch (charge = count dq)
  const double *quat;           // orientation w, x, y, z (body to world)
};

// the charging rule the grains follow (a wall applies the same)
struct ChargingRule {
  int cap;          // |count| <= cap
  double dq;        // charge quantum
  int rule;         // TransferRule (tribo_transfer.h)
};

class PatchSource {
 public:
  // this step's charged patches (built on the first request of the step, after pre_force)
  virtual PatchPoints charged_patches() = 0;
  // the same for all patches, charged or not (q = 0), in each grain's patch order
  virtual PatchPoints all_patches() = 0;
  virtual GrainPatches grain_patches(int i) const = 0;
  virtual ChargingRule charging_rule() const = 0;
  // a grain-wall transfer on patch `patch` of owned grain i (dir +1: the grain donates)
  virtual void apply_wall_transfer(int i, int patch, int dir) = 0;
  // collective, after a wall's transfers: outputs and atom->q follow the new counts
  virtual void wall_transfers_done() = 0;

 protected:
  ~PatchSource() = default;
};

}    // namespace TriboDEM

#endif
