"""Writing LAMMPS data files of spherical grains (atom_style sphere, optionally with charge)."""

from __future__ import annotations

from pathlib import Path

import numpy as np


def write_sphere_data(path: Path, *, box, types: np.ndarray, radii: np.ndarray, density: float,
                      positions: np.ndarray, n_types: int, title: str, charge: bool = False) -> Path:
    """Atoms section in the column order of `atom_style sphere` (id type diameter density x y z),
    or of `atom_style hybrid sphere charge` (id type x y z diameter density q) when charge."""
    path = Path(path)
    n = len(radii)
    ids = np.arange(1, n + 1)
    lines = [f"{title}", "", f"{n} atoms", f"{n_types} atom types", ""]
    for (lo, hi), name in zip(box, "xyz"):
        lines.append(f"{lo:.12g} {hi:.12g} {name}lo {name}hi")
    lines += ["", "Atoms # " + ("hybrid" if charge else "sphere"), ""]
    for i in range(n):
        x, y, z = positions[i]
        if charge:
            lines.append(f"{ids[i]} {types[i]} {x:.12g} {y:.12g} {z:.12g} {2 * radii[i]:.12g} {density:.12g} 0")
        else:
            lines.append(f"{ids[i]} {types[i]} {2 * radii[i]:.12g} {density:.12g} {x:.12g} {y:.12g} {z:.12g}")
    from .folders import write_text_atomic

    write_text_atomic(path, "\n".join(lines) + "\n")  # no temporary file is left if writing fails
    return path
