/* ----------------------------------------------------------------------
   LAMMPS glue for the styles' keyword values (tribo_words.h): the value, or
   one LAMMPS error naming the style, the keyword, its allowed range and the
   word given - where utils::numeric would name only the word.
------------------------------------------------------------------------- */

#ifndef TRIBODEM_TRIBO_ARGS_H
#define TRIBODEM_TRIBO_ARGS_H

#include "tribo_words.h"

#include "error.h"

#include <cmath>
#include <string>

namespace TriboDEM {

// a number in [lo, hi] ((lo, hi] when lo_open); hi may be INFINITY
inline double number_arg(LAMMPS_NS::Error *error, const std::string &style, const std::string &name,
                         const char *word, double lo, double hi, bool lo_open = false)
{
  double v;
  if (!finite_number(word, v) || (lo_open ? !(v > lo) : !(v >= lo)) || !(v <= hi)) {
    const std::string upper = std::isinf(hi) ? "inf)" : fmt::format("{:g}]", hi);
    const std::string lower = std::isinf(lo) ? "(-inf" : fmt::format("{}{:g}", lo_open ? "(" : "[", lo);
    error->all(FLERR, "{}: {} must be a finite number in {}, {}, got '{}'", style, name, lower, upper,
               word ? word : "");
  }
  return v;
}

// an integer in [lo, hi]
inline long long integer_arg(LAMMPS_NS::Error *error, const std::string &style, const std::string &name,
                             const char *word, long long lo, long long hi)
{
  long long v;
  if (!integer_in(word, lo, hi, v))
    error->all(FLERR, "{}: {} must be an integer in [{}, {}], got '{}'", style, name, lo, hi, word ? word : "");
  return v;
}

}    // namespace TriboDEM

#endif
