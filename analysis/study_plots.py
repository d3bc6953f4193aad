"""PNG plots of a parameter study (driver/study.py `plot`): results against swept parameters.

Every point of a figure is one state point of the study: the mean over its repeats (runs that
share `point_id`), with the sample standard deviation (ddof = 1) as error bar. Curves separate
the values of the other swept parameters (those zipped with the x parameter vary with it and do
not separate curves). Theory is drawn beside the data where the study asks for it:
- "dury": the cohesive Dury model (study_theory.fit_dury_viscosity) fitted to each curve of
  theta against omega_rpm, c in the legend and in plots/dury_fit.csv;
- "saturation": |Q|_inf(p) = q_max N_patches 2 min(p, 1 - p) beside the charge against p (the
  summary's Q_transferred, or a column sampled from charge.dat's Q_abs, named Q_abs_at_...);
- "bidisperse": beside the net charge of the small and large grains (Q_by_type.1, Q_by_type.2)
  against p, the well-mixed expectation 0 with the standard deviation of the donor draws and the
  counting bounds; beside per-class |Q| (sampled Q_abs_type1, Q_abs_type2), q_max P_i 2 min(p, 1 - p).
Points where a run's bed does not flow (theta_valid false: flow_regime slipping, aggregate,
centrifuging, ...; analysis/regime.py) are marked with a red cross on the angle and fluctuation plots.
Figures from the runs' files (time series, histograms, sampled columns) are in study_series.py.
A study of one state point (or whose complete runs are all of one point) draws each result's
repeats instead (repeats_figure: each repeat's value, the mean and mean ± std).
A study with runs not complete (pending, failed, interrupted) draws its complete runs; every figure
then says so, in red below the axes and in the PNG's Description: "INCOMPLETE: 2 of 4 runs
complete; missing: omega_rpm=40 (2 runs)" (incomplete_note).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pandas as pd
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from . import study_series, study_theory
from .io import save_figure_atomic, write_csv_atomic

# results of the drum summary (analysis/summary.py) and their units, for axis labels
RESULT_LABELS = {
    "theta": "θ, dynamic angle of repose (deg)",
    "theta_top": "θ_top (deg)",
    "theta_bottom": "θ_bottom (deg)",
    "delta_theta": "Δθ = θ_bottom − θ_top (deg)",
    "sigma_mean": "⟨σ*⟩, mean interface fluctuation / R",
    "Q_transferred": "|Q|, total transferred charge (nC)",
    "bond_q": "Bo_q, charged Bond number",
    "y_over_Rd": "y / R_d (horizontal position in the drum)",
    "depth_over_Rd": "d / R_d, depth below the interface",
    "u_rot_m_s": "u, velocity along the interface in the drum's frame (m/s)",
    "Q_by_type.1": "Q_S, net charge of the small grains (nC)",
    "Q_by_type.2": "Q_L, net charge of the large grains (nC)",
    "Q_abs_type1": "|Q|_S, transferred charge of the small grains (nC)",
    "Q_abs_type2": "|Q|_L, transferred charge of the large grains (nC)",
    "Q_all": "net charge of all grains (nC)",
    "Q_cup": "net charge of the cup grains (nC)",
    "Q_net": "net charge of the grains (nC)",
    "Q_net_grains": "net charge of the grains (nC)",
    "Q_net_type1": "net charge of the type-1 (small) grains (nC)",
    "Q_net_type2": "net charge of the type-2 (large) grains (nC)",
}
# results that need a flowing layer (marked where theta_valid is false)
FLOW_RESULTS = ("theta", "theta_top", "theta_bottom", "delta_theta", "sigma_mean")
BIDISPERSE_NET = {"Q_by_type.1": 1, "Q_by_type.2": -1}     # Q_S and Q_L = -Q_S
BIDISPERSE_ABS = {"Q_abs_type1": 0, "Q_abs_type2": 1}      # index in class_patches
# charges are stored in C and drawn in nC
SCALE = {"Q_transferred": 1e9, "q_max": 1e9, "dq": 1e9, **{k: 1e9 for k in (
    "Q_by_type.1", "Q_by_type.2", "Q_abs_type1", "Q_abs_type2", "Q_all", "Q_cup", "Q_net", "Q_net_grains",
    "Q_net_type1", "Q_net_type2")}}
SATURATION_RESULT = "Q_transferred"  # summary key of the total |q| over all grain patches (C)


def _scale_of(name: str) -> float:
    return SCALE.get(name, 1e9 if name.startswith("Q_abs_at") else 1.0)


def is_saturation_result(name: str) -> bool:
    return name == SATURATION_RESULT or name.startswith("Q_abs_at")


def _figure(width: float = 6.4, height: float = 4.6) -> Figure:
    fig = Figure(figsize=(width, height), layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def axis_label(name: str, units: dict[str, str]) -> str:
    if name in RESULT_LABELS:
        return RESULT_LABELS[name]
    if name.startswith("Q_abs_at_"):  # a sampled column, e.g. Q_abs_at_4s
        return f"|Q| at t = {name.removeprefix('Q_abs_at_')} (nC)"
    unit = units.get(name, "-")
    if name in SCALE and unit == "C":
        unit = "nC"
    return f"{name} ({unit})" if unit not in ("", "-") else name


def point_means(table: pd.DataFrame, x: str, y: str, series: list[str]) -> pd.DataFrame:
    """One row per state point: x, the series columns, mean/std/count of y over its repeats."""
    values = pd.to_numeric(table[y], errors="coerce")
    frame = table.assign(_y=values).dropna(subset=["_y"])
    keys = list(dict.fromkeys([x, *series]))
    grouped = frame.groupby("point_id", sort=False)
    out = grouped[keys].first()
    out["mean"] = grouped["_y"].mean()
    out["std"] = grouped["_y"].std(ddof=1)
    out["n"] = grouped["_y"].count()
    return out.reset_index().sort_values(keys)


def _series_label(key: tuple, names: list[str]) -> str:
    return ", ".join(f"{n} = {_fmt(v, n)}" for n, v in zip(names, key))


def _fmt(value, name: str = "") -> str:
    if isinstance(value, (float, np.floating)):
        return f"{value * SCALE.get(name, 1):.3g}"
    return str(value)


def _groups(points: pd.DataFrame, series: list[str]):
    if not series:
        yield (), points
        return
    for key, group in points.groupby(series, sort=True, dropna=False):
        yield (key if isinstance(key, tuple) else (key,)), group


def result_figure(table: pd.DataFrame, x: str, y: str, series: list[str], units: dict[str, str], *,
                  title: str, logx: bool = False, theory: list[str] = (), fits: list | None = None) -> Figure:
    """y (mean +- std over repeats) against x, one curve per combination of the series columns."""
    points = point_means(table, x, y, series)
    if logx:  # e.g. Bo_q = 0 at p = 0 and p = 1 has no place on a log axis
        points = points[pd.to_numeric(points[x], errors="coerce") > 0]
    fig = _figure()
    ax = fig.add_subplot()
    sx, sy = _scale_of(x), _scale_of(y)
    for key, group in _groups(points, series):
        xs = group[x].to_numpy(float) * sx
        line = ax.errorbar(xs, group["mean"] * sy, yerr=np.nan_to_num(group["std"].to_numpy()) * sy, marker="o",
                           markersize=4, capsize=3, linestyle="-", linewidth=1,
                           label=_series_label(key, series) or f"{y}")
        color = line[0].get_color()
        rows = table[table["point_id"].isin(group["point_id"])]
        if "dury" in theory and y == "theta" and x == "omega_rpm":
            fit = _draw_dury(ax, rows, group, color)
            if fits is not None and fit:
                fits.append({**dict(zip(series, key)), **fit})
        if "saturation" in theory and is_saturation_result(y) and x == "p":
            _draw_saturation(ax, rows, group, color, sy)
        if "bidisperse" in theory and x == "p" and (y in BIDISPERSE_NET or y in BIDISPERSE_ABS):
            _draw_bidisperse(ax, rows, y, color, sy)
        if y in FLOW_RESULTS and "theta_valid" in table:
            _mark_not_flowing(ax, rows, group, x, sx, sy)
    if logx:
        ax.set_xscale("log")
    ax.set_xlabel(axis_label(x, units))
    ax.set_ylabel(axis_label(y, units))
    n_rep = int(points["n"].max()) if len(points) else 0
    ax.set_title(f"{title}\nmean ± std over repeats (up to {n_rep} per point)", fontsize="medium")
    if len(points):
        ax.legend(fontsize="x-small", ncols=2 if len(ax.get_lines()) > 8 else 1)
    return fig


def _constant(rows: pd.DataFrame, name: str) -> float:
    values = pd.to_numeric(rows[name], errors="coerce").unique()
    if len(values) != 1:
        raise ValueError(f"{name} varies within one curve ({values}); the theory needs it fixed")
    return float(values[0])


def _draw_dury(ax, rows: pd.DataFrame, group: pd.DataFrame, color) -> dict | None:
    """Fit c of the cohesive Dury model to this curve's means and draw the model."""
    try:
        mu, bond, drum_radius = (_constant(rows, n) for n in ("mu", "bond", "drum_radius"))
    except ValueError:
        return None
    omega = group["omega_rpm"].to_numpy(float) * 2 * math.pi / 60
    fit = study_theory.fit_dury_viscosity(omega, group["mean"].to_numpy(float), drum_radius, mu, bond)
    fine = np.linspace(0, max(omega.max(), 1e-9) * 1.1, 60)
    ax.plot(fine * 60 / (2 * math.pi), study_theory.dury_curve(fine, drum_radius, mu, bond, fit["c"]),
            linestyle="--", color=color, linewidth=1, alpha=0.8,
            label=f"Dury (cohesive), c = {fit['c']:.3g} s/m², θ₀ = {fit['theta_0']:.1f}°")
    return {"mu": mu, "bond": bond, "drum_radius": drum_radius, **fit, "n_points": len(group)}


