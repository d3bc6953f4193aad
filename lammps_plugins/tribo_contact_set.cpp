#include "tribo_contact_set.h"

namespace TriboDEM {

void ContactSet::group(int nlocal)
{
  first.assign(nlocal + 1, 0);
  for (int c = 0; c < ncontacts; c++)
    if (contacts[c].lo < nlocal) first[contacts[c].lo + 1]++;
  for (int i = 0; i < nlocal; i++) first[i + 1] += first[i];
  grouped_.resize(first[nlocal]);
  fill.assign(first.begin(), first.end() - 1);
  for (int c = 0; c < ncontacts; c++)
    if (contacts[c].lo < nlocal) grouped_[fill[contacts[c].lo]++] = contacts[c];
}

}    // namespace TriboDEM
