/* ----------------------------------------------------------------------
   fix tribo/patch keywords (tribo_patch_settings.h)
------------------------------------------------------------------------- */

#include "tribo_patch_settings.h"

#include "tribo_words.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <climits>
#include <string>
#include <utility>
#include <vector>

namespace TriboDEM {

namespace {

const char *const KEYWORDS = "npatch, npatch/type, npatch/area, p, dq, qmax_count, qmax, d0, rule, seed, "
                             "presaturate, electrostatics, maxcontact, log, log/contacts";

std::string range_text(long long lo, long long hi)
{
  return "an integer in [" + std::to_string(lo) + ", " + std::to_string(hi) + "]";
}

// a number as the deck would write it (%g), not std::to_string's fixed 6 decimals
std::string number_text(double x)
{
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.6g", x);
  return buf;
}

bool yes_no(const std::string &w, bool &v)
{
  if (w == "yes" || w == "on" || w == "true" || w == "1") return v = true, true;
  if (w == "no" || w == "off" || w == "false" || w == "0") return v = false, true;
  return false;
}

// a type or a range of types as LAMMPS writes them: 2, 1*3, *2, 2*, *
bool type_range(const std::string &w, int ntypes, int &lo, int &hi)
{
  const auto star = w.find('*');
  long long a, b;
  if (star == std::string::npos) {
    if (!integer_in(w.c_str(), 1, ntypes, a)) return false;
    lo = hi = static_cast<int>(a);
  } else {
    const std::string left = w.substr(0, star), right = w.substr(star + 1);
    lo = left.empty() ? 1 : (integer_in(left.c_str(), 1, ntypes, a) ? static_cast<int>(a) : -1);
    hi = right.empty() ? ntypes : (integer_in(right.c_str(), 1, ntypes, b) ? static_cast<int>(b) : -1);
  }
  return lo >= 1 && hi <= ntypes && lo <= hi;
}

// keywords that set the same thing: the later would silently win
std::string exclusive_keywords(const std::vector<std::string> &keys)
{
  const std::vector<std::pair<std::string, std::string>> pairs = {
      {"npatch/area", "npatch"}, {"npatch/area", "npatch/type"}, {"qmax", "qmax_count"}};
  auto given = [&](const std::string &key) { return std::find(keys.begin(), keys.end(), key) != keys.end(); };
  for (const auto &[a, b] : pairs)
    if (given(a) && given(b)) return a + " and " + b + " both set the " + (a == "qmax" ? "saturation" : "patch counts") +
        ": give one of them";
  return "";
}

}    // namespace

int PatchSettings::max_patches() const
{
  if (patch_area > 0.0) return area_nmax;
  int n = npatch;
  for (size_t t = 1; t < npatch_type.size(); t++) n = std::max(n, npatch_type[t]);
  return n;
}

std::vector<int> PatchSettings::counts_in_use() const
{
  std::vector<int> counts;
  if (patch_area > 0.0) {
    // every count up to 64, then a doubling sample and nmax: d0 is a fraction of the ideal spacing,
    // so feasibility changes smoothly with n, and placing all of 1..4096 would take a minute; an
    // unsampled count that jams is still an error, when a grain needs it
    for (int n = 1; n <= area_nmax; n = n < 64 ? n + 1 : 2 * n) counts.push_back(n);
    if (counts.back() != area_nmax) counts.push_back(area_nmax);
    return counts;
  }
  counts.push_back(npatch);
  for (size_t t = 1; t < npatch_type.size(); t++)
    if (npatch_type[t] > 0) counts.push_back(npatch_type[t]);
  return counts;
}

std::string parse_patch_settings(PatchSettings &s, int narg, const char *const *arg, int ntypes)
{
  s.npatch_type.assign(ntypes + 1, 0);
  std::vector<std::string> keys;    // the keywords given, in order
  int iarg = 0;
  while (iarg < narg) {
    const std::string key = arg[iarg];
    keys.push_back(key);
    auto value = [&](int k) -> std::string { return iarg + k < narg ? arg[iarg + k] : ""; };
    auto bad = [&](const std::string &what) { return key + " " + what + ", got '" + value(1) + "'"; };
    double x;
    long long n;
    bool flag;
    const std::string patches = range_text(1, MAX_PATCHES);
    if (key == "npatch") {
      if (!integer_in(value(1).c_str(), 1, MAX_PATCHES, n)) return bad("must be " + patches);
      s.npatch = static_cast<int>(n);
      iarg += 2;
    } else if (key == "npatch/type") {
      int lo, hi;
      if (!type_range(value(1), ntypes, lo, hi))
        return key + " needs a type or type range within 1.." + std::to_string(ntypes) + ", got '" + value(1) + "'";
      if (!integer_in(value(2).c_str(), 1, MAX_PATCHES, n))
        return key + " count must be " + patches + ", got '" + value(2) + "'";
      for (int t = lo; t <= hi; t++) s.npatch_type[t] = static_cast<int>(n);
      iarg += 3;
    } else if (key == "npatch/area") {
      if (!finite_number(value(1).c_str(), x) || x <= 0.0) return bad("patch area must be > 0");
      if (!integer_in(value(2).c_str(), 1, MAX_PATCHES, n))
        return key + " nmax must be " + patches + ", got '" + value(2) + "'";
      s.patch_area = x;
      s.area_nmax = static_cast<int>(n);
      iarg += 3;
    } else if (key == "p") {
      if (!finite_number(value(1).c_str(), x) || x < 0.0 || x > 1.0)
        return "donor probability " + bad("must be in [0,1]");
      s.p = x;
      iarg += 2;
    } else if (key == "dq") {
      if (!finite_number(value(1).c_str(), x) || x <= 0.0) return "charge quantum " + bad("must be > 0");
      s.dq = x;
      iarg += 2;
    } else if (key == "qmax_count") {
      if (!integer_in(value(1).c_str(), 1, MAX_QUANTA, n)) return bad("must be " + range_text(1, MAX_QUANTA));
      s.cap = static_cast<int>(n);
      s.qmax = 0.0;
      iarg += 2;
    } else if (key == "qmax") {
      if (!finite_number(value(1).c_str(), x) || x <= 0.0) return bad("must be > 0");
      s.qmax = x;
      iarg += 2;
    } else if (key == "d0") {
      if (!finite_number(value(1).c_str(), x) || x < 0.0) return "d0 factor must be >= 0, got '" + value(1) + "'";
      s.d0 = x;
      iarg += 2;
    } else if (key == "rule") {
      if (value(1) == "onset") s.rule = RULE_ONSET;
      else if (value(1) == "every-step") s.rule = RULE_EVERY_STEP;
      else return bad("must be onset or every-step");
      iarg += 2;
    } else if (key == "seed") {
      if (!integer_in(value(1).c_str(), 1, LLONG_MAX, n)) return bad("must be a positive integer");
      s.seed = n;
      iarg += 2;
    } else if (key == "presaturate" || key == "electrostatics" || key == "log/contacts") {
      if (!yes_no(value(1), flag)) return bad("must be yes or no");
      (key == "presaturate" ? s.presaturate : key == "electrostatics" ? s.electrostatics : s.log_contacts) = flag;
      iarg += 2;
    } else if (key == "maxcontact") {
      if (!integer_in(value(1).c_str(), 1, MAX_CONTACTS, n)) return bad("must be " + range_text(1, MAX_CONTACTS));
      s.maxcontact = static_cast<int>(n);
      iarg += 2;
    } else if (key == "log") {
      if (value(1).empty()) return "log needs a file name";
      s.logfile = value(1);
      iarg += 2;
    } else {
      return "unknown keyword " + key + " (allowed: " + KEYWORDS + ")";
    }
  }
  if (s.log_contacts && s.logfile.empty()) return "log/contacts yes needs a log file (keyword log)";
  return exclusive_keywords(keys);
}

std::string resolve_cap(PatchSettings &s, std::string &warning)
{
  warning.clear();
  if (s.qmax <= 0.0) return "";
  // q_max must hold a whole number of quanta: the cap is a transfer count
  const double ratio = s.qmax / s.dq;
  if (!(ratio <= MAX_QUANTA))
    return "qmax " + number_text(s.qmax) + " is " + number_text(ratio) + " quanta of dq = " + number_text(s.dq) +
        ", more than " + std::to_string(MAX_QUANTA) + ": use a larger dq or a smaller qmax";
  s.cap = static_cast<int>(std::floor(ratio + 1.0e-9));
  if (s.cap < 1) return "qmax " + number_text(s.qmax) + " is smaller than dq " + number_text(s.dq);
  if (std::fabs(ratio - s.cap) > 1.0e-6 * ratio)
    warning = "qmax/dq = " + number_text(ratio) + " is not an integer; using a cap of " + std::to_string(s.cap) +
        " transfers (q_max = " + number_text(s.cap * s.dq) + ")";
  return "";
}

}    // namespace TriboDEM