def _draw_saturation(ax, rows: pd.DataFrame, group: pd.DataFrame, color, scale: float) -> None:
    try:
        q_max = _constant(rows, "q_max")
        patches = {study_theory.total_patches(r) for r in rows.to_dict("records")}
    except (ValueError, KeyError):
        return
    if len(patches) != 1:
        return
    p = np.linspace(0, 1, 101)
    ax.plot(p, study_theory.saturation_charge(p, q_max, patches.pop()) * scale, linestyle="--", color=color,
            linewidth=1, label="|Q|∞ = q_max N_patches 2 min(p, 1−p)")


def _not_flowing(rows: pd.DataFrame) -> pd.Series:
    return rows["theta_valid"].map(lambda v: v is False or str(v).lower() == "false")


def _mark_not_flowing(ax, rows: pd.DataFrame, group: pd.DataFrame, x: str, sx: float, sy: float) -> None:
    """A red cross on each point where at least one repeat's bed does not flow (regime.py)."""
    bad = rows[_not_flowing(rows)]
    if bad.empty:
        return
    marked = group[group["point_id"].isin(bad["point_id"])]
    regimes = ", ".join(sorted(bad["flow_regime"].astype(str).unique())) if "flow_regime" in bad else "?"
    label = None if any(t.get_label().startswith("bed not flowing") for t in ax.collections) else \
        f"bed not flowing in a repeat ({regimes}): not an angle of repose"
    ax.scatter(marked[x].to_numpy(float) * sx, marked["mean"] * sy, marker="x", s=70, color="red", zorder=5,
               label=label)


