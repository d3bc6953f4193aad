"""Every preset of every scenario, and every documented --set option that changes the deck, runs
for real: a few hundred steps on 2 MPI ranks through the user's own code path.

Cases: every preset of driver.scenarios.SCENARIOS (a new preset is picked up automatically),
and OPTION_CASES, one run per deck-changing option (screening hard / shifted / screened / yukawa,
Debye length, patch cut-off, multi-rate coulomb_every, coulomb off, transfer rule, softening off,
cohesion under tribocharging, charged drum wall insulating / grounded / given patch area,
3D drum ends, bi-disperse grains, 2D tribocharging, load_balance=time, the tube's screened
wall and its wall without Coulomb forces, an uncharged tube, tribocharging in the recoater, its
grounded machine). Each case is shrunk with --set to a
few hundred steps (the durations are set in multiples of the case's own time step) and small
grain counts.

How they run: all cases in ONE `mpirun -np 2 python batch.py`, which calls `driver.cli.main(argv)`,
the function behind `python -m driver SCENARIO --preset X --set ... --out DIR`, once per case
with `--no-analysis`; then each folder is analysed here with `driver.cli.main(["analyze", DIR])`,
the function behind `python -m driver analyze DIR` (the same `analyze_folder` a run calls when
it ends), by two serial processes that share the folders (one per core: the analysis and its
plots cost more than the short runs). One MPI launch and two imports of the analysis stack for
all cases; the analysis runs outside MPI so that an idle rank does not spin in a barrier while
the other plots.

Checks per case: the run completed (status, summary.json), no atom was lost (the last frame holds
every grain), the summary has its scenario's keys, the deck ran with the values requested
(deck_values.json agrees with params.json: nothing in `edited_in_deck`), and for tribocharged
runs charge conservation (net charge 0 without a charged wall, grains + wall = 0 for an
insulating one; the recoater's grains + walls + deleted overflow = 0) and no patch charge of the
wrong sign.
"""

from __future__ import annotations

import json
import math
import os
import re
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import pytest

from driver import drum, recoater, tube
from driver.config import ConfigError, build
from driver.scenarios import SCENARIOS

MPIRUN = Path(sys.executable).parent / "mpirun"
NPROCS = 2

# durations in time steps of the case itself
SETTLE, RUN, TRANSIENT, DUMP, THERMO = 150, 250, 50, 50, 25
DRUM_GRAINS = {2: 150, 3: 100}


@dataclass(frozen=True)
class Case:
    id: str
    scenario: str
    preset: str
    options: tuple[str, ...] = ()  # --set assignments beyond the shrinking ones

    def argv(self) -> list[str]:
        own = {item.partition("=")[0] for item in self.options}  # a case's option replaces its shrinking value
        shrink = [item for item in SHRINK[self.scenario](self) if item.partition("=")[0] not in own]
        sets = [a for item in (*shrink, *self.options) for a in ("--set", item)]
        return [self.scenario, "--preset", self.preset, *sets]


def _parse(options: tuple[str, ...]) -> dict:
    from driver.config import parse_assignments

    return parse_assignments(list(options))


def _drum_shrink(case: Case) -> list[str]:
    """At most 100 (3D) / 150 (2D) grains, fill <= 0.3 (radius from the fill), and durations of
    SETTLE, RUN, ... steps of the case's own time step."""
    scenario = SCENARIOS["drum"]
    asked = build(scenario.schema, scenario.preset(case.preset), _parse(case.options))  # not resolved
    n = min(asked.n_grains or DRUM_GRAINS[asked.dimension], DRUM_GRAINS[asked.dimension])
    for fill in (0.3, 0.2, 0.15, 0.1):  # bi-disperse beds insert less densely: the largest fill that fits
        small = {"n_grains": n, "fill": min(asked.fill or fill, fill), "radius": None}
        try:
            params = build(scenario.schema, scenario.preset(case.preset), _parse(case.options), small).resolved()
            break
        except ConfigError:
            continue
    dt = drum.derived(params)["dt"]
    return [f"n_grains={n}", f"fill={small['fill']:.6g}", "radius=null", f"settle_time={SETTLE * dt:.6g}",
            f"run_time={RUN * dt:.6g}", f"transient_time={TRANSIENT * dt:.6g}", f"dump_interval={DUMP * dt:.6g}",
            f"thermo_interval={THERMO * dt:.6g}"]


