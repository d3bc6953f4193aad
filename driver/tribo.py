"""Template variables of patch tribocharging (fix tribo/patch + pair coul/patch), shared by the
scenarios, and the analytic saturation charge of physics.md section 6."""

from __future__ import annotations

from typing import Any

import numpy as np

CHARGE_FILE = "charge.dat"
MULTIRATE_FILE = "coulomb_multirate.dat"    # coulomb_every > 1: staleness of the held forces
PATCH_FILE = "patches.lammpstrj"


def patch_counts(params) -> dict[int, int]:
    """Patches per atom type: n on the small grains, n (R_L/R_S)^2 on the large ones (constant
    patch area, physics.md section 3)."""
    counts = {1: params.n_patches}
    if getattr(params, "bidisperse", False):
        counts[2] = max(1, round(params.n_patches * params.size_ratio**2))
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
    spec = (f"npatch {counts[1]}" if len(counts) == 1
            else " ".join(f"npatch/type {t} {n}" for t, n in counts.items()))
    style = coulomb_law(params)
    cutoff = (f"rcut {params.coulomb_cutoff * 2 * params.radius:.12g}" if absolute_cutoff
              else f"rcut/diameter {params.coulomb_cutoff:.12g}")
    coulomb_style = f"{style} {cutoff}"
    if params.patch_softening > 0:
        coulomb_style += f" soften/radius {params.patch_softening:.12g}"
    if params.coulomb_every > 1:
        coulomb_style += f" every {params.coulomb_every}"
    return {
        "tribo": True,
        "coulomb": params.coulomb,
        "atom_style": "hybrid sphere charge",
        "tribo_fix": {
            "patch_spec": spec,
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
    """|Q|_inf = q_max * (total patch count) * 2 min(p, 1-p) (physics.md section 6; for a
    mono-disperse drum the total is N n). Grain-grain transfers only."""
    return float(q_max * n_patches_total * 2 * min(p, 1 - p))


def total_patches(types: np.ndarray, counts: dict[int, int]) -> int:
    return int(sum(counts[int(t)] for t in np.asarray(types)))
