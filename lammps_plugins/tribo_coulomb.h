/* ----------------------------------------------------------------------
   Patch-patch Coulomb kernels (physics.md section 3, "Electrostatics"):
   hard cut-off, shifted-force cut-off, Debye/Yukawa screening with a
   cut-off. For a patch pair at distance r < rc with charges qa, qb:
     force on a = fscale * (r_a - r_b),   energy = e.
   ke is Coulomb's constant in the deck's units (LAMMPS force->qqrd2e).
   No LAMMPS dependency (unit-tested through tribodem_physics.so).
------------------------------------------------------------------------- */

#ifndef TRIBODEM_TRIBO_COULOMB_H
#define TRIBODEM_TRIBO_COULOMB_H

#include <cmath>

namespace TriboDEM {

enum CoulombCutoff { CUT_HARD = 0, CUT_SHIFTED = 1, CUT_YUKAWA = 2 };

struct CoulombKernel {
  int style = CUT_HARD;
  double ke = 1.0;        // Coulomb's constant (energy * distance / charge^2)
  double lambda = 0.0;    // Debye screening length (CUT_YUKAWA)

  // Force scale and energy for qq = qa * qb at squared distance r2 < rc^2.
  //  hard:    F = ke qq / r^2,                    U = ke qq / r
  //  shifted: F = ke qq (1/r^2 - 1/rc^2),         U = ke qq (1/r - 1/rc + (r - rc)/rc^2)
  //           (force and energy both reach 0 at rc)
  //  yukawa:  F = ke qq e^{-r/l} (1/r^2 + 1/(l r)), U = ke qq e^{-r/l} / r
  inline double force_scale(double r2, double qq, double rc, double &energy) const
  {
    const double r = std::sqrt(r2);
    const double rinv = 1.0 / r;
    const double kq = ke * qq;
    if (style == CUT_HARD) {
      energy = kq * rinv;
      return kq * rinv * rinv * rinv;
    }
    if (style == CUT_SHIFTED) {
      const double rcinv = 1.0 / rc;
      energy = kq * (rinv - rcinv + (r - rc) * rcinv * rcinv);
      return kq * (rinv * rinv - rcinv * rcinv) * rinv;
    }
    const double screen = std::exp(-r / lambda);
    energy = kq * screen * rinv;
    return kq * screen * (rinv * rinv + rinv / lambda) * rinv;
  }
};

}    // namespace TriboDEM

#endif
