"""Interface analysis (README.md "Analysis") on synthetic drum dumps read through MDAnalysis."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from analysis import geometry, io, theory
from analysis.dump import analysis_frames, open_run
from analysis.interface import InterfaceAnalysis, bin_edges, highest_per_bin, wall_height

THETA = 30.0
R = 0.001


def _run_interface(run_dir):
    universe, params = open_run(run_dir)
    return InterfaceAnalysis(universe, params).run(frames=analysis_frames(universe, params))


def _tilted(angle_deg, intercept, side=1, curvature=0.0):
    slope = side * math.tan(math.radians(angle_deg))
    return lambda y: slope * y + intercept - curvature * y * y


@pytest.mark.parametrize("dimension", [2, 3])
@pytest.mark.parametrize("omega_sign", [1, -1])
def test_tilted_flat_bed_recovers_theta(synthetic_drum, tmp_path, dimension, omega_sign):
    """A flat bed at 30 deg rising to the lifted side: theta = theta_top = theta_bottom = 30 deg.

    Settling frames before analysis_start_step hold the mirrored bed (theta = -30 deg): counting
    them would pull theta far off.
    """
    sd = synthetic_drum
    params = sd.drum_params(dimension=dimension, omega_rpm=omega_sign * 10.0, analysis_start_step=5000)
    settling = sd.make_frames(params, _tilted(THETA, -0.004, -omega_sign), None, 5, jitter=0.3 * R, seed=3)
    rotating = sd.make_frames(params, _tilted(THETA, -0.004, omega_sign), None, 15, first_step=5000,
                              jitter=0.3 * R, height_noise=0.2 * R)
    ia = _run_interface(sd.write_run(tmp_path, params, settling + rotating))
    res = ia.results
    assert ia.n_frames == 15
    assert res.steps[0] == 5000
    assert res.side == omega_sign
    assert res.theta == pytest.approx(THETA, abs=0.5)
    assert res.theta_top == pytest.approx(THETA, abs=0.5)
    assert res.theta_bottom == pytest.approx(THETA, abs=0.5)
    assert abs(res.delta_theta) < 0.5
    assert res.fits["theta"]["intercept"] == pytest.approx(-0.004, abs=0.2 * R)
    # theta_top is fitted on the lifted side: y in [0, R_d/2] for omega > 0, [-R_d/2, 0] for omega < 0.
    y_top = res.fits["theta_top"]["y_range"]
    assert omega_sign * (y_top[0] + y_top[1]) > 0


@pytest.mark.parametrize("omega_sign", [1, -1])
def test_convex_bed_gives_positive_delta_theta(synthetic_drum, tmp_path, omega_sign):
    """z = a y' + b - c y^2 (y' = side y): slope a - c R_d/2 on the lifted half, a + c R_d/2 below."""
    sd = synthetic_drum
    params = sd.drum_params(omega_rpm=omega_sign * 10.0)
    curvature, half = 5.0, params["drum_radius"] / 2
    frames = sd.make_frames(params, _tilted(THETA, -0.003, omega_sign, curvature), None, 10, jitter=0.3 * R)
    res = _run_interface(sd.write_run(tmp_path, params, frames)).results
    a = math.tan(math.radians(THETA))
    expected_top = math.degrees(math.atan(a - curvature * half))
    expected_bottom = math.degrees(math.atan(a + curvature * half))
    assert res.theta_top == pytest.approx(expected_top, abs=0.3)
    assert res.theta_bottom == pytest.approx(expected_bottom, abs=0.3)
    assert res.delta_theta == pytest.approx(expected_bottom - expected_top, abs=0.3)
    assert res.delta_theta > 5.0


@pytest.mark.parametrize("dimension", [2, 3])
def test_height_noise_recovers_sigma(synthetic_drum, tmp_path, dimension):
    """Top grains shifted by Gaussian noise of std s each frame: <sigma*> = s / R."""
    sd = synthetic_drum
    noise = 0.3 * R
    params = sd.drum_params(dimension=dimension)
    frames = sd.make_frames(params, _tilted(THETA, -0.004), None, 150, height_noise=noise, layers=3, seed=7)
    res = _run_interface(sd.write_run(tmp_path, params, frames, copies=2)).results
    assert res.n_sigma_bins >= 25
    assert res.sigma_mean == pytest.approx(noise / R, rel=0.04)
    used = res.free_surface
    assert np.all(np.abs(res.sigma_star[used] / (noise / R) - 1) < 0.3)
    # The rule for the mean: interface in >= 95 % of frames, at least a diameter below the wall.
    outer = np.maximum(np.abs(res.bin_edges[:-1]), np.abs(res.bin_edges[1:]))
    wall = wall_height(outer, params["drum_radius"])
    assert np.all(res.coverage[used] >= 0.95)
    assert np.all(res.mean_height[used] <= wall[used] - 2 * R)
    pinned = (res.coverage >= 0.95) & (res.mean_height > wall - 2 * R)
    assert pinned.sum() >= 2  # the lifted side's bins filled up to the wall are left out
    assert not np.any(used & pinned)


def test_frames_before_analysis_start_are_refused(synthetic_drum, tmp_path):
    sd = synthetic_drum
    params = sd.drum_params(analysis_start_step=10**6)
    run = sd.write_run(tmp_path, params, sd.make_frames(params, _tilted(THETA, 0.0), None, 3))
    universe, params = open_run(run)
    with pytest.raises(ValueError, match="analysis_start_step=1000000"):
        analysis_frames(universe, params)


def test_truncated_last_frame_is_left_out(synthetic_drum, tmp_path):
    """A run killed while dumping: the partial last frame is dropped, the others analysed."""
    sd = synthetic_drum
    params = sd.drum_params()
    run = sd.write_run(tmp_path, params, sd.make_frames(params, _tilted(THETA, -0.004), None, 4))
    dump = run / "dump.lammpstrj"
    lines = dump.read_text().splitlines(keepends=True)
    dump.write_text("".join(lines[: len(lines) - 40]))
    universe, params = open_run(run)
    frames = analysis_frames(universe, params)
    assert list(frames) == [0, 1, 2]
    assert InterfaceAnalysis(universe, params).run(frames=frames).results.theta == pytest.approx(THETA, abs=0.1)


def test_dump_reader_keeps_simulation_coordinates(synthetic_drum, tmp_path):
    """Positions as written (the stock reader shifts them to the box corner), SI time = step dt."""
    sd = synthetic_drum
    params = sd.drum_params(dimension=3, dt=2e-5)
    frames = sd.make_frames(params, _tilted(THETA, -0.004), sd.Flow(params["omega"], 0.5, 0.0), 2, jitter=0.3 * R)
    universe, _ = open_run(sd.write_run(tmp_path, params, frames, copies=2))
    ts = universe.trajectory[1]
    assert ts.data["step"] == 1000
    assert ts.time == pytest.approx(1000 * 2e-5)
    n = frames[1].y.size
    assert universe.atoms.n_atoms == 2 * n
    # ids 1..n are the first axial copy: (x, y, z) = (-R, Y, Z); atoms come sorted by id.
    np.testing.assert_allclose(universe.atoms.positions[:n, 1], frames[1].y, atol=1e-7)
    np.testing.assert_allclose(universe.atoms.positions[:n, 2], frames[1].z, atol=1e-7)
    np.testing.assert_allclose(universe.atoms.positions[:n, 0], -R, atol=1e-9)
    np.testing.assert_allclose(universe.atoms.velocities[:n, 1], frames[1].vy, rtol=1e-5, atol=1e-9)
    np.testing.assert_allclose(ts.data["radius"], R)


def test_highest_per_bin_matches_brute_force():
    rng = np.random.default_rng(5)
    edges = bin_edges(0.02, 0.001)
    y = rng.uniform(-0.021, 0.021, 3000)
    top = rng.normal(0.0, 0.01, y.size)
    height, y_top = highest_per_bin(y, top, edges)
    for k in range(edges.size - 1):
        inside = (y >= edges[k]) & (y < edges[k + 1])
        if inside.any():
            best = np.argmax(np.where(inside, top, -np.inf))
            assert height[k] == top[best] and y_top[k] == y[best]
        else:
            assert np.isnan(height[k]) and np.isnan(y_top[k])
    assert edges[0] <= -0.02 and edges[-1] >= 0.02 and np.allclose(np.diff(edges), 0.002)
    assert np.any(edges == 0.0)  # symmetric grid: a mirrored bed sees mirrored bins


@pytest.mark.parametrize("slope,intercept,omega", [(0.6, -0.01, 1.0), (-0.6, 0.012, -2.0), (0.0, 0.0, 0.0)])
def test_chord_and_its_perpendicular(slope, intercept, omega):
    axes = geometry.InterfaceAxes(slope, intercept, 0.05, geometry.lifted_side(omega))
    ends = axes.chord_ends()
    np.testing.assert_allclose(np.hypot(ends[:, 0], ends[:, 1]), 0.05)
    np.testing.assert_allclose(ends[:, 1], slope * ends[:, 0] + intercept, atol=1e-15)
    np.testing.assert_allclose(ends.mean(axis=0), axes.midpoint, atol=1e-15)
    # The perpendicular through the midpoint passes through the centre: M is parallel to n.
    assert abs(axes.midpoint[0] * axes.normal[1] - axes.midpoint[1] * axes.normal[0]) < 1e-15
    assert axes.normal[1] > 0
    # Downhill tangent: away from the lifted side, i.e. z decreases along it when the bed is tilted.
    if slope:
        assert axes.tangent[1] < 0
    # Solid-body velocity omega (-z, y) along t equals |omega| s at every point.
    rng = np.random.default_rng(1)
    y, z = rng.uniform(-0.05, 0.05, (2, 50))
    _, s = axes.coordinates(y, z)
    np.testing.assert_allclose(axes.parallel(-omega * z, omega * y), geometry.solid_body_parallel(omega, s),
                               atol=1e-15)


def test_line_that_misses_the_drum_is_refused():
    with pytest.raises(ValueError, match="does not cut the drum wall"):
        geometry.InterfaceAxes(0.0, 0.06, 0.05, 1)


def test_froude_and_cohesive_dury_model():
    assert theory.froude(2.0, 0.05, 9.81) == pytest.approx(4 * 0.05 / 9.81)
    t0 = theory.aggregate_repose_tangent(0.5, 2.0)
    assert t0 == pytest.approx(0.5 * (1 + math.sqrt(math.pi) / 2))
    assert theory.dury_theta(0.0, 0.05, 0.5, 2.0, 100.0) == pytest.approx(math.degrees(math.atan(t0)))
    theta = theory.dury_theta(3.0, 0.05, 0.5, 2.0, 100.0)
    zp = math.tan(math.radians(theta))
    assert zp**3 - zp**2 * t0 + zp + 100.0 * 3.0 * (0 - 0.05**2) == pytest.approx(t0)
    assert theta > math.degrees(math.atan(t0))
    with pytest.raises(ValueError, match="gravity"):
        theory.froude(1.0, 0.05, 0.0)


def test_atomic_writes(tmp_path):
    target = tmp_path / "summary.json"
    io.write_json_atomic(target, {"a": np.float64(1.5), "b": math.nan, "c": np.arange(2)})
    assert json.loads(target.read_text()) == {"a": 1.5, "b": None, "c": [0, 1]}
    with pytest.raises(RuntimeError):
        with io.atomic_path(target) as tmp:
            tmp.write_text("half")
            raise RuntimeError("killed")
    assert json.loads(target.read_text())["a"] == 1.5  # the old file is intact
    assert [p.name for p in tmp_path.iterdir()] == ["summary.json"]  # no temporary left
