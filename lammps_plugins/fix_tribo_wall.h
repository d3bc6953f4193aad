/* -*- c++ -*- ----------------------------------------------------------
   fix tribo/wall: charged container walls for fix tribo/patch grains
   (docs/model.md, "Charged walls"; docs/fix_tribo_wall.md).
------------------------------------------------------------------------- */

#ifndef LMP_FIX_TRIBO_WALL_H
#define LMP_FIX_TRIBO_WALL_H

#include "fix.h"

#include "tribo_coulomb.h"
#include "tribo_coulomb_settings.h"
#include "tribo_patch_view.h"
#include "tribo_wall_geometry.h"
#include "tribo_wall_surface.h"

#include <map>
#include <memory>
#include <string>
#include <vector>

namespace LAMMPS_NS {

class FixTriboWall : public Fix {
 public:
  FixTriboWall(class LAMMPS *, int, char **);
  ~FixTriboWall() override;
  int setmask() override;
  void init() override;
  void setup(int) override;
  void post_force(int) override;
  void min_setup(int) override;
  void min_post_force(int) override;
  double compute_scalar() override;
  double compute_vector(int) override;
  double compute_array(int, int) override;

  void grow_arrays(int) override;
  void copy_arrays(int, int, int) override;
  void set_arrays(int) override;
  int pack_exchange(int, double *) override;
  int unpack_exchange(int, double *) override;
  int pack_restart(int, double *) override;
  void unpack_restart(int, int) override;
  int size_restart(int) override;
  int maxsize_restart() override;
  void write_restart(FILE *) override;
  void restart(char *) override;
  double memory_usage() override;

 private:
  std::string tribo_id;
  TriboDEM::PatchSource *tribo;    // the grains' patches (fix tribo/patch, tribo_patch_view.h)
  // the wall: a cylinder given by its numbers, or any region (tribo_wall_surface.h)
  std::unique_ptr<TriboDEM::WallSurface> surface;
  TriboDEM::CylinderSurface *cylinder;    // the same object when the wall is a cylinder
  std::string region_id;
  TriboDEM::WallCylinder cyl;    // parsed cylinder geometry
  int nmem;                      // per grain: 2 per wall part (wall patch key, grain patch; -1: none)
  double pD, patch_area;
  int grounded, electrostatics;
  bigint seed;
  TriboDEM::CoulombKernel kernel;
  TriboDEM::CoulombSettings coulomb;    // law, cut-off, softening (tribo_coulomb_settings.h)
  std::string theta_name;
  int theta_index;
  double theta;

  // charged wall patches (replicated on every rank): key -> count and anchor (wall frame)
  struct WallPatch {
    int count;
    double anchor[3];
  };
  std::map<long long, WallPatch> charged;
  bigint **mem;                      // per grain: remembered touching pair per wall part

  bigint ntransfer_total;
  bigint ncontact_local;
  double flocal[4];                  // wall electrostatic force (3) and energy on owned grains
  bigint vector_step;
  std::vector<double> vector_cache;

  struct Proposal {
    int i, part;
    long long w;
    int a, dir;
    double anchor[3];
  };
  std::vector<Proposal> proposals;

  void parse_args(int narg, char **arg);
  void parse_bound(const char *arg, int end);
  int parse_geometry(int narg, char **arg);
  int wall_count(long long key) const;
  int wall_donor(long long key) const;
  void add_to_wall(long long key, int delta, const double *anchor);
  void update_theta();
  void find_proposals();
  bigint apply_transfers();
  void apply_won(const Proposal &p);
  void compute_forces(int vflag);
  void image_forces();
  void wall_patch_forces();
  double cutoff_of(double radius) const;
  double soften2_of(double radius) const;
  void add_patch_force(int i, const double *xa, const double *f, const double *source);
  void charged_patches(int i, const TriboDEM::GrainPatches &grain, std::vector<double> &xa,
                       std::vector<double> &qa) const;
};

}    // namespace LAMMPS_NS

#endif
