"""PNG plots of a tube run: charge and positions along the tube at the end, charge vs time.

matplotlib object API (Figure + Agg canvas), lengths in mm, charges in nC.
"""

from __future__ import annotations

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from .charge import grain_grain_transfers

MM, NC = 1e3, 1e9


def _figure(width: float, height: float) -> Figure:
    fig = Figure(figsize=(width, height), layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def final_state(grains, params: dict) -> Figure:
    """Top: grain charge vs position along the tube; bottom: side view (x, z) coloured by charge."""
    fig = _figure(8, 5)
    ax_q, ax_x = fig.subplots(2, 1, sharex=True)
    x, q = grains["x"].to_numpy() * MM, grains["q"].to_numpy() * NC
    cup = float(params["cup_x"]) * MM
    L = float(params["tube_length"]) * MM
    Rd = float(params["tube_radius"]) * MM
    stuck = grains["stuck"].to_numpy()
    ax_q.scatter(x[~stuck], q[~stuck], s=12, label="free / in the cup")
    ax_q.scatter(x[stuck], q[stuck], s=12, marker="x", label="stuck to the wall")
    ax_q.axvline(cup, color="k", lw=0.8, ls="--", label="cup boundary")
    ax_q.set_ylabel("grain charge (nC)")
    ax_q.legend(fontsize=8)
    ax_q.set_title(f"tube {params['angle']:g} deg, L = {L:g} mm, {params.get('wall')} wall: "
                   f"Q_all = {q.sum():.3g} nC")
    lim = max(np.abs(q).max(), 1e-30)
    art = ax_x.scatter(x, grains["z"].to_numpy() * MM, c=q, cmap="coolwarm", vmin=-lim, vmax=lim, s=14)
    ax_x.plot([0, L, L, 0, 0], [-Rd, -Rd, Rd, Rd, -Rd], color="0.4", lw=0.8)
    ax_x.axvline(cup, color="k", lw=0.8, ls="--")
    ax_x.set_xlabel("x along the tube (mm), lower end cap at 0")
    ax_x.set_ylabel("z (mm)")
    ax_x.set_aspect("equal", adjustable="datalim")
    fig.colorbar(art, ax=ax_x, label="charge (nC)")
    return fig


def charge_vs_time(charge, wall, params: dict) -> Figure:
    """Net grain charge (and wall charge when insulating) and transfer counts vs time."""
    fig = _figure(7, 4)
    ax = fig.subplots()
    ax.plot(charge["time"], charge["Q_net"] * NC, label="grains, net")
    if params.get("wall") == "insulating" and len(wall):
        ax.plot(wall["time"], wall["Q_wall"] * NC, label="wall")
    ax.set_xlabel("time (s)")
    ax.set_ylabel("charge (nC)")
    ax.legend(loc="upper left", fontsize=8)
    twin = ax.twinx()
    if len(wall):
        twin.plot(wall["time"], wall["transfers"], color="0.5", ls=":", label="grain-wall transfers")
    twin.plot(charge["time"], grain_grain_transfers(charge), color="0.7", ls="--", label="grain-grain transfers")
    twin.set_ylabel("transfers")
    twin.legend(loc="lower right", fontsize=8)
    return fig
