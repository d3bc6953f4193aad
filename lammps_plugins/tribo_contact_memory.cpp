#include "tribo_contact_memory.h"

#include <algorithm>

namespace TriboDEM {

void ContactMemory::grow(int nmax)
{
  if (nmax <= static_cast<int>(n.size())) return;
  n.resize(nmax, 0);
  rows.resize(stride() * nmax, 0.0);
}

void ContactMemory::store(int i, int nnew, const double *keys, const double *values)
{
  double *m = &rows[stride() * i];
  for (int k = 0; k < nnew; k++) {
    m[2 * k] = keys[k];
    m[2 * k + 1] = values[k];
  }
  n[i] = nnew;
}

void ContactMemory::copy(int from, int to)
{
  n[to] = n[from];
  std::copy_n(&rows[stride() * from], 2 * n[from], &rows[stride() * to]);
}

int ContactMemory::pack(int i, double *buf) const
{
  buf[0] = n[i];
  std::copy_n(row(i), 2 * n[i], buf + 1);
  return 1 + 2 * n[i];
}

int ContactMemory::unpack(int i, const double *buf)
{
  n[i] = static_cast<int>(buf[0]);
  std::copy_n(buf + 1, 2 * n[i], &rows[stride() * i]);
  return 1 + 2 * n[i];
}

}    // namespace TriboDEM