def _draw_bidisperse(ax, rows: pd.DataFrame, y: str, color, scale: float) -> None:
    """Counting theory of the size classes beside Q_S, Q_L (net) or |Q|_S, |Q|_L (docs/model.md)."""
    try:
        q_max = _constant(rows, "q_max")
        counts = {study_theory.class_patches(r) for r in rows.to_dict("records") if r.get("bidisperse")}
    except (ValueError, KeyError):
        return
    if len(counts) != 1:
        return
    small, large = counts.pop()
    p = np.linspace(0, 1, 201)
    if y in BIDISPERSE_ABS:
        ax.plot(p, study_theory.class_saturation(p, q_max, (small, large)[BIDISPERSE_ABS[y]]) * scale, "--",
                color=color, linewidth=1, label="q_max P_i 2 min(p, 1−p) (well-mixed)")
        return
    sign = BIDISPERSE_NET[y]
    lo, hi = (b * sign * scale for b in study_theory.small_net_bounds(p, q_max, small, large))
    sd = study_theory.small_net_sd(p, q_max, small, large) * scale
    ax.fill_between(p, np.minimum(lo, hi), np.maximum(lo, hi), color=color, alpha=0.08,
                    label="counting bounds on the saturated class charge")
    ax.fill_between(p, -sd, sd, color=color, alpha=0.25, label="well-mixed: 0 ± std of the donor draws")
    ax.axhline(0.0, color=color, linestyle="--", linewidth=0.8)


