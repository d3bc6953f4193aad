"""A deck measures what it ran (issue 12, case 9): the rendered decks derive what depends on their
variables from the variables themselves, write the values they run with to deck_values.json
when they start, and the analysis uses those; summary.json names what was edited.

- every scenario's unedited deck (every preset, and the deck-changing options) evaluates, in
  LAMMPS, to the values the driver requested (params.json): nothing reads as edited;
- editing one variable changes what depends on it (time step and steps from k_n, F_0 from Bo,
  the tube's gravity from its angle, q_max from dq);
- a real edited run: tribo-mono rendered by the driver, `p`, `omega_rpm` and `run_time` edited at
  the top of the deck, run with the wheel's `lmp` on 2 ranks, analysed with
  `python -m driver analyze`: the summary holds the edited omega, the saturation theory of the
  edited p, the edited step count, and `edited_in_deck` says what differs from params.json;
- reading deck_values.json (tolerance, missing file, broken JSON).
"""

from __future__ import annotations

import json
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from analysis.deck_values import DECK_VALUES_FILE, differs, ran_parameters, read_deck_values
from driver.config import build
from driver.run import deck_commands
from driver.scenarios import SCENARIOS

MPIRUN = Path(sys.executable).parent / "mpirun"
LMP = Path(sys.executable).parent / "lmp"
PRINT = re.compile(r"^print\s+'(\{.*\})'\s+file\s+" + re.escape(DECK_VALUES_FILE))


def rendered(scenario: str, preset: str | None, **overrides):
    """(deck text, the request as params.json holds it) for a scenario, preset and --set values."""
    from driver.render import render

    sc = SCENARIOS[scenario]
    params = build(sc.schema, sc.preset(preset), overrides).resolved()
    request = {"scenario": scenario, **params.model_dump(), **sc.module.derived(params)}
    return render(sc.module.TEMPLATE, sc.module.context(params)), json.loads(json.dumps(request))


def deck_values_of(lmp, deck: str, tmp_path: Path, n_grains: int, edit: dict[str, str] | None = None) -> dict:
    """The deck's own values, evaluated by LAMMPS: every `variable ... equal` of the deck (edited
    by `edit`: name -> new formula), then its deck_values `print` (count(all) -> n_grains)."""
    commands = deck_commands(deck)
    dimension = next(c.split()[1] for c in commands if c.startswith("dimension"))
    lmp.command("units si")
    lmp.command(f"dimension {dimension}")
    for command in commands:
        words = command.split()
        if words[0] == "variable" and words[2] == "equal" and "$(" not in command:  # not the immediates of a run
            formula = (edit or {}).get(words[1], " ".join(words[3:]))
            lmp.command(f"variable {words[1]} equal {formula}")
    text = PRINT.match(next(c for c in commands if PRINT.match(c))).group(1)
    out = tmp_path / DECK_VALUES_FILE
    lmp.command(f"print '{text.replace('count(all)', str(n_grains))}' file {out} screen no")
    return {k: v for k, v in json.loads(out.read_text()).items() if k != "deck"}


UNEDITED = [(name, preset, {}) for name, sc in SCENARIOS.items() for preset in sc.presets] + [
    ("drum", "tribo-mono", {"coulomb_every": 10, "screening": "yukawa", "bond": 1.5}),
    ("drum", "tribo-mono", {"coulomb_precision": "mixed", "screening": "shifted"}),
    ("drum", "tribo-bi", {"size_ratio": 1.5, "n_patches": 2}),         # 2 * 1.5^2 = 4.5: rounds up, as LAMMPS
    ("drum", "tribo-wall", {"wall_patch_area": 2e-6, "wall": "grounded"}),
    ("drum", "granular3d", {"ends": "frictional", "fill": 0.35, "polydispersity": 0.2, "restitution": 1.0}),
    ("tube", "grounded", {"angle": 90, "time_limit": 0.01, "rest_window": 0.2}),
    ("recoater", "cohesive", {"tribo": True, "length": 123, "speed": 0.137, "fill_time": 0.21}),
    ("recoater", "tribo", {"wall": "grounded", "wall_patch_area": 3e-6, "wall_softening": 1.0}),
]


@pytest.mark.parametrize("scenario, preset, overrides", UNEDITED,
                         ids=[f"{s}-{p}{'-' + '-'.join(o) if o else ''}" for s, p, o in UNEDITED])
