"""PNG plots of a recoater run: the bed after each pass coloured by layer, and sigma* per layer.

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

MM = 1e3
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
