"""Flow-regime classifier (analysis/regime.py, docs/regime.md) on synthetic drums of each regime,
written as real dumps, and on a real short run."""

from __future__ import annotations

import math

import numpy as np
import pytest

from analysis import regime as rg
from analysis.dump import analysis_frames, open_run
from analysis.interface import InterfaceAnalysis

R = 0.001
SLOPE = math.tan(math.radians(30.0))
INTERCEPT = -0.004
LAYER = 8 * R


def _classify(sd, tmp_path, params, frames, dimension=2):
    params = dict(params, dimension=dimension)
    universe, params = open_run(sd.write_run(tmp_path, params, frames, copies=2))
    selected = analysis_frames(universe, params)
    interface = InterfaceAnalysis(universe, params).run(frames=selected)
    return rg.flow_regime(universe, params, selected, interface)[0]


def _bed_frames(sd, params, surface, speed, n_frames, first_step=0, seed=1):
    flow = sd.Flow(params["omega"], SLOPE, INTERCEPT, layer_depth=LAYER if speed else 0.0, slide_speed=speed)
    return sd.make_frames(params, surface, flow, n_frames, first_step=first_step, seed=seed)


def _line(y):
    return SLOPE * y + INTERCEPT


def _renumber(frames, every):
    for k, frame in enumerate(frames):
        frame.step = k * every
    return frames


@pytest.fixture
def params(synthetic_drum):
    return synthetic_drum.drum_params(omega_rpm=10.0)


def _layer_speed(params):
    return 2 * abs(params["omega"]) * params["drum_radius"]


@pytest.mark.parametrize("dimension", [2, 3])
def test_rolling(synthetic_drum, tmp_path, params, dimension):
    frames = _bed_frames(synthetic_drum, params, _line, _layer_speed(params), 6)
    result = _classify(synthetic_drum, tmp_path, params, frames, dimension)
    assert result["flow_regime"] == "rolling" and result["theta_valid"] is True
    assert result["regime_surface_bulge_over_Rd"] < 0.005
    assert 0.5 < result["regime_f_wall"] < 0.95


def test_cascading_s_shaped_surface(synthetic_drum, tmp_path, params):
    frames = _bed_frames(synthetic_drum, params, lambda y: _line(y) - 800 * y**3, _layer_speed(params), 6)
    result = _classify(synthetic_drum, tmp_path, params, frames)
    assert result["flow_regime"] == "cascading" and result["theta_valid"] is True
    assert result["regime_surface_bulge_over_Rd"] > rg.BULGE_MIN


def test_slumping_avalanches_between_solid_body_frames(synthetic_drum, tmp_path, params):
    sd = synthetic_drum
    quiet = _bed_frames(sd, params, _line, 0.0, 6)
    avalanche = _bed_frames(sd, params, _line, _layer_speed(params), 2, seed=2)
    frames = _renumber(quiet[:3] + avalanche[:1] + quiet[3:] + avalanche[1:], params["dump_every"])
    result = _classify(sd, tmp_path, params, frames)
    assert result["flow_regime"] == "slumping" and result["theta_valid"] is True
    assert result["regime_quiet_frames"] == pytest.approx(0.75)


def test_bed_turning_with_the_wall_without_avalanche_is_not_an_angle(synthetic_drum, tmp_path, params):
    frames = _bed_frames(synthetic_drum, params, _line, 0.0, 5)
    result = _classify(synthetic_drum, tmp_path, params, frames)
    assert result["flow_regime"] == "slumping" and result["theta_valid"] is False
    assert result["regime_spin_ratio"] == pytest.approx(1.0, abs=1e-3)


def test_slipping_bed_at_rest_while_the_wall_turns(synthetic_drum, tmp_path, params):
    frames = synthetic_drum.make_frames(params, _line, None, 5)  # every grain at rest
    result = _classify(synthetic_drum, tmp_path, params, frames)
    assert result["flow_regime"] == "slipping" and result["theta_valid"] is False