def test_an_unedited_deck_runs_with_the_request(lmp, tmp_path, scenario, preset, overrides):
    deck, request = rendered(scenario, preset, **overrides)
    values = deck_values_of(lmp, deck, tmp_path, request["n_grains"])
    ran = ran_parameters(request, tmp_path)
    assert ran["edited_in_deck"] == {} and ran["parameters_from"] == DECK_VALUES_FILE
    compared = [k for k in values if k in request and request[k] is not None]
    assert {"dt", "radius", "gravity", "dump_every", "thermo_every", "n_grains"} <= set(compared)
    for key in compared:  # the same numbers, to the 12 digits the deck renders
        assert values[key] == pytest.approx(request[key], rel=1e-11), key
    if scenario == "drum":
        for key in ("omega", "omega_rpm", "settle_steps", "run_steps", "analysis_start_step", "drum_radius"):
            assert values[key] == request[key] if "steps" in key else values[key] == pytest.approx(request[key]), key
    if request.get("tribo") and request.get("charging", "patch") == "patch":  # the patch model's deck variables
        assert values["q_max"] == pytest.approx(request["q_max"]) and values["p"] == request["p"]
        if request.get("bidisperse"):
            from driver.tribo import patch_counts

            assert values["n_patches_2"] == patch_counts(build(SCENARIOS[scenario].schema, SCENARIOS[scenario]
                                                               .preset(preset), overrides).resolved())[2]


def test_what_depends_on_an_edited_variable_follows_it(lmp, tmp_path):
    """Edit k_n (stiffer), Bo and dq at the top of a cohesive tribo drum: the time step, every step
    count, the tangential spring, F_0 and q_max follow; and the tube's gravity follows its angle."""
    deck, request = rendered("drum", "tribo-mono", bond=2.0)
    base = deck_values_of(lmp, deck, tmp_path, 100)
    lmp.command("clear")
    edited = deck_values_of(lmp, deck, tmp_path, 100, edit={"kn": "800", "bond": "4", "dq": "2e-11"})
    assert edited["dt"] == pytest.approx(base["dt"] / 2, rel=1e-6)        # t_c ~ 1/sqrt(k_n) at this damping
    assert edited["settle_steps"] == pytest.approx(2 * base["settle_steps"], abs=1)
    assert edited["run_steps"] == pytest.approx(2 * base["run_steps"], abs=1)
    assert edited["dump_every"] == pytest.approx(2 * base["dump_every"], abs=1)
    assert edited["cohesion_force"] == pytest.approx(2 * base["cohesion_force"])
    assert edited["q_max"] == pytest.approx(base["q_max"] / 2)
    tube_deck, tube_request = rendered("tube", "grounded", angle=30)
    lmp.command("clear")
    tilted = deck_values_of(lmp, tube_deck, tmp_path, 150, edit={"angle": "60"})
    assert (tilted["gravity_x"], tilted["gravity_z"]) == pytest.approx((-np.sqrt(3) / 2, -0.5))
    assert "vector ${gravity_x} 0 ${gravity_z}" in tube_deck


def test_deck_values_file_is_read_and_compared(tmp_path):
    params = {"scenario": "drum", "omega_rpm": 60.0, "p": 0.5, "dt": 7.2348624407593561e-05, "seed": 5,
              "wall_patch_area": None}
    ran = ran_parameters(params, tmp_path)   # no file: params.json alone, and the summary says so
    assert ran["parameters_from"] == "params.json" and ran["edited_in_deck"] == {} and ran["p"] == 0.5
    (tmp_path / DECK_VALUES_FILE).write_text(json.dumps({
        "deck": "in.drum.lmp", "omega_rpm": 30, "p": 0.5, "dt": 7.23486244076e-05, "patch_seed": 7,
        "wall_patch_area": 1.5e-6, "settle_steps": 4147.0}))
    ran = ran_parameters(params, tmp_path)
    assert ran["omega_rpm"] == 30 and ran["patch_seed"] == 7 and ran["settle_steps"] == 4147
    assert isinstance(ran["settle_steps"], int)
    # the 12-digit dt is not an edit; a derived (null) request is not compared; patch_seed is the seed
    assert ran["edited_in_deck"] == {"omega_rpm": {"requested": 60.0, "ran": 30},
                                     "patch_seed": {"requested": 5, "ran": 7}}
    assert differs(0.5, 0.5 * (1 + 1e-12)) is False and differs(0.5, 0.2) is True and differs(None, 3) is False
    (tmp_path / DECK_VALUES_FILE).write_text('{"p": 0.2, ')
    with pytest.raises(ValueError, match="not valid JSON"):
        read_deck_values(tmp_path)


# --------------------------------------------------------------- a real edited run, end to end

EDITS = {"p": ("0.5", "0.2"), "omega_rpm": ("60", "30")}


