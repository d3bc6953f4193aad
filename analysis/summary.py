"""Analyse one drum run folder: measurements, tables, plots, and DIR/summary.json last.

`analyze_run(run_dir)` reads DIR/params.json, overlaid with the values the deck ran with
(DIR/deck_values.json: an edited deck is measured with its own omega, p, dt, steps...; the
summary's `edited_in_deck` lists what differs from params.json), and DIR/dump.lammpstrj (see
dump.py), runs
InterfaceAnalysis and VelocityProfile over the frames at or after analysis_start_step, and
writes, each atomically (io.py):
- DIR/interface.csv: per bin y, coverage, mean height, sigma, sigma*, free-surface flag;
- DIR/interface_cloud.csv: the interface cloud (frame, step, y, z of the top grain per bin);
- DIR/velocity_profile.csv: per cell depth, d/R_d, s, u_lab, u_rot, spread, samples;
- DIR/regime.csv: per frame the flow-regime measures (regime.py), and the summary keys
  flow_regime, theta_valid (false: the angles and <sigma*> are not those of a flowing layer), regime_*;
- DIR/snapshot.png, DIR/interface.png, DIR/sigma.png, DIR/velocity_profile.png;
- for tribocharged runs also the charge statistics (charge.py): DIR/charge_time.png,
  DIR/charge_histogram.png, DIR/patches.png and the summary keys Q_transferred, Q_net,
  Q_by_type, saturation_time, Q_transferred_theory, ...; star runs also the net charge per star
  (n_bodies, body_charge_mean/std/max_abs/sum);
- for 2D runs the bed's area and dilatancy (shape.py): the summary keys dilatancy, packing_fraction_rest,
  circularity (1 for disks); star runs (shape = star) also theta_centres, clump_circularity, and a
  snapshot.png of the star outlines (docs/grain_shape.md);
- for tribocharged runs DIR/patch_frames.lammpstrj: the patches of every frame (patch_dump.py, OVITO);
- DIR/summary.json, last: an existing summary.json is removed first, so the file exists only if
  every other output of this analysis was written.

A bed too small for a free surface in a region (a few grains: the driver refuses beds less than one
grain layer deep, but `--no-analysis` runs them) is still analysed: what cannot be measured (an angle
whose region holds no interface, <sigma*> without a free-surface bin, the velocity profile without
an interface line) is null in summary.json, with the reason in its `missing` entry ({result: why}),
and the plots say "not measured"; every plot is still drawn.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pandas as pd

from . import plots, theory
from .dump import analysis_frames, open_run
from .interface import COVERAGE_MIN, InterfaceAnalysis
from .deck_values import provenance
from .io import json_ready, save_figure_atomic, write_csv_atomic, write_json_atomic
from .regime import flow_regime
from .velocity import VelocityProfile

SUMMARY_FILE = "summary.json"
OUTPUT_FILES = ("interface.csv", "interface_cloud.csv", "velocity_profile.csv", "regime.csv", "snapshot.png",
                "interface.png", "sigma.png", "velocity_profile.png", SUMMARY_FILE)


def interface_table(interface: InterfaceAnalysis) -> pd.DataFrame:
    """One row per interface bin."""
    res = interface.results
    return pd.DataFrame({
        "y_m": res.bin_centers, "y_over_Rd": res.bin_centers / interface.drum_radius, "coverage": res.coverage,
        "mean_height_m": res.mean_height, "sigma_m": res.sigma, "sigma_star": res.sigma_star,
        "free_surface": res.free_surface,
    })


def cloud_table(interface: InterfaceAnalysis) -> pd.DataFrame:
    """The interface cloud, one row per (frame, non-empty bin)."""
    res = interface.results
    valid = np.isfinite(res.heights)
    rows, _ = np.nonzero(valid)
    return pd.DataFrame({"frame": interface.frames[rows], "step": res.steps[rows],
                         "y_m": res.cloud_y[valid], "z_m": res.heights[valid]})


def summarize(params: dict, interface: InterfaceAnalysis, profile: VelocityProfile) -> dict:
    """The run's scalar results (angles in degrees, lengths in m) and its key parameters."""
    res = interface.results
    fit = res.fits["theta"]
    return {
        "theta": res.theta, "theta_top": res.theta_top, "theta_bottom": res.theta_bottom,
        "delta_theta": res.delta_theta, "sigma_mean": res.sigma_mean, "n_sigma_bins": res.n_sigma_bins,
        "sigma_coverage_min": COVERAGE_MIN,
        "froude": theory.froude(float(params["omega"]), float(params["drum_radius"]), float(params["gravity"])),
        "bond": theory.bond(params),
        "n_frames": int(interface.n_frames), "first_step": int(res.steps[0]), "last_step": int(res.steps[-1]),
        "interface_slope": fit["slope"], "interface_intercept_m": fit["intercept"],
        "velocity_cells": int((profile.results.n_samples > 0).sum()),
        "dimension": int(params["dimension"]), "drum_radius": float(params["drum_radius"]),
        "radius": float(params["radius"]), "omega": float(params["omega"]),
        "omega_rpm": params.get("omega_rpm"), "n_grains": params.get("n_grains"),
        "missing": missing_results(interface, profile),
        **provenance(params),
    }


