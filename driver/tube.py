"""The inclined tube scenario (docs/tube.md): grains dropped at the upper end of a closed,
tilted tube slide and roll down, charging against the tube wall (docs/model.md, "Charged walls").

Geometry (m): tube axis along x, lower end cap at x = 0, upper end cap at x = L = length_factor
* 10 R_d, radius R_d about the x axis. The tilt is applied to GRAVITY, not to the geometry:
g = g (-sin alpha, 0, -cos alpha), so the upper end (x = L) is "up". Mechanics: fix
wall/gran/region on a closed `region cylinder` (side and both caps); charging (patch model): fix
tribo/wall on the same cylinder (grounded: image charges; insulating: wall patch charges); with
charging = condenser or trapped the charging fix itself takes the cylinder as its wall.

The run ends when the grains rest (RMS speed averaged over rest_window below rest_speed, after
at least the time to fall the tube length twice) or stick, via LAMMPS `fix halt`, or at
time_limit (the run length).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from . import files
from .config import TubeParameters
from .datafile import write_sphere_data
from .timing import steps
from .tribo import tribo_context
from .tube_geometry import drop_positions
from .wall import FINAL_FILE as WALL_FINAL_FILE
from .wall import wall_context

TEMPLATE = "tube.lmp.j2"
DECK_NAME = "in.tube.lmp"
DATA_FILE = "initial.data"
DUMP_FILE = "dump.lammpstrj"
DUMP_COLUMNS = "id type radius x y z vx vy vz q"
DECK_VALUES_FILE = files.DECK_VALUES  # the values the deck ran with (templates/base.lmp.j2), read by the analysis
REST_SAMPLES = 50  # samples of the squared RMS speed averaged per rest check


def derived(params: TubeParameters) -> dict:
    """Quantities the deck and the analysis share (all recomputable from the parameters)."""
    p = params
    contact = p.contact()
    dt = contact.time_step(p.radius, p.steps_per_contact)
    run_steps = steps(p.time_limit, dt)
    window = steps(p.rest_window, dt)
    rest_every = max(1, window // REST_SAMPLES)
    # no rest check before the grains could have fallen the tube length twice
    min_time = min(p.time_limit, 2 * math.sqrt(2 * p.length / p.gravity))
    return {
        "dt": dt,
        "settle_steps": 0,
        "run_steps": run_steps,
        "dump_every": steps(p.dump_interval, dt),
        "thermo_every": steps(p.thermo_interval, dt),
        "rest_every": rest_every,
        "rest_check_every": rest_every * REST_SAMPLES,
        "min_rest_steps": steps(min_time, dt),
        "tube_length": p.length,
        "cup_x": p.cup_length * p.radius,
        "reference_mass": contact.mass(p.radius),
        "dimension": 3,
    }


def gravity_direction(angle_deg: float) -> tuple[float, float, float]:
    """Unit gravity vector of a tube tilted by angle_deg: (-sin, 0, -cos), round-off zeroed."""
    a = math.radians(angle_deg)
    clean = lambda v: 0.0 if abs(v) < 1e-12 else v + 0.0  # noqa: E731  (no -0)
    return clean(-math.sin(a)), 0.0, clean(-math.cos(a))


def context(params: TubeParameters) -> dict:
    d = derived(params)
    p = params
    tribo = tribo_context(p, wall_region="tube")
    margin = 2 * p.radius
    return {
        **d,
        **tribo,
        "scenario": "tube",
        "title": f"Inclined tube, {p.angle:g} deg, L = {p.length:.4g} m, {p.n_grains} grains, {p.wall} wall, "
                 f"p = {p.p:g}, p_D = {p.p_D:g}",
        "deck_name": DECK_NAME,
        "deck_values_file": DECK_VALUES_FILE,
        "data_file": DATA_FILE,
        "dump_file": DUMP_FILE,
        "dump_columns": DUMP_COLUMNS if tribo["tribo"] else DUMP_COLUMNS.removesuffix(" q"),
        "boundary": "f f f",
        "steps_per_contact": p.steps_per_contact,
        "skin": 0.3 * p.radius,
        "gravity": p.gravity,
        # gravity tilted by alpha in the x-z plane: the upper end x = L is up (deck variables of angle)
        "gravity_vector": "${gravity_x} 0 ${gravity_z}",
        "bond": p.bond,
        "cohesion_range": p.radius,
        "cohesion_force": p.bond * d["reference_mass"] * p.gravity,
        "tube_radius": p.tube_radius,
        "angle": p.angle,
        **wall_context(p),
        "final_file": WALL_FINAL_FILE,  # the charge bookkeeping at the last step (either charging)
        "rest_speed": p.rest_speed,
        "rest_window": p.rest_window,
        "rest_samples": REST_SAMPLES,
        "time_limit": p.time_limit,
        "cup_length": p.cup_length,
        "min_radius": p.min_radius,
        "dump_interval": p.dump_interval,
        "thermo_interval": p.thermo_interval,
        "parameters": p.model_dump(),
        "box": ((-margin, p.length + margin), (-1.02 * p.tube_radius, 1.02 * p.tube_radius),
                (-1.02 * p.tube_radius, 1.02 * p.tube_radius)),
    }


def write_initial_grains(params: TubeParameters, folder: Path) -> Path:
    """Grains at random non-overlapping positions at the upper end, zero velocity (data file)."""
    p = params
    rng = np.random.default_rng(p.seed)
    positions = drop_positions(n_grains=p.n_grains, tube_radius=p.tube_radius, radius=p.radius,
                               upper_end=p.length, rng=rng)
    box = context(p)["box"]
    return write_sphere_data(Path(folder) / DATA_FILE, box=box, types=np.ones(p.n_grains, dtype=int),
                             radii=np.full(p.n_grains, p.radius), density=p.density, positions=positions,
                             n_types=1, charge=p.tribo,
                             title=f"tribodem tube: {p.n_grains} grains, seed {p.seed}")


def analyze(folder: Path) -> dict:
    """The run folder's analysis (analysis.tube.analyze_run): summary.json and plots; the summary."""
    from analysis.tube import analyze_run

    return analyze_run(folder)
