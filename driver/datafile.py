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
    lines += [_atom_line(ids[i], types[i], positions[i], radii[i], density, charge) for i in range(n)]
    from .folders import write_text_atomic

    write_text_atomic(path, "\n".join(lines) + "\n")  # no temporary file is left if writing fails
    return path


def _atom_line(atom_id: int, atom_type: int, x, radius: float, density: float, charge: bool) -> str:
    """One Atoms line of atom_style sphere, or hybrid sphere charge (q = 0) when charge."""
    if charge:
        return f"{atom_id} {atom_type} {x[0]:.12g} {x[1]:.12g} {x[2]:.12g} {2 * radius:.12g} {density:.12g} 0"
    return f"{atom_id} {atom_type} {2 * radius:.12g} {density:.12g} {x[0]:.12g} {x[1]:.12g} {x[2]:.12g}"


def write_clump_data(path: Path, *, box, positions: np.ndarray, angles: np.ndarray, radii: np.ndarray,
                     offsets: np.ndarray, sphere_radii: np.ndarray, density: float, title: str,
                     charge: bool = False) -> Path:
    """Star clumps (driver/star.py) as atom_style sphere atoms plus a Molecules section (the
    `fix property/atom mol` of the deck): grain g, of equivalent radius radii[g], centred at
    positions[g] and turned by angles[g], is molecule g + 1 of K spheres (offsets, sphere_radii of
    R_eq = 1). `density` is the spheres' own, chosen by the caller so that they weigh the body;
    charge: atom_style hybrid sphere charge (tribocharging, a patch model on every sphere)."""
    from .folders import write_text_atomic
    from .star import rotated

    path = Path(path)
    n, k = len(radii), len(sphere_radii)
    lines = [title, "", f"{n * k} atoms", "1 atom types", ""]
    for (lo, hi), name in zip(box, "xyz"):
        lines.append(f"{lo:.12g} {hi:.12g} {name}lo {name}hi")
    lines += ["", "Atoms # " + ("hybrid" if charge else "sphere"), ""]
    atom = 0
    for g in range(n):
        centres = positions[g, :2] + radii[g] * rotated(offsets, angles[g])
        for (x, y), r in zip(centres, sphere_radii * radii[g]):
            atom += 1
            lines.append(_atom_line(atom, 1, (x, y, 0.0), r, density, charge))
    lines += ["", "Molecules", ""]
    lines += [f"{a + 1} {a // k + 1}" for a in range(n * k)]
    write_text_atomic(path, "\n".join(lines) + "\n")
    return path


def write_body_file(path: Path, *, positions: np.ndarray, bodies: list[dict]) -> Path:
    """The `fix rigid/small ... infile` file: per body (molecule ID) its mass, centre, inertia (lab
    frame; a star's in-plane inertia is isotropic, so any turn about z keeps it) and zero motion."""
    from .folders import write_text_atomic

    lines = ["# tribodem: mass, centre and inertia of every star (driver/star.py, docs/grain_shape.md)",
             f"{len(bodies)}"]
    for g, (body, (x, y, z)) in enumerate(zip(bodies, positions)):
        lines.append(f"{g + 1} {body['mass']:.12g} {x:.12g} {y:.12g} {z:.12g} {body['ixx']:.12g} {body['iyy']:.12g} "
                     f"{body['izz']:.12g} 0 0 0 0 0 0 0 0 0 0 0 0")
    write_text_atomic(Path(path), "\n".join(lines) + "\n")
    return Path(path)
