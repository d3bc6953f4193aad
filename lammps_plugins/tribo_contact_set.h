/* ----------------------------------------------------------------------
   Grain-grain contacts of one step, as every contact-charging fix sees them
   (fix tribo/patch, tribo/condenser, tribo/trapped): the candidate pairs
   (tribo_contact_list.h) that touch, lower-key grain first, and those
   decided on this rank grouped by their owned lower-key grain. Grains are
   ordered by their grain keys (tribo_grain_keys.h), not by atom IDs: a key
   does not change when LAMMPS renumbers IDs, so a contact keeps its deciding
   grain, and the memory that grain holds of it, through reset_atoms id or
   delete_atoms compress. The owner of the lower key decides a contact: the
   candidates hold every owned-owned pair once and every owned-ghost pair on
   both ranks, so it always sees it; a contact whose lower-key grain is a
   ghost here is only recorded (its owned side is updated when the transfer
   round is applied). No LAMMPS dependency.
------------------------------------------------------------------------- */

#ifndef TRIBODEM_TRIBO_CONTACT_SET_H
#define TRIBODEM_TRIBO_CONTACT_SET_H

#include "tribo_contact_list.h"
#include "tribo_transfer.h"

#include <vector>

namespace TriboDEM {

struct Contact {
  int lo, hi;    // local indices, lo = lower grain key
};

// the grains of a fix on this rank (nall rows; x contiguous, 3 per grain)
template <class Key> struct ContactGrains {
  const double *x;
  const double *radius;
  const Key *key;    // grain keys (unique, unchanged by ID renumbering; ghosts: their owner's)
  const int *mask;
  int groupbit;
  const int *eligible;    // nonzero: the grain takes part (e.g. its patch count)
  int nlocal;
};

// The listed pairs that touch. STORE: keep, in store[], those whose grains can still transfer
// to each other (open: open_sides() per grain, nullptr: every grain open), lower-key grain
// first, and return their number; else return the number of touching pairs whose lower-key
// grain is owned (each contact once globally).
template <bool STORE, class Key>
long long scan_touching(const ContactCandidates &cand, const ContactGrains<Key> &g, const int *open, Contact *store)
{
  const double *radius = g.radius;
  const Key *key = g.key;
  const int *mask = g.mask;
  const int *elig = g.eligible;
  const int groupbit = g.groupbit;
  const int nlocal = g.nlocal;
  const int *partner = cand.partners();
  const double *x = g.x;
  const int all_open = OPEN_DONOR | OPEN_ACCEPTOR;
  long long n = 0;
  for (int i = 0; i < nlocal; i++) {
    if (!(mask[i] & groupbit) || elig[i] == 0) continue;
    const int oi = open ? open[i] : all_open;
    if (STORE && oi == 0) continue;    // a closed grain transfers with nobody
    const int k1 = cand.end(i);
    const double xi = x[3 * i], yi = x[3 * i + 1], zi = x[3 * i + 2], ri = radius[i];
    const Key ki = key[i];
    for (int k = cand.begin(i); k < k1; k++) {
      const int j = partner[k];
      const double dx = x[3 * j] - xi, dy = x[3 * j + 1] - yi, dz = x[3 * j + 2] - zi;
      const double radsum = ri + radius[j];
      const bool touch = (dx * dx + dy * dy + dz * dz < radsum * radsum) & ((mask[j] & groupbit) != 0) &
          (elig[j] != 0) & (key[j] != ki);    // not its own periodic image
      // lower key first, selected by mask (the key order of a pair is unpredictable)
      const int lower_i = -static_cast<int>(ki < key[j]);
      const int lo = (i & lower_i) | (j & ~lower_i);
      if (STORE) {
        store[n] = {lo, (j & lower_i) | (i & ~lower_i)};
        n += touch & can_transfer(oi, open ? open[j] : all_open);
      } else {
        n += touch & (lo < nlocal);
      }
    }
  }
  return n;
}

class ContactSet {
 public:
  // this step's contacts that can transfer (see scan_touching), then grouped()
  template <class Key> int detect(const ContactCandidates &cand, const ContactGrains<Key> &g, const int *open)
  {
    // room for every candidate, so the scan stores without a branch per pair (whether a
    // candidate pair touches is unpredictable)
    if (static_cast<int>(contacts.size()) < cand.size()) contacts.resize(cand.size());
    ncontacts = static_cast<int>(scan_touching<true>(cand, g, open, contacts.data()));
    return ncontacts;
  }
  // the decided contacts grouped by their owned lower-key grain (counting sort: linear in the
  // number of contacts; the order within a grain does not matter)
  void group(int nlocal);

  int size() const { return ncontacts; }
  const Contact &operator[](int c) const { return contacts[c]; }
  // decided contacts of owned grain i: grouped entries [begin(i), end(i))
  int begin(int i) const { return first[i]; }
  int end(int i) const { return first[i + 1]; }
  int ngrouped() const { return static_cast<int>(grouped_.size()); }
  const Contact &grouped(int c) const { return grouped_[c]; }

 private:
  std::vector<Contact> contacts;    // the first ncontacts entries (the rest is scratch)
  int ncontacts = 0;
  std::vector<int> first, fill;
  std::vector<Contact> grouped_;
};

}    // namespace TriboDEM

#endif
