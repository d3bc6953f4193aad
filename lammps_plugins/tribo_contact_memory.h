/* ----------------------------------------------------------------------
   Contact memory of the contact-charging fixes: per grain, the contacts
   with higher-key partners it decided at its last step, each as (partner
   key, value). The value is what the model remembers of the contact: the
   patch pair code of its last settled attempt (fix tribo/patch), whether
   its onset packet was settled (tribo/trapped), the contact area of the
   last settled step (tribo/condenser). Partner keys are grain keys
   (tribo_grain_keys.h, unchanged by ID renumbering). Rows migrate with the
   grains (pack/unpack) and go into restarts. No LAMMPS dependency.
------------------------------------------------------------------------- */

#ifndef TRIBODEM_TRIBO_CONTACT_MEMORY_H
#define TRIBODEM_TRIBO_CONTACT_MEMORY_H

#include <cstddef>
#include <vector>

namespace TriboDEM {

// most contacts remembered per grain (the charging fixes' maxcontact): every grain's memory is this
// wide, so an input cannot make it unbounded (docs/fix_tribo_patch.md, "Syntax")
constexpr int MAX_CONTACTS = 1024;

class ContactMemory {
 public:
  explicit ContactMemory(int maxcontact) : maxc(maxcontact) {}
  int maxcontact() const { return maxc; }
  void grow(int nmax);
  int size(int i) const { return n[i]; }
  void forget(int i) { n[i] = 0; }
  // the value remembered for partner `key` (its first entry), or `absent` (a new contact);
  // a scan without an early exit (the exit would be unpredictable)
  double recall(int i, double key, double absent) const
  {
    const double *m = row(i);
    double value = absent;
    bool found = false;
    for (int k = 0; k < n[i]; k++) {
      const bool hit = !found && m[2 * k] == key;
      value = hit ? m[2 * k + 1] : value;
      found = found || hit;
    }
    return value;
  }
  // the new memory of grain i: nnew contacts (nnew <= maxcontact)
  void store(int i, int nnew, const double *keys, const double *values);
  void set_value(int i, int slot, double v) { rows[stride() * i + 2 * slot + 1] = v; }
  void copy(int from, int to);
  // 1 + 2 size(i) values
  int pack(int i, double *buf) const;
  int unpack(int i, const double *buf);
  int packed_max() const { return 1 + 2 * maxc; }
  const double *row(int i) const { return &rows[stride() * i]; }
  double bytes() const { return rows.capacity() * sizeof(double) + n.capacity() * sizeof(int); }

 private:
  int maxc;
  std::vector<double> rows;    // per grain 2 maxcontact: [2k] partner key, [2k+1] value
  std::vector<int> n;
  size_t stride() const { return 2 * static_cast<size_t>(maxc); }
};

}    // namespace TriboDEM

#endif