def profile_figure(table: pd.DataFrame, results: Path, spec, study, units: dict[str, str],
                   title: str) -> Figure | None:
    """Mean over repeats of a per-run profile (e.g. sigma*(y) of interface.csv), one curve per value of `by`."""
    rows, fixed = study_series.select_runs(table, study, spec.by, spec.at)
    fixed = {k: v for k, v in fixed.items() if k != spec.by}
    if rows.empty:
        return None
    fig = _figure()
    ax = fig.add_subplot()
    for value, group in rows.groupby(spec.by, sort=True):
        curves = []
        for run_id in group["run_id"]:
            path = Path(results) / run_id / "run" / spec.file
            if path.is_file():
                data = pd.read_csv(path)
                if "free_surface" in data:
                    data = data[data["free_surface"].astype(bool)]
                curves.append(data[[spec.x, spec.y]].assign(_x=data[spec.x].round(6)))
        if not curves:
            continue
        stacked = pd.concat(curves)
        stats = stacked.groupby("_x")[spec.y].agg(["mean", "std"]).reset_index()
        ax.errorbar(stats["_x"], stats["mean"], yerr=np.nan_to_num(stats["std"].to_numpy()), marker="o", markersize=3,
                    capsize=2, linewidth=1, label=f"{spec.by} = {_fmt(value, spec.by)} ({len(curves)} runs)")
    ax.set_xlabel(axis_label(spec.x, units))
    ax.set_ylabel(RESULT_LABELS.get(spec.y, spec.y) if spec.y != "sigma_star" else "σ*(y) = σ / R")
    at = ", ".join(f"{k} = {_fmt(v, k)}" for k, v in fixed.items())
    ax.set_title(f"{title}\n{spec.y} profile, mean ± std over repeats" + (f" at {at}" if at else ""),
                 fontsize="medium")
    ax.legend(fontsize="x-small")
    return fig


def _numeric(rows: pd.DataFrame, column: str) -> bool:
    return column in rows and pd.to_numeric(rows[column], errors="coerce").notna().any()


def _common_label(names: list[str], units: dict[str, str]) -> str:
    """One axis label for several columns: the label of one, else the names and their common unit."""
    labels = [axis_label(name, units) for name in names]
    if len(labels) == 1:
        return labels[0]
    suffixes = {label.rsplit("(", 1)[-1] for label in labels if label.endswith(")")}
    return ", ".join(names) + (f" ({suffixes.pop()}" if len(suffixes) == 1 else "")


