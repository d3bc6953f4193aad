"""The rotating drum scenario: parameters -> deck context and initial grains (README.md "The rotating drum")."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from . import files, geometry
from .config import DrumParameters
from .datafile import write_body_file, write_clump_data, write_sphere_data
from .tribo import tribo_context, tribo_derived
from .timing import steps
from .wall import end_walls_context

TEMPLATE = "drum.lmp.j2"
DECK_NAME = "in.drum.lmp"
DATA_FILE = "initial.data"
BODY_FILE = "bodies.rigid"  # shape = star: mass, centre and inertia of every clump (fix rigid/small infile)
DUMP_FILE = "dump.lammpstrj"
DUMP_COLUMNS = "id type radius x y z vx vy vz"
# the 3D drum's end walls at x = -+W/2 as (name, region) of templates/drum.lmp.j2: charged region
# walls when the drum's wall is charged (driver/wall.py end_walls_context)
END_WALLS = [("end_lo", "drum_end_lo"), ("end_hi", "drum_end_hi")]
DECK_VALUES_FILE = files.DECK_VALUES  # the values the deck ran with (templates/base.lmp.j2), read by the analysis


def derived(params: DrumParameters) -> dict:
    """Quantities the deck and the analysis share (all recomputable from the parameters)."""
    contact = params.contact()
    dt = contact.time_step(params.time_step_radius, params.steps_per_contact)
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
        **tribo_derived(params),
        **(params.clump().report() if params.shape == "star" else {}),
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
        **end_walls_context(p, END_WALLS if axis_3d and p.ends != "periodic" else []),
        "scenario": "drum",
        "title": f"Rotating drum, {p.dimension}D, {p.n_grains} grains, {p.omega_rpm:g} rpm, Bo = {p.bond:g}"
                 + (f", tribocharging p = {p.p:g}" if p.tribo else ""),
        "deck_name": DECK_NAME,
        "deck_values_file": DECK_VALUES_FILE,
        "data_file": DATA_FILE,
        "dump_file": DUMP_FILE,
        "dump_columns": DUMP_COLUMNS + (" q" if tribo["tribo"] else "") + (" mol" if p.shape == "star" else ""),
        **_shape_context(p),
        "dimension": p.dimension,
        "boundary": ("p f f" if p.ends == "periodic" else "f f f") if axis_3d else "f f p",
        "steps_per_contact": p.steps_per_contact,
        "min_radius": p.time_step_radius,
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


def _shape_context(p: DrumParameters) -> dict:
    """The star clumps' part of the deck (templates/drum.lmp.j2): none for disks."""
    if p.shape != "star":
        return {"star": False}
    clump = p.clump()
    n = clump.n_spheres
    return {
        "star": True,
        "body_file": BODY_FILE,
        "spheres_per_grain": n,
        "n_grains_formula": f"count(all)/{n}",
        "thermo_energies": "c_ke_bodies c_rke",
        # rigid/small: the ghost cut-off must span a body from the sphere that owns it (the central one)
        "ghost_cutoff": 2 * p.max_radius + 0.3 * p.radius,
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
    if params.shape == "star":
        return _write_stars(params, folder, box, radii, positions, rng)
    return write_sphere_data(Path(folder) / DATA_FILE, box=box, types=types, radii=radii, density=params.density,
                             positions=positions, n_types=2 if params.bidisperse else 1, charge=params.tribo,
                             title=f"tribodem drum: {params.n_grains} grains, seed {params.seed}")


def _write_stars(params: DrumParameters, folder: Path, box, radii: np.ndarray, positions: np.ndarray,
                 rng: np.random.Generator) -> Path:
    """The stars' spheres (data file) and bodies (infile), each star turned at random about z."""
    clump = params.clump()
    bodies = [clump.body(r, params.density) for r in radii]
    # the spheres weigh the body (equal density): LAMMPS' per-atom masses agree with the infile's
    sphere_volume = 4 / 3 * math.pi * float(np.sum(clump.radii**3))
    density = bodies[0]["mass"] / (sphere_volume * radii[0] ** 3)
    angles = rng.uniform(0.0, 2 * math.pi / params.star_spikes, len(radii))
    write_body_file(Path(folder) / BODY_FILE, positions=positions, bodies=bodies)
    return write_clump_data(Path(folder) / DATA_FILE, box=box, positions=positions, angles=angles, radii=radii,
                            offsets=clump.offsets, sphere_radii=clump.radii, density=density, charge=params.tribo,
                            title=f"tribodem drum: {params.n_grains} stars R/R_0 = {params.star_ratio:g}, "
                                  f"{clump.n_spheres} spheres each, seed {params.seed}")


def analyze(folder: Path) -> dict:
    """The run folder's analysis (analysis.summary.analyze_run): summary.json and plots; the summary."""
    from analysis.summary import analyze_run

    return analyze_run(folder)
