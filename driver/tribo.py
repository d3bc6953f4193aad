"""Template variables of patch tribocharging (fix tribo/patch + pair coul/patch), shared by the
scenarios, and the analytic saturation charge of docs/model.md, "Saturation charge"."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

CHARGE_FILE = "charge.dat"
MULTIRATE_FILE = "coulomb_multirate.dat"    # coulomb_every > 1: staleness of the held forces
PATCH_FILE = "patches.lammpstrj"


def lammps_round(value: float) -> int:
    """LAMMPS' round() of an equal-style variable: half away from zero (Python's round() is
    half to even), so that the driver and the deck's own formulas agree."""
    return int(math.floor(value + 0.5)) if value >= 0 else int(math.ceil(value - 0.5))


def patch_counts(params) -> dict[int, int]:
    """Patches per atom type: n on the small grains, n (R_L/R_S)^2 on the large ones (constant
    patch area, docs/model.md, "Patch model"; the deck's n_patches_2 = round(n_patches size_ratio^2))."""
    counts = {1: params.n_patches}
    if getattr(params, "bidisperse", False):
        counts[2] = max(1, lammps_round(params.n_patches * float(f"{params.size_ratio:.12g}") ** 2))
    return counts


def coulomb_law(params) -> str:
    """The `cutoff` keyword of pair coul/patch and fix tribo/wall (screening = yukawa or
    screened renders `cutoff screened LAMBDA`: the word yukawa would start LAMMPS' pair style
    yukawa inside pair_style hybrid/overlay)."""
    if params.screening in ("yukawa", "screened"):
        return f"cutoff screened {params.debye_length * 2 * params.radius:.12g}"
    return f"cutoff {params.screening}"


def tribo_context(params, absolute_cutoff: bool = False) -> dict[str, Any]:
    """Variables of the `tribo` parts of templates/base.lmp.j2 (tribo False for plain decks).

    absolute_cutoff: give coul/patch one r_cut (coulomb_cutoff mean diameters) instead of
    `rcut/diameter`, for decks whose atom types have no grains when the run starts (the
    recoater's top-up type): LAMMPS cannot size their neighbour cut-off from the grains."""
    if not getattr(params, "tribo", False):
        return {"tribo": False, "coulomb": False, "atom_style": "sphere"}
    counts = patch_counts(params)
    # the counts are deck variables (n_patches, n_patches_2: base.lmp.j2)
    spec = "npatch ${n_patches}" if len(counts) == 1 else "npatch/type 1 ${n_patches} npatch/type 2 ${n_patches_2}"
    style = coulomb_law(params)
    cutoff = (f"rcut {params.coulomb_cutoff * 2 * params.radius:.12g}" if absolute_cutoff
              else f"rcut/diameter {params.coulomb_cutoff:.12g}")
    coulomb_style = f"{style} {cutoff}"
    if params.patch_softening > 0:
        coulomb_style += f" soften/radius {params.patch_softening:.12g}"
    coulomb_style += " every ${coulomb_every}"  # the deck variable coulomb_every (base.lmp.j2)
    if params.coulomb_precision != "double":
        coulomb_style += f" precision {params.coulomb_precision}"
    return {
        "tribo": True,
        "coulomb": params.coulomb,
        "atom_style": "hybrid sphere charge",
        "tribo_fix": {
            "patch_spec": spec,
            "patch_counts": counts,
            "size_ratio": float(getattr(params, "size_ratio", 1.0)),
            "p": params.p,
            "dq": params.dq,
            "qmax_count": int(round(params.q_max / params.dq)),
            "rule": params.transfer_rule,
            "seed": params.seed,
        },
        "coulomb_style": coulomb_style,
        "coulomb_every": params.coulomb_every,
        "charge_file": CHARGE_FILE,
        "multirate_file": MULTIRATE_FILE,
        "patch_file": PATCH_FILE,
    }


def saturation_charge(q_max: float, p: float, n_patches_total: int | float) -> float:
    """|Q|_inf = q_max * (total patch count) * 2 min(p, 1-p) (docs/model.md, "Saturation charge"; for a
    mono-disperse drum the total is N n). Grain-grain transfers only."""
    return float(q_max * n_patches_total * 2 * min(p, 1 - p))


def total_patches(types: np.ndarray, counts: dict[int, int]) -> int:
    return int(sum(counts[int(t)] for t in np.asarray(types)))