def panel_figure(rows: pd.DataFrame, spec, units: dict[str, str], title: str) -> Figure:
    """One panel per value of spec.panels_by, side by side, each with its own x range: every y of
    spec (mean +- std over repeats) against spec.x, one curve per (y, series) combination."""
    levels = sorted(rows[spec.panels_by].dropna().unique(), key=str)
    fig = _figure(4.2 * len(levels) + 0.8, 4.4)
    axes = np.atleast_1d(fig.subplots(1, len(levels), sharey=True))
    series = spec.series or []
    sx = _scale_of(spec.x)
    for ax, level in zip(axes, levels):
        panel = study_series.filter_at(rows, {spec.panels_by: level})
        for y in spec.y:
            if not _numeric(panel, y):
                continue  # e.g. the net charge of type 2 in a mono-disperse bed
            sy = _scale_of(y)
            for key, group in _groups(point_means(panel, spec.x, y, series), series):
                name = axis_label(y, units).removesuffix(" (nC)")
                label = ", ".join([name, _series_label(key, series)]) if series else name
                ax.errorbar(group[spec.x].to_numpy(float) * sx, group["mean"] * sy,
                            yerr=np.nan_to_num(group["std"].to_numpy()) * sy, marker="o", markersize=4,
                            capsize=3, linestyle="-", linewidth=1, label=label)
        ax.axhline(0.0, color="0.6", linewidth=0.6)
        ax.locator_params(axis="x", nbins=5)
        ax.set_title(f"{spec.panels_by} = {_fmt(level)}", fontsize="medium")
        ax.set_xlabel(spec.panel_x_labels.get(str(level), axis_label(spec.x, units)))
        if ax.get_lines():
            ax.legend(fontsize="x-small")
    axes[0].set_ylabel(_common_label(spec.y, units))
    fixed = ", ".join(f"{k} = {_fmt(v)}" for k, v in spec.at.items())
    fig.suptitle(f"{title}: {', '.join(spec.y)} vs {spec.x}, one panel per {spec.panels_by}"
                 + (f" ({fixed})" if fixed else ""), fontsize="medium")
    return fig


def panel_figures(rows: pd.DataFrame, spec, units: dict[str, str], title: str):
    """(figure, file name) per value of spec.by (one figure when by is not given), panels by panels_by."""
    name = spec.name or f"{'_'.join(spec.y)}_vs_{spec.x}_by_{spec.panels_by}"
    if rows.empty:
        return
    if spec.by is None:
        yield panel_figure(rows, spec, units, title), f"{name}.png"
        return
    for level in sorted(rows[spec.by].dropna().unique(), key=str):
        part = study_series.filter_at(rows, {spec.by: level})
        yield panel_figure(part, spec, units, f"{title}, {spec.by} = {_fmt(level)}"), f"{name}_{spec.by}_{_fmt(level)}.png"


def incomplete_note(table: pd.DataFrame, swept: list[str], shown: int = 3) -> str | None:
    """What a figure of an unfinished study says about it: 'INCOMPLETE: 2 of 4 runs complete;
    missing: omega_rpm=40 (2 runs)' (the first `shown` points without all their runs); None when
    every run is complete."""
    missing = table[table["state"] != "complete"]
    if missing.empty:
        return None
    labels = []
    for _, rows in missing.groupby("point_id", sort=False):
        point = ", ".join(f"{n}={_fmt(rows[n].iloc[0])}" for n in swept if n in rows)
        labels.append(f"{point or 'the point'} ({len(rows)} run{'s' if len(rows) > 1 else ''})")
    more = f"; and {len(labels) - shown} more points" if len(labels) > shown else ""
    return (f"INCOMPLETE: {len(table) - len(missing)} of {len(table)} runs complete; "
            f"missing: {'; '.join(labels[:shown])}{more}")


def mark_incomplete(fig: Figure, note: str) -> None:
    """The note of an unfinished study on the figure itself, in red below the axes."""
    fig.supxlabel(note, color="red", fontsize="small", wrap=True)


def repeats_figure(table: pd.DataFrame, y: str, swept: list[str], units: dict[str, str], title: str) -> Figure:
    """A study of one state point: y of each repeat, their mean and mean ± std (ddof = 1)."""
    values = pd.to_numeric(table[y], errors="coerce")
    rows = table.assign(_y=values).dropna(subset=["_y"])
    sy = _scale_of(y)
    fig = _figure()
    ax = fig.add_subplot()
    ax.plot(rows["repeat"].to_numpy(int), rows["_y"] * sy, "o", label=f"{y} of each repeat")
    mean, std = rows["_y"].mean() * sy, rows["_y"].std(ddof=1) * sy
    ax.axhline(mean, color="k", linewidth=1, label=f"mean {mean:.4g}")
    if np.isfinite(std):
        ax.axhspan(mean - std, mean + std, color="0.5", alpha=0.2, label=f"mean ± std ({std:.3g})")
    ax.set_xlabel("repeat")
    ax.set_ylabel(axis_label(y, units))
    ax.xaxis.get_major_locator().set_params(integer=True)
    point = ", ".join(f"{n} = {_fmt(table[n].iloc[0], n)}" for n in swept if n in table)
    ax.set_title(f"{title}\n{y} of {len(rows)} repeat(s)" + (f" at {point}" if point else ""), fontsize="medium")
    ax.legend(fontsize="x-small")
    return fig


