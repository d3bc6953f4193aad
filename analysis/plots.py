"""PNG plots of a drum run: snapshot (and the grain pictures of every scenario: grain_picture, also
the frames of movies), interface cloud with fits, sigma*(y), velocity profile.

Figures are built with matplotlib's object API (Figure + Agg canvas, no pyplot state), so they
work headless and in threads. Lengths in the cross-section are drawn in mm, the drum wall as a
black circle, the sense of rotation as an arrow beside the wall. Each function returns the
Figure; `io.save_figure_atomic` writes it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.collections import EllipseCollection, PolyCollection
from matplotlib.colors import BoundaryNorm, ListedColormap, Normalize
from matplotlib.figure import Figure
from matplotlib.patches import Circle, FancyArrowPatch

from .views import MM, draw_outline, extent, view_of

NANO = 1e9  # C -> nC


def _figure(width: float = 6.4, height: float = 6.4) -> Figure:
    fig = Figure(figsize=(width, height), layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def _drum_axes(ax, drum_radius: float, omega: float) -> None:
    """Equal-aspect cross-section axes in mm with the wall and the sense of rotation drawn."""
    rd = drum_radius * MM
    ax.add_patch(Circle((0.0, 0.0), rd, fill=False, color="black", linewidth=1.5, label="drum wall"))
    ax.plot([0.0], [0.0], marker="+", color="black", markersize=8)
    if omega != 0.0:  # arc outside the wall, lower right quadrant, pointing the way the wall moves
        start, end = (-70.0, -20.0) if omega > 0 else (-20.0, -70.0)
        points = [1.08 * rd * np.array([math.cos(math.radians(a)), math.sin(math.radians(a))]) for a in (start, end)]
        ax.add_patch(FancyArrowPatch(points[0], points[1], connectionstyle=f"arc3,rad={0.2 if omega > 0 else -0.2}",
                                     arrowstyle="-|>", mutation_scale=15, color="tab:red"))
        ax.annotate(f"ω = {omega * 60 / (2 * math.pi):.3g} rpm", xy=(0.62 * rd, -1.05 * rd), color="tab:red", ha="left")
    ax.set_xlim(-1.15 * rd, 1.2 * rd)
    ax.set_ylim(-1.15 * rd, 1.15 * rd)
    ax.set_aspect("equal")
    ax.set_xlabel("y (mm), horizontal")
    ax.set_ylabel("z (mm), vertical")


@dataclass
class Colouring:
    """Per-grain colours of a picture: values (N,), a colour map and its norm (fixed over the
    frames of a movie), the colour bar's label and, for categories (type, layer), its ticks."""

    values: np.ndarray
    cmap: object
    norm: Normalize
    label: str
    ticks: list[int] | None = None


def speed_colouring(speed: np.ndarray, vmax: float | None = None) -> Colouring:
    top = float(np.max(speed)) if vmax is None and speed.size else (vmax or 0.0)
    return Colouring(speed, "viridis", Normalize(0.0, max(top, 1e-12)), "grain speed |v| (m/s)")


def charge_colouring(charge: np.ndarray, vmax: float | None = None) -> Colouring:
    """Grain net charges in nC on a diverging map centred on 0 (coolwarm: negative blue)."""
    q = charge * NANO
    top = float(np.max(np.abs(q))) if vmax is None and q.size else (vmax or 0.0) * NANO
    top = max(top, 1e-12)
    return Colouring(q, "coolwarm", Normalize(-top, top), "grain net charge (nC)")


def category_colouring(values: np.ndarray, n: int, label: str, names: list[str] | None = None) -> Colouring:
    """Integer categories 1..n (0 = none, grey): atom types, recoater layers."""
    import matplotlib

    base = matplotlib.colormaps["tab10" if n <= 10 else "tab20"]
    cmap = ListedColormap(["#b0b0b0"] + [base(i % base.N) for i in range(n)])
    return Colouring(values.astype(float), cmap, BoundaryNorm(np.arange(-0.5, n + 1.5), cmap.N), label,
                     ticks=list(range(0, n + 1)))


