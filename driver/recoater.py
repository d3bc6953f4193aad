"""The recoater scenario: powder spreading in a 2D powder bed (docs/recoater.md).

Geometry (x along the container, y up, gravity -y, disks in the x-y plane; all in m):
- the container is 0 <= x <= L below the rim y = 0; its side walls are the faces of two fixed
  banks (x <= 0 and x >= L, tops at y = 0) whose tops are also the stages on which the
  recoater parks, left and right of the container;
- the floor (build platform) spans 0 <= x <= L, top initially at y = 0, and goes down by one
  layer thickness before each pass, so each pass spreads one layer between the previous bed
  surface and the rim;
- the recoater is two vertical walls (blades, 2 d thick) `gap` apart, lower edges at y = 0,
  holding the heap between them. It parks on the left stage, sweeps right at `speed` until it
  is parked on the right stage, and comes back at the same speed (one pass);
- before each pass, while parked left, the recoater is topped up to `heap_grains` grains by
  random insertion (`create_atoms random ... overlap`) into the space between its blades.
  This keeps the heap between passes the same size, whatever the previous pass used.

Timeline of pass k (deck phases, unrolled in the deck):
  fill (fill_time: top-up falls in; the floor goes down one layer over lower_time),
  forward stroke, back stroke (each travel/speed), rest (rest_time), then
  `write_dump` of DIR/layer_<k>.lammpstrj: the bed after pass k, what the analysis reads.
The deck computes its step counts from its own variables (so that L, gap, speed... can be edited
by hand); `derived()` reproduces the same numbers from the rendered values, so that
params.json knows the step of every layer frame.

Charging (tribo = true): the grains charge against each other (fix tribo/patch); with wall =
insulating or grounded the machine charges them too: one fix tribo/wall per region of
CHARGED_WALLS (both blades, the floor, the two banks whose faces are the container's sides and
whose tops are the stages), all of the same p_D and kind (templates/wall.j2 tribo_region_walls).
With charging = condenser or trapped the charging fix (fix tribo/condenser, fix tribo/trapped)
takes every region of CHARGED_WALLS as one of its walls (the condenser's walls of
wall_work_function charge the grains; grounded walls pull them with the image force).
The deck counts the charge of the overflow grains it deletes (q_deleted, n_deleted) and prints
the bookkeeping of the last step to wall_final.json: grains + walls + deleted = 0 exactly for an
insulating (or uncharged) machine.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from . import files, geometry
from .config import RecoaterParameters
from .datafile import write_sphere_data
from .render import lammps_number
from .timing import steps
from .tribo import charge_wall_words, tribo_context
from .wall import FINAL_FILE, WALL_FILE, region_walls_context

TEMPLATE = "recoater.lmp.j2"
DECK_NAME = "in.recoater.lmp"
DATA_FILE = "initial.data"
DUMP_FILE = "dump.lammpstrj"
DUMP_COLUMNS = "id type radius x y z vx vy vz"
LAYER_DUMP = "layer_{:03d}.lammpstrj"
DECK_VALUES_FILE = files.DECK_VALUES  # the values the deck ran with (templates/base.lmp.j2), read by the analysis

BLADE_THICKNESS = 2.0   # recoater wall thickness, in d
MARGIN = 1.0            # clearance between the parked recoater and the container edge, in d
FLOOR_THICKNESS = 2.0   # thickness of the floor block, in d
STAGE_OVERHANG = 10.0   # the stages reach this far beyond the parked recoater, in d (overflow lands there)
INSERT_FRACTION = 0.35  # area fraction of the recoater space filled by random top-up insertion
# the machine's walls that charge when wall != none: (name, region of the deck). Fix wall_NAME,
# summary.json's Q_walls[NAME]; the banks' faces are the container's sides, their tops the stages.
# The end walls of the stages (fix wall/gran xplane, not a region) stay uncharged.
CHARGED_WALLS = (("blade_a", "blade_a"), ("blade_b", "blade_b"), ("floor", "floor"),
                 ("left_bank", "left_bank"), ("right_bank", "right_bank"))
BLADES = ("blade_a", "blade_b")


def rendered(value: float) -> float:
    """A number as the deck holds it (12 significant digits), for arithmetic that must match LAMMPS'."""
    return float(lammps_number(float(value)))


def lammps_round(value: float) -> int:
    """LAMMPS' round() of an equal-style variable (half away from zero)."""
    return int(math.floor(value + 0.5)) if value >= 0 else int(math.ceil(value - 0.5))


