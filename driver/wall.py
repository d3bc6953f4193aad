"""Template variables of a charged container wall (fix tribo/wall, docs/model.md, "Charged walls"), shared by
the scenarios whose container carries patches (tube, drum): templates/wall.j2 renders them."""

from __future__ import annotations

import math
from typing import Any

from .tribo import coulomb_law

WALL_FILE = "wall_charge.dat"
FINAL_FILE = "wall_final.json"


def wall_patch_area(params) -> float:
    """The wall patch area: given, or the (small) grains' patch area 4 pi R^2 / n_patches."""
    return params.wall_patch_area or 4 * math.pi * params.radius**2 / params.n_patches


def wall_coulomb_style(params) -> str:
    """fix tribo/wall electrostatics keywords: the cut-off of pair coul/patch (same keyword names)
    and the wall's own Plummer softening, wall_softening grain radii."""
    return f"{coulomb_law(params)} rcut/diameter {params.coulomb_cutoff:.12g} soften/radius {params.wall_softening:.12g}"


def wall_context(params) -> dict[str, Any]:
    """Variables of templates/wall.j2 (wall_charged False: no charged wall)."""
    charged = bool(getattr(params, "tribo", False)) and params.wall != "none"
    if not charged:
        return {"wall_charged": False}
    return {
        "wall_charged": True,
        "wall": params.wall,
        "p_D": params.p_D,
        "wall_patch_area_used": wall_patch_area(params),
        "wall_patch_area_given": params.wall_patch_area,  # None: the deck derives it from R and n_patches
        "wall_coulomb_style": wall_coulomb_style(params),
        "wall_file": WALL_FILE,
        "final_file": FINAL_FILE,
    }