def picture_size(params: dict, width: float = 7.0) -> tuple[float, float]:
    """Figure size (inches) of a scenario's picture: the drum's 7 x 5.8, else the machine's aspect."""
    if params["scenario"] == "drum":
        return 7.0, 5.8
    x0, x1, y0, y1 = extent(params)
    return 10.0, float(np.clip(10.0 * (y1 - y0) / (x1 - x0) + 1.6, 2.4, 8.0))


def grain_picture(positions: np.ndarray, radii: np.ndarray, colouring: Colouring, params: dict, step: int,
                  title: str, *, patches=None, outlines: list[np.ndarray] | None = None,
                  limits: tuple[float, float, float, float] | None = None,
                  size: tuple[float, float] | None = None) -> tuple[Figure, object]:
    """The one drawing of grains of the toolkit (snapshot.png, patches.png, movie frames): the
    scenario's view (views.py) with its outline, the grains as circles to scale, drawn far to near,
    coloured by `colouring` with a colour bar, and the donor (red) / acceptor (blue) patches facing
    the viewer as dots (size growing with |q| / q_max) when `patches` (charge.Patches) is given.
    With `outlines` (one (K, 2) polygon per clump in the view's coordinates, analysis/shape.py) the
    clumps are drawn as those outlines coloured by `colouring` (one value per outline) over their
    spheres in grey: the grain shape the user asked for beside what LAMMPS integrates."""
    view = view_of(params)
    fig = _figure(*(size or picture_size(params)))
    ax = fig.add_subplot()
    order = view.order(positions)
    u, v = view.project(positions[order])
    diameter = 2 * radii[order] * MM
    grains = EllipseCollection(diameter, diameter, np.zeros_like(diameter), units="xy",
                               offsets=np.column_stack([u, v]) * MM, offset_transform=ax.transData)
    ax.add_collection(grains)
    if outlines is None:
        coloured = grains
        grains.set(cmap=colouring.cmap, norm=colouring.norm, edgecolors="none")
        grains.set_array(colouring.values[order])
    else:
        grains.set(facecolors="none", edgecolors="0.6", linewidths=0.3)
        coloured = PolyCollection([o * MM for o in outlines], edgecolors="black", linewidths=0.4, alpha=0.85,
                                  cmap=colouring.cmap, norm=colouring.norm)
        coloured.set_array(colouring.values)
        ax.add_collection(coloured)
    bar = fig.colorbar(coloured, ax=ax, label=colouring.label, shrink=0.85)
    if colouring.ticks is not None:
        bar.set_ticks(colouring.ticks)
    if patches is not None:
        _draw_patches(ax, patches, view, float(params["q_max"]))
    draw_outline(ax, params, step)
    if params["scenario"] != "drum":  # the drum's axes are set by its outline
        x0, x1, y0, y1 = limits or extent(params)
        ax.set_xlim(x0 * MM, x1 * MM)
        ax.set_ylim(y0 * MM, y1 * MM)
        ax.set_aspect("equal")
        ax.set_xlabel(view.xlabel)
        ax.set_ylabel(view.ylabel)
    ax.set_title(title)
    return fig, ax


def _draw_patches(ax, patches, view, q_max: float) -> None:
    pos = patches.positions
    visible = view.facing(pos, patches.centres)
    size = 4 + 26 * np.clip(np.abs(np.nan_to_num(patches.charges)) / q_max, 0, 1)
    for kind, colour in ((True, "red"), (False, "blue")):
        sel = visible & (patches.donor == kind)
        ax.scatter(pos[..., view.axes[0]][sel] * MM, pos[..., view.axes[1]][sel] * MM, s=size[sel], c=colour,
                   edgecolors="white", linewidths=0.3, label="donor patches" if kind else "acceptor patches",
                   zorder=3)


def frame_title(params: dict, step: int, n_grains: int, extra: str = "") -> str:
    """'<Machine> at step S (t = ... s), N grains' and the view, the time stamp of every picture."""
    names = {"drum": "Drum", "tube": "Tube", "recoater": "Recoater"}
    dimension = int(params.get("dimension", 3))
    views = {"drum": "disks, x-y plane" if dimension == 2 else "spheres projected along the drum axis x",
             "tube": "side view, seen from -y", "recoater": "disks, x-y plane"}
    time = step * float(params["dt"])
    return (f"{names[params['scenario']]} at step {step} (t = {time:.3g} s), {n_grains} grains\n"
            f"({views[params['scenario']]}{extra})")


