"""Template variables of patch tribocharging (fix tribo/patch + pair coul/patch), shared by the
scenarios, and the analytic saturation charge of docs/model.md, "Saturation charge"."""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

CHARGE_FILE = "charge.dat"
MULTIRATE_FILE = "coulomb_multirate.dat"    # coulomb_every > 1: staleness of the held forces
PATCH_FILE = "patches.lammpstrj"
# minimum great-circle spacing of a grain's patch generators, as a fraction of the mean spacing
# (fix tribo/patch `d0`, docs/fix_tribo_patch.md; its default): the deck's patch_d0, in params.json as
# d0_factor, so the analysis regenerates the patches as the run made them
D0_FACTOR = 0.5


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


def has_patch_forces(params) -> bool:
    """Whether the run computes patch Coulomb forces (pair coul/patch): patch charging with coulomb on."""
    return bool(getattr(params, "tribo", False) and params.charging == "patch" and params.coulomb)


def coulomb_law(params) -> str:
    """The `cutoff` keyword of pair coul/patch and fix tribo/wall (screening = yukawa or
    screened renders `cutoff screened LAMBDA`: the word yukawa would start LAMMPS' pair style
    yukawa inside pair_style hybrid/overlay)."""
    if params.screening in ("yukawa", "screened"):
        return f"cutoff screened {params.debye_length * 2 * params.radius:.12g}"
    return f"cutoff {params.screening}"


def pair_coulomb_keywords(params, absolute_cutoff: bool = False) -> str:
    """The Coulomb keywords of pair coul/patch (law, cut-off, softening; tribo_context)."""
    cutoff = (f"rcut {params.coulomb_cutoff * 2 * params.radius:.12g}" if absolute_cutoff
              else f"rcut/diameter {params.coulomb_cutoff:.12g}")
    keywords = f"{coulomb_law(params)} {cutoff}"
    if params.patch_softening > 0:
        keywords += f" soften/radius {params.patch_softening:.12g}"
    return keywords


# the parameters behind each Coulomb keyword the driver renders (for the error message)
_KEYWORD_PARAMETERS = {"cutoff": "screening, debye_length", "rcut": "coulomb_cutoff, radius",
                       "rcut/diameter": "coulomb_cutoff"}


def check_coulomb_keywords(style: str, keywords: str, softening: str) -> None:
    """Parse rendered Coulomb `keywords` as the styles do (lammps_plugins.patch_physics.parse_coulomb,
    the parser of pair coul/patch and fix tribo/wall): ConfigError, one line naming the parameters
    (`softening`: the one behind soften/radius), when `style` would refuse them."""
    from lammps_plugins.patch_physics import parse_coulomb

    from .console import ConfigError

    words = keywords.split()
    k = 0
    while k < len(words):
        used, _, message = parse_coulomb(words[k:])
        if used <= 0:
            names = _KEYWORD_PARAMETERS.get(words[k], softening)
            reason = message if used < 0 else f"{words[k]} is not one of its Coulomb keywords"
            raise ConfigError(f"{names}: {style} would refuse its keywords '{keywords}': {reason}")
        k += used


def check_coulomb(params) -> None:
    """Every Coulomb keyword string the driver renders for this run (pair coul/patch; fix
    tribo/wall when the wall is charged), checked by check_coulomb_keywords before anything is
    written."""
    if not getattr(params, "tribo", False):
        return
    from .wall import wall_coulomb_style

    absolute = getattr(params, "scenario", None) == "recoater"
    check_coulomb_keywords("pair coul/patch", pair_coulomb_keywords(params, absolute), "patch_softening")
    if getattr(params, "wall", "none") != "none":
        check_coulomb_keywords("fix tribo/wall", wall_coulomb_style(params), "wall_softening")


def deck_atom_types(params) -> int:
    """Atom types of the scenario's data file: the recoater's two (type 2 marks top-ups while they
    are sized), a bi-disperse drum's two, else one."""
    if getattr(params, "scenario", None) == "recoater" or getattr(params, "bidisperse", False):
        return 2
    return 1


def transfer_columns(n_types: int) -> dict[str, int]:
    """1-based indices, in the charging fixes' global vector (docs/fix_tribo_patch.md, "Output"), of
    the grain-grain and grain-wall transfers and the charge the walls took (after the 4 + 2 N values)."""
    return {"grain_grain": 5 + 2 * n_types, "grain_wall": 6 + 2 * n_types, "wall_charge": 7 + 2 * n_types}