def _figure_name(spec, y: str) -> str:
    if spec.name is None:
        return f"{y}_vs_{spec.x}.png"
    return f"{spec.name}.png" if len(spec.y) == 1 else f"{spec.name}_{y}.png"


def study_figures(study, table: pd.DataFrame, results: Path, outdir: Path,
                  incomplete: str | None = None) -> tuple[list[Path], list[str]]:
    """Every figure the study asks for, written to outdir; returns (written files, notes).
    `incomplete` (incomplete_note): the study is unfinished; every figure says so, on itself and in
    its PNG's Description."""
    outdir = Path(outdir)
    outdir.mkdir(parents=True, exist_ok=True)
    settings = study.settings.plots
    units = {name: (info.json_schema_extra or {}).get("unit", "-")
             for name, info in study.scenario.schema.model_fields.items()}
    swept = study.swept
    title = study.settings.study
    written: list[Path] = []
    fits: list[dict] = []
    table, notes = study_series.add_samples(table, results, settings.samples)

    def save(fig: Figure | None, name: str) -> None:
        if fig is not None:
            if incomplete:
                mark_incomplete(fig, incomplete)
            save_figure_atomic(fig, outdir / name, metadata={"Description": incomplete} if incomplete else None)
            written.append(outdir / name)

    def present(column: str) -> bool:
        if column in table and pd.to_numeric(table[column], errors="coerce").notna().any():
            return True
        notes.append(f"'{column}' is not a numeric column of the results; skipped")
        return False

    one_point = table["point_id"].nunique() == 1
    for y in settings.results:
        if not present(y):
            continue
        axes = swept if settings.against is None else settings.against
        for x in axes:
            if table[x].nunique(dropna=True) < 2:
                continue  # one value (e.g. a quick variant): nothing to draw against
            partners = study.zip_partners(x)
            series = [n for n in swept if n not in partners]
            save(result_figure(table, x, y, series, units, title=title, theory=settings.theory, fits=fits),
                 f"{y}_vs_{x}.png")
        if axes and one_point:  # one state point (of the complete runs): its repeats
            save(repeats_figure(table, y, swept, units, title), f"{y}_repeats.png")
    for spec in settings.figures:
        rows = study_series.filter_at(table, spec.at)
        if spec.panels_by is not None:
            if rows.empty:
                notes.append(f"figure {spec.name or spec.x}: no complete run at {spec.at}")
            for fig, name in panel_figures(rows, spec, units, title):
                save(fig, name)
            continue
        for y in spec.y:
            if rows.empty:
                notes.append(f"figure {spec.name or y}: no complete run at {spec.at}")
            elif present(spec.x) and present(y):
                save(result_figure(rows, spec.x, y, spec.series or [], units, title=title, logx=spec.logx,
                                   theory=settings.theory, fits=fits), _figure_name(spec, y))
    for spec in settings.profiles:
        fig = profile_figure(table, results, spec, study, units, title)
        if fig is None:
            notes.append(f"profile of {spec.y} by {spec.by}: no complete run at {spec.at or 'the first values'}")
        save(fig, f"{spec.y}_profile_by_{spec.by}.png")
    for spec in settings.timeseries:
        fig = study_series.timeseries_figure(table, results, spec, study, title, settings.theory)
        if fig is None:
            notes.append(f"time series {spec.name or spec.y} by {spec.by}: no complete run at {spec.at}")
        save(fig, f"{spec.name or '_'.join(spec.y)}_vs_{spec.x}_by_{spec.by}.png")
    for spec in settings.histograms:
        fig = study_series.histogram_figure(table, results, spec, study, title)
        if fig is None:
            notes.append(f"histogram of {spec.column} by {spec.by}: no complete run at {spec.at}")
        save(fig, f"{spec.name or spec.column + '_histogram'}_by_{spec.by}.png")
    if fits:
        write_csv_atomic(outdir / "dury_fit.csv", pd.DataFrame(fits))
        written.append(outdir / "dury_fit.csv")
    return written, notes
