"""Analysis of a tube run (docs/tube.md): where the grains ended and what charge they carry.

Reads DIR/params.json, DIR/final.lammpstrj (positions at the end), DIR/patches.lammpstrj (net
charge per grain, f_tribo[1]), DIR/charge.dat (grain charge vs time, fix tribo/patch) and
DIR/wall_charge.dat (fix tribo/wall: wall charge, grain-wall transfers ...) and
DIR/wall_final.json (the charge bookkeeping at the last step). With charging = condenser or
trapped (one charge per grain, docs/fix_tribo_condenser.md, docs/fix_tribo_trapped.md) the grain
charges are the column q of final.lammpstrj, charge.dat is that fix's log and there is no wall
log: the wall holds minus the grains' net charge (grains start neutral), the summary adds the
model's own entries (analysis/charge_models.py).

Definitions (docs/tube.md): the "Faraday cup" holds the grains whose centre is within
cup_length R of the lower end cap (x < cup_x); a grain is stuck to the wall when it is outside
the cup and touches the tube wall (side or upper cap, centre within 1.02 R of it) at the end.

Outputs, each atomic: DIR/grains.csv, DIR/final.png, DIR/charge_time.png and, last,
DIR/summary.json (Q_all, Q_cup, n_cup, n_stuck, Q_wall, run_time, halted, ...).
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np
import pandas as pd

from lammps_plugins.patch_physics import output_columns

from .charge import multirate_summary, read_charge_log
from .columns import WALL_COLUMNS
from .deck_values import provenance
from .dump import read_params
from .io import save_figure_atomic, write_csv_atomic, write_json_atomic
from .wall import read_bookkeeping

SUMMARY_FILE = "summary.json"
FINAL_FILE = "final.lammpstrj"
PATCH_FILE = "patches.lammpstrj"
WALL_FILE = "wall_charge.dat"
REQUIRED = ("scenario", "dt", "radius", "tube_radius", "tube_length", "cup_x", "run_steps", "n_grains", "angle")
TOUCH = 1.02  # a grain touches the wall when its centre is within this many radii of it


def read_last_frame(path: Path) -> pd.DataFrame:
    """Last frame of a LAMMPS text dump as a table (columns named as in the dump), sorted by id."""
    if not path.is_file():
        raise FileNotFoundError(f"no {path.name} in {path.parent}")
    lines = path.read_text().splitlines()
    starts = [k for k, line in enumerate(lines) if line.startswith("ITEM: TIMESTEP")]
    if not starts:
        raise ValueError(f"{path}: not a LAMMPS dump (no ITEM: TIMESTEP)")
    k = starts[-1]
    step = int(lines[k + 1])
    n = int(lines[k + 3])
    header = lines[k + 8]
    if not header.startswith("ITEM: ATOMS"):
        raise ValueError(f"{path}: unexpected dump layout at line {k + 9}")
    names = header.split()[2:]
    rows = np.array([line.split() for line in lines[k + 9:k + 9 + n]], dtype=float)
    table = pd.DataFrame(rows, columns=names)
    table["id"] = table["id"].astype(int)
    table.attrs["step"] = step
    return table.sort_values("id").reset_index(drop=True)


def grain_table(run_dir: Path, params: dict) -> pd.DataFrame:
    """Per grain: id, x, y, z, rho (distance from the axis), charge q, in_cup, stuck."""
    final = read_last_frame(run_dir / FINAL_FILE)
    R, Rd, L = float(params["radius"]), float(params["tube_radius"]), float(params["tube_length"])
    table = final[["id", "x", "y", "z"]].copy()
    table["rho"] = np.hypot(table["y"], table["z"])
    if params.get("tribo", True) and charging(params) != "patch":  # one charge per grain, in q
        table["q"] = final["q"].to_numpy()
    elif params.get("tribo", True):
        patches = read_last_frame(run_dir / PATCH_FILE)
        if not np.array_equal(final["id"].to_numpy(), patches["id"].to_numpy()):
            raise ValueError(f"{run_dir}: {FINAL_FILE} and {PATCH_FILE} hold different grains")
        table["q"] = patches[f"f_tribo[{output_columns().net_charge + 1}]"].to_numpy()
    else:  # tribo = false: the mechanics alone, no charge anywhere
        table["q"] = 0.0
    table["in_cup"] = table["x"] < float(params["cup_x"])
    touches = (table["rho"] >= Rd - TOUCH * R) | (table["x"] >= L - TOUCH * R)
    table["stuck"] = ~table["in_cup"] & touches
    return table


def charging(params: dict) -> str:
    return params.get("charging", "patch")


def model_bookkeeping(run_dir: Path) -> dict:
    """The bookkeeping of a condenser or trapped run at its last step (tube.lmp.j2): the charge the
    wall took (the fix's own count; a run made before it counted them: minus the grains' net
    charge, and no grain-wall and grain-grain transfers apart, None)."""
    path = run_dir / "wall_final.json"
    if not path.is_file():
        raise FileNotFoundError(f"no {path.name} in {run_dir}")
    book = json.loads(path.read_text())
    return {"step": int(book["step"]), "Q_wall": float(book.get("Q_wall", -float(book["Q_grains"]))),
            "Q_grains": float(book["Q_grains"]), "transfers_grain_wall": book.get("transfers_grain_wall"),
            "transfers_grain_grain": book.get("transfers_grain_grain"), "transfers": int(book["transfers"])}


def _count(value) -> int | None:
    return None if value is None else int(value)


def read_table(path: Path, names: list[str], dt: float) -> pd.DataFrame:
    if not path.is_file():
        raise FileNotFoundError(f"no {path.name} in {path.parent}")
    table = pd.read_csv(path, sep=r"\s+", comment="#", header=None)
    table = table.iloc[:, :len(names)]
    table.columns = names[:table.shape[1]]
    table["time"] = table["step"] * dt
    return table


def summarize(params: dict, grains: pd.DataFrame, book: dict, end_step: int, wall_time: float | None) -> dict:
    dt = float(params["dt"])
    cup = grains[grains["in_cup"]]
    return {
        "scenario": "tube",
        "n_grains": int(len(grains)),
        "angle": float(params["angle"]),
        "length_factor": float(params.get("length_factor", float("nan"))),
        "tube_length": float(params["tube_length"]),
        "wall": params.get("wall"),
        "p": params.get("p"),
        "p_D": params.get("p_D"),
        "Q_all": float(grains["q"].sum()),
        "Q_cup": float(cup["q"].sum()),
        "n_cup": int(len(cup)),
        "n_stuck": int(grains["stuck"].sum()),
        "n_elsewhere": int(len(grains) - len(cup) - grains["stuck"].sum()),
        "Q_mean_per_grain": float(grains["q"].mean()),
        "Q_wall": float(book["Q_wall"]),
        "transfers_grain_wall": _count(book["transfers_grain_wall"]),
        "transfers_grain_grain": _count(book["transfers_grain_grain"]),
        "run_time": end_step * dt,
        "halted": bool(end_step < int(params["run_steps"])),
        "wall_time": wall_time,
        **provenance(params),
    }


def analyze_run(run_dir: str | os.PathLike) -> dict:
    """Analyse DIR, write grains.csv, final.png, charge_time.png and summary.json (last)."""
    from . import tube_plots

    run_dir = Path(run_dir)
    params = read_params(run_dir, "tube", REQUIRED)
    dt = float(params["dt"])
    tribo = bool(params.get("tribo", True))
    grains = grain_table(run_dir, params)
    end_step = read_last_frame(run_dir / FINAL_FILE).attrs["step"]
    status = run_dir / "status.json"
    wall_time = None
    if status.is_file():
        wall_time = json.loads(status.read_text()).get("wall_time")
    model_summary, model_figures = {}, {}
    if tribo and charging(params) != "patch":
        from .charge_models import analyze_model_charge

        book = model_bookkeeping(run_dir)
        model_summary, model_figures = analyze_model_charge(run_dir, params)
    elif tribo:
        charge = read_charge_log(run_dir, params)
        wall = read_table(run_dir / WALL_FILE, WALL_COLUMNS, dt)
        book = read_bookkeeping(run_dir)
    else:  # an uncharged tube (tribo = false): no charge files, nothing transferred
        book = {"step": end_step, "Q_wall": 0.0, "Q_grains": 0.0, "transfers_grain_wall": 0, "transfers_grain_grain": 0}
    if tribo and int(book["step"]) != end_step:
        raise ValueError(f"{run_dir}: the wall bookkeeping is at step {book['step']}, {FINAL_FILE} at {end_step}")
    summary = summarize(params, grains, book, end_step, wall_time)
    summary["tribo"] = tribo
    if tribo:  # the model and its parameter (analysis/summary.py charging_parameter)
        from .summary import charging_parameter

        summary.update({**model_summary, "charging": charging(params), "charging_parameter": charging_parameter(params)})
    summary.update(multirate_summary(run_dir, params))  # coulomb_every > 1: the error of the held forces
    write_csv_atomic(run_dir / "grains.csv", grains)
    save_figure_atomic(tube_plots.final_state(grains, params), run_dir / "final.png")
    for name, figure in model_figures.items():
        save_figure_atomic(figure, run_dir / name)
    if tribo and not model_figures:
        save_figure_atomic(tube_plots.charge_vs_time(charge, wall, params), run_dir / "charge_time.png")
        from .patch_dump import has_patch_state, write_patch_dump

        if has_patch_state(run_dir / "dump.lammpstrj"):  # the patches at every frame, for OVITO (docs/ovito.md)
            write_patch_dump(run_dir, params)
    write_json_atomic(run_dir / SUMMARY_FILE, summary)
    return summary
