"""Charge of a tribocharged recoater run (docs/recoater.md "Charging"): per deposited layer, on the
machine's walls, and the bookkeeping of the charge.

Inputs in a run folder (written by the deck when `tribo` is on, templates/recoater.lmp.j2):
- layer_<k>.lammpstrj: the `q` column, each grain's net charge (atom_style hybrid sphere charge,
  kept current by fix tribo/patch) after pass k;
- wall_final.json: the bookkeeping of the last step (templates/wall.j2 region_walls_bookkeeping):
  grain charge Q_grains and |Q| Q_abs_grains, summed wall charge Q_wall and grain-wall transfers,
  per wall {"Q", "transfers", "charged_patches"}, grain-grain transfers, and the charge Q_deleted
  and number n_deleted of the overflow grains the deck deleted;
- wall_charge.dat (charged walls only): `fix ave/time` every thermo interval of each wall's charge
  and grain-wall transfers (in the order of params["charged_walls"]) and the deleted charge;
- charge.dat: fix tribo/patch's global vector over time (analysis/charge.py read_charge_log).

A grain belongs to layer j when it first lies in the container after pass j (analysis.recoater
deposit_layer). The charge of layer j is the net charge and the sum of |q| of its grains that are
in the container on a frame: on the frame of its own pass ("spread") and on the last frame (the
final bed, after later strokes and heaps rubbed its top).

Bookkeeping: charges are whole multiples of the quantum dq, so the charge balance is exact in
quanta: round(Q_grains/dq) + sum_walls round(Q_wall/dq) + round(Q_deleted/dq) = 0 for an insulating
or uncharged machine; for a grounded one it is minus what went to ground (Q_ground).
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np
import pandas as pd

FINAL_FILE = "wall_final.json"
WALL_FILE = "wall_charge.dat"
FINAL_KEYS = {"step", "Q_grains", "Q_abs_grains", "Q_wall", "transfers_grain_wall", "transfers_grain_grain",
              "Q_deleted", "n_deleted", "walls"}


def in_container(positions: np.ndarray, length: float) -> np.ndarray:
    """Grains present (finite) with 0 <= x <= L and y <= 0 (below the rim)."""
    x, y = positions[:, 0], positions[:, 1]
    return np.isfinite(x) & (x >= 0.0) & (x <= length) & (y <= 0.0)


def layer_charges(universe, charges: np.ndarray, layer_of: np.ndarray, length: float) -> dict[str, np.ndarray]:
    """Net charge and |Q| (sum of |q_i|) of the grains of each layer on each frame.

    universe: analysis.recoater.open_layers (one frame per pass); charges: (n_frames, n_atoms),
    NaN where a grain is absent; layer_of: deposit_layer. Returns net, abs, grains (n_frames,
    n_layers; layer j on frame k is NaN / 0 for j > k+1) and, per frame, the net and |Q| of the
    grains present but in no layer yet or out of the container (recoater heap, stages):
    unspread_net, unspread_abs, and all_net (every grain present)."""
    n = universe.trajectory.n_frames
    net = np.full((n, n), np.nan)
    absolute = np.full((n, n), np.nan)
    grains = np.zeros((n, n), dtype=np.int64)
    unspread_net, unspread_abs, all_net = np.zeros(n), np.zeros(n), np.zeros(n)
    for ts in universe.trajectory:
        k = ts.frame
        q = charges[k]
        present = np.isfinite(q)
        inside = in_container(ts.positions, length)
        counted = np.zeros(q.size, dtype=bool)
        for j in range(1, k + 2):
            mine = inside & (layer_of == j)
            net[k, j - 1] = q[mine].sum()
            absolute[k, j - 1] = np.abs(q[mine]).sum()
            grains[k, j - 1] = int(mine.sum())
            counted |= mine
        rest = present & ~counted
        unspread_net[k], unspread_abs[k] = q[rest].sum(), np.abs(q[rest]).sum()
        all_net[k] = q[present].sum()
    return {"net": net, "abs": absolute, "grains": grains, "unspread_net": unspread_net,
            "unspread_abs": unspread_abs, "all_net": all_net}


def read_final(run_dir: str | os.PathLike) -> dict:
    """DIR/wall_final.json: the charge bookkeeping of the last step."""
    path = Path(run_dir) / FINAL_FILE
    if not path.is_file():
        raise FileNotFoundError(f"no {FINAL_FILE} in {run_dir} (was the run made with tribo = true?)")
    try:
        book = json.loads(path.read_text())
    except json.JSONDecodeError as exc:
        raise ValueError(f"{path}: not valid JSON ({exc})") from None
    missing = FINAL_KEYS - set(book)
    if missing:
        raise ValueError(f"{path}: missing {', '.join(sorted(missing))}")
    return book


def quanta(charge: float, dq: float) -> int:
    """A charge as a whole number of quanta dq (charges are integer multiples of dq)."""
    return int(round(float(charge) / dq))


def bookkeeping(book: dict, params: dict) -> dict:
    """summary.json entries of the machine's charge at the last step (see the module docstring)."""
    dq = float(params["dq"])
    walls = book["walls"]
    names = list(params.get("charged_walls") or walls)
    missing = [name for name in names if name not in walls]
    if missing:
        raise ValueError(f"{FINAL_FILE}: no entry for the charged wall(s) {', '.join(missing)}")
    q_walls = {name: float(walls[name]["Q"]) for name in names}
    balance = (quanta(book["Q_grains"], dq) + sum(quanta(q, dq) for q in q_walls.values())
               + quanta(book["Q_deleted"], dq))
    grounded = params.get("wall") == "grounded" and bool(names)
    blades = [b for b in params.get("blades", ()) if b in q_walls]
    return {
        "Q_net_grains": float(book["Q_grains"]),
        "Q_abs_grains": float(book["Q_abs_grains"]),
        "Q_walls": q_walls,
        "Q_blades": {name: q_walls[name] for name in blades},
        "Q_machine": float(sum(q_walls.values())),
        "Q_net_wall": float(book["Q_wall"]),  # the drum's key: the machine's net charge
        "transfers_by_wall": {name: int(walls[name]["transfers"]) for name in names},
        "charged_wall_patches": {name: int(walls[name]["charged_patches"]) for name in names},
        "transfers_grain_wall": int(book["transfers_grain_wall"]),
        "transfers_grain_grain": int(book["transfers_grain_grain"]),
        "Q_deleted": float(book["Q_deleted"]),
        "n_deleted": int(book["n_deleted"]),
        # grains + walls + deleted, in quanta: 0 exactly unless the machine is grounded
        "charge_balance_quanta": balance,
        "Q_ground": -balance * dq if grounded else 0.0,
        "charge_final_step": int(book["step"]),
    }