def tribo_context(params, absolute_cutoff: bool = False,
                  wall_region: str | Sequence[str] | None = None) -> dict[str, Any]:
    """Variables of the `tribo` parts of templates/base.lmp.j2 (tribo False for plain decks).

    absolute_cutoff: give coul/patch one r_cut (coulomb_cutoff mean diameters) instead of
    `rcut/diameter`, for decks whose atom types have no grains when the run starts (the
    recoater's top-up type): LAMMPS cannot size their neighbour cut-off from the grains.
    wall_region: the region (or regions) of the scenario's container walls, charged by the
    condenser model (wall != none) and, when grounded, the image of the grain charges for both
    charge models."""
    if not getattr(params, "tribo", False):
        return {"tribo": False, "coulomb": False, "atom_style": "sphere", "charging": "patch"}
    if params.charging != "patch":
        regions = [wall_region] if isinstance(wall_region, str) else list(wall_region or [])
        return {**charge_model_context(params, regions), "transfer_columns": transfer_columns(deck_atom_types(params))}
    counts = patch_counts(params)
    # the counts are deck variables (n_patches, n_patches_2: base.lmp.j2)
    spec = "npatch ${n_patches}" if len(counts) == 1 else "npatch/type 1 ${n_patches} npatch/type 2 ${n_patches_2}"
    coulomb_style = pair_coulomb_keywords(params, absolute_cutoff)
    coulomb_style += " every ${coulomb_every}"  # the deck variable coulomb_every (base.lmp.j2)
    if params.coulomb_precision != "double":
        coulomb_style += f" precision {params.coulomb_precision}"
    return {
        "tribo": True,
        "charging": "patch",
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
            "d0": D0_FACTOR,
            "seed": params.seed,
        },
        "coulomb_style": coulomb_style,
        "coulomb_every": params.coulomb_every,
        "charge_file": CHARGE_FILE,
        "multirate_file": MULTIRATE_FILE,
        "patch_file": PATCH_FILE,
        "transfer_columns": transfer_columns(deck_atom_types(params)),
    }


def tribo_derived(params) -> dict[str, Any]:
    """What a tribocharged run's analysis needs of the patch model that the parameters only imply
    (params.json): d0_factor, the generators' spacing. Empty without tribocharging."""
    return {"d0_factor": D0_FACTOR} if getattr(params, "tribo", False) else {}


def _g(value: float) -> str:
    return f"{value:.12g}"


def per_type(params, first: float, second: float | None) -> list[float]:
    """A per-type value for every atom type of the deck: type 1, and type 2 of a bidisperse bed
    (None: the same as type 1); the recoater's type 2 (top-ups being sized) is type 1's material."""
    if getattr(params, "bidisperse", False):
        return [first, first if second is None else second]
    return [first] * deck_atom_types(params)


def coulomb_pair(params) -> str:
    """LAMMPS' own pair style for the centre charges of the charge models (docs/model.md,
    "Electrostatics"): coul/cut (hard), coul/debye (screened, kappa = 1 / debye_length) or
    coul/dsf with alpha 0 (shifted: force and energy go to zero at the cut-off)."""
    rc = _g(params.coulomb_cutoff * 2 * params.radius)
    if params.screening in ("yukawa", "screened"):
        return f"coul/debye {_g(1.0 / (params.debye_length * 2 * params.radius))} {rc}"
    if params.screening == "shifted":
        return f"coul/dsf 0 {rc}"
    return f"coul/cut {rc}"


def charge_wall_words(params, regions: Sequence[str]) -> list[str]:
    """The `wall REGION kind` keywords of a charge-model fix: every region when the condenser's
    walls charge (wall != none), or when they are grounded (the image force, both models)."""
    wall = getattr(params, "wall", "none")
    if wall == "none" or not (params.charging == "condenser" or wall == "grounded"):
        return []
    return [word for region in regions for word in ("wall", region, wall)]


def charge_model_context(params, regions: Sequence[str]) -> dict[str, Any]:
    """Variables of the charge-model block of templates/base.lmp.j2 (fix tribo/condenser or
    fix tribo/trapped, charges in q, forces by coul_pair); `regions` the container's wall regions."""
    words = []
    if params.charging == "condenser":
        phis = per_type(params, params.work_function, params.work_function_2)
        words += ["work_function", *map(_g, phis), "z0", _g(params.z0)]
    else:
        rhos = per_type(params, params.rho_H, params.rho_H_2)
        words += ["rho_H", *map(_g, rhos), "e_q", _g(params.e_q)]
    walls = charge_wall_words(params, regions)
    words += walls
    if walls and params.charging == "condenser":
        words += ["wall_work_function", _g(params.wall_work_function)]
    return {
        "tribo": True,
        "charging": params.charging,
        "coulomb": params.coulomb,
        "atom_style": "hybrid sphere charge",
        "charge_fix": f"tribo/{params.charging} " + " ".join(words),
        "coulomb_pair": coulomb_pair(params),
        "charge_file": CHARGE_FILE,
        "coulomb_every": 1,
    }


def saturation_charge(q_max: float, p: float, n_patches_total: int | float) -> float:
    """|Q|_inf = q_max * (total patch count) * 2 min(p, 1-p) (docs/model.md, "Saturation charge"; for a
    mono-disperse drum the total is N n). Grain-grain transfers only."""
    return float(q_max * n_patches_total * 2 * min(p, 1 - p))


def total_patches(types: np.ndarray, counts: dict[int, int]) -> int:
    return int(sum(counts[int(t)] for t in np.asarray(types)))
