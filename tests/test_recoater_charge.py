"""The charged recoater (docs/recoater.md "Charging"): blades, floor and banks carry wall patches
(fix tribo/wall on their regions), the grains charge against them and against each other.

- bad input: a charged machine without tribo is refused (exit 2, one line, nothing written);
- the deck: one fix tribo/wall per machine region, after fix tribo/patch, each with its own ID;
- the analysis on synthetic frames of known charges (per layer, on the walls, the bookkeeping);
- a real run through the CLI on 2 ranks, shrunk to a 12 d machine (two passes, the second tops
  the heap up): the insulating preset `tribo` (grain-wall transfers, the blades' among them,
  per-layer charges, grains + walls + deleted overflow = 0 exactly, in quanta).
The grounded machine (image charges; the walls hold nothing, the ground takes the balance) runs
on the same tiny machine in tests/test_presets_run.py (case recoater-tribo-grounded), with the
preset itself (one MPI launch for all the cases).
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from driver import recoater
from driver.config import ConfigError, RecoaterParameters, build
from driver.render import render
from driver.run import deck_commands
from driver.scenarios import SCENARIOS

# the tiny machine of tests/test_presets_run.py (12 d container of 8 mm grains, layers of 1.2 d),
# two passes of ~2150 steps each
TINY = ["length=12", "layer_thickness=1.2", "depth=3", "gap=3", "radius=0.004", "speed=1", "fill_time=0.03",
        "lower_time=0.01", "rest_time=0.01", "n_layers=2", "dump_interval=0.02", "thermo_interval=0.005"]


def sets(*values: str) -> list[str]:
    return [word for value in values for word in ("--set", value)]


def tribo_params(**values) -> RecoaterParameters:
    scenario = SCENARIOS["recoater"]
    return build(RecoaterParameters, scenario.preset("tribo"), values).resolved()


# ----------------------------------------------------------------------------- input, deck

def test_a_charged_machine_needs_tribo():
    with pytest.raises(ConfigError, match=r"^wall = 'grounded': a charged recoater .* needs tribo = true"):
        build(RecoaterParameters, {"wall": "grounded"})
    assert build(RecoaterParameters, {"wall": "none"}).wall == "none"


@pytest.mark.parametrize("argv, name", [(["--set", "wall=insulating"], "wall"),                 # default preset: no tribo
                                        (["--preset", "tribo", "--set", "tribo=false"], "wall")])
def test_wall_without_tribo_through_the_cli_exits_2(driver_cli, rejected, tmp_path, argv, name):
    out = tmp_path / "run"
    proc = driver_cli("recoater", *argv, "--out", str(out))
    rejected(proc, name, out)
    assert "needs tribo = true" in proc.stderr


def test_the_deck_charges_every_machine_region_after_fix_tribo_patch():
    for wall in ("insulating", "grounded"):
        deck = render(recoater.TEMPLATE, recoater.context(tribo_params(wall=wall)))
        commands = [" ".join(c.split()) for c in deck_commands(deck)]
        fixes = [c.split() for c in commands if c.startswith("fix ")]
        ids = [f[1] for f in fixes]
        walls = [f for f in fixes if f[3] == "tribo/wall"]
        assert [f[1] for f in walls] == [f"wall_{name}" for name, _ in recoater.CHARGED_WALLS]
        assert all(ids.index(f[1]) > ids.index("tribo") for f in walls)       # after fix tribo/patch
        for f in walls:
            region = f[f.index("region") + 1]
            assert f"fix {region} all wall/gran/region" in " ".join(commands)  # the mechanics' own region
            assert f[f.index("type") + 1] == wall and f[f.index("soften/radius") + 1] == "${wall_softening}"
        seeds = {f[f.index("seed") + 1] for f in walls}
        assert len(seeds) == len(walls)                                        # independent donor patterns
        # moving walls: the blades and the floor are regions that move
        moving = [c for c in commands if c.startswith("region") and " move " in c]
        assert {c.split()[1] for c in moving} == {"blade_a", "blade_b", "floor"}
        # overflow grains leave with their charge: counted before each delete
        deletes = [i for i, c in enumerate(commands) if c.startswith("delete_atoms")]
        assert deletes and all(commands[i - 2].startswith("variable q_deleted equal $(v_q_deleted+charge(all,")
                               for i in deletes)
    plain = render(recoater.TEMPLATE, recoater.context(tribo_params(wall="none")))
    assert "tribo/wall" not in plain and "wall_final.json" in plain   # grain-grain only: bookkeeping still


# ----------------------------------------------------------------------------- synthetic analysis

def _frame(path: Path, step: int, rows: list[tuple[int, float, float, float, float]]) -> None:
    """A layer frame `id type radius x y z vx vy vz q` of grains (id, x, y, radius, q)."""
    lines = ["ITEM: TIMESTEP", str(step), "ITEM: NUMBER OF ATOMS", str(len(rows)),
             "ITEM: BOX BOUNDS ff ff pp", "-1 1", "-1 1", "-0.01 0.01", "ITEM: ATOMS id type radius x y z vx vy vz q"]
    lines += [f"{i} 1 {r:.12g} {x:.12g} {y:.12g} 0 0 0 0 {q:.17g}" for i, x, y, r, q in rows]
    path.write_text("\n".join(lines) + "\n")


def test_charge_per_layer_and_bookkeeping_of_synthetic_frames(tmp_path):
    """Two passes: grains 1-3 spread in pass 1, 4-5 in pass 2 (4 in the container after pass 1 is
    layer 1 too), 6 stays in the heap, 7 is on a stage; known charges in quanta of dq."""
    from analysis.recoater import analyze_run

    p = tribo_params(length=40, depth=9, n_layers=2, radius=0.001)
    derived = recoater.derived(p)
    (tmp_path / "params.json").write_text(json.dumps({"scenario": "recoater", **p.model_dump(), **derived}))
    dq, R, d, t = p.dq, p.radius, p.diameter, 3 * p.diameter
    heap, stage = (-0.01, 0.003), (0.1, 0.002)
    q1 = {1: -3, 2: 1, 3: -2, 4: -1, 6: 2, 7: 0}              # after pass 1 (4 is already in the container)
    q2 = {1: -4, 2: 1, 3: -2, 4: -1, 5: 3, 6: 1, 7: -5}       # after pass 2
    where1 = {1: (0.01, -t + R), 2: (0.02, -t + R), 3: (0.03, -t + R), 4: (0.04, -t + 3 * R), 6: heap, 7: stage}
    where2 = {i: (x, y - t) for i, (x, y) in where1.items() if i <= 4} | {5: (0.05, -t + R), 6: heap, 7: stage}
    for k, (charges, where) in enumerate([(q1, where1), (q2, where2)]):
        rows = [(i, *where[i], R, charges[i] * dq) for i in sorted(charges)]
        _frame(tmp_path / derived["layer_dumps"][k], derived["pass_end_steps"][k], rows)
    # charge.dat (fix tribo/patch's vector over time: step |Q| Q transfers contacts Q_type1 |Q|_type1)
    q_end = sum(q2.values()) * dq
    abs_end = sum(abs(v) for v in q2.values()) * dq
    last = derived["pass_end_steps"][-1]
    (tmp_path / "charge.dat").write_text(f"# fix\n0 0 0 0 0 0 0\n{last} {abs_end!r} {q_end!r} 40 2 {q_end!r} {abs_end!r}\n")
    walls = {"blade_a": (5, 20, 3), "blade_b": (-2, 9, 2), "floor": (4, 15, 4), "left_bank": (0, 1, 0),
             "right_bank": (1, 2, 1)}                       # (quanta, transfers, charged patches)
    deleted = -(sum(q2.values()) + sum(w[0] for w in walls.values()))  # insulating: the balance closes
    book = {"step": last, "Q_grains": q_end, "Q_abs_grains": abs_end, "transfers_grain_grain": 40,
            "Q_wall": sum(w[0] for w in walls.values()) * dq, "transfers_grain_wall": sum(w[1] for w in walls.values()),
            "Q_deleted": deleted * dq, "n_deleted": 2,
            "walls": {n: {"Q": w[0] * dq, "transfers": w[1], "charged_patches": w[2]} for n, w in walls.items()}}
    (tmp_path / "wall_final.json").write_text(json.dumps(book))
    log = [[0] + [0] * 10 + [0.0], [last] + [v for w in walls.values() for v in (w[0] * dq, w[1])] + [deleted * dq]]
    (tmp_path / "wall_charge.dat").write_text("# wall log\n" + "\n".join(" ".join(map(repr, row)) for row in log) + "\n")

    summary = analyze_run(tmp_path)
    # layer 1 = grains 1-4, layer 2 = grain 5; on the final bed and right after each layer's pass
    assert summary["Q_net_by_layer"] == pytest.approx([-6 * dq, 3 * dq], rel=1e-12)
    assert summary["Q_abs_by_layer"] == pytest.approx([8 * dq, 3 * dq], rel=1e-12)
    assert summary["Q_net_by_layer_spread"] == pytest.approx([-5 * dq, 3 * dq], rel=1e-12)
    assert summary["Q_abs_by_layer_spread"] == pytest.approx([7 * dq, 3 * dq], rel=1e-12)
    assert summary["grains_by_layer"] == [4, 1]
    assert summary["Q_net_unspread"] == pytest.approx(-4 * dq, rel=1e-12)       # heap + stage
    assert summary["Q_walls"]["blade_a"] == pytest.approx(5 * dq) and set(summary["Q_blades"]) == {"blade_a", "blade_b"}
    assert summary["Q_machine"] == pytest.approx(8 * dq) and summary["transfers_by_wall"]["floor"] == 15
    assert summary["charge_balance_quanta"] == 0 and summary["Q_ground"] == 0.0
    for name in ("charge_layers.png", "charge_time.png", "bed.png", "sigma.png"):
        assert (tmp_path / name).stat().st_size > 0, name
    import pandas as pd

    table = pd.read_csv(tmp_path / "layers.csv")
    assert table["Q_net_C"].tolist() == pytest.approx([-6 * dq, 3 * dq], rel=1e-12)
    # a bookkeeping that does not close is reported, not hidden
    from analysis.recoater_charge import bookkeeping

    book["Q_deleted"] = (deleted + 1) * dq
    assert bookkeeping(book, json.loads((tmp_path / "params.json").read_text()))["charge_balance_quanta"] == 1


# ----------------------------------------------------------------------------- real runs, 2 ranks

def _run(driver_cli, out: Path, *extra: str, nprocs: int = 2) -> tuple[dict, dict]:
    proc = driver_cli("recoater", "--preset", "tribo", *sets(*TINY, *extra), "--out", str(out), "--quiet",
                      nprocs=nprocs, timeout=300)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    status = json.loads((out / "status.json").read_text())
    assert status["state"] == "complete" and status["ranks"] == nprocs
    return json.loads((out / "summary.json").read_text()), json.loads((out / "params.json").read_text())


def _check_layers(summary: dict, params: dict) -> None:
    n = params["n_layers"]
    for key in ("Q_net_by_layer", "Q_abs_by_layer", "Q_net_by_layer_spread", "Q_abs_by_layer_spread"):
        assert len(summary[key]) == n and all(math.isfinite(v) for v in summary[key]), key
    assert summary["Q_abs_by_layer"][0] > 0                                   # the first layer is charged
    assert all(a >= abs(q) - 1e-20 for a, q in zip(summary["Q_abs_by_layer"], summary["Q_net_by_layer"]))
    # the grains of the last frame are the grains the deck's bookkeeping counted at that step
    assert summary["Q_net_last_frame"] == pytest.approx(summary["Q_net_grains"], abs=1e-3 * params["dq"])
    assert summary["charge_final_step"] == params["pass_end_steps"][-1]


def test_the_charged_recoater_end_to_end_on_two_ranks(driver_cli, tmp_path):
    """The preset `tribo` (insulating machine, p = 0.3, p_D = 0.7) on the tiny machine."""
    out = tmp_path / "tribo"
    summary, params = _run(driver_cli, out)
    assert params["wall"] == "insulating" and params["charged_walls"] == [n for n, _ in recoater.CHARGED_WALLS]
    assert summary["edited_in_deck"] == {} and summary["parameters_from"] == "deck_values.json"
    # the machine charges the grains: transfers on the walls, the blades among them
    assert summary["transfers_grain_wall"] > 0 and summary["transfers_grain_grain"] > 0
    assert sum(summary["transfers_by_wall"].values()) == summary["transfers_grain_wall"]
    assert summary["transfers_by_wall"]["blade_a"] + summary["transfers_by_wall"]["blade_b"] > 0
    assert set(summary["Q_blades"]) == {"blade_a", "blade_b"} and set(summary["Q_walls"]) == set(params["charged_walls"])
    # donor-rich walls (p_D = 0.7 > p = 0.3): the machine ends positive, the grains negative
    assert summary["Q_machine"] > 0 > summary["Q_net_grains"]
    # insulating: grains + walls + deleted overflow = 0, exactly (whole quanta)
    assert summary["charge_balance_quanta"] == 0 and summary["Q_ground"] == 0.0
    q = params["dq"]
    total = summary["Q_net_grains"] + summary["Q_machine"] + summary["Q_deleted"]
    assert abs(total) < 1e-6 * q
    _check_layers(summary, params)
    for name in ("charge_layers.png", "charge_time.png", "bed.png", "sigma.png", "wall_charge.dat", "wall_final.json"):
        assert (out / name).stat().st_size > 0, name
    # the log's last row is the wall charges of the last thermo step (each wall's charge and transfers)
    last = [float(v) for v in (out / "wall_charge.dat").read_text().splitlines()[-1].split()]
    assert len(last) == 2 + 2 * len(params["charged_walls"])
    # fix tribo/patch counts the grain-wall transfers apart from the grain-grain ones: at the last
    # thermo step they add up to its `transfers`, and its grain-wall count is the walls' own
    charge = [float(v) for v in (out / "charge.dat").read_text().splitlines()[-1].split()]
    assert charge[0] == last[0] and charge[3] == charge[-3] + charge[-2] and charge[-2] > 0 and charge[-3] > 0
    assert charge[-2] == sum(last[2:-1:2])
    assert summary["n_transfers"] == summary["n_transfers_grain_grain"] + summary["n_transfers_grain_wall"]


# ----------------------------------------------------------------------------- charging models

@pytest.mark.parametrize("extra, name", [
    (["charging=condenser", "work_function=-1"], "work_function"),
    (["charging=condenser", "wall_work_function=30"], "wall_work_function"),
    (["charging=condenser", "z0=0"], "z0"),
    (["charging=trapped", "rho_H=-1"], "rho_H"),
    (["charging=trapped", "e_q=0"], "e_q"),
    (["charging=trapped", "coulomb_every=2"], "coulomb_every"),
    (["charging=trapped", "tribo=false", "wall=none"], "charging"),
])
def test_bad_charge_model_parameters_exit_2_before_the_run(driver_cli, rejected, tmp_path, extra, name):
    out = tmp_path / "run"
    rejected(driver_cli("recoater", "--preset", "tribo", *sets(*extra), "--out", str(out)), name, out)


def _deck(*values: str) -> str:
    params = tribo_params(**dict(v.split("=", 1) for v in values))
    return render(recoater.TEMPLATE, recoater.context(params))


@pytest.mark.parametrize("charging, wall, kinds", [("condenser", "insulating", "insulating"),
                                                   ("condenser", "grounded", "grounded"),
                                                   ("trapped", "grounded", "grounded"),
                                                   ("trapped", "insulating", None)])
def test_a_charge_model_takes_every_machine_region_as_its_wall(charging, wall, kinds):
    deck = _deck(f"charging={charging}", f"wall={wall}")
    fix = next(c for c in deck_commands(deck) if c.startswith("fix") and c.split()[1] == "tribo")
    assert f"tribo/{charging}" in fix and "tribo/wall" not in deck and "tribo/patch" not in deck
    assert "coul/cut" in deck and "coul/patch" not in deck
    walls = [region for _, region in recoater.CHARGED_WALLS]
    if kinds is None:  # trapped electrons charge grain-grain only: an insulating wall is no wall of theirs
        assert " wall " not in f" {fix} "
    else:
        assert all(f"wall {region} {kinds}" in fix for region in walls)
    # one value per atom type: the top-ups' type 2 is the grains' material
    assert ("work_function 4.5 4.5" in fix) == (charging == "condenser")
    assert ("wall_work_function 5" in fix) == (charging == "condenser")


# the material of the machine: condenser of a higher work function than the grains (they end
# positive, the machine negative), of the grains' own (nothing ever charges); trapped electrons
# on a grounded machine (grain-grain only, the image force of the grounded walls), two high-energy
# electrons a grain: once a grain's are given, its onsets take packets (one material, equal
# reservoirs: the exchanges of two full grains cancel)
MODEL_CASES = {"condenser": ["charging=condenser", "work_function=4.5", "wall_work_function=5.0"],
               "condenser-one-material": ["charging=condenser", "work_function=4.5", "wall_work_function=4.5"],
               "trapped-grounded": ["charging=trapped", "wall=grounded", "rho_H=1e4"]}


def _last_layer(out: Path, params: dict) -> dict[str, np.ndarray]:
    """radius and q of the grains of the last layer frame (layer_<n>.lammpstrj)."""
    lines = (out / params["layer_dumps"][-1]).read_text().splitlines()
    k = next(i for i, line in enumerate(lines) if line.startswith("ITEM: ATOMS"))
    names = lines[k].split()[2:]
    rows = np.array([line.split() for line in lines[k + 1:]], dtype=float)
    return {name: rows[:, names.index(name)] for name in ("radius", "q")}


def _charge_log_row(out: Path) -> list[float]:
    return [float(v) for v in (out / "charge.dat").read_text().splitlines()[-1].split()]


@pytest.mark.mpi
@pytest.mark.parametrize("case, nprocs", [("condenser", 1), ("condenser", 2), ("condenser-one-material", 2),
                                          ("trapped-grounded", 1), ("trapped-grounded", 2)])
def test_the_recoater_with_a_charge_model(driver_cli, tmp_path, case, nprocs):
    out = tmp_path / case
    summary, params = _run(driver_cli, out, *MODEL_CASES[case], nprocs=nprocs)
    assert summary["charging"] == params["charging"] and params["charged_walls"] == []
    assert {"Q_net_type1", "Q_net_type2", "charging_parameter", "Q_net_by_layer"} <= set(summary)
    assert summary["Q_net_type2"] == 0.0   # top-ups are type 2 only until they are sized
    # the fix's transfers are its grain-grain and grain-wall ones
    row = _charge_log_row(out)
    assert row[3] == row[-3] + row[-2] == summary["n_transfers"]
    assert summary["n_transfers_grain_wall"] == row[-2]
    total = summary["Q_net_grains"] + summary["Q_machine"] + summary["Q_ground"] + summary["Q_deleted"]
    assert summary["charge_balance_C"] == pytest.approx(total, abs=1e-30)
    if case == "condenser":
        # lower work function: the grains end positive, the insulating machine keeps the opposite
        assert summary["transfers_grain_wall"] > 0 and summary["Q_net_grains"] > 0 > summary["Q_machine"]
        assert summary["Q_ground"] == 0.0
        # grains + machine + deleted overflow = 0 to round-off
        assert abs(total) <= 1e-9 * summary["Q_abs_grains"]
        # a grain's potential never passes the contact potential: 0 <= q_i <= R_i (phi_w - phi) / (e k_e)
        from analysis.charge_models import COULOMB_SI
        grains = _last_layer(out, params)
        assert grains["q"].max() > 0 and grains["q"].min() >= 0
        assert np.all(grains["q"] <= grains["radius"] * 0.5 / COULOMB_SI * (1 + 1e-9))
    elif case == "condenser-one-material":  # equal work functions, equal (zero) potentials: no flow at all
        assert summary["Q_abs_grains"] == 0.0 and summary["n_transfers"] == 0 and summary["Q_machine"] == 0.0
        assert summary["Q_transferred"] == 0.0
    else:
        # grain-grain packets only: the grounded walls take nothing, the total stays 0 in whole packets
        assert summary["transfers_grain_wall"] == 0 and summary["Q_ground"] == 0.0 and summary["Q_machine"] == 0.0
        assert summary["transfers_grain_grain"] > 0 and summary["Q_abs_grains"] > 0
        assert summary["charge_balance_quanta"] == 0
        assert abs(summary["Q_net_grains"] + summary["Q_deleted"]) <= 1e-6 * params["e_q"]
        # q_i <= e_q N_H,i(0): a grain gives at most its reservoir
        from lammps_plugins import patch_physics as pp
        grains = _last_layer(out, params)
        reservoir = np.array([pp.trapped_reservoir(params["rho_H"], r) for r in grains["radius"]])
        assert np.all(grains["q"] <= params["e_q"] * reservoir * (1 + 1e-12)) and reservoir.max() == 2
    for name in ("charge_layers.png", "charge_time.png", "bed.png", "sigma.png", "wall_final.json"):
        assert (out / name).stat().st_size > 0, name
