/* ----------------------------------------------------------------------
   Coulomb settings parser (tribo_coulomb_settings.h)
------------------------------------------------------------------------- */

#include "tribo_coulomb_settings.h"

#include "tribo_words.h"

#include <string>

namespace TriboDEM {

const char *const COULOMB_KEYWORDS = "cutoff, rcut, rcut/diameter, soften, soften/radius";

namespace {

// the value of keyword arg[iarg] (at arg[iarg + 1 + offset]) as a number >= 0 (> 0 when positive)
int number_after(int narg, const char *const *arg, int iarg, int offset, bool positive, const char *what,
                 double &value, std::string &error)
{
  const int at = iarg + 1 + offset;
  if (at >= narg || !finite_number(arg[at], value) || (positive ? value <= 0.0 : value < 0.0)) {
    error = std::string(what) + (positive ? " must be > 0" : " must be >= 0") + " (a finite number), got " +
        (at < narg ? arg[at] : "nothing");
    return -1;
  }
  return 2 + offset;
}

// "hard, shifted or screened LAMBDA": the laws of the table, for messages
std::string law_words()
{
  std::string words;
  int n = 0;
#define TRIBODEM_LAW_LIST(id, word, kind, length) \
  words += std::string(n++ ? (n == N_COULOMB_LAWS ? " or " : ", ") : "") + word + ((length) ? " LAMBDA" : "");
  TRIBODEM_COULOMB_LAWS(TRIBODEM_LAW_LIST)
#undef TRIBODEM_LAW_LIST
  return words;
}

constexpr double MAX_SOFTENING = 1.0e100;

// record that keyword `which` of a pair set a value; false (and the error) if the other one did
bool given_once(int &recorded, int which, const char *conflict, std::string &error)
{
  if (recorded && recorded != which) {
    error = std::string(conflict) + ": give one of them";
    return false;
  }
  recorded = which;
  return true;
}

}    // namespace

int parse_coulomb_keyword(CoulombSettings &s, int narg, const char *const *arg, int iarg,
                          std::string &error)
{
  const std::string key = arg[iarg];
  if (key == "cutoff") {
    const std::string law = iarg + 1 < narg ? arg[iarg + 1] : "";
    // the laws of TRIBODEM_COULOMB_LAWS (tribo_coulomb.h); a law with a length takes it next
#define TRIBODEM_LAW_WORD(id, word, kind, length)                                                     \
    if (law == word) {                                                                                \
      if (!(length)) {                                                                                \
        s.law = id;                                                                                   \
        s.lambda = 0.0;                                                                               \
        return 2;                                                                                     \
      }                                                                                               \
      const int used = number_after(narg, arg, iarg, 1, true, "cutoff " word " LAMBDA (screening length)", \
                                    s.lambda, error);                                                  \
      if (used > 0) s.law = id;                                                                       \
      return used;                                                                                    \
    }
    TRIBODEM_COULOMB_LAWS(TRIBODEM_LAW_WORD)
#undef TRIBODEM_LAW_WORD
    if (law == "yukawa")
      error = "cutoff yukawa is now spelled cutoff screened LAMBDA (under pair_style hybrid/overlay the "
              "word yukawa starts LAMMPS' pair style yukawa)";
    else if (law.empty())
      error = "cutoff needs " + law_words() + ", got nothing (under pair_style hybrid/overlay a word "
              "that names a LAMMPS pair style, such as yukawa or soft, ends this style's arguments; "
              "the screened law is written cutoff screened LAMBDA)";
    else
      error = "cutoff must be " + law_words() + ", got " + law;
    return -1;
  }
  if (key == "rcut" || key == "rcut/diameter") {
    double value;
    const int used = number_after(narg, arg, iarg, 0, true, key.c_str(), value, error);
    if (used < 0) return used;
    if (!given_once(s.rcut_keyword, key == "rcut" ? 1 : 2, "rcut and rcut/diameter both set the cut-off", error))
      return -1;
    s.rcut = key == "rcut" ? value : 0.0;
    s.rcut_factor = key == "rcut" ? 0.0 : value;
    return used;
  }
  if (key == "soften" || key == "soften/radius") {
    double value;
    const int used = number_after(narg, arg, iarg, 0, false, key.c_str(), value, error);
    if (used < 0) return used;
    if (value > MAX_SOFTENING) {    // its square enters every force: it must stay finite
      error = key + " must be <= 1e100, got " + arg[iarg + 1];
      return -1;
    }
    if (!given_once(s.soften_keyword, key == "soften" ? 1 : 2, "soften and soften/radius both set the softening",
                    error))
      return -1;
    s.soften = key == "soften" ? value : 0.0;
    s.soften_factor = key == "soften" ? 0.0 : value;
    return used;
  }
  return 0;
}

}    // namespace TriboDEM
