"""The rotating drum scenario: parameters -> deck context and initial grains (README.md "The rotating drum")."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from . import files, geometry
from .config import DrumParameters
from .datafile import write_sphere_data
from .tribo import tribo_context
from .timing import steps
from .wall import wall_context

TEMPLATE = "drum.lmp.j2"
DECK_NAME = "in.drum.lmp"
DATA_FILE = "initial.data"
DUMP_FILE = "dump.lammpstrj"
DUMP_COLUMNS = "id type radius x y z vx vy vz"
DECK_VALUES_FILE = files.DECK_VALUES  # the values the deck ran with (templates/base.lmp.j2), read by the analysis


def derived(params: DrumParameters) -> dict:
    """Quantities the deck and the analysis share (all recomputable from the parameters)."""
    contact = params.contact()
    dt = contact.time_step(params.min_radius, params.steps_per_contact)
    settle = steps(params.settle_time, dt)
    reference_mass = contact.mass(params.radius)
    return {
        "omega": params.omega,
        "dt": dt,
        "dump_every": steps(params.dump_interval, dt),
        "thermo_every": steps(params.thermo_interval, dt),
        "settle_steps": settle,
        "run_steps": steps(params.run_time, dt),
        "rotate_start_step": settle,
        "analysis_start_step": settle + steps(params.transient_time, dt),
        "reference_mass": reference_mass,
        "cohesion_force": params.bond * reference_mass * params.gravity,
        "froude": params.omega**2 * params.drum_radius / params.gravity,
    }


def context(params: DrumParameters) -> dict:
    d = derived(params)
    p = params
    axis_3d = p.dimension == 3
    half = p.drum_radius * 1.02
    tribo = tribo_context(p, wall_region="drum")
    return {
        **d,
        **tribo,
        **wall_context(p),
        "scenario": "drum",
        "title": f"Rotating drum, {p.dimension}D, {p.n_grains} grains, {p.omega_rpm:g} rpm, Bo = {p.bond:g}"
                 + (f", tribocharging p = {p.p:g}" if p.tribo else ""),
        "deck_name": DECK_NAME,
        "deck_values_file": DECK_VALUES_FILE,
        "data_file": DATA_FILE,
        "dump_file": DUMP_FILE,
        "dump_columns": DUMP_COLUMNS + (" q" if tribo["tribo"] else ""),
        "dimension": p.dimension,
        "boundary": ("p f f" if p.ends == "periodic" else "f f f") if axis_3d else "f f p",
        "steps_per_contact": p.steps_per_contact,
        "min_radius": p.min_radius,
        "settle_time": p.settle_time,
        "run_time": p.run_time,
        "transient_time": p.transient_time,
        "dump_interval": p.dump_interval,
        "thermo_interval": p.thermo_interval,
        "skin": 0.3 * p.radius,
        "gravity": p.gravity,
        "gravity_vector": "0 0 -1" if axis_3d else "0 -1 0",
        "bond": p.bond,
        "cohesion_range": p.radius,
        "drum_radius": p.drum_radius,
        "width": p.width,
        "ends": p.ends,
        "omega_rpm": p.omega_rpm,
        "balance_dims": "yz" if axis_3d else "xy",
        "balance_weight": " weight time 1.0" if p.load_balance == "time" else "",
        "parameters": p.model_dump(),
        "box": _box(p, half),
    }


def _box(p: DrumParameters, half: float) -> tuple[tuple[float, float], ...]:
    if p.dimension == 2:
        thick = 1.1 * p.max_radius
        return ((-half, half), (-half, half), (-thick, thick))
    return ((-p.width / 2, p.width / 2), (-half, half), (-half, half))


def write_initial_grains(params: DrumParameters, folder: Path) -> Path:
    """Grains at random non-overlapping positions with zero velocity, as a LAMMPS data file."""
    rng = np.random.default_rng(params.seed)
    radii, types = geometry.grain_radii(params.n_grains, params.radius, bidisperse=params.bidisperse,
                                        size_ratio=params.size_ratio, polydispersity=params.polydispersity, rng=rng)
    # place the large grains first is unnecessary: every site fits the largest grain
    positions = geometry.random_positions(params.n_grains, dimension=params.dimension, drum_radius=params.drum_radius,
                                          width=params.width, max_radius=params.max_radius, rng=rng)
    box = _box(params, params.drum_radius * 1.02)
    return write_sphere_data(Path(folder) / DATA_FILE, box=box, types=types, radii=radii, density=params.density,
                             positions=positions, n_types=2 if params.bidisperse else 1, charge=params.tribo,
                             title=f"tribodem drum: {params.n_grains} grains, seed {params.seed}")


def analyze(folder: Path) -> dict:
    """The run folder's analysis (analysis.summary.analyze_run): summary.json and plots; the summary."""
    from analysis.summary import analyze_run

    return analyze_run(folder)