def snapshot(universe, params: dict, frame: int, fit: dict | None = None) -> Figure:
    """Grains of `frame` as circles to scale in the cross-section, coloured by speed |v|."""
    ts = universe.trajectory[frame]
    speed = np.linalg.norm(universe.atoms.velocities.astype(np.float64), axis=1)
    positions = universe.atoms.positions.astype(np.float64)
    fig, ax = grain_picture(positions, np.asarray(ts.data["radius"], dtype=float), speed_colouring(speed), params,
                            int(ts.data["step"]), frame_title(params, int(ts.data["step"]), universe.atoms.n_atoms))
    _draw_fit(ax, fit, params)
    return fig


def star_snapshot(universe, params: dict, frame: int, outlines: list, fit: dict | None = None) -> Figure:
    """The stars of `frame` drawn as their real outlines (star polygons, analysis/shape.py), filled by
    the speed of their centres, over the clumps' spheres (grey): what LAMMPS integrates."""
    ts = universe.trajectory[frame]
    order = np.argsort(universe.atoms.ids)
    speed = np.linalg.norm(universe.atoms.velocities[order].astype(np.float64), axis=1)
    k = len(order) // max(len(outlines), 1)
    centre_speed = speed[: k * len(outlines)].reshape(len(outlines), k)[:, 0]  # the central sphere: the centre's speed
    colouring = speed_colouring(centre_speed)
    colouring.label = "star centre speed |v| (m/s)"
    step = int(ts.data["step"])
    title = frame_title(params, step, len(outlines),
                        f"; stars R/R_0 = {float(params['star_ratio']):g}, C = {float(params['circularity']):.2f}, "
                        "grey: the clumps' spheres").replace(" grains\n", " stars\n")
    fig, ax = grain_picture(universe.atoms.positions.astype(np.float64), np.asarray(ts.data["radius"], dtype=float),
                            colouring, params, step, title, outlines=outlines)
    _draw_fit(ax, fit, params)
    return fig


def _degrees(angle: float) -> str:
    """An angle of the analysis for a label: '12.34°', or 'not measured' (NaN: summary.json's missing)."""
    return f"{angle:.2f}°" if math.isfinite(angle) else "not measured"


def _not_measured(ax, text: str) -> None:
    """A note in the middle of an axes whose measurement a degenerate bed does not allow."""
    ax.text(0.5, 0.5, text, transform=ax.transAxes, ha="center", va="center", wrap=True, color="tab:red",
            fontsize="small")


def _draw_fit(ax, fit: dict | None, params: dict) -> None:
    """The interface fit's chord and its angle in the legend, when there is a fit."""
    if fit is not None and math.isfinite(fit["angle"]):
        _draw_chord(ax, fit, float(params["drum_radius"]), label=f"interface fit, θ = {fit['angle']:.1f}°")
        ax.legend(loc="upper left", fontsize="small")


def _draw_chord(ax, fit: dict, drum_radius: float, label: str, **style) -> None:
    """The fitted line z = a y + b across the whole drum (clipped to the wall)."""
    a, b = fit["slope"], fit["intercept"]
    # Intersections of the line with the circle: (1 + a^2) y^2 + 2ab y + b^2 - R_d^2 = 0.
    disc = (a * b) ** 2 - (1 + a * a) * (b * b - drum_radius**2)
    if disc <= 0:
        return
    ys = (-a * b + np.array([-1.0, 1.0]) * math.sqrt(disc)) / (1 + a * a)
    ax.plot(ys * MM, (a * ys + b) * MM, linestyle="--", color="tab:orange", linewidth=1.2, label=label, **style)