@dataclass(frozen=True)
class Machine:
    """Positions and sizes of container, floor, banks and recoater (m), as the deck renders them."""

    d: float
    dmax: float
    L: float
    h: float
    gap: float
    layer: float
    speed: float
    blade: float
    margin: float
    floor_thickness: float
    overhang: float
    blade_top: float

    @classmethod
    def of(cls, p: RecoaterParameters) -> "Machine":
        d = p.diameter
        # blades tall enough that the whole heap fits at the random-insertion packing
        heap_area = p.heap_grains * math.pi * p.radius**2 * (1 + p.polydispersity**2 / 3)
        blade_top = heap_area / (INSERT_FRACTION * (p.gap - (1 + p.polydispersity)) * d) + 2 * d
        return cls(d=rendered(d), dmax=rendered(2 * p.max_radius), L=rendered(p.length * d), h=rendered(p.depth * d),
                   gap=rendered(p.gap * d), layer=rendered(p.layer_thickness * d), speed=rendered(p.speed),
                   blade=rendered(BLADE_THICKNESS * d), margin=rendered(MARGIN * d),
                   floor_thickness=rendered(FLOOR_THICKNESS * d), overhang=rendered(STAGE_OVERHANG * d),
                   blade_top=rendered(blade_top))

    @property
    def travel(self) -> float:
        """Recoater displacement from the left to the right parking place (deck: v_travel)."""
        return self.L + 2 * self.margin + 2 * self.blade + self.gap

    @property
    def hopper(self) -> tuple[float, float]:
        """x range between the blades of the recoater parked on the left."""
        return -(self.margin + self.blade + self.gap), -(self.margin + self.blade)

    @property
    def parked_range(self) -> tuple[float, float]:
        """Outer faces of the recoater parked left and parked right: beyond them is overflow."""
        return -(self.margin + 2 * self.blade + self.gap), self.L + self.margin + 2 * self.blade + self.gap

    @property
    def x_range(self) -> tuple[float, float]:
        """Left end of the left bank and right end of the right bank."""
        lo, hi = self.parked_range
        return lo - self.overhang, hi + self.overhang

    @property
    def bank_bottom(self) -> float:
        return -(self.h + self.floor_thickness + self.d)

    def box(self, thick: float) -> tuple[tuple[float, float], ...]:
        lo, hi = self.x_range
        return ((lo - self.d, hi + self.d), (self.bank_bottom - self.d, self.blade_top + 2 * self.d), (-thick, thick))


def phase_steps(p: RecoaterParameters, dt: float) -> dict[str, int]:
    """Step counts of the phases of one pass, as the deck computes them (round(duration / dt))."""
    m = Machine.of(p)
    dt = float(f"{dt:.15g}")  # the deck computes dt itself; LAMMPS references a variable with 15 digits
    return {
        "fill_steps": lammps_round(rendered(p.fill_time) / dt),
        "lower_steps": lammps_round(rendered(p.lower_time) / dt),
        "stroke_steps": lammps_round(m.travel / m.speed / dt),
        "rest_steps": lammps_round(rendered(p.rest_time) / dt),
    }


def derived(params: RecoaterParameters) -> dict:
    """Quantities the deck and the analysis share (all recomputable from the parameters)."""
    p = params
    contact = p.contact()
    dt = contact.time_step(p.min_radius, p.steps_per_contact)
    phases = phase_steps(p, dt)
    per_pass = phases["fill_steps"] + 2 * phases["stroke_steps"] + phases["rest_steps"]
    m = Machine.of(p)
    reference_mass = contact.mass(p.radius)
    return {
        "dimension": 2,
        "dt": dt,
        **phases,
        "pass_steps": per_pass,
        "settle_steps": phases["fill_steps"],  # the first fill phase settles the initial heap
        "run_steps": p.n_layers * per_pass - phases["fill_steps"],
        "pass_end_steps": [k * per_pass for k in range(1, p.n_layers + 1)],
        "layer_dumps": [LAYER_DUMP.format(k) for k in range(1, p.n_layers + 1)],
        "floor_levels": [-k * m.layer for k in range(1, p.n_layers + 1)],  # floor top during pass k (m)
        "n_grains": p.heap_grains,  # grains at the start; top-ups add more
        "layer_grains": p.layer_grains(),
        "diameter": p.diameter,
        "container_length": m.L,
        "container_depth": m.h,
        "gap_m": m.gap,
        "layer_m": m.layer,
        "travel": m.travel,
        "blade_top": m.blade_top,
        "sweep_time": m.travel / m.speed,
        "dump_every": steps(p.dump_interval, dt),
        "thermo_every": steps(p.thermo_interval, dt),
        "reference_mass": reference_mass,
        "cohesion_force": p.bond * reference_mass * p.gravity,
        # charging: the walls that carry patches (wall_NAME fixes), the deck's charge files
        "charged_walls": [name for name, _ in CHARGED_WALLS] if charged(p) else [],
        # charging = condenser | trapped: the walls the charging fix itself charges or images (its `wall`s)
        "model_walls": [name for name, _ in CHARGED_WALLS] if charge_wall_words(p, ["-"]) else [],
        "blades": list(BLADES),
        "wall_file": WALL_FILE if charged(p) else None,
        "final_file": FINAL_FILE if p.tribo else None,
    }