def _tube_shrink(case: Case) -> list[str]:
    """30 grains in a 4 mm tube tilted 40 deg, SETTLE + RUN steps."""
    base = {"n_grains": 30, "tube_radius": 0.004, "angle": 40}
    scenario = SCENARIOS["tube"]
    params = build(scenario.schema, scenario.preset(case.preset), _parse(case.options), base).resolved()
    dt = tube.derived(params)["dt"]
    return [*(f"{k}={v}" for k, v in base.items()), f"time_limit={(SETTLE + RUN) * dt:.6g}",
            f"dump_interval={DUMP * dt:.6g}", f"thermo_interval={THERMO * dt:.6g}"]


def _recoater_shrink(case: Case) -> list[str]:
    """A 12 d container of 8 mm grains, layers of 1.2 d, a fast sweep: two passes (the second
    tops the heap up) of ~1080 steps each (10 steps per contact time instead of 20: the sweeps'
    thousands of steps are most of the batch's simulation time)."""
    return ["length=12", "layer_thickness=1.2", "depth=3", "gap=3", "radius=0.004", "speed=1",
            "fill_time=0.03", "lower_time=0.01", "rest_time=0.01", "n_layers=2", "dump_interval=0.02",
            "thermo_interval=0.005", "steps_per_contact=10"]


SHRINK = {"drum": _drum_shrink, "tube": _tube_shrink, "recoater": _recoater_shrink}

PRESET_CASES = [Case(f"{name}-{preset}", name, preset) for name, scenario in SCENARIOS.items()
                for preset in scenario.presets]

OPTION_CASES = [
    # the screened patch law as the command spells it (rendered `cutoff screened LAMBDA`)
    Case("drum-screening-yukawa", "drum", "tribo-mono", ("screening=yukawa",)),
    Case("drum-screened-multirate-everystep-cohesion-timebalance", "drum", "tribo-mono",
         ("screening=screened", "debye_length=0.5", "coulomb_every=5", "transfer_rule=every-step", "bond=1",
          "load_balance=time")),
    Case("drum-shifted-pointcharges-mixed", "drum", "tribo-mono",
         ("screening=shifted", "coulomb_cutoff=1.5", "patch_softening=0", "coulomb_precision=mixed")),
    Case("drum-charging-without-coulomb", "drum", "tribo-bi", ("coulomb=false",)),
    Case("drum-wall-grounded-patch-area", "drum", "tribo-wall",
         ("wall=grounded", "wall_patch_area=2e-6", "wall_softening=1")),
    Case("drum-ends-frictional-cohesion", "drum", "granular3d", ("ends=frictional", "bond=1")),
    Case("drum-ends-frictionless-bidisperse-timebalance", "drum", "granular3d",
         ("ends=frictionless", "bidisperse=true", "load_balance=time")),
    Case("drum-2d-tribo-bidisperse", "drum", "granular2d", ("tribo=true", "bidisperse=true")),
    # the charge models with LAMMPS' screened and shifted pair styles, a grounded wall (images),
    # per-type parameters of a bi-disperse bed
    Case("drum-condenser-grounded-screened", "drum", "condenser-wall", ("wall=grounded", "screening=screened", "z0=1e-7")),
    Case("drum-condenser-bidisperse-shifted", "drum", "tribo-bi", ("charging=condenser", "work_function_2=4.8",
                                                                  "screening=shifted")),
    Case("drum-trapped-grounded-per-type", "drum", "trapped-bi", ("wall=grounded", "rho_H_2=5e5", "e_q=2e-11")),
    # the charged tube wall with the screened law (fix tribo/wall), multi-rate patch forces, cohesion
    Case("tube-screened-cohesion-multirate", "tube", "grounded", ("screening=yukawa", "bond=1", "coulomb_every=3")),
    Case("tube-insulating-without-coulomb-everystep", "tube", "insulating",
         ("coulomb=false", "transfer_rule=every-step")),
    Case("tube-uncharged", "tube", "grounded", ("tribo=false",)),
    # the charge models in the tube: the condenser against the insulating tube, shifted point charges
    Case("tube-condenser-insulating-shifted", "tube", "insulating", ("charging=condenser", "screening=shifted")),
    Case("recoater-tribo-shifted", "recoater", "free", ("tribo=true", "screening=shifted")),
    # the grounded machine: blades, floor and banks of grounded metal (image charges)
    Case("recoater-tribo-grounded", "recoater", "tribo", ("wall=grounded",)),
]
CASES = {case.id: case for case in PRESET_CASES + OPTION_CASES}

