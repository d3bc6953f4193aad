"""Velocity profile (README.md "Analysis") and the whole-run analysis on synthetic dumps."""

from __future__ import annotations

import json
import math

import numpy as np
import pandas as pd
import pytest

from analysis.dump import analysis_frames, open_run
from analysis.interface import InterfaceAnalysis
from analysis.summary import OUTPUT_FILES, analyze_run
from analysis.table import run_table
from analysis.velocity import VelocityProfile

R = 0.001
SLOPE = math.tan(math.radians(30.0))
INTERCEPT = -0.004
LAYER = 6 * R  # depth of the sliding layer (three diameters)
SPEED = 0.05  # m/s, sliding speed of the layer relative to the drum


def _profile(sd, tmp_path, dimension, omega_rpm, layer_depth, speed, n_frames=8):
    """Bed tilted at 30 deg towards the lifted side, solid-body rotation plus a sliding layer."""
    params = sd.drum_params(dimension=dimension, omega_rpm=omega_rpm)
    side = -1 if omega_rpm < 0 else 1
    slope = side * SLOPE
    flow = sd.Flow(params["omega"], slope, INTERCEPT, layer_depth=layer_depth, slide_speed=speed)
    frames = sd.make_frames(params, lambda y: slope * y + INTERCEPT, flow, n_frames, jitter=0.4 * R)
    universe, params = open_run(sd.write_run(tmp_path, params, frames, copies=2))
    selected = analysis_frames(universe, params)
    fit = InterfaceAnalysis(universe, params).run(frames=selected).results.fits["theta"]
    assert fit["slope"] == pytest.approx(slope, abs=1e-4)  # the bed's tops are exactly on the line
    profile = VelocityProfile(universe, params, fit["slope"], fit["intercept"]).run(frames=selected)
    return profile, params


@pytest.mark.parametrize("dimension", [2, 3])
@pytest.mark.parametrize("omega_rpm", [10.0, -15.0])
def test_solid_body_rotation_reads_zero_in_the_rotating_frame(synthetic_drum, tmp_path, dimension, omega_rpm):
    profile, params = _profile(synthetic_drum, tmp_path, dimension, omega_rpm, 0.0, 0.0)
    table = profile.table()
    omega, drum_radius = abs(params["omega"]), params["drum_radius"]
    assert len(table) >= 15  # the perpendicular is sampled from the interface to the wall
    assert table["depth_over_Rd"].min() < 0.05 and table["depth_over_Rd"].max() > 0.8
    np.testing.assert_allclose(table["u_rot_m_s"], 0.0, atol=1e-4 * omega * drum_radius)
    # Lab frame: the bed turns with the drum, |omega| s along the downhill tangent (s of the cell
    # centre vs the grains' own s: within |omega| R), uphill (< 0) below the centre.
    np.testing.assert_allclose(table["u_lab_m_s"], omega * table["s_m"], atol=1.01 * omega * R)
    assert table["u_lab_m_s"].iloc[-1] < -0.5 * omega * drum_radius
    np.testing.assert_allclose(table["depth_over_Rd"], table["depth_m"] / drum_radius)


@pytest.mark.parametrize("dimension", [2, 3])
@pytest.mark.parametrize("omega_rpm", [10.0, -10.0, 0.0])
def test_sliding_layer_speed_is_recovered(synthetic_drum, tmp_path, dimension, omega_rpm):
    """Grains shallower than LAYER slide downhill at SPEED relative to the drum; the rest turn with it."""
    profile, _ = _profile(synthetic_drum, tmp_path, dimension, omega_rpm, LAYER, SPEED)
    res = profile.results
    top, bottom = res.depth_edges[:-1], res.depth_edges[1:]
    seen = res.n_samples > 0
    inside = seen & (bottom <= LAYER) & (top >= 0)
    below = seen & (top >= LAYER)
    assert inside.sum() == 3 and below.sum() >= 10
    np.testing.assert_allclose(res.u_rot[inside], SPEED, rtol=1e-4)
    np.testing.assert_allclose(res.u_rot[below], 0.0, atol=1e-4 * SPEED)
    if omega_rpm == 0.0:
        np.testing.assert_allclose(res.u_lab[seen], res.u_rot[seen])


