"""PNG plots of a drum run: snapshot, interface cloud with fits, sigma*(y), velocity profile.

Figures are built with matplotlib's object API (Figure + Agg canvas, no pyplot state), so they
work headless and in threads. Lengths in the cross-section are drawn in mm, the drum wall as a
black circle, the sense of rotation as an arrow beside the wall. Each function returns the
Figure; `io.save_figure_atomic` writes it.
"""

from __future__ import annotations

import math

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.collections import EllipseCollection
from matplotlib.figure import Figure
from matplotlib.patches import Circle, FancyArrowPatch

from .dump import cross_section

MM = 1e3  # m -> mm for the axes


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


def _finish_snapshot(fig, ax, mappable, label: str, params: dict, fit: dict | None) -> None:
    """Colour bar, drum wall and sense of rotation, and the interface fit of a snapshot."""
    fig.colorbar(mappable, ax=ax, label=label, shrink=0.85)
    _drum_axes(ax, float(params["drum_radius"]), float(params["omega"]))
    if fit is not None:
        _draw_chord(ax, fit, float(params["drum_radius"]), label=f"interface fit, θ = {fit['angle']:.1f}°")
        ax.legend(loc="upper left", fontsize="small")


def snapshot(universe, params: dict, frame: int, fit: dict | None = None) -> Figure:
    """Grains of `frame` as circles to scale in the cross-section, coloured by speed |v|."""
    ts = universe.trajectory[frame]
    dimension = int(params["dimension"])
    y, z = cross_section(universe.atoms.positions, dimension)
    speed = np.linalg.norm(universe.atoms.velocities.astype(np.float64), axis=1)
    diameter = 2 * ts.data["radius"] * MM
    fig = _figure(7.0, 5.8)
    ax = fig.add_subplot()
    grains = EllipseCollection(diameter, diameter, np.zeros_like(diameter), units="xy",
                               offsets=np.column_stack([y, z]) * MM, offset_transform=ax.transData,
                               cmap="viridis", edgecolors="none")
    grains.set_array(speed)
    ax.add_collection(grains)
    _finish_snapshot(fig, ax, grains, "grain speed |v| (m/s)", params, fit)
    view = "disks, x-y plane" if dimension == 2 else "spheres projected along the drum axis x"
    time = ts.data["step"] * float(params["dt"])
    ax.set_title(f"Drum at step {ts.data['step']} (t = {time:.3g} s), {universe.atoms.n_atoms} grains\n({view})")
    return fig


def star_snapshot(universe, params: dict, frame: int, outlines: list, fit: dict | None = None) -> Figure:
    """The stars of `frame` drawn as their real outlines (star polygons, analysis/shape.py), filled by
    the speed of their centres, over the clumps' spheres (grey): what LAMMPS integrates."""
    from matplotlib.collections import PolyCollection

    ts = universe.trajectory[frame]
    y, z = cross_section(universe.atoms.positions, int(params["dimension"]))
    diameter = 2 * ts.data["radius"] * MM
    fig = _figure(7.0, 5.8)
    ax = fig.add_subplot()
    spheres = EllipseCollection(diameter, diameter, np.zeros_like(diameter), units="xy",
                                offsets=np.column_stack([y, z]) * MM, offset_transform=ax.transData,
                                facecolors="none", edgecolors="0.6", linewidths=0.3)
    ax.add_collection(spheres)
    stars = PolyCollection([o * MM for o in outlines], edgecolors="black", linewidths=0.4, alpha=0.85,
                           cmap="viridis")
    order = np.argsort(universe.atoms.ids)
    speed = np.linalg.norm(universe.atoms.velocities[order].astype(np.float64), axis=1)
    k = len(order) // max(len(outlines), 1)
    stars.set_array(speed[: k * len(outlines)].reshape(len(outlines), k)[:, 0])  # the central sphere: the centre's speed
    ax.add_collection(stars)
    _finish_snapshot(fig, ax, stars, "star centre speed |v| (m/s)", params, fit)
    time = ts.data["step"] * float(params["dt"])
    ax.set_title(f"Drum at step {ts.data['step']} (t = {time:.3g} s), {len(outlines)} stars R/R_0 = "
                 f"{float(params['star_ratio']):g}, C = {float(params['circularity']):.2f}\n(star outlines; grey: "
                 "the clumps' spheres)")
    return fig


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
                label=f"{symbol} = {fit['angle']:.2f}° (fit over y ∈ [{fit['y_range'][0] * MM:.0f}, "
                      f"{fit['y_range'][1] * MM:.0f}] mm)")
    ax.set_title(f"Free-surface interface: θ = {res.theta:.2f}°, Δθ = θ_bottom − θ_top = {res.delta_theta:.2f}°")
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
    ax.set_xlabel("mean velocity parallel to the interface, downhill > 0 (m/s)")
    ax.set_ylabel("depth below the interface d / R_d")
    omega_rpm = profile.omega * 60 / (2 * math.pi)
    ax.set_title(f"Velocity profile along the chord's perpendicular\n(ω = {omega_rpm:.3g} rpm, "
                 f"{profile.n_frames} frames, cells one diameter square)")
    ax.legend(fontsize="small")
    return fig