BATCH = r'''
"""Run the cases of cases.json one after another through driver.cli.main (--no-analysis)."""
import json, sys, traceback
from pathlib import Path
from mpi4py import MPI
from driver.cli import main

root = Path(sys.argv[1])
comm = MPI.COMM_WORLD
cases = json.loads((root / "cases.json").read_text())
results = {}
for cid, argv in cases.items():
    if comm.rank == 0:
        (root / "current.txt").write_text(cid)
    try:
        code = main([*argv, "--quiet", "--no-analysis", "--out", str(root / cid)])
        results[cid] = {"ok": code == 0, "error": None if code == 0 else f"exit code {code}"}
    except Exception:
        results[cid] = {"ok": False, "error": traceback.format_exc()[-4000:]}
    comm.Barrier()
    if comm.rank == 0:
        (root / "results.json").write_text(json.dumps(results, indent=1))
'''

ANALYSE = r'''
"""Analyse the folders given on the command line one after another (driver.cli.main analyze);
write {folder name: error or None} to the JSON file of argv[1]."""
import json, sys, traceback
from pathlib import Path
from driver.cli import main

errors = {}
for folder in sys.argv[2:]:
    try:
        code = main(["analyze", folder])
        errors[Path(folder).name] = None if code == 0 else f"analysis: exit code {code}"
    except Exception:
        errors[Path(folder).name] = "analysis: " + traceback.format_exc()[-4000:]
Path(sys.argv[1]).write_text(json.dumps(errors))
'''


def analyse_in_parallel(root: Path, cids: list[str], workers: int = 2) -> dict[str, str | None]:
    """{case id: error or None}: `driver analyze` of the folders root/CID, shared round-robin by
    `workers` serial processes run side by side."""
    (root / "analyse.py").write_text(ANALYSE)
    shares = [share for k in range(workers) if (share := sorted(cids)[k::workers])]
    procs = [subprocess.Popen([sys.executable, "-P", str(root / "analyse.py"), str(root / f"analysed_{k}.json"),
                               *(str(root / cid) for cid in share)], cwd=root, stdout=subprocess.PIPE,
                              stderr=subprocess.STDOUT, text=True)
             for k, share in enumerate(shares)]
    outputs = [proc.communicate(timeout=900)[0] for proc in procs]
    errors = {}
    for k, share in enumerate(shares):
        path = root / f"analysed_{k}.json"
        done = json.loads(path.read_text()) if path.is_file() else {}
        errors.update({cid: done.get(cid, f"analysis: not done ({outputs[k][-3000:]})") for cid in share})
    return errors


@pytest.fixture(scope="module")
def batch(request, tmp_path_factory):
    """{case id: {"ok", "error", "folder"}} after the MPI batch and the analysis of every folder
    (only the cases of the tests selected in this session, e.g. with -k)."""
    module = request.module.__name__
    wanted = {item.callspec.params["cid"] for item in request.session.items
              if item.module.__name__ == module and hasattr(item, "callspec") and "cid" in item.callspec.params}
    root = tmp_path_factory.mktemp("presets")
    (root / "cases.json").write_text(json.dumps({cid: case.argv() for cid, case in CASES.items() if cid in wanted}))
    (root / "batch.py").write_text(BATCH)
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    try:
        proc = subprocess.run([str(MPIRUN), "-np", str(NPROCS), sys.executable, "-P", str(root / "batch.py"), str(root)],
                              cwd=root, capture_output=True, text=True, timeout=900, env=env)
        output = proc.stdout[-3000:] + proc.stderr[-3000:]
    except subprocess.TimeoutExpired as exc:
        output = f"timed out in case {(root / 'current.txt').read_text()}: {exc}"
    results = json.loads((root / "results.json").read_text()) if (root / "results.json").is_file() else {}
    for cid in wanted:
        result = results.setdefault(cid, {"ok": False, "error": f"not run by the batch: {output}"})
        result["folder"] = root / cid
    analysed = analyse_in_parallel(root, [cid for cid in wanted if results[cid]["ok"]])
    for cid, error in analysed.items():
        if error is not None:
            results[cid].update(ok=False, error=error)
    return results


def last_frame_atoms(path: Path) -> int:
    """Atoms in the last frame of a LAMMPS text dump."""
    lines = path.read_text().splitlines()
    k = max(i for i, line in enumerate(lines) if line.startswith("ITEM: NUMBER OF ATOMS"))
    return int(lines[k + 1])