@pytest.fixture(scope="module")
def edited_run(tmp_path_factory):
    """tribo-mono (60 grains, 0.05 s) rendered by the driver, p and omega_rpm edited and run_time
    shortened in the deck, run with `mpirun -np 2 lmp -in in.drum.lmp`, analysed with
    `python -m driver analyze .`."""
    root = tmp_path_factory.mktemp("edited")
    render = subprocess.run([sys.executable, "-P", "-m", "driver", "drum", "--preset", "tribo-mono",
                             "--set", "n_grains=60", "--set", "settle_time=0.02", "--set", "run_time=0.03",
                             "--set", "transient_time=0.004", "--set", "dump_interval=0.002",
                             "--set", "thermo_interval=0.001", "--render-only", "--out", "run"],
                            cwd=root, capture_output=True, text=True, timeout=120)
    assert render.returncode == 0, render.stderr
    folder = root / "run"
    deck = (folder / "in.drum.lmp").read_text()
    for name, (old, new) in EDITS.items():
        line = re.compile(rf"^(variable\s+{name}\s+equal\s+){re.escape(old)}\b", re.MULTILINE)
        deck, n = line.subn(rf"\g<1>{new}", deck)
        assert n == 1, name
    deck, n = re.subn(r"^(variable\s+run_time\s+equal\s+)0\.03\b", r"\g<1>0.024", deck, flags=re.MULTILINE)
    assert n == 1
    # the test's own probe, after the deck's last command: the drum angle at the end
    deck += "print '{\"theta\": $(v_theta:%.17g), \"step\": $(step)}' file theta.json screen no\n"
    (folder / "in.drum.lmp").write_text(deck)
    run = subprocess.run([str(MPIRUN), "-np", "2", str(LMP), "-in", "in.drum.lmp"], cwd=folder, capture_output=True,
                         text=True, timeout=300)
    assert run.returncode == 0, run.stdout[-3000:] + run.stderr
    analyze = subprocess.run([sys.executable, "-P", "-m", "driver", "analyze", "."], cwd=folder,
                             capture_output=True, text=True, timeout=300)
    assert analyze.returncode == 0, analyze.stdout + analyze.stderr
    return folder


@pytest.mark.mpi
def test_an_edited_deck_is_analysed_with_the_values_it_ran(edited_run):
    summary = json.loads((edited_run / "summary.json").read_text())
    params = json.loads((edited_run / "params.json").read_text())
    ran = json.loads((edited_run / DECK_VALUES_FILE).read_text())
    assert (params["p"], params["omega_rpm"]) == (0.5, 60.0)          # the request is unchanged
    assert (ran["p"], ran["omega_rpm"]) == (0.2, 30)
    # rotating frame: the velocity analysis and the summary use the omega that ran
    assert summary["omega_rpm"] == 30 and summary["omega"] == pytest.approx(np.pi, rel=1e-12)
    assert summary["froude"] == pytest.approx(np.pi**2 * params["drum_radius"] / params["gravity"])
    # the saturation theory of the p that ran: q_max (N n) 2 min(p, 1 - p)
    theory = params["q_max"] * params["n_grains"] * params["n_patches"] * 2 * 0.2
    assert summary["Q_transferred_theory"] == pytest.approx(theory, rel=1e-12)
    # the donors regenerated with p = 0.2 carry every positive charge: the run used p = 0.2 too
    assert summary["Q_transferred"] > 0 and summary["patch_sign_violations"] == 0
    # the shortened run: its own step counts decide the frames analysed (the last dump frame)
    end = ran["settle_steps"] + ran["run_steps"]
    assert end < params["settle_steps"] + params["run_steps"]
    assert summary["last_step"] == end // ran["dump_every"] * ran["dump_every"]
    assert summary["first_step"] >= ran["analysis_start_step"]
    edited = summary["edited_in_deck"]
    assert summary["parameters_from"] == DECK_VALUES_FILE
    assert edited["p"] == {"requested": 0.5, "ran": 0.2}
    assert edited["omega_rpm"] == {"requested": 60.0, "ran": 30}
    assert edited["omega"]["ran"] == pytest.approx(np.pi, rel=1e-12)
    assert edited["run_time"] == {"requested": 0.03, "ran": 0.024}
    assert set(edited) == {"p", "omega_rpm", "omega", "run_time", "run_steps"}


@pytest.mark.mpi
def test_the_edited_omega_turned_the_drum(edited_run):
    """The drum wall turned at the edited rate: theta = omega (steps since rotation) dt at the end."""
    ran = json.loads((edited_run / DECK_VALUES_FILE).read_text())
    probe = json.loads((edited_run / "theta.json").read_text())
    assert probe["step"] == ran["settle_steps"] + ran["run_steps"]
    assert probe["theta"] == pytest.approx(np.pi * ran["run_steps"] * ran["dt"], rel=1e-9)
