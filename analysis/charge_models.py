"""Charge statistics of a run with a one-charge-per-grain model, fix tribo/condenser or
fix tribo/trapped (docs/model.md, "Condenser model" and "Trapped-electron model").

Inputs in a run folder: charge.dat (the fix's global vector, the same layout as fix tribo/patch's,
analysis/columns.py) and the last frame of dump.lammpstrj (grain radius, type and charge q).
Theory per model: the condenser against a charged wall tends to q_i = R_i (phi_w - phi_i) / (e k_e)
for every grain (C API `condenser_wall_saturation`), a bed of one material without a charged wall
never charges (|Q| = 0); the trapped-electron model has no saturation value, only the bound
|q_i| <= e_q N_H,i(0) (C API `trapped_reservoir`).
"""

from __future__ import annotations

import warnings
from pathlib import Path

import MDAnalysis as mda
import numpy as np

from .charge import (SATURATED_FRACTION, is_saturated, n_types, read_charge_log, saturation_time,  # noqa: F401
                     transfer_summary)
from .dump import DrumDumpReader

DUMP_FILE = "dump.lammpstrj"
COULOMB_SI = 8.9875517923e9    # LAMMPS' qqr2e in units si (the driver's decks)


def final_grains(run_dir: Path, params: dict) -> dict[str, np.ndarray]:
    """types, radii and charges q of the grains in the last frame of dump.lammpstrj."""
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message="Guessed all Masses")
        u = mda.Universe(str(Path(run_dir) / DUMP_FILE), topology_format="LAMMPSDUMP", format=DrumDumpReader,
                         additional_columns=True, convert_units=False, dt=float(params["dt"]))
    ts = u.trajectory[-1]
    return {"types": u.atoms.types.astype(int), "radii": np.asarray(ts.data["radius"], dtype=float),
            "q": np.asarray(ts.data["q"], dtype=float)}


def per_type(params: dict, first: str, second: str) -> dict[int, float]:
    values = {1: float(params[first])}
    if n_types(params) == 2:
        values[2] = float(params[second] if params.get(second) is not None else params[first])
    return values


def theory(params: dict, grains: dict[str, np.ndarray]) -> tuple[float | None, float | None]:
    """(|Q| saturation value or None, |Q| upper bound or None) of the run's model."""
    from lammps_plugins import patch_physics as pp

    types, radii = grains["types"], grains["radii"]
    if params["charging"] == "condenser":
        phi = per_type(params, "work_function", "work_function_2")
        if params.get("wall", "none") != "none":
            dphi = [params["wall_work_function"] - phi[int(t)] for t in types]
            return float(sum(abs(pp.condenser_wall_saturation(r, d, COULOMB_SI)) for r, d in zip(radii, dphi))), None
        return (0.0 if len(set(phi.values())) == 1 else None), None
    rho = per_type(params, "rho_H", "rho_H_2")
    reservoir = sum(pp.trapped_reservoir(rho[int(t)], r) for t, r in zip(types, radii))
    return None, float(params["e_q"]) * reservoir


def analyze_model_charge(run_dir: Path, params: dict) -> tuple[dict, dict]:
    """(summary entries, figures) of a condenser or trapped-electron run."""
    from . import charge_plots

    log = read_charge_log(run_dir, params)
    grains = final_grains(run_dir, params)
    time, q_abs = log["time"].to_numpy(), log["Q_abs"].to_numpy()
    value, bound = theory(params, grains)
    summary = {
        "charging": params["charging"],
        "Q_transferred": float(q_abs[-1]),
        "Q_net": float(log["Q_net"].iloc[-1]),
        "Q_by_type": {str(t): float(log[f"Q_net_type{t}"].iloc[-1]) for t in range(1, n_types(params) + 1)},
        "saturation_time": saturation_time(time, q_abs),
        "saturated": is_saturated(time, q_abs),
        "Q_transferred_theory": value,
        "Q_transferred_over_theory": float(q_abs[-1] / value) if value else None,
        "Q_transferred_bound": bound,
        **transfer_summary(log),
        "grain_charge_std": float(np.std(grains["q"])),
        "grain_charge_max_abs": float(np.max(np.abs(grains["q"]))),
    }
    figures = {"charge_time.png": charge_plots.model_charge_vs_time(log, params, summary),
               "charge_histogram.png": charge_plots.model_charge_histogram(grains, params)}
    return summary, figures
