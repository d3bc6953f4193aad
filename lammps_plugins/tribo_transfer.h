/* ----------------------------------------------------------------------
   Charge transfer rule of the patch model (docs/model.md, "Transfer rule").
   A patch's state is a signed transfer count c: charge = c * dq, donors
   count up (c >= 0), acceptors count down (c <= 0); |c| <= cap (q_max/dq).
   No LAMMPS dependency (unit-tested through tribodem_physics.so).
------------------------------------------------------------------------- */

#ifndef TRIBODEM_TRIBO_TRANSFER_H
#define TRIBODEM_TRIBO_TRANSFER_H

namespace TriboDEM {

enum TransferRule {
  RULE_ONSET = 0,        // attempt at contact onset and whenever a touching patch changes
  RULE_EVERY_STEP = 1    // attempt at every step the two patches touch
};

// patch-pair memory code of a contact: which patches (a on the lower-key grain,
// b on the other) touched when the last attempt was settled; NO_PAIR before any
inline int patch_pair_code(int a, int b, int maxpatch) { return a * maxpatch + b; }
constexpr int NO_PAIR = -1;

// Is an attempt due for a contact now touching `code`, given the remembered code?
inline bool attempt_due(int rule, int remembered, int code)
{
  if (rule == RULE_EVERY_STEP) return true;
  return remembered != code;
}

// Direction of the transfer between patch A (donor flag donorA, count cA) and patch B:
// +1: A donates (cA += 1, cB -= 1); -1: B donates; 0: no transfer, because both patches
// are of the same kind or the donor or the acceptor is saturated (|count| == cap).
inline int transfer_direction(int donorA, int cA, int donorB, int cB, int cap)
{
  if (donorA && !donorB) return (cA < cap && -cB < cap) ? 1 : 0;
  if (!donorA && donorB) return (cB < cap && -cA < cap) ? -1 : 0;
  return 0;
}

// Which transfers a grain can still take part in: OPEN_DONOR if one of its donor patches is
// below the cap, OPEN_ACCEPTOR if one of its acceptors is. Counts only move towards the cap
// (donors up, acceptors down), so a closed side stays closed for the rest of the run.
enum OpenSide { OPEN_DONOR = 1, OPEN_ACCEPTOR = 2 };
inline int open_sides(const int *donor, const int *count, int n, int cap)
{
  int open = 0;
  for (int k = 0; k < n; k++) open |= donor[k] ? (count[k] < cap ? OPEN_DONOR : 0) : (-count[k] < cap ? OPEN_ACCEPTOR : 0);
  return open;
}
// Can any patch pair of two grains with these open sides still transfer? If not,
// transfer_direction() is 0 for every patch pair of the two, now and later.
inline bool can_transfer(int open_a, int open_b)
{
  return ((open_a & OPEN_DONOR) && (open_b & OPEN_ACCEPTOR)) || ((open_a & OPEN_ACCEPTOR) && (open_b & OPEN_DONOR));
}
}    // namespace TriboDEM

#endif
