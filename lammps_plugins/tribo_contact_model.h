/* ----------------------------------------------------------------------
   The contact charging model of the patch model, for every contact type
   (docs/model.md, "Transfer rule"): grain-grain (fix tribo/patch) and
   grain-wall (fix tribo/wall) contacts run the same rule:
     touch -> touching patch pair -> remembered pair -> rule -> direction.
   No LAMMPS dependency (unit-tested through tribodem_physics.so, C API
   tribodem_contact_attempt).
------------------------------------------------------------------------- */

#ifndef TRIBODEM_TRIBO_CONTACT_MODEL_H
#define TRIBODEM_TRIBO_CONTACT_MODEL_H

#include "tribo_transfer.h"

namespace TriboDEM {

// one side of a contact: the touching patch's kind and transfer count
struct PatchState {
  int donor;
  int count;
};

// Is an attempt due for a contact whose touching patch pair is `now`, given the pair
// remembered from its last settled attempt (has_memory false: a new contact)? If so, dir is
// the transfer direction (+1: side a donates, -1: side b donates, 0: nothing can move, the
// attempt is settled without transfer). TouchingPair is anything comparable with ==.
template <class TouchingPair>
inline bool contact_attempt(int rule, bool has_memory, const TouchingPair &remembered, const TouchingPair &now,
                            PatchState a, PatchState b, int cap, int &dir)
{
  dir = 0;
  if (rule != RULE_EVERY_STEP && has_memory && remembered == now) return false;
  dir = transfer_direction(a.donor, a.count, b.donor, b.count, cap);
  return true;
}

}    // namespace TriboDEM

#endif
