/* ----------------------------------------------------------------------
   The condenser (work-function) charging law (docs/model.md, "Condenser
   model"): while the contact area S of bodies i and j grows, charge flows
   to i at the rate dq_i/dS = (eps0 / z0) u, u = dphi_ij - (V_i - V_j), with
   dphi_ij = (phi_j - phi_i) / e the contact potential and V = k_e q / R the
   potential of an isolated sphere (a wall: V = 0). As dq_i changes u by
   -kappa dq_i, kappa = k_e (1/R_i + 1/R_j) (a wall: k_e / R_i), the law is
   integrated exactly over a step's area growth dS:
       dq_i = u (1 - exp(-kappa eps0 dS / z0)) / kappa,
   so no step overshoots the equilibrium u = 0 however large dS is.
   No LAMMPS dependency (C API tribodem_condenser_*).
------------------------------------------------------------------------- */

#ifndef TRIBODEM_TRIBO_CONDENSER_H
#define TRIBODEM_TRIBO_CONDENSER_H

#include <cmath>

namespace TriboDEM {

constexpr double EQUILIBRIUM_TOLERANCE = 1e-12;    // relative: |u| below it counts as u = 0

// contact area S = pi R* delta of spheres ri, rj with overlap delta (rj <= 0: a wall, R* = ri)
inline double condenser_area(double ri, double rj, double overlap)
{
  if (overlap <= 0.0) return 0.0;
  const double rstar = rj > 0.0 ? ri * rj / (ri + rj) : ri;
  return M_PI * rstar * overlap;
}

// 1/(4 pi k_e): the permittivity of the deck's units
inline double permittivity(double ke) { return 1.0 / (4.0 * M_PI * ke); }

// charge moved to body i (j gets -dq) while the area grows by ds > 0; dphi = (phi_j - phi_i)/e,
// q and r of both bodies (rj <= 0: a wall, whose potential is 0), ke Coulomb's constant
inline double condenser_transfer(double ds, double z0, double ke, double dphi, double qi, double ri, double qj,
                                 double rj)
{
  if (ds <= 0.0) return 0.0;
  const bool wall = rj <= 0.0;
  const double vi = ke * qi / ri, vj = wall ? 0.0 : ke * qj / rj;
  const double u = dphi - vi + vj;
  // at equilibrium (u zero to round-off) nothing moves: no transfers of round-off charge, whose
  // count would depend on the last bits of the positions
  if (std::fabs(u) <= EQUILIBRIUM_TOLERANCE * (std::fabs(dphi) + std::fabs(vi) + std::fabs(vj))) return 0.0;
  const double kappa = ke * (1.0 / ri + (wall ? 0.0 : 1.0 / rj));
  return u * (-std::expm1(-kappa * permittivity(ke) * ds / z0)) / kappa;
}

// the charge a sphere of radius r tends to against a grounded wall: V = dphi (docs/model.md)
inline double condenser_wall_saturation(double r, double dphi, double ke) { return r * dphi / ke; }

}    // namespace TriboDEM

#endif
