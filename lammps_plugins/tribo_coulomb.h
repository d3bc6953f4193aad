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
#include <type_traits>

namespace TriboDEM {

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

// The Coulomb laws. Each is a struct with
//   template <bool SOFT> static double force(r2, eps2, kq, shift, lambinv, e):
// the force scale and energy (e) for kq = ke qa qb at squared distance r2 < rc^2, softening eps2
// (used only when SOFT), screening 1/lambda; and `vector`: whether the vector kernels
// (AVX-512 and AVX2: vector_law in tribo_patch_rows.h) have its formula (else the portable kernel).
struct HardLaw {
  static constexpr bool vector = true;
  template <bool SOFT>
  static double force(double r2, double eps2, double kq, const ShiftTerms &, double, double &e)
  {
    const double sinv = 1.0 / std::sqrt(SOFT ? r2 + eps2 : r2);
    e = kq * sinv;
    return e * sinv * sinv;
  }
};

struct ShiftedLaw {
  static constexpr bool vector = true;
  template <bool SOFT>
  static double force(double r2, double eps2, double kq, const ShiftTerms &shift, double, double &e)
  {
    const double s2 = SOFT ? r2 + eps2 : r2;
    const double sinv = 1.0 / std::sqrt(s2);
    const double r = SOFT ? std::sqrt(r2) : s2 * sinv;
    // softened, r = 0: the direction r_a - r_b is 0, so is the force (finite fscale)
    const double rinv = SOFT ? (r2 > 0.0 ? 1.0 / r : 0.0) : sinv;
    e = kq * (sinv - shift.uc + (r - shift.rc) * shift.fc);
    return kq * (sinv * sinv * sinv - shift.fc * rinv);
  }
};

struct ScreenedLaw {
  static constexpr bool vector = false;    // the vector code has no exponential
  template <bool SOFT>
  static double force(double r2, double eps2, double kq, const ShiftTerms &, double lambinv, double &e)
  {
    const double s2 = SOFT ? r2 + eps2 : r2;
    const double sinv = 1.0 / std::sqrt(s2);
    const double screen = std::exp(-s2 * sinv * lambinv);
    e = kq * screen * sinv;
    return e * (sinv + lambinv) * sinv;
  }
};

// THE table of laws, the one place a new law is added (with its struct above; the Python side:
// COULOMB_LAWS in lammps_plugins/patch_physics.py). X(id, keyword, law struct, needs a length):
// the id is its value in CoulombCutoff (the C API's `style`), the keyword its word after `cutoff`
// (tribo_coulomb_settings.cpp), a law that needs a length takes it after the keyword (lambda).
#define TRIBODEM_COULOMB_LAWS(X)                \
  X(CUT_HARD, "hard", HardLaw, false)           \
  X(CUT_SHIFTED, "shifted", ShiftedLaw, false)  \
  X(CUT_YUKAWA, "screened", ScreenedLaw, true)

#define TRIBODEM_LAW_ID(id, word, law, length) id,
enum CoulombCutoff { TRIBODEM_COULOMB_LAWS(TRIBODEM_LAW_ID) N_COULOMB_LAWS };
#undef TRIBODEM_LAW_ID

// the law struct of a CoulombCutoff value
template <int STYLE> struct LawOf;
#define TRIBODEM_LAW_OF(id, word, law, length) \
  template <> struct LawOf<id> {               \
    using type = law;                          \
  };
TRIBODEM_COULOMB_LAWS(TRIBODEM_LAW_OF)
#undef TRIBODEM_LAW_OF

// force scale and energy of law STYLE (see the law structs)
template <int STYLE, bool SOFT>
inline double patch_kernel(double r2, double eps2, double kq, const ShiftTerms &shift,
                           double lambinv, double &e)
{
  return LawOf<STYLE>::type::template force<SOFT>(r2, eps2, kq, shift, lambinv, e);
}

// calls fn(std::integral_constant<int, STYLE>()) for the law `style` at run time
template <class Fn> inline void with_law(int style, Fn &&fn)
{
#define TRIBODEM_LAW_CASE(id, word, law, length) \
  if (style == id) return fn(std::integral_constant<int, id>());
  TRIBODEM_COULOMB_LAWS(TRIBODEM_LAW_CASE)
#undef TRIBODEM_LAW_CASE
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
    const double lambinv = lambda > 0.0 ? 1.0 / lambda : 0.0;
    const double kq = ke * qq;
    double fscale = 0.0;
    with_law(style, [&](auto law) {
      constexpr int STYLE = decltype(law)::value;
      fscale = eps2 > 0.0 ? patch_kernel<STYLE, true>(r2, eps2, kq, shift, lambinv, energy)
                          : patch_kernel<STYLE, false>(r2, eps2, kq, shift, lambinv, energy);
    });
    return fscale;
  }
};

}    // namespace TriboDEM

#endif
