/* ----------------------------------------------------------------------
   Grain keys of the contact-charging fixes (fix tribo/patch, tribo/condenser,
   tribo/trapped; docs/fix_tribo_patch.md, "Patch keys"): one positive
   integer per grain, unique, given once and then carried by the grain
   (migration, restarts, ghosts), so renumbering atom IDs (reset_atoms id,
   delete_atoms compress yes) changes no key. A contact is decided by its
   lower-key grain and remembered by the partner's key, and the transfer
   round orders its proposals by keys, so no contact or outcome depends on
   the ID numbering. fix tribo/patch also generates a grain's patches from
   its key.
     - grains present when the fix is defined take their ID (adopt_ids);
     - grains created since (create_atoms, read_data add) get keys above
       every key given so far, in the order of their IDs (assign, collective,
       at every init: rank-independent);
     - grains inserted during a run (fix pour, fix deposit) take ID + the
       largest key given before the run (key_of): above every earlier key,
       and unique among themselves since live IDs are;
     - a restart keeps the largest key given so far, those given during the
       run it is written in included.
   No LAMMPS dependency; the communicator is passed in.
------------------------------------------------------------------------- */

#ifndef TRIBODEM_TRIBO_GRAIN_KEYS_H
#define TRIBODEM_TRIBO_GRAIN_KEYS_H

#include <mpi.h>

#include <algorithm>
#include <cstring>
#include <limits>
#include <vector>

namespace TriboDEM {

using GrainKey = long long;    // 0: not given yet

class GrainKeys {
 public:
  void grow(int nmax)
  {
    if (nmax > static_cast<int>(k.size())) k.resize(nmax, 0);
  }
  GrainKey operator[](int i) const { return k[i]; }
  const GrainKey *data() const { return k.data(); }
  void forget(int i) { k[i] = 0; }    // a created grain: keyed later (assign or key_of)
  void copy(int from, int to) { k[to] = k[from]; }
  // the grain's key in one double, bit for bit (as LAMMPS' ubuf), and back
  double pack(int i) const
  {
    double d;
    std::memcpy(&d, &k[i], sizeof d);
    return d;
  }
  void unpack(int i, double d) { std::memcpy(&k[i], &d, sizeof d); }
  // collective (write_restart runs on every rank): the largest key given so far, with those key_of
  // gave during this run (a restart written mid-run must keep the keys of grains inserted and
  // deleted since the run began out of use after it is read)
  GrainKey largest(MPI_Comm world) const
  {
    GrainKey mine = std::max(keymax, given), all = 0;
    MPI_Allreduce(&mine, &all, 1, MPI_LONG_LONG, MPI_MAX, world);
    return all;
  }
  void restore_largest(GrainKey m) { keymax = std::max(keymax, m); }

  // collective, when the fix is defined: the nlocal grains present take their IDs
  template <class Tag> void adopt_ids(MPI_Comm world, int nlocal, const Tag *tag)
  {
    GrainKey mine = 0;
    for (int i = 0; i < nlocal; i++) {
      k[i] = static_cast<GrainKey>(tag[i]);
      mine = std::max(mine, k[i]);
    }
    MPI_Allreduce(&mine, &keymax, 1, MPI_LONG_LONG, MPI_MAX, world);
  }

  // collective (at every init): owned grains without a key get keys above every key given so
  // far, in the order of their IDs; then the shift for grains inserted during the run
  template <class Tag> void assign(MPI_Comm world, int nlocal, const Tag *tag)
  {
    // max over ranks of: assigned key (also those given during the last run to grains deleted
    // since, so that no key is given twice), -(lowest unkeyed ID), highest unkeyed ID
    GrainKey local[3] = {given, -std::numeric_limits<GrainKey>::max(), 0}, global[3];
    for (int i = 0; i < nlocal; i++) {
      const GrainKey t = static_cast<GrainKey>(tag[i]);
      if (k[i] > 0) local[0] = std::max(local[0], k[i]);
      else {
        local[1] = std::max(local[1], -t);
        local[2] = std::max(local[2], t);
      }
    }
    MPI_Allreduce(local, global, 3, MPI_LONG_LONG, MPI_MAX, world);
    keymax = std::max(keymax, global[0]);
    if (global[2] > 0) {    // unkeyed grains somewhere
      const GrainKey lowest = -global[1];
      for (int i = 0; i < nlocal; i++)
        if (k[i] <= 0) k[i] = keymax + (static_cast<GrainKey>(tag[i]) - lowest + 1);
      keymax += global[2] - lowest + 1;
    }
    // (above every key given so far whatever the inserted grain's ID: an ID freed by a deletion
    // during the run, e.g. fix evaporate, is given again by fix deposit / pour)
    shift = keymax;
  }

  // the key of owned grain i, given now if it arrived during the run without one
  template <class Tag> GrainKey key_of(int i, const Tag *tag)
  {
    if (k[i] <= 0) given = std::max(given, k[i] = static_cast<GrainKey>(tag[i]) + shift);
    return k[i];
  }
  // key_of for every owned grain (before the keys are sent to the ghosts)
  template <class Tag> void key_all(int nlocal, const Tag *tag)
  {
    for (int i = 0; i < nlocal; i++) key_of(i, tag);
  }

 private:
  std::vector<GrainKey> k;    // per grain (owned and ghost)
  GrainKey keymax = 0;        // largest key given so far (global)
  GrainKey shift = 0;         // keys of grains inserted during a run: ID + shift
  GrainKey given = 0;         // the largest key key_of gave on this rank
};

}    // namespace TriboDEM

#endif
