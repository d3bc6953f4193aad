/* -*- c++ -*- ----------------------------------------------------------
   The LAMMPS glue shared by the charging models with one charge per grain
   (fix tribo/condenser, fix tribo/trapped; docs/architecture.md, "Charging
   fixes"): a base class that owns what fix tribo/patch also uses, the
   contact candidates and this step's contacts (tribo_contact_set.h), the
   contact memory (tribo_contact_memory.h), the rank-independent transfer
   round with one slot per grain (tribo_transfer_round.h) and the global
   vector (tribo_charge_totals.h), plus region walls (grounded: image force
   of the centre charge; insulating) and the per-atom model state that
   migrates and is saved in restarts. A model says, per contact, whether a
   transfer is due and what it moves (decide), and what its grains carry.
   Charges live in atom->q; LAMMPS pair styles coul/cut, coul/debye, coul/dsf give the forces.
------------------------------------------------------------------------- */

#ifndef LMP_TRIBO_CHARGE_FIX_H
#define LMP_TRIBO_CHARGE_FIX_H

#include "fix.h"
#include "tribo_charge_totals.h"
#include "tribo_contact_list.h"
#include "tribo_contact_memory.h"
#include "tribo_contact_set.h"
#include "tribo_grain_keys.h"
#include "tribo_transfer_round.h"
#include "tribo_wall_region.h"

#include <memory>
#include <string>
#include <vector>

namespace LAMMPS_NS {

class FixTriboCharge : public Fix, public TriboDEM::GhostKeys {
 public:
  // nstate: per-atom model state columns; ninc: increments a transfer adds to a grain
  FixTriboCharge(class LAMMPS *, int, char **, const char *style, int nstate, int ninc);
  ~FixTriboCharge() override;
  int setmask() override;
  void init() override;
  void setup_pre_force(int) override;
  void setup(int) override;
  void pre_force(int) override;
  void post_force(int) override;
  void min_setup(int) override;
  void min_post_force(int) override;
  void post_run() override;
  double compute_scalar() override;
  double compute_vector(int) override;

  void grow_arrays(int) override;
  void copy_arrays(int, int, int) override;
  void set_arrays(int) override;
  int pack_exchange(int, double *) override;
  int unpack_exchange(int, double *) override;
  int pack_restart(int, double *) override;
  void unpack_restart(int, int) override;
  int size_restart(int) override;
  int maxsize_restart() override;
  int pack_forward_comm(int, int *, double *, int, int *) override;
  void unpack_forward_comm(int, int, double *) override;
  int pack_reverse_comm(int, int, double *) override;
  void unpack_reverse_comm(int, int *, double *) override;
  void write_restart(FILE *) override;
  void restart(char *) override;
  double memory_usage() override;

  void reverse_min_keys() override;
  void forward_keys() override;

 protected:
  static constexpr double NO_MEMORY = -1.0;
  struct Wall {
    std::string region_id;
    bool grounded;
    std::unique_ptr<TriboDEM::RegionSurface> surface;
  };
  const char *style;
  int nstate, ninc;
  double **state;        // per-atom model state (forwarded to ghosts, migrates, restarts)
  double **inc;          // per-atom increments of this step's won transfers (reverse comm)
  double ke;             // Coulomb's constant of the deck's units
  std::vector<Wall> walls;
  int maxcontact;
  TriboDEM::TransferCounts transfers;    // global: grain-grain, grain-wall, the walls' charge
  bool callbacks = false;    // GROW and RESTART callbacks registered

  // keywords common to both models: returns the words used at arg[iarg] (0: not one of them)
  int parse_common(int narg, char **arg, int iarg);
  void finish_setup();    // after the model's parsing: arrays, callbacks, initial state

  // ---- the model ----
  // a new grain's state (owned grain i; created grains may get their radius and type later)
  virtual void init_grain(int i) = 0;
  // owned grains created since the last call take their final state (their radius and type are
  // set by now): at the start of a run and at reneighbouring steps, before the ghosts are updated
  virtual void settle_new_grains() {}
  // a decided contact of owned lower-key grain i with j; remembered: the memory value
  // (NO_MEMORY: a new contact). Returns true to propose a transfer: its increments for i and j
  // (ninc each) and the memory value kept if it wins; else `keep` is the memory value kept.
  virtual bool decide(int i, int j, double remembered, double &keep, double *inc_i, double *inc_j) = 0;
  // the increments of a won transfer added to owned grain i (also updates atom->q)
  virtual void apply(int i, const double *d) = 0;
  // grain-wall contacts of owned grain i with wall w (touching points c[0..n)); returns the
  // transfers made (contact parts that moved charge) and adds the grain's gain, in units of
  // charge_unit(), to `gained`
  virtual int wall_contacts(int i, int w, const TriboDEM::WallContact *c, int n, double &gained) { return 0; }
  // grain i's state was read from a restart file (after atom->q, which the model may derive)
  virtual void restored(int i) {}
  // the charge of owned grain i in units of charge_unit() (exact sums where it is a count)
  virtual double grain_charge(int i) const = 0;
  virtual double charge_unit() const = 0;
  // the charge model's own restart check (the values it writes after the common ones)
  virtual std::vector<double> restart_values() const { return {}; }

 private:
  TriboDEM::ContactCandidates candidates;
  std::vector<long long> clump;    // molecule ID per grain for them (tribo_clump_ids.h)
  bigint candidates_built;
  TriboDEM::ContactSet contacts;
  TriboDEM::ContactMemory contact_memory;
  // grain keys (tribo_grain_keys.h): who decides a contact and the partner key of its memory,
  // unchanged when LAMMPS renumbers atom IDs; migrate, go into restarts, forwarded to ghosts
  TriboDEM::GrainKeys keys;
  bool restart_keys = true;    // the per-atom restart data carry keys (files before them did not)
  TriboDEM::TransferRound round;
  TriboDEM::ChargeTotals totals;
  std::vector<int> eligible;
  std::vector<double> proposed;    // per attempt: 2 ninc increments, then the memory value
  int comm_mode;
  int stale;
  long long ncontact_last;
  bigint vector_step;

  TriboDEM::ContactGrains<TriboDEM::GrainKey> contact_grains();
  void ensure_candidates();
  bigint contact_round();
  bool wall_round();
  double image_energy = 0.0;    // this rank's image energy of the last force evaluation
  bigint image_energy_step = -1;
  double image_energy_all = 0.0;
  void image_forces(int vflag);
  int pack_state(int i, double *buf) const;
  int unpack_state(int i, const double *buf, bool with_key = true);
};

}    // namespace LAMMPS_NS

#endif
