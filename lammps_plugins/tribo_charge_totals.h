/* ----------------------------------------------------------------------
   The global vector every contact-charging fix gives (docs/fix_tribo_patch.md,
   "Output"; the same layout for tribo/condenser and tribo/trapped, so the
   analysis reads any of them): 1 sum |Q|, 2 net Q, 3 transfers (grain-grain
   and grain-wall), 4 contacts, 5 .. 4+N net Q per type, 5+N .. 4+2N sum |Q|
   per type, then 5+2N grain-grain transfers, 6+2N grain-wall transfers,
   7+2N the charge the walls took (grounded: what went to ground). Grains add
   their charge in the fix's unit (patch: transfer counts, exact in doubles),
   the reduction scales it to charge. LAMMPS-free; the communicator is passed in.
------------------------------------------------------------------------- */

#ifndef TRIBODEM_TRIBO_CHARGE_TOTALS_H
#define TRIBODEM_TRIBO_CHARGE_TOTALS_H

#include <mpi.h>
#include <vector>

namespace TriboDEM {

// the transfers since the fix was defined (global counts) and the charge the walls took, in
// the fix's charge unit
struct TransferCounts {
  long long grain_grain = 0;
  long long grain_wall = 0;
  double wall_charge = 0.0;
};

class ChargeTotals {
 public:
  static int size(int ntypes) { return 7 + 2 * ntypes; }
  void begin(int ntypes_)
  {
    ntypes = ntypes_;
    local.assign(3 + 2 * ntypes, 0.0);
  }
  // one grain of type (1-based), its net charge and charge magnitude
  void add(int type, double net, double mag)
  {
    local[0] += mag;
    local[1] += net;
    local[2 + type - 1] += net;
    local[2 + ntypes + type - 1] += mag;
  }
  void set_contacts(double n) { local[2 + 2 * ntypes] = n; }
  // collective: the vector, charges times scale; contacts: counted now (in_run) or the
  // count kept from the last run (ncontact_last is updated when in_run)
  void reduce(MPI_Comm world, double scale, const TransferCounts &transfers, bool in_run, long long &ncontact_last);
  double operator[](int k) const { return vec[k]; }

 private:
  int ntypes = 0;
  std::vector<double> local, vec;
};

}    // namespace TriboDEM

#endif
