/* ----------------------------------------------------------------------
   Column layout of fix tribo/patch's per-atom output array (0-based here;
   LAMMPS' f_ID[k] numbers them from 1). The one definition of the layout:
   Python reads it through the physics C API (tribodem_output_columns), so
   driver, analysis and tests never re-declare it (docs/fix_tribo_patch.md,
   "Output").
------------------------------------------------------------------------- */

#ifndef TRIBODEM_TRIBO_OUTPUTS_H
#define TRIBODEM_TRIBO_OUTPUTS_H

namespace TriboDEM {

enum PatchOutputColumn {
  OUT_NET_CHARGE = 0,    // sum of the patch charges of the grain
  OUT_QUAT = 1,          // orientation quaternion w, x, y, z (4 columns)
  OUT_NPATCH = 5,        // patch count of the grain (0 outside the fix group)
  OUT_PATCH_KEY = 6,     // the grain's patch key: its patches are generated from (seed, key)
  OUT_PATCH0 = 7,        // charge of patch 0; patch k at OUT_PATCH0 + k
};

}    // namespace TriboDEM

#endif
