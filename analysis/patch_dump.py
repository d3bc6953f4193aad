"""The patch dump of a tribocharged run, for OVITO (docs/ovito.md): one particle per surface
patch at its world position, at every frame of the grain dump.

The patches are not simulated particles: every frame of the grain dump carries fix tribo/patch's
per-atom state (quaternion, patch key, patch charges), and charge.patches_of_frame regenerates
each grain's patches from it exactly as the fix makes them (docs/model.md, "Patch keys"). Columns
(a LAMMPS `dump custom` text file, which OVITO reads by its column names):

    id      patch number in the frame, 1..N n (grain by grain)
    grain   the grain's atom id (the `id` of dump.lammpstrj)
    patch   the patch index on its grain, 1..n
    donor   1 donor, 0 acceptor
    q       the patch charge (C)
    x y z   the patch generator on the grain's surface (m)
    radius  a display radius, R / sqrt(n): the patches of a grain overlap little
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from .charge import patches_of_frame
from .dump import DUMP_FILE, iter_dump_frames
from .io import atomic_path

PATCH_FRAMES_FILE = "patch_frames.lammpstrj"
COLUMNS = "id grain patch donor q x y z radius"


def patch_rows(patches) -> np.ndarray:
    """(M, 9) rows of the patch dump of one frame (charge.Patches), grain by grain."""
    n_grains, n_max = patches.charges.shape
    present = np.isfinite(patches.positions[..., 0])
    grain = np.repeat(patches.ids[:, None], n_max, axis=1)
    index = np.tile(np.arange(1, n_max + 1), (n_grains, 1))
    display = patches.radii / np.sqrt(present.sum(axis=1).clip(min=1))
    radius = np.repeat(display[:, None], n_max, axis=1)
    rows = np.column_stack([grain[present], index[present], patches.donor[present].astype(int),
                            patches.charges[present], patches.positions[present], radius[present]])
    return np.column_stack([np.arange(1, len(rows) + 1), rows])


def has_patch_state(dump: str | os.PathLike) -> bool:
    """The grain dump carries fix tribo/patch's per-atom columns (tribo runs of this driver; fix
    tribo/trapped's three per-atom columns are f_tribo[1..3] too, without the patch charges)."""
    from lammps_plugins.patch_physics import output_columns

    with open(dump) as handle:
        header = [handle.readline() for _ in range(9)][-1]
    return f"f_tribo[{output_columns().patch0 + 1}]" in header.split()


def write_patch_dump(run_dir: str | os.PathLike, params: dict, out: str | os.PathLike | None = None) -> Path:
    """DIR/patch_frames.lammpstrj from DIR/dump.lammpstrj (atomically); its path."""
    run_dir = Path(run_dir)
    path = Path(out) if out is not None else run_dir / PATCH_FRAMES_FILE
    cache: dict = {}
    with atomic_path(path) as tmp, open(tmp, "w") as handle:
        for frame in iter_dump_frames(run_dir / DUMP_FILE):
            if "f_tribo[1]" not in frame.columns:
                raise ValueError(f"{run_dir / DUMP_FILE}: no fix tribo/patch columns (f_tribo[*]): not a tribo run "
                                 "of this version of the driver")
            rows = patch_rows(patches_of_frame(frame.columns, params, cache))
            box = frame.box or ["ITEM: BOX BOUNDS ff ff ff", "-1 1", "-1 1", "-1 1"]
            handle.write(f"ITEM: TIMESTEP\n{frame.step}\nITEM: NUMBER OF ATOMS\n{len(rows)}\n" + "\n".join(box)
                         + f"\nITEM: ATOMS {COLUMNS}\n")
            np.savetxt(handle, rows, fmt=["%d", "%d", "%d", "%d", "%.9g", "%.9g", "%.9g", "%.9g", "%.6g"])
    return path
