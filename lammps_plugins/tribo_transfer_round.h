/* ----------------------------------------------------------------------
   The rank-independent transfer round of the contact-charging fixes
   (docs/fix_tribo_patch.md, "Parallel algorithm"): every grain has `width`
   slots (fix tribo/patch: its patches; tribo/condenser and tribo/trapped:
   one, the grain), and a slot takes part in at most one transfer per step.
     1. the deciding rank proposes attempts, each on one slot of the lower-key
        grain i and one of its partner j, keyed (key_i, key_j) in one double
        (grain keys, tribo_grain_keys.h: the outcome does not depend on how
        LAMMPS numbers the atoms either);
     2. each slot keeps its smallest key: reverse comm with min to the owner,
        forward comm back to the ghosts (through GhostKeys, which the fix
        implements with LAMMPS' comm and this class's pack/unpack);
     3. an attempt wins when it holds the smallest key on both its slots, and
        every rank applies the won contacts to the grains it owns (a contact
        won when both grains carry its key), so both sides change together.
   The smallest attempt always wins (progress), the outcome does not depend
   on the domain decomposition. LAMMPS-free; the communicator is passed in.
------------------------------------------------------------------------- */

#ifndef TRIBODEM_TRIBO_TRANSFER_ROUND_H
#define TRIBODEM_TRIBO_TRANSFER_ROUND_H

#include "tribo_contact_set.h"

#include <mpi.h>
#include <string>
#include <cstddef>
#include <vector>

namespace TriboDEM {

struct Attempt {
  int i, a, j, b, slot;    // lower-key grain i (owned) slot a, partner j slot b; memory slot
  double key;
  int dir;                 // model's direction (patch: +1 i donates, -1 j donates)
};

// the ghost exchange of the round's keys: reverse comm with min, then forward comm
class GhostKeys {
 public:
  virtual void reverse_min_keys() = 0;
  virtual void forward_keys() = 0;

 protected:
  ~GhostKeys() = default;
};

class TransferRound {
 public:
  static constexpr double NO_KEY = 1.0e300;    // "no proposal"
  static constexpr double MAX_GRAIN_KEY = 9.0e7;
  explicit TransferRound(int width) : w(width) {}
  int width() const { return w; }
  void grow(int nmax);    // rows for nmax grains; new rows hold no key

  std::vector<Attempt> attempts;    // this step's proposals (filled by the fix)

  // collective: the key base (largest grain key + 1) when some rank proposed something, else 0;
  // error: set when grain keys are too large for exact pair keys
  template <class Key> double key_base(MPI_Comm world, int nlocal, const Key *gkey, std::string &error) const
  {
    Key maxkey = 0;
    for (int i = 0; i < nlocal; i++) maxkey = maxkey > gkey[i] ? maxkey : gkey[i];
    double local[2] = {static_cast<double>(attempts.size()), static_cast<double>(maxkey)};
    double global[2];
    MPI_Allreduce(local, global, 2, MPI_DOUBLE, MPI_MAX, world);
    // keys (key_lo, key_hi) are encoded in one double: exact while (max key + 1)^2 < 2^53
    if (global[1] > MAX_GRAIN_KEY)
      error = "supports grain keys up to 90000000 (a grain's key is its atom ID when the fix was defined, "
              "grains created later get keys above every earlier one)";
    return global[0] > 0.0 ? global[1] + 1.0 : 0.0;
  }
  static double pair_key(double lo, double hi, double keybase) { return lo * keybase + hi; }

  // phase 1 and 2: keys onto the slots, exchanged with the ghosts
  template <class Key> void post_keys(const Key *gkey, double keybase, GhostKeys &comm)
  {
    // best holds no key outside a round (clear_keys): only the rows of attempts get keys here,
    // the comms mark the rows they fill
    for (auto &t : attempts) {
      t.key = pair_key(gkey[t.i], gkey[t.j], keybase);
      double &bi = best[slot(t.i, t.a)], &bj = best[slot(t.j, t.b)];
      bi = bi < t.key ? bi : t.key;
      bj = bj < t.key ? bj : t.key;
      keyed.push_back(t.i);
      keyed.push_back(t.j);
    }
    comm.reverse_min_keys();
    comm.forward_keys();
  }
  bool won(const Attempt &t) const { return best[slot(t.i, t.a)] == t.key && best[slot(t.j, t.b)] == t.key; }

  // phase 3: f(contact, slot of lo, slot of hi) for every contact of `set` that won (every
  // rank sees each of its owned sides exactly once)
  template <class Key, class F> void for_each_won(const ContactSet &set, int nall, const Key *gkey, double keybase, F f)
  {
    // only contacts between two keyed grains can have won (most contacts proposed nothing)
    keyed_flag.assign(nall, 0);
    for (int i : keyed) keyed_flag[i] = 1;
    for (int c = 0; c < set.size(); c++) {
      const Contact &ct = set[c];
      if (!(keyed_flag[ct.lo] & keyed_flag[ct.hi])) continue;
      const double key = pair_key(gkey[ct.lo], gkey[ct.hi], keybase);
      const int a = slot_with_key(ct.lo, key), b = slot_with_key(ct.hi, key);
      if (a < 0 || b < 0) continue;
      f(ct, a, b);
    }
  }
  // back to "no key" on every row that received one (cheaper than clearing all rows)
  void clear_keys();

  // the comms of phase 2 (comm_reverse = comm_forward = width values per grain)
  int pack_keys(int i, double *buf) const;
  void unpack_keys_min(int i, const double *buf);
  void unpack_keys(int i, const double *buf);
  // slots a grain can have a key on (patch count; the fix sets it before post_keys)
  void set_slots(const int *nslot) { slots = nslot; }

 private:
  int w;
  const int *slots = nullptr;
  std::vector<double> best;    // per grain w slots: the smallest key of this round
  int nmax_best = 0;
  std::vector<int> keyed;      // rows of best that hold a key
  std::vector<char> keyed_flag;
  size_t slot(int i, int a) const { return static_cast<size_t>(w) * i + a; }
  int slot_with_key(int i, double key) const
  {
    const int n = slots ? slots[i] : w;
    for (int k = 0; k < n; k++)
      if (best[slot(i, k)] == key) return k;
    return -1;
  }
};

}    // namespace TriboDEM

#endif