def test_only_the_slab_through_the_centre_counts(synthetic_drum, tmp_path):
    """Grains farther than 1.5 R from the perpendicular through the centre slide; the slab (|u| <= R)
    must not see them."""
    sd = synthetic_drum
    params = sd.drum_params(omega_rpm=10.0)
    flow = sd.Flow(params["omega"], SLOPE, INTERCEPT)
    tangent, _, _ = flow.axes()
    frames = sd.make_frames(params, lambda y: SLOPE * y + INTERCEPT, flow, 6, jitter=0.4 * R)
    for frame in frames:
        outside = np.abs(frame.y * tangent[0] + frame.z * tangent[1]) > 1.5 * R
        frame.vy = frame.vy + outside * SPEED * tangent[0]
        frame.vz = frame.vz + outside * SPEED * tangent[1]
    universe, params = open_run(sd.write_run(tmp_path, params, frames))
    profile = VelocityProfile(universe, params, SLOPE, INTERCEPT).run()
    table = profile.table()
    assert len(table) >= 15
    np.testing.assert_allclose(table["u_rot_m_s"], 0.0, atol=1e-4 * SPEED)


def test_analyze_run_writes_every_output(synthetic_drum, tmp_path):
    sd = synthetic_drum
    params = sd.drum_params(dimension=2, omega_rpm=12.0, bond=3.0, analysis_start_step=2000)
    flow = sd.Flow(params["omega"], SLOPE, INTERCEPT, layer_depth=LAYER, slide_speed=SPEED)
    frames = sd.make_frames(params, lambda y: SLOPE * y + INTERCEPT - 3.0 * y * y, flow, 12, jitter=0.3 * R,
                            height_noise=0.2 * R)
    run = sd.write_run(tmp_path / "run", params, frames)
    (run / "summary.json").write_text('{"stale": true}')
    summary = analyze_run(run)
    for name in OUTPUT_FILES:
        assert (run / name).stat().st_size > 0, name
    assert not [p.name for p in run.iterdir() if p.name.startswith(".")]  # no temporaries left
    written = json.loads((run / "summary.json").read_text())
    assert written == summary
    for key in ("theta", "theta_top", "theta_bottom", "delta_theta", "sigma_mean", "froude", "bond", "n_frames"):
        assert isinstance(written[key], (int, float)) and math.isfinite(written[key]), key
    assert written["n_frames"] == 10 and written["first_step"] == 2000
    assert written["froude"] == pytest.approx(params["omega"] ** 2 * params["drum_radius"] / 9.81)
    assert written["bond"] == 3.0
    assert written["delta_theta"] == pytest.approx(written["theta_bottom"] - written["theta_top"])
    assert written["delta_theta"] > 0  # convex bed
    assert (run / "summary.json").stat().st_mtime_ns >= max((run / n).stat().st_mtime_ns for n in OUTPUT_FILES)
    profile = pd.read_csv(run / "velocity_profile.csv")
    assert {"depth_over_Rd", "u_rot_m_s", "u_lab_m_s", "n_samples"} <= set(profile.columns)
    interface = pd.read_csv(run / "interface.csv")
    assert interface["free_surface"].sum() == written["n_sigma_bins"]


def test_failed_analysis_leaves_no_summary(synthetic_drum, tmp_path):
    sd = synthetic_drum
    params = sd.drum_params(analysis_start_step=10**7)
    run = sd.write_run(tmp_path, params, sd.make_frames(params, lambda y: SLOPE * y, None, 2))
    (run / "summary.json").write_text('{"theta": 1.0}')
    with pytest.raises(ValueError, match="no dump frame at or after analysis_start_step"):
        analyze_run(run)
    assert not (run / "summary.json").exists()


def test_run_table_has_one_row_per_analysed_run(synthetic_drum, tmp_path):
    sd = synthetic_drum
    runs = []
    for k, rpm in enumerate([5.0, 20.0, 30.0]):
        params = sd.drum_params(omega_rpm=rpm)
        runs.append(sd.write_run(tmp_path / f"run{k}", params, sd.make_frames(params, lambda y: SLOPE * y, None, 3)))
    summaries = [analyze_run(run) for run in runs[:2]]  # the third is not analysed
    table = run_table(runs)
    assert list(table["run_dir"]) == [str(runs[0]), str(runs[1])]
    assert list(table["omega_rpm"]) == [5.0, 20.0]
    assert list(table["theta"]) == [s["theta"] for s in summaries]
    assert {"froude", "sigma_mean", "drum_radius", "dump_every"} <= set(table.columns)