def _ring(params, n_frames, layers=2):
    """Grains in rings on the wall, turning with the drum."""
    from synthetic_drum import Frame, solid_body

    rings = []
    for k in range(layers):
        r_ring = params["drum_radius"] - R * (1 + 2 * k)
        n = int(math.floor(2 * math.pi * r_ring / (2 * R)))
        phi = 2 * math.pi * np.arange(n) / n
        rings.append((r_ring * np.cos(phi), r_ring * np.sin(phi)))
    y, z = np.concatenate([a for a, _ in rings]), np.concatenate([b for _, b in rings])
    vy, vz = solid_body(params["omega"], y, z)
    return [Frame(k * params["dump_every"], y, z, vy, vz, np.full(y.size, R)) for k in range(n_frames)]


def test_centrifuging_ring(synthetic_drum, tmp_path):
    params = synthetic_drum.drum_params(omega_rpm=200.0)
    result = _classify(synthetic_drum, tmp_path, params, _ring(params, 4))
    assert result["flow_regime"] == "centrifuging" and result["theta_valid"] is False
    assert result["regime_wall_coverage"] == 1.0


def test_cataracting_grains_in_free_flight(synthetic_drum, tmp_path, params):
    from synthetic_drum import Frame

    rng = np.random.default_rng(3)
    bed = _bed_frames(synthetic_drum, params, _line, _layer_speed(params), 5)
    # a cloud of grains 4 R apart in the empty part of the drum, 3 R or more above the bed
    gy, gz = np.meshgrid(np.arange(-0.036, 0.0361, 4 * R), np.arange(-0.02, 0.0361, 4 * R))
    inside = (np.hypot(gy, gz) < params["drum_radius"] - 3 * R) & (gz > _line(gy) + 3 * R)
    fly_y, fly_z = gy[inside], gz[inside]
    frames = []
    for frame in bed:
        fly_v = rng.normal(0.0, 0.2, (2, fly_y.size))
        frames.append(Frame(frame.step, np.concatenate([frame.y, fly_y]), np.concatenate([frame.z, fly_z]),
                            np.concatenate([frame.vy, fly_v[0]]), np.concatenate([frame.vz, fly_v[1]]),
                            np.full(frame.y.size + fly_y.size, R)))
    result = _classify(synthetic_drum, tmp_path, params, frames)
    assert result["regime_airborne"] >= rg.AIRBORNE_MIN
    assert result["flow_regime"] == "cataracting" and result["theta_valid"] is False


def test_aggregate_turning_as_one_ball_on_the_wall(synthetic_drum, tmp_path, params):
    from synthetic_drum import Frame

    drum_radius, a = params["drum_radius"], 0.4 * params["drum_radius"]
    centre = np.array([0.0, -(drum_radius - a)])
    grid = 2 * R * np.arange(-20, 21)
    gy, gz = np.meshgrid(grid, grid)
    keep = np.hypot(gy, gz) <= a - R
    y, z = gy[keep] + centre[0], gz[keep] + centre[1]
    spin = params["omega"] * drum_radius / a  # rolls on the wall without slip: Omega a = omega R_d
    vy, vz = -spin * (z - centre[1]), spin * (y - centre[0])
    frames = [Frame(k * params["dump_every"], y, z, vy, vz, np.full(y.size, R)) for k in range(4)]
    result = _classify(synthetic_drum, tmp_path, params, frames)
    assert result["regime_spin_ratio"] == pytest.approx(drum_radius / a, rel=1e-3)
    assert result["flow_regime"] == "aggregate" and result["theta_valid"] is False


def test_real_short_run_of_a_cohesionless_drum_is_rolling(finished_run):
    """150 disks at 30 rpm (Fr = 0.02), 0.8 s: a flowing layer on a flat surface, angles valid."""
    import json

    run = finished_run("rolling", ["drum", "--preset", "cohesion2d", "--set", "n_grains=150",
                                   "--set", "drum_radius=0.02", "--set", "bond=0", "--set", "settle_time=0.15",
                                   "--set", "run_time=0.8", "--set", "transient_time=0.2",
                                   "--set", "dump_interval=0.02"], nprocs=1)
    summary = json.loads((run / "summary.json").read_text())
    assert summary["flow_regime"] == "rolling" and summary["theta_valid"] is True
    assert summary["regime_f_rigid"] < rg.RIGID_MIN and summary["regime_airborne"] < rg.AIRBORNE_MIN
    frames = __import__("pandas").read_csv(run / "regime.csv")
    assert len(frames) == summary["regime_frames"] and frames["f_wall"].between(0, 1).all()
