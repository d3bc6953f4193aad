"""Study figures from the files of each run (study_plots.py draws the summary values): time series
per level of a swept parameter (mean +- std over repeats), histograms of a per-grain column at
the end of the runs (pooled over repeats), and results columns sampled from each run's time
series (e.g. |Q| at 4 s). Files are read by run_files.read_run_file; the study file's keys are in
studies/README.md ("plots").
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from . import study_theory
from .run_files import read_run_file, sample

NANO = 1e9
TYPE_NAMES = {1: "small", 2: "large"}


def is_charge(name: str) -> bool:
    """Charges (C) are drawn in nC: Q_abs, Q_net, Q_by_type.1, net_charge, Q_wall, ..."""
    return name.startswith("Q") or name in ("net_charge", "q", "q_max", "dq")


def _scale(name: str) -> float:
    return NANO if is_charge(name) else 1.0


def _label(name: str) -> str:
    return f"{name} (nC)" if is_charge(name) else name


def _matches(column: pd.Series, value) -> pd.Series:
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        return pd.Series(np.isclose(pd.to_numeric(column, errors="coerce"), float(value)), index=column.index)
    return column == value


def filter_at(table: pd.DataFrame, at: dict) -> pd.DataFrame:
    """The runs with the given values of parameters."""
    for name, value in at.items():
        table = table[_matches(table[name], value)]
    return table


def select_runs(table: pd.DataFrame, study, by: str | None, at: dict,
                values: list | None = None) -> tuple[pd.DataFrame, dict]:
    """Runs at `at`, the swept parameters not given (nor varied with `by` or an `at` one) at their
    first value, and `by` in `values` if given; (rows, the fixed values)."""
    free = {n for name in [by, *at] if name for n in study.zip_partners(name)}
    fixed = dict(at)
    for name in study.swept:
        if name not in free and name in table:
            fixed[name] = sorted(table[name].dropna().unique())[0]
    rows = filter_at(table, fixed)
    if values is not None and by is not None and len(rows):
        rows = rows[np.logical_or.reduce([_matches(rows[by], v).to_numpy() for v in values])]
    return rows, fixed


def run_dir(results: Path, run_id: str) -> Path:
    return Path(results) / run_id / "run"


def add_samples(table: pd.DataFrame, results: Path, specs) -> tuple[pd.DataFrame, list[str]]:
    """The table with one column per SampleSpec (nan where a run lacks the file)."""
    notes: list[str] = []
    table = table.copy()
    for spec in specs:
        values, missing = [], []
        for run_id in table["run_id"]:
            try:
                values.append(sample(read_run_file(run_dir(results, run_id), spec.file), spec.x, spec.y, spec.at))
            except (FileNotFoundError, KeyError):  # e.g. Q_abs_type2 of a mono-disperse run
                values.append(np.nan)
                missing.append(run_id)
        if missing:
            notes.append(f"sample {spec.name}: no {spec.y} in {spec.file} of {len(missing)} run(s), e.g. {missing[0]}")
        table[spec.name] = values
    return table, notes


def _fmt(value) -> str:
    return f"{value:.3g}" if isinstance(value, (float, np.floating)) else str(value)


def _saturation_level(rows: pd.DataFrame, y: str) -> float | None:
    """|Q|_inf of the runs (docs/model.md, "Saturation charge"), for y = Q_abs, else None."""
    if y != "Q_abs":
        return None
    first = rows.iloc[0].to_dict()
    return float(study_theory.saturation_charge(float(first["p"]), float(first["q_max"]),
                                                study_theory.total_patches(first)))


def timeseries_figure(table: pd.DataFrame, results: Path, spec, study, title: str, theory=()):
    """y(x) of each level of `by`, mean +- std over its repeats (runs interpolated on the first run's x)."""
    from .study_plots import _figure

    rows, fixed = select_runs(table, study, spec.by, spec.at, spec.values)
    if rows.empty:
        return None
    fig = _figure(7.0, 4.8)
    ax = fig.add_subplot()
    styles = ["-", "--", ":", "-."]
    colors = {}
    for level, group in rows.groupby(spec.by, sort=True):
        logs = []
        for run_id in group["run_id"]:
            try:
                logs.append(read_run_file(run_dir(results, run_id), spec.file))
            except FileNotFoundError:
                continue
        if not logs:
            continue
        grid = logs[0][spec.x].to_numpy(float)
        for k, y in enumerate(spec.y):
            stack = np.array([np.interp(grid, log[spec.x].to_numpy(float), log[y].to_numpy(float),
                                        right=np.nan) for log in logs]) * _scale(y)
            mean = np.nanmean(stack, axis=0)
            std = np.nanstd(stack, axis=0, ddof=1) if len(logs) > 1 else np.zeros_like(mean)
            label = f"{spec.by} = {_fmt(level)}" + (f", {y}" if len(spec.y) > 1 else "") + f" ({len(logs)} runs)"
            line, = ax.plot(grid, mean, linestyle=styles[k % len(styles)], color=colors.get(level), label=label)
            colors[level] = line.get_color()
            ax.fill_between(grid, mean - std, mean + std, color=colors[level], alpha=0.2, linewidth=0)
            level_inf = _saturation_level(group, y) if "saturation" in theory else None
            if level_inf is not None:
                ax.axhline(level_inf * _scale(y), color=colors[level], linestyle="--", linewidth=0.8)
    if "saturation" in theory and "Q_abs" in spec.y:
        ax.plot([], [], "k--", linewidth=0.8, label="|Q|∞ = q_max N_patches 2 min(p, 1−p)")
    ax.set_xlabel("time (s)" if spec.x == "time" else spec.x)
    ax.set_ylabel(", ".join(_label(y) for y in spec.y))
    at = ", ".join(f"{k} = {_fmt(v)}" for k, v in fixed.items())
    ax.set_title(f"{title}\n{', '.join(spec.y)} vs {spec.x}, mean ± std over repeats" + (f" at {at}" if at else ""),
                 fontsize="medium")
    ax.legend(fontsize="x-small", ncols=2 if len(ax.get_lines()) > 8 else 1)
    return fig


def histogram_figure(table: pd.DataFrame, results: Path, spec, study, title: str):
    """Density histograms of a per-grain column at the end of the runs, one panel per level of `by`."""
    from .study_plots import _figure

    rows, fixed = select_runs(table, study, spec.by, spec.at, spec.values)
    levels = sorted(rows[spec.by].dropna().unique()) if not rows.empty else []
    if not levels:
        return None
    fig = _figure(3.2 * len(levels) + 1, 3.8)
    axes = np.atleast_1d(fig.subplots(1, len(levels), sharey=True))
    for ax, level in zip(axes, levels):
        grains = []
        for run_id in rows[_matches(rows[spec.by], level)]["run_id"]:
            try:
                grains.append(read_run_file(run_dir(results, run_id), spec.file))
            except FileNotFoundError:
                continue
        if not grains:
            continue
        pooled = pd.concat(grains)
        values = pooled[spec.column].to_numpy(float) * _scale(spec.column)
        edges = np.histogram_bin_edges(values, bins=spec.bins)
        parts = pooled.groupby(spec.split) if spec.split else [(None, pooled)]
        for key, part in parts:
            name = TYPE_NAMES.get(int(key), key) if spec.split == "type" and key is not None else key
            ax.hist(part[spec.column].to_numpy(float) * _scale(spec.column), bins=edges, density=True,
                    histtype="step", linewidth=1.2, label=f"{spec.split} {name}" if key is not None else None)
        ax.set_title(f"{spec.by} = {_fmt(level)} ({len(grains)} runs, {len(pooled)} grains)", fontsize="small")
        ax.set_xlabel(_label(spec.column))
        if spec.split:
            ax.legend(fontsize="x-small")
    axes[0].set_ylabel("probability density")
    at = ", ".join(f"{k} = {_fmt(v)}" for k, v in fixed.items())
    fig.suptitle(f"{title}: {spec.column} of the grains at the end of the runs" + (f", {at}" if at else ""),
                 fontsize="medium")
    return fig
