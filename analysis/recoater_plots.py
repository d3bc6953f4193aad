"""PNG plots of a recoater run: the bed after each pass coloured by layer, sigma* per layer and,
when tribocharged, the charge per layer and the charge of the grains and the machine vs time.

matplotlib object API (Figure + Agg canvas, no pyplot state), lengths in mm, disks drawn to
scale. Each function returns the Figure; `io.save_figure_atomic` writes it.
"""

from __future__ import annotations

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.collections import EllipseCollection
from matplotlib.colors import ListedColormap
from matplotlib.figure import Figure
from matplotlib.patches import Patch

from .charge import grain_grain_transfers

MM = 1e3
NC = 1e9   # C -> nC
UNSPREAD = "#b0b0b0"  # grains not (yet) in the container: heap, grains on the stages


def _figure(width: float, height: float) -> Figure:
    fig = Figure(figsize=(width, height), layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def layer_colors(n_layers: int) -> list:
    """One distinct colour per layer (tab10, then tab20 beyond 10 layers)."""
    import matplotlib

    cmap = matplotlib.colormaps["tab10" if n_layers <= 10 else "tab20"]
    return [cmap(i % cmap.N) for i in range(n_layers)]


def _disks(ax, x, y, r, colors) -> None:
    diameter = 2 * r * MM
    ax.add_collection(EllipseCollection(diameter, diameter, np.zeros_like(diameter), units="xy",
                                        offsets=np.column_stack([x, y]) * MM, offset_transform=ax.transData,
                                        facecolors=colors, edgecolors="none"))


def bed(universe, params: dict, profile, layer_of: np.ndarray, zoom_width: float = 60.0) -> Figure:
    """One panel per pass: the container (equal aspect, to scale) with the grains coloured by the
    layer they were spread in, the measured surface h(x) in black, the floor top in brown. A last
    panel zooms on `zoom_width` diameters in the middle of the final bed."""
    n = universe.trajectory.n_frames
    length = float(params["container_length"])
    d = float(params["diameter"])
    zoom = length > 1.5 * zoom_width * d  # a zoom panel only helps a long container
    colors = np.array(layer_colors(n), dtype=object)
    top, bottom = 3 * d, min(params["floor_levels"][:n]) - 1.5 * d
    panel = max(0.6, 15.0 * (top - bottom) / length)
    rows = n + int(zoom)
    fig = _figure(15.0, rows * (panel + 0.5) + 1.0)
    axes = np.atleast_1d(fig.subplots(rows, 1))
    edges = profile.results.bin_edges
    for k, ts in enumerate(universe.trajectory):
        ax = axes[k]
        x, y = ts.positions[:, 0].astype(np.float64), ts.positions[:, 1].astype(np.float64)
        show = np.isfinite(x)
        facecolors = np.array([colors[layer_of[i] - 1] if 0 < layer_of[i] <= k + 1 else UNSPREAD
                               for i in np.flatnonzero(show)], dtype=object)
        _disks(ax, x[show], y[show], universe.atoms.radii[show], list(facecolors))
        ax.stairs(profile.results.heights[k] * MM, edges * MM, color="black", linewidth=0.8, baseline=None)
        ax.axhline(params["floor_levels"][k] * MM, color="saddlebrown", linewidth=1.2)
        ax.set_xlim(-2 * d * MM, (length + 2 * d) * MM)
        ax.set_ylim(bottom * MM, top * MM)
        ax.set_aspect("equal")
        ax.set_title(f"after pass {k + 1}: sigma* = {profile.results.sigma_star[k]:.2f}", fontsize=9, loc="left")
        ax.set_ylabel("y (mm)")
        if k == n - 1:
            last = (x, y, show, facecolors)
    if not zoom:
        axes[n - 1].set_xlabel("x (mm) along the container")
        _legend(fig, colors, n, params)
        return fig
    ax = axes[n]
    x, y, show, facecolors = last
    mid = length / 2
    _disks(ax, x[show], y[show], universe.atoms.radii[show], list(facecolors))
    ax.stairs(profile.results.heights[n - 1] * MM, edges * MM, color="black", linewidth=1.0, baseline=None)
    ax.set_xlim((mid - zoom_width * d / 2) * MM, (mid + zoom_width * d / 2) * MM)
    ax.set_ylim(bottom * MM, top * MM)
    ax.set_aspect("equal")
    ax.set_title(f"final bed, zoom on {zoom_width:g} d at the middle (surface bins one d wide)",
                 fontsize=9, loc="left")
    ax.set_xlabel("x (mm) along the container")
    ax.set_ylabel("y (mm)")
    _legend(fig, colors, n, params)
    return fig


def _legend(fig, colors, n: int, params: dict) -> None:
    handles = [Patch(color=colors[j], label=f"layer {j + 1}") for j in range(n)]
    handles.append(Patch(color=UNSPREAD, label="not spread (recoater heap, stages)"))
    fig.legend(handles=handles, loc="outside lower center", ncol=min(len(handles), 8), fontsize=9, frameon=False)
    fig.suptitle(f"Powder bed after each pass, Bo = {float(params['bond']):g} (black: surface h(x); brown: floor "
                 f"top; rim of the container at y = 0)", fontsize=11)


def sigma_vs_layer(table) -> Figure:
    """sigma* = sigma/R of the top surface after each pass, with its mean over the layers."""
    fig = _figure(5.5, 4.0)
    ax = fig.add_subplot()
    ax.plot(table["layer"], table["sigma_star"], marker="o", color="tab:blue", label="sigma* of the layer")
    mean = float(table["sigma_star"].mean())
    ax.axhline(mean, color="tab:blue", linestyle="--", linewidth=1.0, label=f"mean = {mean:.2f}")
    ax.set_xlabel("layer (pass)")
    ax.set_ylabel("sigma* = sigma / R")
    ax.set_xticks(list(table["layer"]))
    ax.set_ylim(0, max(1.0, 1.2 * float(table["sigma_star"].max())))
    ax.set_title(f"Top-surface roughness, Bo = {float(table['bond'].iloc[0]):g}")
    ax.grid(alpha=0.3)
    ax.legend()
    return fig


def charge_vs_layer(table, params: dict) -> Figure:
    """Net charge and |Q| (sum of the grains' |q|) of each deposited layer, in nC: on the final bed
    (solid) and right after the layer was spread (dashed)."""
    fig = _figure(6.0, 4.2)
    ax = fig.add_subplot()
    layer = table["layer"]
    ax.plot(layer, table["Q_abs_C"] * NC, marker="o", color="tab:red", label="|Q|, final bed")
    ax.plot(layer, table["Q_net_C"] * NC, marker="s", color="tab:blue", label="net Q, final bed")
    ax.plot(layer, table["Q_abs_spread_C"] * NC, marker="o", ls="--", color="tab:red", alpha=0.5,
            label="|Q|, after its own pass")
    ax.plot(layer, table["Q_net_spread_C"] * NC, marker="s", ls="--", color="tab:blue", alpha=0.5,
            label="net Q, after its own pass")
    ax.axhline(0.0, color="0.5", lw=0.8)
    ax.set_xlabel("layer (pass)")
    ax.set_ylabel("charge of the layer's grains (nC)")
    ax.set_xticks(list(layer))
    wall = params.get("wall", "none")
    machine = "uncharged machine" if wall == "none" else f"{wall} machine, p_D = {float(params.get('p_D', 0)):g}"
    ax.set_title(f"Charge per layer: grains p = {float(params['p']):g}, {machine}", fontsize=10)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    return fig


def charge_vs_time(charge, walls, params: dict) -> Figure:
    """Charge vs time, in nC: the grains' |Q| and net charge (charge.dat); for a charged machine,
    on its own scale, the charge on each wall (blades bold) and of the deleted overflow grains;
    last, the cumulative grain-grain transfers and grain-wall transfers per wall."""
    fig = _figure(8.0, 7.5 if walls is not None else 5.5)
    axes = fig.subplots(3 if walls is not None else 2, 1, sharex=True)
    grains, bottom = axes[0], axes[-1]
    grains.plot(charge["time"], charge["Q_abs"] * NC, color="0.3", label="grains |Q|")
    grains.plot(charge["time"], charge["Q_net"] * NC, color="black", ls="--", label="grains, net")
    grains.set_ylabel("grains (nC)")
    bottom.plot(charge["time"], grain_grain_transfers(charge), color="black", ls="--", label="grain-grain")
    if "transfers_grain_wall" in charge and not params.get("charged_walls"):  # a charge model's walls
        bottom.plot(charge["time"], charge["transfers_grain_wall"], color="tab:blue", label="grain-wall (all walls)")
    blades = set(params.get("blades", ()))
    if walls is not None:
        machine = axes[1]
        for name in params.get("charged_walls", []):
            lw = 2.0 if name in blades else 1.0
            machine.plot(walls["time"], walls[f"Q_{name}"] * NC, lw=lw, label=name.replace("_", " "))
            bottom.plot(walls["time"], walls[f"transfers_{name}"], lw=lw, label=f"grain-{name.replace('_', ' ')}")
        machine.plot(walls["time"], walls["Q_deleted"] * NC, color="0.5", ls=":", label="deleted overflow grains")
        machine.axhline(0.0, color="0.5", lw=0.8)
        machine.set_ylabel("walls (nC)")
        machine.legend(fontsize=7, ncol=3)
        machine.grid(alpha=0.3)
    grains.axhline(0.0, color="0.5", lw=0.8)
    wall = params.get("wall", "none")
    kind = {"insulating": "insulating machine: the walls keep their charge",
            "grounded": "grounded machine: the walls hold none"}.get(wall, "uncharged machine: grain-grain only")
    grains.set_title(f"Charge vs time ({kind})", fontsize=10)
    grains.legend(fontsize=7)
    grains.grid(alpha=0.3)
    bottom.set_xlabel("time (s)")
    bottom.set_ylabel("transfers (cumulative)")
    bottom.legend(fontsize=7, ncol=3)
    bottom.grid(alpha=0.3)
    return fig
