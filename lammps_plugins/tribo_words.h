/* ----------------------------------------------------------------------
   Keyword values as whole words (LAMMPS-free): a number or an integer in a
   range, never a prefix ("1.5x"), never NaN or inf, never an integer wrapped
   to fit its type (2147483648 for an int). Used by the styles' keyword parsers.
------------------------------------------------------------------------- */

#ifndef TRIBODEM_TRIBO_WORDS_H
#define TRIBODEM_TRIBO_WORDS_H

#include <cerrno>
#include <cmath>
#include <cstdlib>

namespace TriboDEM {

// whether the whole word w is a finite number (into v)
inline bool finite_number(const char *w, double &v)
{
  if (!w || !*w) return false;
  char *end = nullptr;
  errno = 0;
  v = std::strtod(w, &end);
  return errno == 0 && *end == '\0' && std::isfinite(v);
}

// whether the whole word w is an integer in [lo, hi] (into v)
inline bool integer_in(const char *w, long long lo, long long hi, long long &v)
{
  if (!w || !*w) return false;
  char *end = nullptr;
  errno = 0;
  v = std::strtoll(w, &end, 10);
  return errno == 0 && *end == '\0' && v >= lo && v <= hi;
}

}    // namespace TriboDEM

#endif
