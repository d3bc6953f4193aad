#include "tribo_transfer_round.h"

#include <algorithm>

namespace TriboDEM {

void TransferRound::grow(int nmax)
{
  if (nmax <= nmax_best) return;
  best.resize(static_cast<size_t>(w) * nmax, NO_KEY);
  nmax_best = nmax;
}

void TransferRound::clear_keys()
{
  for (int i : keyed) std::fill_n(&best[slot(i, 0)], w, NO_KEY);
  keyed.clear();
}

int TransferRound::pack_keys(int i, double *buf) const
{
  std::copy_n(&best[slot(i, 0)], w, buf);
  return w;
}

void TransferRound::unpack_keys_min(int i, const double *buf)
{
  bool has_key = false;
  for (int k = 0; k < w; k++) {
    if (buf[k] < best[slot(i, k)]) {
      best[slot(i, k)] = buf[k];
      has_key = true;
    }
  }
  if (has_key) keyed.push_back(i);
}

void TransferRound::unpack_keys(int i, const double *buf)
{
  bool has_key = false;
  for (int k = 0; k < w; k++) {
    best[slot(i, k)] = buf[k];
    has_key = has_key || buf[k] != NO_KEY;
  }
  if (has_key) keyed.push_back(i);
}

}    // namespace TriboDEM