def missing_results(interface: InterfaceAnalysis, profile: VelocityProfile) -> dict[str, str]:
    """{result: why it is null} of the measurements a degenerate bed does not allow (too small to reach a
    fitted region, no free-surface bin, no velocity profile); {} for a bed with a free surface."""
    missing = dict(interface.results.missing)
    if profile.missing is not None:
        missing["velocity_cells"] = f"no velocity profile: {profile.missing}"
    return missing


def analyze_stars(universe, params: dict, frames, fit: dict) -> tuple[dict, dict]:
    """The star run's extra results: theta of the centres, the outline's circularity, dilatancy and the
    packing fraction at rest (analysis/shape.py); the snapshot redrawn with the star outlines."""
    from .shape import CentreInterface, bed_measures, star_outlines

    centres = CentreInterface(universe, params).run(frames=frames)
    last = int(frames[-1])
    results = {
        "shape": "star", "star_ratio": float(params["star_ratio"]), "star_spikes": int(params["star_spikes"]),
        "circularity": float(params["circularity"]), "clump_circularity": float(params["clump_circularity"]),
        "theta_centres": centres.results.theta, "sigma_mean_centres": centres.results.sigma_mean,
        **bed_measures(universe, params, frames),
    }
    figures = {"snapshot.png": plots.star_snapshot(universe, params, last, star_outlines(universe, params, last), fit)}
    return results, figures


def charging_parameter(params: dict) -> float:
    """The parameter that sets the sign of the charge in each charging model (studies/charging_models.yaml):
    patch p; condenser the work-function difference large - small grains (bi-disperse bed) or wall - grains
    (charged wall); trapped rho_H."""
    charging = params.get("charging", "patch")
    if charging == "patch":
        return float(params["p"])
    if charging == "condenser":
        other = params.get("work_function_2") if params.get("bidisperse") else params.get("wall_work_function")
        return float((other if other is not None else params["work_function"]) - params["work_function"])
    return float(params["rho_H"])


def analyze_run(run_dir: str | os.PathLike) -> dict:
    """Analyse DIR, write its tables, plots and summary.json (last); return the summary dict.

    Raises FileNotFoundError if params.json or dump.lammpstrj is missing, ValueError if the
    parameters are invalid or no frame is at or after analysis_start_step.
    """
    run_dir = Path(run_dir)
    (run_dir / SUMMARY_FILE).unlink(missing_ok=True)
    universe, params = open_run(run_dir)
    frames = analysis_frames(universe, params)
    interface = InterfaceAnalysis(universe, params).run(frames=frames)
    fit = interface.results.fits["theta"]
    profile = VelocityProfile(universe, params, fit["slope"], fit["intercept"]).run(frames=frames)
    regime, regime_frames = flow_regime(universe, params, frames, interface)

    write_csv_atomic(run_dir / "interface.csv", interface_table(interface))
    write_csv_atomic(run_dir / "interface_cloud.csv", cloud_table(interface))
    write_csv_atomic(run_dir / "velocity_profile.csv", profile.table())
    write_csv_atomic(run_dir / "regime.csv", regime_frames)
    figures = {
        "snapshot.png": plots.snapshot(universe, params, int(frames[-1]), fit),
        "interface.png": plots.interface_plot(interface),
        "sigma.png": plots.sigma_plot(interface),
        "velocity_profile.png": plots.velocity_plot(profile),
    }
    results = summarize(params, interface, profile)
    if params.get("shape") == "star":  # star clumps (docs/grain_shape.md): centres, dilatancy, packing
        shape_results, shape_figures = analyze_stars(universe, params, frames, fit)
        results.update(shape_results)
        figures.update(shape_figures)
    elif int(params["dimension"]) == 2:  # disks: the same bed measures, C = 1
        from .shape import bed_measures

        results.update({"shape": "disk", "circularity": 1.0, **bed_measures(universe, params, frames)})
    results.update(regime)
    if params.get("tribo"):  # charge statistics of a tribocharged run (README.md "Analysis")
        from .charge import analyze_charge
        from .charge_models import analyze_model_charge

        charging = params.get("charging", "patch")
        analyze = analyze_charge if charging == "patch" else analyze_model_charge
        charge_results, charge_figures = analyze(run_dir, params)
        results.update({"charging": charging, "charging_parameter": charging_parameter(params), **charge_results})
        # the net charge per type as flat keys too (the study table reads numeric columns)
        results.update({f"Q_net_type{t}": q for t, q in charge_results["Q_by_type"].items()})
        if params.get("wall", "none") != "none" and charging == "patch":  # charged drum wall (fix tribo/wall)
            from .wall import wall_summary

            results.update(wall_summary(run_dir))
        figures.update(charge_figures)
        from .patch_dump import has_patch_state, write_patch_dump

        if has_patch_state(run_dir / "dump.lammpstrj"):  # the patches at every frame, for OVITO (docs/ovito.md)
            write_patch_dump(run_dir, params)
    for name, fig in figures.items():
        save_figure_atomic(fig, run_dir / name, tight=name != "snapshot.png")  # snapshot: a movie frame's size

    summary = json_ready(results)  # non-finite -> None, as in the file
    write_json_atomic(run_dir / SUMMARY_FILE, summary)
    return summary