def completed(batch, cid: str) -> tuple[Path, dict, dict]:
    result = batch[cid]
    assert result["ok"], f"{cid}: {' '.join(CASES[cid].argv())}\n{result['error']}"
    folder = result["folder"]
    status = json.loads((folder / "status.json").read_text())
    assert status["state"] == "complete" and status["ranks"] == NPROCS
    summary = json.loads((folder / "summary.json").read_text())
    params = json.loads((folder / "params.json").read_text())
    # the deck ran with what was requested: its own values agree with params.json
    assert summary["parameters_from"] == "deck_values.json" and summary["edited_in_deck"] == {}, summary["edited_in_deck"]
    return folder, summary, params


def check_drum(folder: Path, summary: dict, params: dict) -> None:
    assert last_frame_atoms(folder / "dump.lammpstrj") == params["n_grains"]  # no lost atoms
    for key in ("theta", "sigma_mean", "froude", "bond", "n_frames", "velocity_cells"):
        assert key in summary, key
    assert summary["n_frames"] >= 3 and summary["omega_rpm"] == params["omega_rpm"]
    assert summary["last_step"] == params["settle_steps"] + params["run_steps"]
    if params["tribo"] and params.get("charging", "patch") != "patch":
        check_charge_model(summary, params)
        return
    if params["tribo"]:
        for key in ("Q_transferred", "Q_net", "Q_by_type", "Q_transferred_theory", "n_transfers"):
            assert key in summary, key
        assert summary["patch_sign_violations"] == 0
        assert summary["patch_charge_max_abs"] <= params["q_max"] * (1 + 1e-12)
        if params["wall"] == "none":  # grain-grain transfers conserve the charge exactly
            assert summary["Q_net"] == pytest.approx(0.0, abs=1e-6 * params["dq"])
            # each transfer adds dq to a donor and -dq to an acceptor (no patch changes sign)
            assert summary["Q_transferred"] == pytest.approx(2 * params["dq"] * summary["n_transfers"], rel=1e-9,
                                                             abs=1e-30)
        else:
            assert "Q_net_wall" in summary and summary["Q_net"] == pytest.approx(summary["Q_net_grains"], abs=1e-20)
            if params["wall"] == "insulating":  # the wall holds what the grains lost
                assert summary["Q_net_wall"] + summary["Q_net_grains"] == pytest.approx(0.0, abs=1e-6 * params["dq"])
            else:  # grounded: the wall keeps no charge
                assert summary["Q_net_wall"] == 0.0


def check_charge_model(summary: dict, params: dict) -> None:
    """fix tribo/condenser or tribo/trapped (docs/model.md, "Condenser model", "Trapped-electron model")."""
    for key in ("charging", "charging_parameter", "Q_transferred", "Q_net", "Q_by_type", "n_transfers"):
        assert key in summary, key
    assert summary["charging"] == params["charging"]
    if params["charging"] == "trapped":  # whole packets, grain-grain only: exactly 0, within the reservoirs
        assert summary["Q_net"] == 0.0 and summary["Q_transferred"] <= summary["Q_transferred_bound"]
    elif summary["Q_transferred_theory"] is not None:  # no grain beyond its wall equilibrium
        assert summary["Q_transferred"] <= summary["Q_transferred_theory"] * (1 + 1e-6)
        if params["wall"] == "none":  # one material without a charged wall: no charge at all
            assert summary["Q_transferred"] == 0.0


def check_tube(folder: Path, summary: dict, params: dict) -> None:
    assert last_frame_atoms(folder / "final.lammpstrj") == params["n_grains"]
    for key in ("Q_all", "Q_cup", "n_cup", "n_stuck", "Q_wall", "run_time", "halted"):
        assert key in summary, key
    assert summary["n_cup"] + summary["n_stuck"] + summary["n_elsewhere"] == params["n_grains"]
    if not params["tribo"]:  # the mechanics alone
        assert summary["Q_all"] == summary["Q_wall"] == 0 and summary["transfers_grain_wall"] == 0
    elif params["charging"] != "patch":  # the tube as the charge model's wall: what the grains took came from it
        check_charge_model(summary, params)
        assert summary["Q_wall"] == pytest.approx(-summary["Q_all"], abs=1e-30, rel=1e-9)
    elif params["wall"] == "insulating":
        assert summary["Q_wall"] == pytest.approx(-summary["Q_all"], abs=1e-6 * params["dq"])
    else:
        assert summary["Q_wall"] == 0.0


