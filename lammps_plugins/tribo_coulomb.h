/* ----------------------------------------------------------------------
   Patch-patch Coulomb kernels (docs/model.md, "Electrostatics"):
   hard cut-off, shifted-force cut-off, Debye/Yukawa screening with a
   cut-off, each optionally Plummer-softened. For a patch pair at distance
   r < rc with charges qa, qb:
     force on a = fscale * (r_a - r_b),   energy = e.
   ke is Coulomb's constant in the deck's units (LAMMPS force->qqrd2e).
   No LAMMPS dependency (unit-tested through tribodem_physics.so).

   Softening (docs/pair_coul_patch.md, "Softening"): a patch's charge is
   spread over its area, so the point-charge singularity is replaced by
   Plummer's law with s = sqrt(r^2 + eps^2) in place of r:
     hard:    F = ke qq r / s^3,                U = ke qq / s
     shifted: F = ke qq (r / s^3 - rc / sc^3),  U = ke qq (1/s - 1/sc + (r - rc) rc / sc^3)
              (sc = sqrt(rc^2 + eps^2); F and U both reach 0 at rc)
     yukawa:  F = ke qq e^{-s/l} (1/s^2 + 1/(l s)) r / s,  U = ke qq e^{-s/l} / s
   eps = 0 is pure Coulomb (the specification's law). Every force is the
   exact -dU/dr of its energy.
------------------------------------------------------------------------- */

#ifndef TRIBODEM_TRIBO_COULOMB_H
#define TRIBODEM_TRIBO_COULOMB_H

#include <cmath>

namespace TriboDEM {

enum CoulombCutoff { CUT_HARD = 0, CUT_SHIFTED = 1, CUT_YUKAWA = 2 };

// constants of the shifted form for a cut-off rc and softening eps^2
struct ShiftTerms {
  double rc = 0.0;
  double uc = 0.0;    // 1 / sc
  double fc = 0.0;    // rc / sc^3 (the softened force at rc per unit ke qq)
};

inline ShiftTerms shift_terms(double rc, double eps2)
{
  ShiftTerms s;
  s.rc = rc;
  s.uc = 1.0 / std::sqrt(rc * rc + eps2);
  s.fc = rc * s.uc * s.uc * s.uc;
  return s;
}

// force scale and energy (e) for kq = ke qa qb at squared distance r2 < rc^2, softening eps2
// (used only when SOFT), screening 1/lambda (yukawa)
template <int STYLE, bool SOFT>
inline double patch_kernel(double r2, double eps2, double kq, const ShiftTerms &shift,
                           double lambinv, double &e)
{
  const double s2 = SOFT ? r2 + eps2 : r2;
  const double sinv = 1.0 / std::sqrt(s2);
  if (STYLE == CUT_HARD) {
    e = kq * sinv;
    return e * sinv * sinv;
  }
  if (STYLE == CUT_SHIFTED) {
    const double r = SOFT ? std::sqrt(r2) : s2 * sinv;
    // softened, r = 0: the direction r_a - r_b is 0, so is the force (finite fscale)
    const double rinv = SOFT ? (r2 > 0.0 ? 1.0 / r : 0.0) : sinv;
    e = kq * (sinv - shift.uc + (r - shift.rc) * shift.fc);
    return kq * (sinv * sinv * sinv - shift.fc * rinv);
  }
  const double screen = std::exp(-s2 * sinv * lambinv);
  e = kq * screen * sinv;
  return e * (sinv + lambinv) * sinv;
}

struct CoulombKernel {
  int style = CUT_HARD;
  double ke = 1.0;        // Coulomb's constant (energy * distance / charge^2)
  double lambda = 0.0;    // Debye screening length (CUT_YUKAWA)
  double eps = 0.0;       // Plummer softening length (0: pure Coulomb)

  // one patch pair, qq = qa * qb, r2 < rc^2 (reference path for tests; the pair style calls
  // patch_kernel directly in its loops)
  inline double force_scale(double r2, double qq, double rc, double &energy) const
  {
    const double eps2 = eps * eps;
    const ShiftTerms shift = shift_terms(rc, eps2);
    const double lambinv = style == CUT_YUKAWA ? 1.0 / lambda : 0.0;
    const double kq = ke * qq;
    const bool soft = eps2 > 0.0;
    if (style == CUT_HARD)
      return soft ? patch_kernel<CUT_HARD, true>(r2, eps2, kq, shift, lambinv, energy)
                  : patch_kernel<CUT_HARD, false>(r2, eps2, kq, shift, lambinv, energy);
    if (style == CUT_SHIFTED)
      return soft ? patch_kernel<CUT_SHIFTED, true>(r2, eps2, kq, shift, lambinv, energy)
                  : patch_kernel<CUT_SHIFTED, false>(r2, eps2, kq, shift, lambinv, energy);
    return soft ? patch_kernel<CUT_YUKAWA, true>(r2, eps2, kq, shift, lambinv, energy)
                : patch_kernel<CUT_YUKAWA, false>(r2, eps2, kq, shift, lambinv, energy);
  }
};

}    // namespace TriboDEM

#endif
