"""The tube study's two plots (docs/tube.md): net charge of all grains (Q_all) and of the cup
grains (Q_cup) against the tube angle and against the tube length, from the results tables of
studies/tube_angle.yaml and studies/tube_length.yaml (`python -m driver study FILE collect`).

    python -m analysis.tube_study ANGLE_RESULTS LENGTH_RESULTS   # writes */plots/charge_vs_*.png
"""

from __future__ import annotations

import sys
from pathlib import Path

import pandas as pd
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from .io import save_figure_atomic

NC = 1e9
LABELS = {"angle": "tube angle alpha (deg)", "length_factor": "tube length L / L_0"}


def charge_figure(table: pd.DataFrame, x: str) -> Figure:
    """Q_all and Q_cup (mean and spread over repeats) against x."""
    done = table[table["state"] == "complete"]
    stats = done.groupby(x)[["Q_all", "Q_cup"]].agg(["mean", "std"]).sort_index()
    fig = Figure(figsize=(6.4, 4.4), layout="constrained")
    FigureCanvasAgg(fig)
    ax = fig.subplots()
    for name, label in (("Q_all", "all grains"), ("Q_cup", "grains in the cup (8 R)")):
        mean, std = stats[(name, "mean")] * NC, stats[(name, "std")].fillna(0.0) * NC
        ax.errorbar(stats.index, mean, yerr=std, marker="o", capsize=3, label=label)
    ax.axhline(0.0, color="0.6", lw=0.6)
    ax.set_xlabel(LABELS.get(x, x))
    ax.set_ylabel("net charge (nC)")
    ax.legend()
    return fig


def reference_runs(table: pd.DataFrame) -> pd.DataFrame:
    """The reference tube of a table that also holds variants (tube_angle.yaml: q_max x 2, mu_roll x 20):
    the runs at the smallest q_max and mu_roll."""
    for name in ("q_max", "mu_roll"):
        if name in table and table[name].nunique() > 1:
            table = table[table[name] == table[name].min()]
    return table


def main(argv: list[str]) -> int:
    if len(argv) != 2:
        print(__doc__.strip().splitlines()[-1], file=sys.stderr)
        return 2
    for folder, x, name in ((argv[0], "angle", "charge_vs_angle.png"),
                            (argv[1], "length_factor", "charge_vs_length.png")):
        table = reference_runs(pd.read_csv(Path(folder) / "results.csv"))
        path = Path(folder) / "plots" / name
        path.parent.mkdir(parents=True, exist_ok=True)
        save_figure_atomic(charge_figure(table, x), path)
        print(path)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
