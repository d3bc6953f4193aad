"""The size limits of the driver: no input can make it allocate, run or write without bound.

Every quantity that an input scales is computed arithmetically (never by allocating it first)
and checked here before any expensive work; beyond a limit the input is refused with one line
giving the number and the limit (a ConfigError, exit code 2). The limits are far beyond every
preset and study of this project (the largest preset has 2000 grains, 3300 lattice sites and
5e5 steps) and are documented in docs/run_folders.md; raise them here if a real study needs it.
The patch forces' cost model, `patch_work_scale`, is here too: the limit MAX_PATCH_WORK and the study
planner (driver/study/plan.py) use the one function.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Mapping

from .console import ConfigError

# ---- one run ----
MAX_GRAINS = 500_000               # grains of one run (LAMMPS atoms; recoater: all top-ups included)
MAX_SITES = 4_000_000              # grain-sized cells of the simulation box: insertion lattice sites
                                   # (~80 bytes each while built) and LAMMPS' neighbour bins
MAX_STEPS = 100_000_000            # time steps of one run (settling + run)
MAX_ATOM_STEPS = 1e12              # grains x steps: ~2 days on 2 cores at 5e6 atom-steps/s
MAX_PATCH_WORK = 2e11              # grains x steps x patch_work_scale: patch-force atom-steps of the benchmarked
                                   # drum (8 patches, cut-off 1 d), ~1.5 days on 2 cores at its measured
                                   # 1.6e6 per second (benchmarks/latest.json tribo800_on minus tribo800_off)
MAX_FRAMES = 100_000               # dump frames of one run
MAX_THERMO_LINES = 1_000_000       # thermo / charge records of one run
MAX_DUMP_BYTES = 20e9              # estimated size of the dump file (~120 bytes per grain and frame)
MAX_MEMORY_BYTES = 4 * 2**30       # estimated memory of the grains' per-atom arrays (patches included)
MAX_QUANTA = 1_000_000             # q_max / dq: charge quanta of a saturated patch (an integer in the deck)
MAX_WALL_PATCHES = 100_000_000     # patches of a charged cylinder wall (fix tribo/wall's own limit)
MAX_PATCHES_PER_GRAIN = 4096       # patches of one grain, large grains included (fix tribo/patch's own limit)
DUMP_BYTES_PER_GRAIN = 120.0
MEMORY_BYTES_PER_GRAIN = 2048.0    # LAMMPS atom, neighbour and contact-history arrays, roughly
MEMORY_BYTES_PER_PATCH = 16.0      # fix tribo/patch's per-atom patch columns (value + ghost copy)

# ---- the patch forces' cost model (this limit and the study planner, driver/study/plan.py) ----
PATCHES_MEASURED = 8               # patches per grain of the benchmarked tribocharged drum
CUTOFF_MEASURED = 1.0              # its coulomb_cutoff, in grain diameters

# ---- studies ----
MAX_STUDY_RUNS = 10_000            # points x repeats of one study file (each is validated at `plan`)

# ---- input files ----
MAX_INPUT_BYTES = 1_000_000        # a --config or study file
MAX_YAML_NODES = 100_000           # values of a YAML document with its aliases expanded


def count_text(value: float) -> str:
    """A count for a message: with thousands separators below 1e15, else 3 significant digits (never
    hundreds of digits)."""
    if not math.isfinite(value):
        return "more than can be counted"
    return f"{value:,.0f}" if value < 1e15 else f"{value:.3g}"


def check(name: str, value, count: float, limit: float, what: str, hint: str = "") -> None:
    """ConfigError `name = value: <what> ~count, more than the limit of limit` unless count <= limit."""
    if not math.isfinite(count) or count > limit:
        shown = count_text(count)
        raise ConfigError(f"{name} = {value}: {what} {shown}, more than the limit of {count_text(limit)} "
                          f"(driver/limits.py)" + (f"; {hint}" if hint else ""))


def patch_work_scale(params) -> float:
    """The patch-force work of a grain and step against the benchmarked drum's (PATCHES_MEASURED
    patches, cut-off CUTOFF_MEASURED): pairs of patches (n_patches^2, the mean over a bi-disperse
    bed's two kinds, whose large grains carry n size_ratio^2) times the neighbours within reach of
    the cut-off ((1 + c)^3 for a cut-off of c diameters). `params`: a run's parameters (a schema)
    or its resolved parameters as a study holds them (a dict)."""
    get = params.get if isinstance(params, Mapping) else functools.partial(getattr, params)
    n = float(get("n_patches", PATCHES_MEASURED))
    if get("bidisperse", False):
        n *= (1.0 + float(get("size_ratio", 1.0)) ** 2) / 2.0  # patches follow the area
    reach = (1.0 + float(get("coulomb_cutoff", CUTOFF_MEASURED))) / (1.0 + CUTOFF_MEASURED)
    return (n / PATCHES_MEASURED) ** 2 * reach**3


def lattice_site_estimate(*, dimension: int, drum_radius: float, width: float, max_radius: float) -> float:
    """Upper estimate of the insertion lattice sites of a drum (geometry.lattice_sites), arithmetically.

    Triangular lattice of spacing a = 1.05 (2 R_max) in a disk of radius R_d: area / (a^2 sqrt(3)/2)
    sites, plus a rim of a few rows; in 3D that many per layer, layers a sqrt(2/3) apart along W.
    """
    a = 1.05 * 2 * max_radius
    reach = max(drum_radius, 0.0) + 2 * a
    per_layer = math.pi * reach**2 / (a * a * math.sqrt(3) / 2) + 4 * reach / a + 4
    if dimension == 2:
        return per_layer
    return per_layer * (max(1.0, width / (a * math.sqrt(2 / 3))) + 1)


def check_run_size(params, *, grains: float, grains_name: str, steps: float, duration_name: str, shorten: str,
                   frames: float, thermo_lines: float, patches_per_grain: float = 0.0,
                   patch_scale: float = 0.0) -> None:
    """Refuse a run whose grains, steps, atom-steps, patch-force work, frames, dump size or memory
    exceed the limits.

    Each message names the parameter to change: `grains_name` for the grain count, `duration_name`
    for the step count (`shorten` says how to change it), n_patches and coulomb_cutoff for the patch
    forces (`patch_scale`: patch_work_scale of a run with patch forces, else 0), dump_interval and
    thermo_interval for the outputs."""
    value = lambda name: getattr(params, name, None)  # noqa: E731
    check(grains_name, value(grains_name), grains, MAX_GRAINS, "gives grains:")
    check(duration_name, value(duration_name), steps, MAX_STEPS, "gives time steps:",
          f"{shorten}, a smaller steps_per_contact, or larger / softer grains")
    check(duration_name, value(duration_name), grains * steps, MAX_ATOM_STEPS,
          f"with {count_text(grains)} grains gives atom-steps (grains x steps):", "fewer grains or a shorter run")
    if patch_scale > 0:
        check("n_patches", f"{value('n_patches')}, coulomb_cutoff = {value('coulomb_cutoff'):.3g} d",
              grains * steps * patch_scale, MAX_PATCH_WORK,
              f"with {count_text(grains)} grains and {count_text(steps)} steps gives patch-force work (grains x steps x "
              f"{patch_scale:.3g}, the patch pairs and reach against the benchmarked drum's {PATCHES_MEASURED} "
              f"patches and cut-off of {CUTOFF_MEASURED:g} d) of",
              f"fewer n_patches, a shorter coulomb_cutoff, fewer {grains_name} or {shorten}")
    check("dump_interval", value("dump_interval"), frames, MAX_FRAMES, "gives dump frames:",
          "a longer dump_interval")
    check("dump_interval", value("dump_interval"), frames * grains * DUMP_BYTES_PER_GRAIN, MAX_DUMP_BYTES,
          f"with {count_text(grains)} grains gives an estimated dump size in bytes of", "a longer dump_interval or fewer grains")
    check("thermo_interval", value("thermo_interval"), thermo_lines, MAX_THERMO_LINES, "gives thermo records:",
          "a longer thermo_interval")
    memory = grains * (MEMORY_BYTES_PER_GRAIN + MEMORY_BYTES_PER_PATCH * patches_per_grain)
    check(grains_name, value(grains_name), memory, MAX_MEMORY_BYTES,
          f"with {patches_per_grain:g} patches per grain needs an estimated memory in bytes of",
          "fewer grains or fewer patches")


def check_wall_patches(params, surface: float) -> None:
    """A charged wall of `surface` m^2 (sides and caps) cut into patches of params' wall patch area:
    at most MAX_WALL_PATCHES of them; nothing to check when the wall is not charged."""
    from .wall import wall_is_charged, wall_patch_area

    if not wall_is_charged(params):
        return
    area = wall_patch_area(params)
    check("wall_patch_area", f"{area:.3g} m^2" if params.wall_patch_area is not None else
          f"null (the grains' patch area {area:.3g} m^2)", surface / area, MAX_WALL_PATCHES,
          "gives patches of the charged wall:", "a larger wall_patch_area")