def interface_plot(interface) -> Figure:
    """The interface cloud over all analysed frames with the theta, theta_top, theta_bottom fits."""
    res = interface.results
    y, z = interface.cloud()
    fig = _figure()
    ax = fig.add_subplot()
    ax.scatter(y * MM, z * MM, s=5, color="black", alpha=0.25, linewidths=0,
               label=f"interface cloud ({y.size} points, {interface.n_frames} frames)")
    _drum_axes(ax, interface.drum_radius, interface.omega)
    styles = {"theta": ("tab:blue", "θ"), "theta_top": ("tab:red", "θ_top"), "theta_bottom": ("tab:green", "θ_bottom")}
    for name, (color, symbol) in styles.items():
        fit = res.fits[name]
        span = np.linspace(*fit["y_range"], 2)
        ax.plot(span * MM, (fit["slope"] * span + fit["intercept"]) * MM, color=color, linewidth=1.5, alpha=0.9,
                label=f"{symbol} = {_degrees(fit['angle'])} (fit over y ∈ [{fit['y_range'][0] * MM:.0f}, "
                      f"{fit['y_range'][1] * MM:.0f}] mm)")
    ax.set_title(f"Free-surface interface: θ = {_degrees(res.theta)}, Δθ = θ_bottom − θ_top = "
                 f"{_degrees(res.delta_theta)}")
    fig.legend(loc="outside lower center", fontsize="small", ncols=2)
    return fig


def sigma_plot(interface) -> Figure:
    """sigma*(y) = sigma(y) / R per bin, the bins used for <sigma*> filled, and <sigma*>."""
    res = interface.results
    y = res.bin_centers / interface.drum_radius
    used = res.free_surface
    fig = _figure(6.4, 4.2)
    ax = fig.add_subplot()
    ax.plot(y[used], res.sigma_star[used], "o", color="tab:blue", markersize=4,
            label=f"free-surface bins (coverage ≥ 95 %, below the wall): {res.n_sigma_bins}")
    others = ~used & np.isfinite(res.sigma_star)
    ax.plot(y[others], res.sigma_star[others], "o", markerfacecolor="none", color="tab:gray", markersize=4,
            label="other bins (not averaged)")
    if res.n_sigma_bins:
        ax.axhline(res.sigma_mean, color="tab:red", linestyle="--", label=f"⟨σ*⟩ = {res.sigma_mean:.3f}")
    ax.set_xlim(-1.0, 1.0)
    ax.set_ylim(bottom=0.0)
    ax.set_xlabel("y / R_d (bin centre, bins one grain diameter wide)")
    ax.set_ylabel("σ* = σ / R (std of interface height / grain radius)")
    ax.set_title(f"Interface fluctuation over {interface.n_frames} frames")
    ax.legend(fontsize="small")
    return fig


def velocity_plot(profile) -> Figure:
    """Mean interface-parallel velocity vs depth d / R_d: rotating frame (± frame std) and lab."""
    table = profile.table()
    d = table["depth_over_Rd"].to_numpy()
    fig = _figure(5.6, 5.6)
    ax = fig.add_subplot()
    omega_rpm = profile.omega * 60 / (2 * math.pi)
    ax.set_title(f"Velocity profile along the chord's perpendicular\n(ω = {omega_rpm:.3g} rpm, "
                 f"{profile.n_frames} frames, cells one diameter square)")
    ax.set_xlabel("mean velocity parallel to the interface, downhill > 0 (m/s)")
    ax.set_ylabel("depth below the interface d / R_d")
    if table.empty:
        _not_measured(ax, f"no velocity profile:\n{profile.missing}")
        return fig
    u_rot = table["u_rot_m_s"].to_numpy()
    band = np.nan_to_num(table["u_rot_frame_std_m_s"].to_numpy())
    ax.fill_betweenx(d, u_rot - band, u_rot + band, color="tab:blue", alpha=0.2, linewidth=0,
                     label="± std over frames")
    ax.plot(u_rot, d, "o-", color="tab:blue", markersize=3, label="rotating frame (u − |ω| s)")
    ax.plot(table["u_lab_m_s"], d, "s--", color="tab:gray", markersize=3, label="lab frame")
    ax.axhline(0.0, color="black", linewidth=0.8)
    ax.annotate("interface", xy=(0.02, 0.0), xycoords=("axes fraction", "data"), va="bottom", fontsize="small")
    ax.axvline(0.0, color="black", linewidth=0.5, linestyle=":")
    ax.set_ylim(np.nanmax(d) + 0.05, min(np.nanmin(d), 0.0) - 0.05)  # inverted: depth grows downwards
    ax.legend(fontsize="small")
    return fig
