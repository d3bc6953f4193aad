/* ----------------------------------------------------------------------
   The trapped-electron charging law (docs/model.md, "Trapped-electron
   model"): a grain starts with N_H = round(rho_H A) electrons in
   high-energy states (A its surface area); at the onset of a grain-grain
   contact each grain with N_H > 0 gives one packet e_q to the other, where
   it drops into a low-energy state for good. A grain's charge is
   e_q (given - received). No LAMMPS dependency (C API tribodem_trapped_*).
------------------------------------------------------------------------- */

#ifndef TRIBODEM_TRIBO_TRAPPED_H
#define TRIBODEM_TRIBO_TRAPPED_H

#include <cmath>

namespace TriboDEM {

// high-energy electrons of a grain of radius r, density rho_h per area (dim 2: a disc's
// perimeter area is not used: the grains are spheres in both cases)
inline double trapped_reservoir_size(double rho_h, double r) { return rho_h * 4.0 * M_PI * r * r; }
inline long long trapped_reservoir(double rho_h, double r) { return std::llround(trapped_reservoir_size(rho_h, r)); }

// most electrons of one grain: the count is held in a double, exact up to 2^53 ~ 9e15
constexpr double MAX_TRAPPED_ELECTRONS = 1.0e15;

// the onset of a contact between grains holding nh_a and nh_b high-energy electrons:
// packets given by a and by b (0 or 1 each); a's net packet count changes by give_a - give_b
struct TrappedOnset {
  int give_a, give_b;
};
inline TrappedOnset trapped_onset(long long nh_a, long long nh_b) { return {nh_a > 0 ? 1 : 0, nh_b > 0 ? 1 : 0}; }

}    // namespace TriboDEM

#endif