def check_recoater(folder: Path, summary: dict, params: dict) -> None:
    assert summary["n_layers"] == params["n_layers"] == len(summary["sigma_star"])
    for k in range(1, params["n_layers"] + 1):
        assert last_frame_atoms(folder / f"layer_{k:03d}.lammpstrj") > 0
    assert all(math.isfinite(v) for v in summary["packing_fraction"])
    if params["tribo"]:
        assert abs(summary["Q_net"]) <= summary["Q_transferred"] and summary["n_transfers"] >= 0
        for key in ("Q_net_by_layer", "Q_abs_by_layer", "Q_walls", "Q_blades", "Q_deleted", "charge_balance_quanta"):
            assert key in summary, key
        assert len(summary["Q_net_by_layer"]) == params["n_layers"]
        assert set(summary["Q_walls"]) == set(params["charged_walls"])
        # overflow grains are deleted with their charge, which the deck counts: grains + walls +
        # deleted = 0 exactly (whole quanta) unless the machine is grounded
        if params["wall"] == "grounded":  # the walls hold nothing; the ground took the balance,
            assert all(q == 0.0 for q in summary["Q_walls"].values()) and summary["Q_machine"] == 0.0
            # a whole number of quanta, at most one per grain-wall transfer
            assert abs(summary["charge_balance_quanta"]) <= summary["transfers_grain_wall"]
            ground = -(summary["Q_net_grains"] + summary["Q_deleted"])
            assert summary["Q_ground"] == pytest.approx(ground, rel=1e-9, abs=1e-6 * params["dq"])
        else:
            assert summary["charge_balance_quanta"] == 0, summary
        if params["wall"] != "none":
            assert summary["transfers_grain_wall"] > 0


CHECKS = {"drum": check_drum, "tube": check_tube, "recoater": check_recoater}


@pytest.mark.mpi
@pytest.mark.parametrize("cid", [case.id for case in PRESET_CASES])
def test_every_preset_runs(batch, cid):
    folder, summary, params = completed(batch, cid)
    CHECKS[CASES[cid].scenario](folder, summary, params)


@pytest.mark.mpi
@pytest.mark.parametrize("cid", [case.id for case in OPTION_CASES])
def test_every_deck_changing_option_runs(batch, cid):
    folder, summary, params = completed(batch, cid)
    CHECKS[CASES[cid].scenario](folder, summary, params)
    deck = next(folder.glob("in.*.lmp")).read_text()
    options = _parse(CASES[cid].options)
    if options.get("screening") in ("yukawa", "screened"):  # the screened law reached the styles
        if params.get("charging", "patch") == "patch":
            assert "cutoff screened" in deck and "cutoff yukawa" not in deck
        else:  # the charge models' centre charges: LAMMPS' own screened Coulomb
            assert re.search(r"^pair_style\s+hybrid/overlay granular.* coul/debye ", deck, re.M), "coul/debye"
    if "coulomb_every" in options:
        assert "coulomb_force_change_mean" in summary
        if CASES[cid].scenario == "drum":  # the multi-rate drum charges as every drum does (check_drum) and
            # reports the RMS change of its held patch forces between refreshes: finite and below the force
            assert summary["coulomb_every"] == options["coulomb_every"] and summary["Q_transferred"] > 0
            assert 0.0 < summary["coulomb_force_change_last"] < 1.0
            assert 0.0 < summary["coulomb_force_change_mean"] < 1.0
            assert 0.0 < summary["coulomb_torque_change_mean"] < 1.0
            # the largest grain's change is at least the RMS one (both relative to the RMS force)
            assert summary["coulomb_force_change_max_mean"] >= summary["coulomb_force_change_mean"]
            assert summary["coulomb_torque_change_max_mean"] >= summary["coulomb_torque_change_mean"]


def test_the_cases_cover_every_preset_and_the_options():
    """The case list follows the scenarios (a new preset is a new case) and names every
    deck-changing choice of the schemas at least once."""
    assert {(c.scenario, c.preset) for c in PRESET_CASES} == {
        (name, preset) for name, scenario in SCENARIOS.items() for preset in scenario.presets}
    chosen = {(key, str(value)) for case in OPTION_CASES for key, value in _parse(case.options).items()}
    for key, value in [("screening", "yukawa"), ("screening", "screened"), ("screening", "shifted"),
                       ("transfer_rule", "every-step"), ("coulomb", "False"), ("wall", "grounded"),
                       ("ends", "frictional"), ("ends", "frictionless"), ("bidisperse", "True"),
                       ("load_balance", "time"), ("tribo", "True"), ("patch_softening", "0"),
                       ("coulomb_precision", "mixed")]:
        assert (key, value) in chosen, (key, value)
    for key in ("coulomb_every", "bond", "debye_length", "coulomb_cutoff", "wall_patch_area", "wall_softening"):
        assert any(key in _parse(c.options) for c in OPTION_CASES), key