def model_bookkeeping(book: dict, params: dict) -> dict:
    """summary.json entries of the machine's charge at the last step with charging = condenser or
    trapped: the charging fix counts what its walls took as one total (Q_wall; grounded walls pass it
    to ground), not per wall. Balance: grains + walls (or ground) + deleted grains = 0 to round-off,
    charge_balance_C; for trapped electrons also exactly in packets e_q, charge_balance_quanta."""
    walls_took = float(book["Q_wall"])
    grounded = params.get("wall") == "grounded"
    total = float(book["Q_grains"]) + walls_took + float(book["Q_deleted"])
    out = {
        "Q_net_grains": float(book["Q_grains"]),
        "Q_abs_grains": float(book["Q_abs_grains"]),
        "Q_walls": {},
        "Q_blades": {},
        "Q_machine": 0.0 if grounded else walls_took,
        "Q_net_wall": 0.0 if grounded else walls_took,
        "Q_ground": walls_took if grounded else 0.0,
        "transfers_grain_wall": int(book["transfers_grain_wall"]),
        "transfers_grain_grain": int(book["transfers_grain_grain"]),
        "Q_deleted": float(book["Q_deleted"]),
        "n_deleted": int(book["n_deleted"]),
        "charge_balance_C": total,
        "charge_balance_quanta": None,
        "charge_final_step": int(book["step"]),
    }
    if params.get("charging") == "trapped":
        e_q = float(params["e_q"])
        out["charge_balance_quanta"] = (quanta(book["Q_grains"], e_q) + quanta(walls_took, e_q)
                                        + quanta(book["Q_deleted"], e_q))
    return out


def read_wall_log(run_dir: str | os.PathLike, params: dict) -> pd.DataFrame | None:
    """DIR/wall_charge.dat as a table: step, Q_<wall>, transfers_<wall> per charged wall,
    Q_deleted, time (s); None when the machine is not charged."""
    names = list(params.get("charged_walls") or [])
    if not names:
        return None
    path = Path(run_dir) / WALL_FILE
    if not path.is_file():
        raise FileNotFoundError(f"no {WALL_FILE} in {run_dir} (the charged walls' log)")
    table = pd.read_csv(path, sep=r"\s+", comment="#", header=None)
    columns = ["step"] + [f"{kind}_{name}" for name in names for kind in ("Q", "transfers")] + ["Q_deleted"]
    if table.shape[1] != len(columns):
        raise ValueError(f"{path}: {table.shape[1]} columns, expected {len(columns)} ({' '.join(columns)})")
    table.columns = columns
    table["time"] = table["step"] * float(params["dt"])
    return table


def layer_table_columns(charge: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """Columns of layers.csv: each layer's charge on its own frame (spread) and on the last frame."""
    return {"Q_net_spread_C": np.diag(charge["net"]).copy(), "Q_abs_spread_C": np.diag(charge["abs"]).copy(),
            "Q_net_C": charge["net"][-1].copy(), "Q_abs_C": charge["abs"][-1].copy(),
            "grains_final": charge["grains"][-1].copy()}


def charge_summary(charge: dict[str, np.ndarray]) -> dict:
    """summary.json entries of the charge per layer (C)."""
    columns = layer_table_columns(charge)
    return {
        "Q_net_by_layer": columns["Q_net_C"].tolist(),
        "Q_abs_by_layer": columns["Q_abs_C"].tolist(),
        "Q_net_by_layer_spread": columns["Q_net_spread_C"].tolist(),
        "Q_abs_by_layer_spread": columns["Q_abs_spread_C"].tolist(),
        "grains_by_layer": columns["grains_final"].tolist(),
        "Q_net_unspread": float(charge["unspread_net"][-1]),   # heap and stages, last frame
        "Q_abs_unspread": float(charge["unspread_abs"][-1]),
        "Q_net_last_frame": float(charge["all_net"][-1]),
    }
