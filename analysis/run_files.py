"""Tables read from the files of one run folder, by file name, for the study plots (time series,
samples, histograms; analysis/study_series.py):

- charge.dat: the patch-charge log (charge.py read_charge_log: time, Q_abs, Q_net, Q_net_type1, ...);
- wall_charge.dat: the charged-wall log (columns.py WALL_COLUMNS, plus time);
- patches.lammpstrj: one row per grain of the final frame: id, type, radius, net_charge (C);
- any *.csv the analysis writes (interface.csv, velocity_profile.csv, regime.csv, ...).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd


def _params(run_dir: Path) -> dict:
    return json.loads((run_dir / "params.json").read_text())


def _final_grains(run_dir: Path) -> pd.DataFrame:
    from lammps_plugins.patch_physics import output_columns

    from .charge import open_patches

    universe = open_patches(run_dir, _params(run_dir))
    ts = universe.trajectory[-1]
    net = np.asarray(ts.data[f"f_tribo[{output_columns().net_charge + 1}]"], dtype=float)
    return pd.DataFrame({"id": universe.atoms.ids, "type": universe.atoms.types.astype(int),
                         "radius": np.asarray(ts.data["radius"], dtype=float), "net_charge": net})


def _wall_log(run_dir: Path) -> pd.DataFrame:
    from .columns import WALL_COLUMNS

    table = pd.read_csv(run_dir / "wall_charge.dat", sep=r"\s+", comment="#", header=None, names=WALL_COLUMNS)
    return table.assign(time=table["step"] * float(_params(run_dir)["dt"]))


def read_run_file(run_dir: Path, name: str) -> pd.DataFrame:
    """The table of file `name` of the run folder run_dir (FileNotFoundError if it is absent)."""
    run_dir = Path(run_dir)
    if not (run_dir / name).is_file():
        raise FileNotFoundError(f"no {name} in {run_dir}")
    if name == "charge.dat":
        from .charge import read_charge_log

        return read_charge_log(run_dir, _params(run_dir))
    if name == "wall_charge.dat":
        return _wall_log(run_dir)
    if name == "patches.lammpstrj":
        return _final_grains(run_dir)
    if name.endswith(".csv"):
        return pd.read_csv(run_dir / name)
    raise ValueError(f"{name}: no reader for this run file; readable: charge.dat, wall_charge.dat, "
                     "patches.lammpstrj, *.csv")


def sample(table: pd.DataFrame, x: str, y: str, at: float | None) -> float:
    """y at x = at, linearly interpolated (the last row if at is None; nan outside the data)."""
    if at is None:
        return float(table[y].iloc[-1])
    xs, ys = table[x].to_numpy(float), table[y].to_numpy(float)
    if not xs.size or at < xs[0] or at > xs[-1]:
        return float("nan")
    return float(np.interp(at, xs, ys))
