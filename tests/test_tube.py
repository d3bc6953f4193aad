"""Tube scenario (docs/tube.md): parameters and bad input, the deck (tilt in gravity,
closed cylinder, charged wall, stop rule), and short real runs on 2 ranks with their summary."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from driver import tube
from driver.config import ConfigError, TubeParameters, build
from driver.render import render
from driver.run import deck_commands

# A small tube for real runs: 30 grains of 1 mm in a 4 mm tube, L = 4 cm, at most 0.15 s.
SHORT = ["--set", "n_grains=30", "--set", "tube_radius=0.004", "--set", "time_limit=0.15",
         "--set", "dump_interval=0.05", "--set", "angle=40"]


def params(**values) -> TubeParameters:
    return build(TubeParameters, values).resolved()


def test_defaults_follow_the_spec():
    p = params()
    assert (p.n_grains, p.p, p.p_D, p.wall) == (150, 0.0, 1.0, "grounded")
    assert p.length == pytest.approx(10 * p.tube_radius)         # L_0 = 10 R_d
    from driver.wall import wall_patch_area

    assert wall_patch_area(p) == pytest.approx(4 * math.pi * p.radius ** 2 / 8)


@pytest.mark.parametrize("setting, name", [("angle=95", "angle"), ("angle=-1", "angle"), ("p_D=1.5", "p_D"),
                                           ("p_D=-0.1", "p_D"), ("wall=copper", "wall")])
def test_bad_input_exits_2_and_writes_nothing(driver_cli, rejected, tmp_path, setting, name):
    out = tmp_path / "run"
    proc = driver_cli("tube", "--set", setting, "--out", str(out))
    rejected(proc, name, out)


def test_a_tube_too_short_for_the_grains_is_refused(driver_cli, tmp_path):
    with pytest.raises(ConfigError, match="too short for 150 grains"):
        params(length_factor=0.3)
    out = tmp_path / "run"
    proc = driver_cli("tube", "--set", "length_factor=0.3", "--out", str(out))
    assert proc.returncode == 2 and "length_factor = 0.3" in proc.stderr and not out.exists()
    params(length_factor=0.6)                                    # long enough


def test_grains_start_in_the_drop_zone_without_overlap(tmp_path):
    p = params()
    tube.write_initial_grains(p, tmp_path)
    lines = (tmp_path / tube.DATA_FILE).read_text().splitlines()
    start = next(k for k, line in enumerate(lines) if line.startswith("Atoms")) + 1
    rows = [line.split() for line in lines[start:] if line.strip()]
    x = np.array([[float(v) for v in r[2:5]] for r in rows])
    assert len(x) == 150
    assert x[:, 0].max() + p.radius < p.length                   # below the upper cap
    assert x[:, 0].min() - p.radius > p.cup_length * p.radius    # above the cup
    assert (np.hypot(x[:, 1], x[:, 2]) + p.radius < p.tube_radius).all()
    d = np.linalg.norm(x[:, None] - x[None], axis=2) + np.eye(len(x))
    assert d.min() >= 2 * p.radius


@pytest.mark.parametrize("angle, expected", [(0, (0, 0, -1)), (30, (-0.5, 0, -math.sqrt(3) / 2)), (90, (-1, 0, 0))])
def test_deck_tilts_gravity_and_closes_the_tube(lmp, angle, expected):
    p = params(angle=angle)
    deck = render(tube.TEMPLATE, tube.context(p))
    commands = deck_commands(deck)
    grav = next(c for c in commands if c.startswith("fix") and " gravity " in c).split()
    assert grav[-3:] == ["${gravity_x}", "0", "${gravity_z}"]     # from the deck's variable angle
    for command in commands:
        if command.split()[0] == "variable" and command.split()[1] in ("angle", "gravity_x", "gravity_z"):
            lmp.command(command)
    direction = (lmp.extract_variable("gravity_x"), 0.0, lmp.extract_variable("gravity_z"))
    assert np.allclose(direction, expected, atol=1e-12)
    assert np.allclose(direction, tube.gravity_direction(angle), atol=1e-12)
    region = next(c for c in commands if c.startswith("region") and " tube " in c)
    assert "cylinder x 0 0 ${tube_radius} 0 ${tube_length}" in region and "INF" not in region
    wall = next(c for c in commands if "tribo/wall" in c)
    assert "type grounded" in wall and "pD ${p_D}" in wall and "soften/radius 0.5" in wall
    assert any(c.startswith("fix") and " halt " in c and "error continue" in c for c in commands)
    assert any(c.startswith("run") and c.endswith("upto") for c in commands)


def run_short(driver_cli, tmp_path, *extra):
    out = tmp_path / "tube"
    proc = driver_cli("tube", *SHORT, *extra, "--out", str(out), "--quiet", nprocs=2, timeout=300)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    return out, json.loads((out / "summary.json").read_text()), json.loads((out / "params.json").read_text())


def test_short_grounded_tube_on_two_ranks(driver_cli, tmp_path):
    out, s, prm = run_short(driver_cli, tmp_path)
    assert s["n_grains"] == 30 and s["n_cup"] + s["n_stuck"] + s["n_elsewhere"] == 30
    # p = 0, p_D = 1: every transfer is grain-wall and moves -dq onto a grain; the wall stays neutral
    assert s["transfers_grain_wall"] > 10 and s["transfers_grain_grain"] == 0
    assert s["Q_all"] == pytest.approx(-4e-11 * s["transfers_grain_wall"], rel=1e-12)
    assert s["Q_wall"] == 0.0
    assert s["Q_all"] <= s["Q_cup"] <= 0.0
    assert 0 < s["run_time"] <= 0.15 + 1e-9
    assert s["n_cup"] > 0                                        # 40 deg: grains reach the lower end
    for name in ("final.png", "charge_time.png", "grains.csv"):
        assert (out / name).is_file()


def test_short_insulating_tube_conserves_charge(driver_cli, tmp_path):
    out, s, prm = run_short(driver_cli, tmp_path, "--preset", "insulating")
    assert s["wall"] == "insulating" and s["transfers_grain_wall"] > 10
    assert s["Q_wall"] == pytest.approx(-s["Q_all"], abs=1e-21)
    assert s["Q_all"] < 0


# ------------------------------------------------------- the charge models (docs/fix_tribo_condenser.md, ..._trapped.md)

@pytest.mark.parametrize("charging, wall, words", [
    ("condenser", "grounded", "wall tube grounded wall_work_function 5"),
    ("condenser", "insulating", "wall tube insulating wall_work_function 5"),
    ("trapped", "grounded", "wall tube grounded"),
    ("trapped", "insulating", None)])        # the trapped model charges no wall: nothing to name
def test_charge_model_decks_take_the_tube_as_their_wall(charging, wall, words):
    deck = render(tube.TEMPLATE, tube.context(params(charging=charging, wall=wall)))
    commands = deck_commands(deck)
    fix = next(c for c in commands if c.startswith("fix") and f"tribo/{charging}" in c)
    assert (words in fix) if words else " wall " not in fix
    assert not any("tribo/wall" in c or "coul/patch" in c or "tribo/patch" in c for c in commands)
    final = next(c for c in commands if c.startswith("write_dump") and "final.lammpstrj" in c)
    assert " vx vy vz q modify format float %.17g" in final


def test_short_condenser_tube_charges_grains_up_to_the_wall_potential(driver_cli, tmp_path):
    """Grains of work function 4.5 eV against a grounded tube of 5 eV: each grain's charge has the
    sign of the difference and at most q = R (phi_w - phi) / (e k_e) (docs/model.md, "Condenser
    model"); what the grains gained came from the wall."""
    from lammps_plugins.patch_physics import condenser_wall_saturation

    out, s, prm = run_short(driver_cli, tmp_path, "--set", "charging=condenser")
    assert (s["charging"], s["charging_parameter"]) == ("condenser", pytest.approx(0.5))
    assert s["n_grains"] == 30 and s["n_cup"] + s["n_stuck"] + s["n_elsewhere"] == 30
    q = np.genfromtxt(out / "grains.csv", delimiter=",", names=True)["q"]
    q_sat = condenser_wall_saturation(prm["radius"], 0.5, 8.9875517923e9)
    assert q_sat > 0 and q.max() <= q_sat * (1 + 1e-9) and q.min() >= 0
    assert s["Q_all"] > 0.3 * 30 * q_sat                          # most grains touched the wall
    assert s["Q_all"] == pytest.approx(q.sum(), rel=1e-12)
    assert s["Q_wall"] == pytest.approx(-s["Q_all"], rel=1e-9)    # the fix's own total (wall_final.json)
    # the fix counts grain-wall transfers apart from grain-grain ones; together they are its `transfers`
    book = json.loads((out / "wall_final.json").read_text())
    assert s["transfers_grain_wall"] == book["transfers_grain_wall"] > 0 and s["transfers_grain_grain"] >= 0
    assert book["transfers"] == s["transfers_grain_grain"] + s["transfers_grain_wall"]
    assert s["Q_transferred_theory"] == pytest.approx(30 * q_sat, rel=1e-9)
    for name in ("final.png", "charge_time.png", "charge_histogram.png"):
        assert (out / name).stat().st_size > 5000


def test_short_trapped_tube_moves_no_net_charge(driver_cli, tmp_path):
    """Trapped electrons move between grains only (the grounded tube gives the image force): the
    grains' total stays 0, each grain holds whole packets, q_i <= e_q N_H,i(0) (docs/model.md,
    "Trapped-electron model"). rho_H = 3e5 / m^2: N_H = 4 per grain, emptied by a few contacts."""
    from lammps_plugins.patch_physics import trapped_reservoir

    out, s, prm = run_short(driver_cli, tmp_path, "--set", "charging=trapped", "--set", "rho_H=3e5")
    assert (s["charging"], s["charging_parameter"]) == ("trapped", 3e5)
    grains = np.genfromtxt(out / "grains.csv", delimiter=",", names=True)
    q, e_q = grains["q"], 4e-11
    assert s["n_transfers"] > 0 and np.abs(q).max() > 0               # reservoirs emptied: charges
    # a grain gives at most its reservoir (a negative charge is bounded by what its partners gave)
    assert q.max() <= e_q * trapped_reservoir(3e5, prm["radius"]) * (1 + 1e-12) and q.min() < 0
    assert np.allclose(q / e_q, np.round(q / e_q), atol=1e-6)        # whole packets
    assert abs(s["Q_all"]) < 1e-3 * e_q and s["Q_wall"] == pytest.approx(-s["Q_all"], abs=1e-25)
    # grain-grain only: no grain-wall transfers, the wall took nothing
    book = json.loads((out / "wall_final.json").read_text())
    assert s["transfers_grain_wall"] == 0 and s["transfers_grain_grain"] == book["transfers"] > 0
    assert book["Q_wall"] == 0.0


# ----------------------------------------------------------------------------- the study

@pytest.mark.parametrize("name, axis, values", [("tube_angle", "angle", [5, 15, 30, 45, 60, 80]),
                                                ("tube_length", "length_factor", [0.75, 1.0, 1.5, 2.0, 2.5, 3.0]),
                                                ("tube_qmax", "q_max", [2e-10, 4e-10, 8e-10, 1.2e-9, 1.6e-9])])
def test_tube_studies_are_valid_full_and_quick(name, axis, values):
    from pathlib import Path

    from driver.study_spec import load_study

    path = Path(__file__).parents[1] / "studies" / f"{name}.yaml"
    study = load_study(path)
    assert sorted({run.swept[axis] for run in study.runs}) == values
    assert study.settings.ranks == 2
    assert len(load_study(path, quick=True).runs) == 2


def test_tube_study_charge_plot(tmp_path):
    import pandas as pd

    from analysis.tube_study import charge_figure, main

    rows = [dict(angle=a, Q_all=-a * 1e-9, Q_cup=-a * 2e-10, state="complete") for a in (10, 20, 40)]
    rows.append(dict(angle=40, Q_all=-50e-9, Q_cup=-9e-9, state="complete"))    # a repeat
    table = pd.DataFrame(rows)
    fig = charge_figure(table, "angle")
    (ax,) = fig.axes
    lines = ax.get_lines()
    means = [line.get_ydata() for line in lines if line.get_marker() == "o"]
    assert np.allclose(means[0], [-10, -20, -45]) and np.allclose(means[1], [-2, -4, -8.5])
    for folder, col in (("a", "angle"), ("l", "length_factor")):
        (tmp_path / folder).mkdir()
        table.rename(columns={"angle": col}).to_csv(tmp_path / folder / "results.csv", index=False)
    assert main([str(tmp_path / "a"), str(tmp_path / "l")]) == 0
    assert (tmp_path / "a/plots/charge_vs_angle.png").is_file()
    assert (tmp_path / "l/plots/charge_vs_length.png").is_file()
