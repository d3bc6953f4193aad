/* ----------------------------------------------------------------------
   One virial term in LAMMPS' order (xx, yy, zz, xy, xz, yz): v = a (x) b,
   v[3] = a_x b_y, v[4] = a_x b_z, v[5] = a_y b_z. LAMMPS' pair styles pass
   (separation, force) (Pair::ev_tally_xyz), its wall fixes (force,
   separation) (FixWallRegion): the term differs only for a force that is
   not along the separation. No LAMMPS dependency.
------------------------------------------------------------------------- */
#ifndef TRIBODEM_TRIBO_VIRIAL_H
#define TRIBODEM_TRIBO_VIRIAL_H

namespace TriboDEM {

inline void virial_term(const double *a, const double *b, double *v)
{
  v[0] = a[0] * b[0];
  v[1] = a[1] * b[1];
  v[2] = a[2] * b[2];
  v[3] = a[0] * b[1];
  v[4] = a[0] * b[2];
  v[5] = a[1] * b[2];
}

}    // namespace TriboDEM
#endif