def charged(p: RecoaterParameters) -> bool:
    """The machine's walls carry patches (tribo, the patch model and wall != none; the schema refuses
    wall without tribo). With charging = condenser or trapped the charging fix takes the walls itself."""
    return bool(p.tribo) and p.wall != "none" and p.charging == "patch"


def context(params: RecoaterParameters) -> dict:
    p = params
    d = derived(p)
    m = Machine.of(p)
    hopper_lo, hopper_hi = m.hopper
    inset = m.dmax / 2
    return {
        **d,
        # grain-grain tribocharging (tribo = true); a charge model's fix also takes the machine's walls
        **tribo_context(p, absolute_cutoff=True, wall_region=[region for _, region in CHARGED_WALLS]),
        **region_walls_context(p, list(CHARGED_WALLS)),  # charged blades, floor, banks (wall != none)
        "final_file": FINAL_FILE,
        "scenario": "recoater",
        "title": (f"Recoater, 2D: L = {p.length:g} d, gap {p.gap:g} d, {p.n_layers} layers of {p.layer_thickness:g} d, "
                  f"{p.speed * 1e3:.4g} mm/s, Bo = {p.bond:g}"),
        "deck_name": DECK_NAME,
        "deck_values_file": DECK_VALUES_FILE,
        "data_file": DATA_FILE,
        "dump_file": DUMP_FILE,
        "dump_columns": DUMP_COLUMNS + (" q" if p.tribo else ""),
        "dimension": 2,
        "boundary": "f f p",
        "steps_per_contact": p.steps_per_contact,
        "min_radius": p.min_radius,
        "dump_interval": p.dump_interval,
        "thermo_interval": p.thermo_interval,
        "skin": 0.3 * p.radius,
        "gravity": p.gravity,
        "gravity_vector": "0 -1 0",
        "bond": p.bond,
        "cohesion_range": p.radius,
        "parameters": p.model_dump(),
        "machine": m,
        "polydispersity": p.polydispersity,
        "density": p.density,
        "heap_grains": p.heap_grains,
        "fill_time": p.fill_time,
        "lower_time": p.lower_time,
        "rest_time": p.rest_time,
        "n_layers": p.n_layers,
        "passes": [{"k": k, "seed": (p.seed + 7919 * k) % (2**31 - 1) or 1, "dump": LAYER_DUMP.format(k)}
                   for k in range(1, p.n_layers + 1)],
        "hopper": {"xlo": hopper_lo, "xhi": hopper_hi, "fill_xlo": hopper_lo + inset, "fill_xhi": hopper_hi - inset,
                   "fill_ylo": inset, "fill_yhi": m.blade_top - inset},
        "box": m.box(1.1 * p.max_radius),
    }


def heap_sites(n: int, *, xlo: float, xhi: float, ylo: float, spacing: float) -> np.ndarray:
    """n sites (rows of x, y, 0) of a triangular lattice of `spacing`, rows filled bottom up in [xlo, xhi]."""
    per_row = max(1, math.floor((xhi - xlo - spacing / 2) / spacing) + 1)
    k = np.arange(n)
    row, col = k // per_row, k % per_row
    x = xlo + spacing * (col + 0.5 * (row % 2))
    y = ylo + spacing * math.sqrt(3) / 2 * row
    return np.column_stack([x, y, np.zeros(n)])


def write_initial_grains(params: RecoaterParameters, folder: Path) -> Path:
    """The first heap: heap_grains grains on a lattice between the blades of the parked recoater."""
    p = params
    m = Machine.of(p)
    rng = np.random.default_rng(p.seed)
    radii, types = geometry.grain_radii(p.heap_grains, p.radius, bidisperse=False, size_ratio=1.0,
                                        polydispersity=p.polydispersity, rng=rng)
    spacing = geometry.SITE_GAP * m.dmax
    lo, hi = m.hopper
    positions = heap_sites(p.heap_grains, xlo=lo + spacing / 2, xhi=hi - spacing / 2, ylo=spacing / 2, spacing=spacing)
    top = positions[:, 1].max() + spacing / 2
    if top > m.blade_top:
        raise ValueError(f"initial heap {top:.4g} m high does not fit the recoater ({m.blade_top:.4g} m)")
    return write_sphere_data(Path(folder) / DATA_FILE, box=m.box(1.1 * p.max_radius), types=types, radii=radii,
                             density=p.density, positions=positions, n_types=2, charge=p.tribo,
                             title=f"tribodem recoater: initial heap of {p.heap_grains} grains, seed {p.seed}")


def analyze(folder: Path) -> dict:
    """The run folder's analysis (analysis.recoater.analyze_run): summary.json and plots; the summary."""
    from analysis.recoater import analyze_run

    return analyze_run(folder)
