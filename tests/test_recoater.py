"""Recoater scenario: parameters, bad input, deck, the analysis on a synthetic bed of known
roughness and packing, and one short real layer on 2 MPI ranks."""

from __future__ import annotations

import json
import math
import re
from pathlib import Path

import numpy as np
import pytest

from driver import recoater
from driver.config import ConfigError, RecoaterParameters, build
from driver.render import render
from driver.run import deck_commands
from driver.scenarios import SCENARIOS

# A short machine for real runs: 40 d container, one layer, large grains (long time step), fast sweep.
SHORT_LAYER = ["--preset", "cohesive", "--set", "length=40", "--set", "depth=6", "--set", "gap=8",
               "--set", "n_layers=1", "--set", "radius=0.002", "--set", "speed=0.4",
               "--set", "fill_time=0.15", "--set", "rest_time=0.05", "--set", "dump_interval=0.1"]


def params(**values) -> RecoaterParameters:
    return build(RecoaterParameters, values).resolved()


# ----------------------------------------------------------------------------- parameters

def test_defaults_follow_the_spec_machine():
    p = params()
    assert p.length == 300 and p.depth == 15 and p.layer_thickness == 3
    assert p.gap == pytest.approx(p.length / 10)                      # walls L/10 apart
    assert p.speed == pytest.approx(p.length * p.diameter / 4)        # L/4 per second
    assert p.heap_grains >= p.layer_grains()                          # at least one layer's worth
    d = recoater.derived(p)
    assert d["pass_end_steps"] == [k * d["pass_steps"] for k in range(1, p.n_layers + 1)]
    assert d["floor_levels"] == pytest.approx([-k * 3 * p.diameter for k in range(1, p.n_layers + 1)])


@pytest.mark.parametrize("key, value, words", [
    ("gap", 1.0, ["gap = 1 d", ">= 2.2 d"]),                   # smaller than two grains
    ("gap", 0.5, ["gap = 0.5 d"]),                             # smaller than a grain
    ("layer_thickness", 0.8, ["layer_thickness = 0.8 d", ">= 1.1 d"]),
    ("speed", 0.0, ["speed = 0.0", "greater than or equal to 0.000001 [m/s]"]),  # the range of every number
    ("speed", -0.1, ["speed = -0.1", "greater than or equal to 0.000001 [m/s]"]),
    ("n_layers", 6, ["n_layers = 6", "depth >= 18 d"]),
])
def test_bad_machine_is_a_config_error(key, value, words):
    with pytest.raises(ConfigError) as info:
        build(RecoaterParameters, {key: value})
    assert all(w in str(info.value) for w in words), str(info.value)


def test_a_phase_shorter_than_a_time_step_is_refused():
    with pytest.raises(ConfigError, match=r"lower_time = 1e-07 s: shorter than one time step; must be >= "
                                          r"[0-9.e-]+ s \(dt = "):
        SCENARIOS["recoater"].resolve({"lower_time": 1e-7})


@pytest.mark.parametrize("setting, name", [("gap=0.5", "gap"), ("layer_thickness=0.5", "layer_thickness"),
                                           ("speed=0", "speed"), ("speed=-1", "speed")])
def test_bad_input_through_the_cli_exits_2_and_writes_nothing(driver_cli, rejected, tmp_path, setting, name):
    out = tmp_path / "run"
    proc = driver_cli("recoater", "--set", setting, "--out", str(out))
    rejected(proc, name, out)
    assert "must be" in proc.stderr and not (tmp_path / "runs").exists()


# ----------------------------------------------------------------------------- deck

def test_deck_is_plain_lammps_with_one_layer_frame_per_pass():
    p = params(n_layers=3)
    deck = render(recoater.TEMPLATE, recoater.context(p))
    commands = deck_commands(deck)
    assert not any(re.match(r"(jump|label|next)\b", c) for c in commands)
    dumps = [c for c in commands if c.startswith("write_dump")]
    assert [c.split()[3] for c in dumps] == recoater.derived(p)["layer_dumps"]
    assert sum(c.startswith("create_atoms") for c in commands) == 2          # top-ups before passes 2, 3
    assert sum(c == "run ${stroke_steps}" for c in [" ".join(c.split()) for c in commands]) == 6


