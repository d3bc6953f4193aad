"""Charge bookkeeping of a charged container wall (fix tribo/wall, docs/fix_tribo_wall.md): the
deck prints it at the last step to DIR/wall_final.json (templates/wall.j2 wall_bookkeeping)."""

from __future__ import annotations

import json
import os
from pathlib import Path

from .columns import WALL_FINAL_KEYS

FINAL_FILE = "wall_final.json"


def read_bookkeeping(run_dir: str | os.PathLike) -> dict:
    """{"step", "Q_wall", "Q_grains", "transfers_grain_wall", "transfers_grain_grain"} at the end."""
    path = Path(run_dir) / FINAL_FILE
    if not path.is_file():
        raise FileNotFoundError(f"no {FINAL_FILE} in {run_dir} (was the run made with a charged wall?)")
    book = json.loads(path.read_text())
    missing = set(WALL_FINAL_KEYS) - set(book)
    if missing:
        raise ValueError(f"{path}: missing {', '.join(sorted(missing))}")
    return book


def wall_summary(run_dir: str | os.PathLike) -> dict:
    """summary.json entries of a run with a charged wall: net charge of the grains and of the wall
    (all its parts)."""
    book = read_bookkeeping(run_dir)
    out = {
        "Q_net_grains": float(book["Q_grains"]),
        "Q_net_wall": float(book["Q_wall"]),
        "transfers_grain_wall": int(book["transfers_grain_wall"]),
    }
    # charged end walls too (the 3D drum with end walls): Q_net_wall and transfers_grain_wall are
    # the sums, each wall's own share as Q_net_wall_<name>, transfers_grain_wall_<name>
    for name, wall in book.get("walls", {}).items():
        out[f"Q_net_wall_{name}"] = float(wall["Q"])
        out[f"transfers_grain_wall_{name}"] = int(wall["transfers"])
    return out
