"""Template variables of charged container walls (fix tribo/wall, docs/model.md, "Charged walls"), shared by
the scenarios whose container carries patches: one cylinder wall (tube, drum: wall_context) or
several region walls (the recoater's blades, floor and banks: region_walls_context);
templates/wall.j2 renders them."""

from __future__ import annotations

import math
from typing import Any

from .tribo import coulomb_law

WALL_FILE = "wall_charge.dat"
END_WALLS_FILE = "wall_ends_charge.dat"  # the drum's charged end walls (fix wall_ends)
FINAL_FILE = "wall_final.json"
DECK_SOFTENING = "${wall_softening}"  # the deck variable of the wall forces' softening (templates/wall.j2)


def wall_patch_area(params) -> float:
    """The wall patch area: given, or the (small) grains' patch area 4 pi R^2 / n_patches."""
    return params.wall_patch_area or 4 * math.pi * params.radius**2 / params.n_patches


def wall_coulomb_style(params, softening: str | None = None) -> str:
    """fix tribo/wall electrostatics keywords: the cut-off of pair coul/patch (same keyword names)
    and the wall's own Plummer softening, wall_softening grain radii (or `softening`, e.g. a deck
    variable ${wall_softening})."""
    soften = softening if softening is not None else f"{params.wall_softening:.12g}"
    return f"{coulomb_law(params)} rcut/diameter {params.coulomb_cutoff:.12g} soften/radius {soften}"


def wall_is_charged(params) -> bool:
    """Whether the container's wall carries patches (fix tribo/wall): patch walls belong to the patch
    model; the condenser charges its walls itself."""
    return (bool(getattr(params, "tribo", False)) and params.wall != "none"
            and getattr(params, "charging", "patch") == "patch")


def wall_context(params) -> dict[str, Any]:
    """Variables of templates/wall.j2 (wall_charged False: no charged wall)."""
    if not wall_is_charged(params):
        return {"wall_charged": False, "end_walls_charged": False}
    return {
        "wall_charged": True,
        "end_walls_charged": False,  # a scenario with charged end walls sets it (end_walls_context)
        "wall": params.wall,
        "p_D": params.p_D,
        "wall_patch_area_used": wall_patch_area(params),
        "wall_patch_area_given": params.wall_patch_area,  # None: the deck derives it from R and n_patches
        "wall_coulomb_style": wall_coulomb_style(params),
        "wall_file": WALL_FILE,
        "final_file": FINAL_FILE,
    }


def end_walls_context(params, end_walls: list[tuple[str, str]]) -> dict[str, Any]:
    """wall_context() and, when the wall is charged and the container has flat end walls
    `end_walls` ((name, region) pairs, e.g. the 3D drum's with ends = frictional / frictionless),
    the variables of templates/wall.j2 tribo_end_walls(): each end wall is a charged region wall
    of the same material, fix wall_NAME, patch seed patch_seed + its 1-based index."""
    out = wall_context(params)
    if not (out["wall_charged"] and end_walls):
        return out
    return {**out, "end_walls_charged": True, "end_walls_file": END_WALLS_FILE,
            "end_walls": [{"name": name, "region": region, "seed_offset": k}
                          for k, (name, region) in enumerate(end_walls, start=1)],
            "wall_region_style": wall_coulomb_style(params)}


def region_walls_context(params, walls: list[tuple[str, str]]) -> dict[str, Any]:
    """Variables of templates/wall.j2 tribo_region_walls(): wall_context() and, when the walls are
    charged, `region_walls`, one dict per (name, region) of `walls` (fix wall_NAME on region
    REGION, patch seed patch_seed + its 1-based index), and the fixes' Coulomb keywords with the
    deck variable wall_softening. Not charged: region_walls is empty."""
    out = wall_context(params)
    if not out["wall_charged"]:
        return {**out, "region_walls": []}
    return {
        **out,
        "region_walls": [{"name": name, "region": region, "seed_offset": k}
                          for k, (name, region) in enumerate(walls, start=1)],
        "wall_softening": params.wall_softening,
        # the region walls' fixes read their softening from the deck variable wall_softening
        "wall_region_style": wall_coulomb_style(params, softening=DECK_SOFTENING),
    }