def test_deck_step_counts_are_the_ones_in_params(lmp, tmp_path, monkeypatch):
    """The deck computes its phase lengths from its own (hand-editable) variables; they must be
    the numbers derived() puts in params.json, or the analysis would look for the wrong frames.
    (Run in a folder of its own, as a deck is: its first command writes deck_finished.json.)"""
    monkeypatch.chdir(tmp_path)
    p = params(length=123, speed=0.137, fill_time=0.21, lower_time=0.07, rest_time=0.13)
    d = recoater.derived(p)
    deck = render(recoater.TEMPLATE, recoater.context(p))
    head = deck.split("read_data")[0]  # units, dimension, the deck's variables
    for command in deck_commands(head):
        lmp.command(command)
    for name in ("fill_steps", "lower_steps", "stroke_steps", "rest_steps"):
        assert lmp.extract_variable(name) == d[name], name
    assert lmp.extract_variable("travel") == pytest.approx(d["travel"], rel=1e-12)


# ----------------------------------------------------------------------------- synthetic bed

def write_dump(path: Path, step: int, rows: list[tuple[float, float, float]]) -> None:
    """A `write_dump ... custom id type radius x y z vx vy vz` frame of grains (x, y, radius)."""
    lines = ["ITEM: TIMESTEP", str(step), "ITEM: NUMBER OF ATOMS", str(len(rows)),
             "ITEM: BOX BOUNDS ff ff pp", "-1 1", "-1 1", "-0.01 0.01", "ITEM: ATOMS id type radius x y z vx vy vz"]
    lines += [f"{i} 1 {r:.12g} {x:.12g} {y:.12g} 0 0 0 0" for i, (x, y, r) in rows]
    path.write_text("\n".join(lines) + "\n")


def synthetic_run(folder: Path, columns: list[np.ndarray]) -> tuple[dict, list[dict]]:
    """A run folder of n_layers = len(columns) passes on a 40 d container, written the way a run does.

    After pass k the bed is columns of touching disks (radius R = d/2, one column per bin of width
    d, centred in it) standing on the floor at -k t (t = 3 d): layers j < k are full columns of
    3 disks, layer k has columns[k-1][i] disks in bin i. The surface heights, sigma*, and the
    packing fraction of each band are then known exactly. A heap of grains outside the container
    (x < 0) and different grain counts per frame check that only the container counts.
    """
    p = params(length=40, depth=9, n_layers=len(columns), radius=0.001)
    d, R, t = p.diameter, p.radius, 3 * p.diameter
    derived = recoater.derived(p)
    resolved = {"scenario": "recoater", **p.model_dump(), **derived}
    (folder / "params.json").write_text(json.dumps(resolved))
    expected = []
    next_id = 1
    ids_of = {}
    for k, counts in enumerate(columns, start=1):
        floor = -k * t
        rows = []
        for i in range(40):
            x = (i + 0.5) * d
            stack = 3 * (k - 1) + int(counts[i])
            for level in range(stack):
                key = (i, level)
                if key not in ids_of:
                    ids_of[key] = next_id
                    next_id += 1
                rows.append((ids_of[key], (x, floor + R + level * d, R)))
        heap = [(10_000 + 100 * k + j, (-0.02 - 0.003 * (j % 5), 0.002 + 0.003 * (j // 5), R)) for j in range(10 + k)]
        write_dump(folder / derived["layer_dumps"][k - 1], derived["pass_end_steps"][k - 1],
                   [(i, xyr) for i, xyr in rows + heap])
        tops = floor + 3 * (k - 1) * d + counts * d
        empty = counts == 0
        expected.append({"sigma_star": tops.std() / R, "mean_height": tops.mean(), "empty": int(empty.sum()),
                         # touching disks in a column fill pi/4 of it; layer k's band holds min(count, 3) of them
                         "packing": math.pi / 4 * np.minimum(counts, 3).sum() / (3 * 40)})
    return resolved, expected


def test_analysis_of_a_synthetic_bed_of_known_roughness(tmp_path):
    from analysis.recoater import analyze_run

    rng = np.random.default_rng(4)
    layer1 = rng.integers(1, 4, 40)          # 1..3 disks: rough
    layer2 = np.full(40, 3)
    layer2[::4] = 2                          # every 4th column one disk short
    layer2[5] = 0                            # an empty bin reads as the floor top
    _, expected = synthetic_run(tmp_path, [layer1, layer2])
    summary = analyze_run(tmp_path)

    assert summary["n_layers"] == 2 and summary["n_bins"] == 40
    for k, exp in enumerate(expected):
        assert summary["sigma_star"][k] == pytest.approx(exp["sigma_star"], rel=1e-5)
        assert summary["mean_height_m"][k] == pytest.approx(exp["mean_height"], rel=1e-5)
        assert summary["packing_fraction"][k] == pytest.approx(exp["packing"], rel=1e-5)
    assert summary["empty_bins"] == [0, 0]   # bin 5 of layer 2 still has layer 1 under it
    assert summary["sigma_mean"] == pytest.approx(np.mean([e["sigma_star"] for e in expected]), rel=1e-5)
    # on the last frame, layer 1 lies one band lower, full columns of 3 except where layer1 had fewer
    assert summary["packing_fraction_final"][0] == pytest.approx(math.pi / 4, rel=1e-5)
    assert layer1.std() > 0.5 and summary["sigma_star"][0] > summary["sigma_star"][1] > 0
    for name in ("layers.csv", "profiles.csv", "bed.png", "sigma.png", "summary.json"):
        assert (tmp_path / name).stat().st_size > 0, name
    import pandas as pd

    profiles = pd.read_csv(tmp_path / "profiles.csv")
    last = profiles[profiles.layer == 2].height_m.to_numpy()
    d = 0.002
    assert last[5] == pytest.approx(-6 * d + 3 * d, rel=1e-5)  # empty in layer 2: the top of layer 1's column


def test_an_empty_bin_on_the_bare_floor_reads_the_floor(tmp_path):
    from analysis.recoater import analyze_run

    counts = np.full(40, 2)
    counts[[3, 17]] = 0
    _, expected = synthetic_run(tmp_path, [counts])
    summary = analyze_run(tmp_path)
    assert summary["empty_bins"] == [2]
    assert summary["sigma_star"][0] == pytest.approx(expected[0]["sigma_star"], rel=1e-5)


def test_analysis_refuses_a_frame_at_the_wrong_step(tmp_path):
    from analysis.recoater import analyze_run

    resolved, _ = synthetic_run(tmp_path, [np.full(40, 3)])
    dump = tmp_path / resolved["layer_dumps"][0]
    dump.write_text(dump.read_text().replace(f"\n{resolved['pass_end_steps'][0]}\n", "\n17\n", 1))
    with pytest.raises(ValueError, match="expected the end of pass 1"):
        analyze_run(tmp_path)
    assert not (tmp_path / "summary.json").exists()


def test_band_area_is_exact():
    from analysis.recoater import band_area

    r = np.array([1.0, 1.0, 1.0, 2.0])
    y = np.array([0.0, 0.0, 5.0, 0.0])
    area = band_area(y, r, -10.0, 0.0)       # lower halves, and a disk entirely above the band
    assert area == pytest.approx([math.pi / 2, math.pi / 2, 0.0, 2 * math.pi])
    assert band_area(np.array([0.0]), np.array([1.0]), -0.5, 0.5)[0] == pytest.approx(
        2 * (0.5 * math.sqrt(0.75) + math.asin(0.5)))


# ----------------------------------------------------------------------------- a real layer

def test_one_short_real_layer_on_two_ranks(driver_cli, tmp_path):
    out = tmp_path / "layer"
    proc = driver_cli("recoater", *SHORT_LAYER, "--out", str(out), "--quiet", nprocs=2, timeout=300)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    status = json.loads((out / "status.json").read_text())
    assert status["state"] == "complete" and status["ranks"] == 2
    params = json.loads((out / "params.json").read_text())
    summary = json.loads((out / "summary.json").read_text())
    assert len(summary["sigma_star"]) == 1 and summary["steps"] == params["pass_end_steps"]
    # a spread layer: rougher than a flat one, far smoother than an empty container (sigma* ~ 0)
    assert 0.05 < summary["sigma_star"][0] < 4.0, summary
    assert 0.3 < summary["packing_fraction"][0] < 0.91, summary
    # the surface lies between the floor and one grain above the rim
    assert params["floor_levels"][0] < summary["mean_height_m"][0] < params["diameter"]
    # cohesion was on (preset cohesive): the deck used the plugin pair style
    assert "cohesion/bond" in (out / recoater.DECK_NAME).read_text()
    frames = (out / "layer_001.lammpstrj").read_text().count("ITEM: TIMESTEP")
    assert frames == 1 and (out / "bed.png").is_file() and (out / "sigma.png").is_file()


def test_a_tribocharged_layer_on_two_ranks(driver_cli, tmp_path):
    """tribo = true: the grains charge against each other while the recoater spreads them."""
    out = tmp_path / "tribo"
    proc = driver_cli("recoater", *SHORT_LAYER, "--set", "tribo=true", "--set", "p=0.5", "--out", str(out),
                      "--quiet", nprocs=2, timeout=300)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    deck = (out / recoater.DECK_NAME).read_text()
    assert "atom_style      hybrid sphere charge" in deck and "tribo/patch" in deck and "coul/patch" in deck
    summary = json.loads((out / "summary.json").read_text())
    params = json.loads((out / "params.json").read_text())
    assert summary["Q_transferred"] > 0
    # |Q| counts every transfer twice (donor +dq, acceptor -dq) among the grains still present
    assert summary["Q_transferred"] <= 2 * params["dq"] * summary["n_transfers"] * (1 + 1e-9)
