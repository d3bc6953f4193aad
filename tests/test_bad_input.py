"""Bad input through the real command line: one line naming the parameter, exit code 2, nothing
written (issue 13). One case per class of bad input: non-finite and huge numbers, booleans for
numbers, sizes beyond driver/limits.py, settings that cannot give a result, bad --out, bad files,
and the bounded `study plan`. No simulation runs here."""

from __future__ import annotations

import hashlib
import os
import time
from pathlib import Path

import pytest

from driver import limits

ALIAS_BOMB = "".join(f"{c}: &{c} [{', '.join([f'*{p}'] * 9) if p else ', '.join(['1'] * 9)}]\n"
                     for p, c in zip([None, "a", "b", "c", "d", "e", "f"], "abcdefg"))


def snapshot(folder: Path) -> dict[str, str]:
    """Every file and folder below `folder` with a hash of its content."""
    out = {}
    for root, dirs, files in os.walk(folder):
        for name in dirs:
            out[os.path.relpath(Path(root) / name, folder) + "/"] = ""
        for name in files:
            path = Path(root) / name
            out[os.path.relpath(path, folder)] = hashlib.sha256(path.read_bytes()).hexdigest()
    return out


def prepare(folder: Path) -> None:
    """Things bad input must not touch: a file, a finished-looking run, input files."""
    (folder / "notes.txt").write_text("mine\n")
    (folder / "done").mkdir()
    (folder / "done" / "summary.json").write_text("{}\n")
    (folder / "dup.yaml").write_text("omega_rpm: 20\nbond: 1\nomega_rpm: 30\n")
    (folder / "bomb.yaml").write_text(ALIAS_BOMB)
    (folder / "recursive.yaml").write_text("a: &a [1, *a]\n")
    (folder / "big.yaml").write_text("omega_rpm: 20\n" + "#" * (limits.MAX_INPUT_BYTES + 10) + "\n")


CASES = [
    # (scenario and arguments, the parameter the one line must name, the class tested through a subprocess)
    # non-finite numbers: refused by the finite check of every field (config.Bounded)
    (["drum", "--set", "q_max=inf"], "q_max", "non-finite"),
    (["drum", "--set", "mu=inf"], "mu", ""),
    (["drum", "--set", "gravity=.inf"], "gravity", ""),
    (["drum", "--set", "run_time=inf"], "run_time", ""),
    (["drum", "--set", "steps_per_contact=inf"], "steps_per_contact", ""),
    (["drum", "--set", "drum_radius=inf"], "drum_radius", ""),
    (["drum", "--set", "coulomb_cutoff=inf"], "coulomb_cutoff", ""),
    (["drum", "--set", "patch_softening=inf"], "patch_softening", ""),
    (["drum", "--set", "dq=inf", "--set", "q_max=inf"], "dq", ""),
    (["recoater", "--set", "gap=nan"], "gap", ""),
    (["recoater", "--set", "layer_thickness=nan"], "layer_thickness", ""),
    (["recoater", "--set", "speed=inf"], "speed", ""),
    (["tube", "--set", "time_limit=inf"], "time_limit", ""),
    # huge numbers: beyond the physical range of the field
    (["drum", "--set", "q_max=1e300"], "q_max", "huge"),
    (["drum", "--set", "run_time=1e308"], "run_time", ""),
    (["drum", "--set", "density=1e308"], "density", ""),
    (["drum", "--set", "n_grains=1000000000000"], "n_grains", ""),
    (["drum", "--set", "q_max=1e-6", "--set", "dq=1e-15"], "q_max", ""),       # 1e9 quanta per patch
    # lengths below their physical lower bounds (areas of 1e-300 m underflow to 0: ZeroDivisionError before)
    (["drum", "--set", "drum_radius=1e-300"], "drum_radius = '1e-300': must be greater than or equal to 0.0001",
     "tiny length"),
    (["drum", "--preset", "cohesion2d", "--set", "drum_radius=1e-200"], "drum_radius = '1e-200'", ""),
    (["drum", "--set", "width=1e-300"], "width = '1e-300'", ""),
    (["recoater", "--set", "radius=1e-300"], "radius = '1e-300': must be greater than or equal to 0.000001", ""),
    (["tube", "--set", "radius=1e-300"], "radius = '1e-300'", ""),
    (["tube", "--set", "tube_radius=1e-300", "--set", "radius=1e-6"], "tube_radius = '1e-300'", ""),
    (["drum", "--preset", "granular3d", "--set", "fill=5e-324"], "fill = 4.94e-324 with n_grains = 2000: gives "
     "grains of radius 0 m, below the smallest of 1e-06 m", ""),
    (["recoater", "--set", "speed=5e-324"], "speed = '5e-324': must be greater than or equal to 0.000001", ""),
    # booleans are not numbers; an empty preset is not the default
    (["drum", "--set", "n_grains=true"], "n_grains", "boolean"),
    (["tube", "--set", "seed=false"], "seed", ""),
    (["drum", "--preset", ""], "--preset", "empty preset"),
    # sizes computed before anything is allocated (driver/limits.py)
    (["drum", "--preset", "cohesion2d", "--set", "drum_radius=10"], "drum_radius", "lattice cells"),
    (["drum", "--preset", "granular3d", "--set", "radius=0.0001", "--set", "n_grains=null"], "n_grains", "grain count"),
    (["tube", "--set", "tube_radius=0.9"], "tube_radius", ""),
    (["recoater", "--set", "length=100000"], "length", ""),
    (["drum", "--preset", "cohesion2d", "--set", "k_n=1e9", "--set", "steps_per_contact=1000"], "run_time", "steps"),
    (["drum", "--set", "settle_time=10000"], "settle_time", "settling steps"),
    # durations shorter than one time step (the deck counts whole steps)
    (["drum", "--set", "settle_time=1e-300"], "settle_time", "sub-step"),
    (["drum", "--set", "transient_time=1e-9"], "transient_time", ""),
    (["tube", "--set", "rest_window=1e-300"], "rest_window", ""),
    (["recoater", "--set", "rest_time=1e-9"], "rest_time", ""),
    # a recoater too long in steps: the message names the phase that makes the steps, not n_layers
    (["recoater", "--set", "speed=1e-6"], "speed = 1e-06: gives time steps", ""),
    (["recoater", "--set", "fill_time=1e4"], "fill_time = 10000.0: gives time steps", ""),
    # more digits than Python converts to an integer: still the range
    (["drum", "--set", "seed=" + "9" * 5000], "must be an integer, in [1, 2147483647]", ""),
    # a charged wall of more patches than fix tribo/wall numbers (it would overflow an int)
    (["drum", "--preset", "tribo-wall", "--set", "wall_patch_area=1e-30"], "wall_patch_area", "wall patches"),
    (["tube", "--set", "wall_patch_area=1e-30"], "wall_patch_area", ""),
    # more patches on a large grain than fix tribo/patch places (its per-atom arrays are that wide)
    (["drum", "--preset", "tribo-bi", "--set", "n_patches=1000", "--set", "size_ratio=2.1",
      "--set", "n_grains=30"],
     "n_patches = 1000: with size_ratio = 2.1 gives the large grains patches: 4,410", ""),
    # patch-force work (grains x steps x patch pairs x reach, driver/limits.py patch_work_scale) beyond the limit,
    # in every scenario with patch forces
    (["drum", "--set", "n_patches=1000", "--set", "coulomb_cutoff=10"],
     "n_patches = 1000, coulomb_cutoff = 10 d: with 100 grains and", "patch work"),
    (["drum", "--preset", "tribo-bi", "--set", "n_patches=400", "--set", "coulomb_cutoff=4"], "n_patches = 400", ""),
    (["tube", "--set", "n_patches=1000", "--set", "coulomb_cutoff=2"], "n_patches = 1000, coulomb_cutoff = 2 d", ""),
    (["recoater", "--preset", "tribo", "--set", "n_patches=200"], "n_patches = 200, coulomb_cutoff = 1 d", ""),
    # settings that cannot give a result, refused before the run
    (["drum", "--set", "dump_interval=10"], "dump_interval", "no result"),
    (["tube", "--set", "thermo_interval=5"], "thermo_interval", ""),
    # a drum bed too shallow for a free surface (no angle of repose): the fewest grains of this radius that make one
    (["drum", "--preset", "cohesion2d", "--set", "n_grains=3"],
     "n_grains = 3, fill = 0.00146: too shallow a bed for a free surface", "bed too small"),
    (["drum", "--preset", "cohesion2d", "--set", "n_grains=10"], "fill >= 0.0288, i.e. n_grains >= 60 grains of this radius", ""),
    (["drum", "--set", "n_grains=1"], "n_grains = 1, fill = 0.00333: too shallow a bed", ""),
    (["drum", "--preset", "tribo-bi", "--set", "n_grains=4"], "n_grains >= 16 grains", ""),
    (["drum", "--preset", "granular3d", "--set", "fill=0.01"], "n_grains = 2000, fill = 0.01: too shallow a bed", ""),
    (["tube", "--set", "time_limit=0.05", "--set", "dump_interval=5", "--set", "thermo_interval=0.01"],
     "dump_interval", ""),
    # input files: duplicate keys, alias bombs, recursion, size
    (["drum", "--config", "dup.yaml"], "--config", "duplicate key"),
    (["drum", "--config", "bomb.yaml"], "--config", "alias bomb"),
    (["drum", "--config", "recursive.yaml"], "--config", ""),
    (["drum", "--config", "big.yaml"], "--config", ""),
    # bad --out, checked before MPI or LAMMPS start
    (["drum", "--out", ""], "--out", ""),
    (["drum", "--out", "."], "--out", "out dot"),
    (["drum", "--out", ".."], "--out", ""),
    (["drum", "--out", "notes.txt"], "--out", ""),
    (["drum", "--out", "notes.txt/run"], "--out", "out parent file"),
    (["drum", "--out", "x" * 300], "--out", ""),
    (["drum", "--out", "new\nline"], "--out", ""),
    (["drum", "--out", "done"], "--out", "out finished"),
    # the command line itself
    (["drum", "--bogus", "mu=1"], "unrecognized arguments", "argument"),
    # a parameter or an option given twice: refused, not the last silently winning
    (["drum", "--set", "seed=5", "--set", "seed=6"], "seed is already set to 5", "given twice"),
    (["drum", "--preset", "granular2d", "--preset", "cohesion2d"], "--preset: given twice", ""),
    (["drum", "--out", "a", "--out", "b"], "--out: given twice", ""),
    # Coulomb keywords the styles would refuse (checked by their own parser, parse_coulomb): a
    # screening length or softening that underflows to a subnormal number in the deck
    (["drum", "--preset", "tribo-mono", "--set", "screening=screened", "--set", "debye_length=1e-320"],
     "debye_length", "coulomb keywords"),
    (["drum", "--preset", "tribo-mono", "--set", "patch_softening=1e-320"], "patch_softening", ""),
    (["drum", "--preset", "tribo-wall", "--set", "wall_softening=1e-320"], "wall_softening", ""),
    (["recoater", "--preset", "tribo", "--set", "wall_softening=1e-320"], "wall_softening", ""),
]


def run_main(capsys, monkeypatch, folder: Path, args: list[str]) -> tuple[int, str]:
    """The driver's command line in this process, in `folder` (the same code path, without the
    interpreter start-up of a subprocess); returns (exit code, stderr)."""
    from driver.cli import main

    monkeypatch.chdir(folder)
    try:
        code = main(args)
    except SystemExit as exc:  # argparse (--help, usage errors)
        code = exc.code
    captured = capsys.readouterr()
    print(captured.out, end="")  # stdout stays readable by the caller
    return code, captured.err


def with_out(args: list[str]) -> list[str]:
    return args if "--out" in args else [*args, "--out", "run"]


# one case of each class through the real command line (a subprocess `python -m driver ...`)
CLASSES = [(args, name, label) for args, name, label in CASES if label]


@pytest.mark.parametrize("args, name, label", CLASSES, ids=[label for _, _, label in CLASSES])
def test_bad_input_through_the_cli_gives_one_line_exit_2_and_writes_nothing(driver_cli, tmp_path, args, name, label):
    prepare(tmp_path)
    before = snapshot(tmp_path)
    proc = driver_cli(*with_out(args), timeout=120)
    assert proc.returncode == 2, proc.stdout + proc.stderr
    assert proc.stderr.startswith("error: ") and proc.stderr.count("\n") == 1, proc.stderr
    assert name in proc.stderr and "Traceback" not in proc.stderr, proc.stderr
    assert snapshot(tmp_path) == before  # nothing written, nothing touched (no run folder, no runs/)


@pytest.mark.parametrize("args, name, label", CASES, ids=[" ".join(a)[:60] for a, _, _ in CASES])
def test_every_bad_input_gives_one_line_naming_it_and_writes_nothing(capsys, monkeypatch, tmp_path, args, name,
                                                                     label):
    prepare(tmp_path)
    before = snapshot(tmp_path)
    code, err = run_main(capsys, monkeypatch, tmp_path, with_out(args))
    assert code == 2, err
    assert err.startswith("error: ") and err.count("\n") == 1, err
    assert name in err, err
    assert snapshot(tmp_path) == before


def test_the_error_names_the_range_and_the_limit(capsys, monkeypatch, tmp_path):
    code, err = run_main(capsys, monkeypatch, tmp_path, ["drum", "--set", "q_max=inf", "--out", "run"])
    assert err.strip() == "error: q_max = 'inf': must be a finite number, in (0, 1e-06] [C]"
    code, err = run_main(capsys, monkeypatch, tmp_path, ["drum", "--preset", "cohesion2d", "--set", "drum_radius=10"])
    assert code == 2 and f"{limits.MAX_SITES:,}" in err and "driver/limits.py" in err


def test_a_derived_number_in_a_message_has_a_few_digits(capsys, monkeypatch, tmp_path):
    """The fill of grains too large for the drum, once printed with all its digits (~300 for width=1e-300)."""
    code, err = run_main(capsys, monkeypatch, tmp_path, ["drum", "--set", "drum_radius=1e-4", "--set", "width=1e-4",
                                                         "--out", "run"])
    assert code == 2 and "fill 1.78e+06 of the drum: must be < 1" in err, err


def test_help_shows_every_numeric_range(capsys, monkeypatch, tmp_path):
    from driver.config import range_text
    from driver.scenarios import SCENARIOS

    for scenario in SCENARIOS.values():
        code, _ = run_main(capsys, monkeypatch, tmp_path, [scenario.name, "--help"])
        assert code == 0
    text = capsys.readouterr().out  # run_main keeps stdout: all three help texts
    for scenario in SCENARIOS.values():
        section = text.split(f"usage: python -m driver {scenario.name} ")[1]
        for name, info in scenario.schema.model_fields.items():
            interval = range_text(info)
            if interval:
                line = next(row for row in section.splitlines() if row.startswith(f"  {name} "))
                assert f"range {interval}" in line, (name, line)


def test_every_numeric_parameter_has_a_range():
    """The schemas refuse a numeric field without both bounds when the class is defined."""
    from driver.config import Bounded, field, value_range
    from driver.scenarios import SCENARIOS

    for scenario in SCENARIOS.values():
        for name, info in scenario.schema.model_fields.items():
            if info.annotation in (int, float, int | None, float | None):
                lower, upper = value_range(info)
                assert lower is not None and upper is not None, name
    with pytest.raises(TypeError, match="needs a lower and an upper bound"):
        class Unbounded(Bounded):  # noqa: F841
            x: float = field(1.0, "m", "no upper bound", gt=0)


def test_the_patch_work_error_names_every_parameter_and_the_limit(driver_cli, tmp_path):
    proc = driver_cli("drum", "--set", "n_patches=1000", "--set", "coulomb_cutoff=10", "--out", "big", timeout=120)
    assert proc.returncode == 2 and proc.stderr.count("\n") == 1, proc.stderr
    for word in ("n_patches = 1000", "coulomb_cutoff = 10 d", "100 grains", "steps", "patch-force work",
                 f"limit of {limits.MAX_PATCH_WORK:,.0f}", "fewer n_grains", "a shorter run_time"):
        assert word in proc.stderr, (word, proc.stderr)
    assert not (tmp_path / "big").exists()


def patch_work(scenario, params) -> float:
    """grains x steps x patch_work_scale of a resolved run, as the run-size limit counts it (0 without patch forces)."""
    from driver.scenarios import run_counts
    from driver.tribo import has_patch_forces

    grains, steps = run_counts(scenario, params, scenario.module.derived(params))
    return grains * steps * limits.patch_work_scale(params) if has_patch_forces(params) else 0.0


def test_every_preset_and_study_is_well_inside_the_patch_work_limit():
    """A tenth of MAX_PATCH_WORK at most: every preset, every run of every study file (and of its quick variant)."""
    import importlib

    from driver.scenarios import SCENARIOS
    from driver.study.spec import load_study

    plan = importlib.import_module("driver.study.plan")
    assert plan.patch_work_scale is limits.patch_work_scale  # the planner's cost model is the limit's
    works = {f"{s.name} --preset {name}": patch_work(s, s.resolve(s.preset(name)))
             for s in SCENARIOS.values() for name in s.presets}
    studies = sorted((Path(__file__).resolve().parents[1] / "studies").glob("*.yaml"))
    assert len(studies) >= 10
    for path in studies:
        for quick in (False, True):
            study = load_study(path, quick=quick)
            works[f"{path.name}{' --quick' if quick else ''}"] = max(
                patch_work(study.scenario, study.scenario.resolve(run.request)) for run in study.runs)
    assert max(works.values()) > 0  # the patch forces are counted
    too_close = {name: f"{work:.3g}" for name, work in works.items() if work > limits.MAX_PATCH_WORK / 10}
    assert not too_close, too_close


# ----------------------------------------------------------------------------- bounded `study plan`

STUDY = """\
study: huge
scenario: drum
preset: granular2d
base: {n_grains: 100, drum_radius: 0.02, settle_time: 0.1, run_time: 0.3, transient_time: 0.1}
repeats: 1
"""


@pytest.mark.parametrize("tail, words", [
    # a 10^9-point grid of three axes of 1000 values: counted (1000 x 1000 x 1000) before expansion
    ("sweep:\n  omega_rpm: {start: 1, stop: 60, num: 1000}\n  mu: {start: 0.1, stop: 0.9, num: 1000}\n"
     "  bond: {start: 0, stop: 2, num: 1000}\n", ["1,000,000,000 runs", f"limit of {limits.MAX_STUDY_RUNS:,}"]),
    ("sweep:\n  omega_rpm: {start: 1, stop: 60, num: 1.0e+9}\n", ["1,000,000,000 values", f"{limits.MAX_STUDY_RUNS:,}"]),
    ("sweep:\n  omega_rpm: {start: 1, stop: 60, step: 1.0e-12}\n", ["values, more than the limit"]),
    ("sweep:\n  omega_rpm: [20, 40]\n" + ALIAS_BOMB, ["expands to more than", f"{limits.MAX_YAML_NODES:,}"]),
], ids=["grid-1e9", "num-1e9", "step-1e-12", "alias-bomb"])
def test_study_plan_is_bounded(capsys, monkeypatch, tmp_path, tail, words):
    path = tmp_path / "huge.yaml"
    path.write_text(STUDY + tail)
    t0 = time.perf_counter()
    code, err = run_main(capsys, monkeypatch, tmp_path, ["study", str(path), "plan"])
    assert time.perf_counter() - t0 < 5  # refused at once, not after expanding
    assert code == 2, err
    assert err.startswith(f"error: {path}:") and "Traceback" not in err
    for word in words:
        assert word in err, err
    assert not (tmp_path / "runs").exists()


@pytest.mark.parametrize("action, extra, words", [
    ("run", ["--jobs", "0"], "--jobs: '0': must be an integer from 1 to 1024"),
    ("run", ["--jobs", "-3"], "--jobs: '-3'"),
    ("run", ["--jobs", "100000"], "--jobs: '100000'"),
    ("submit", ["--dry-run"], "wall_time '0:00:00': must be longer than 0"),
    ("plan", ["--results", ""], "--results: '': must name a folder"),
    ("plan", [], "results = '': must name a folder"),
], ids=["jobs-0", "jobs-negative", "jobs-huge", "wall-time-0", "results-option-empty", "results-key-empty"])
def test_study_jobs_wall_time_and_results_are_checked(capsys, monkeypatch, tmp_path, action, extra, words):
    path = tmp_path / "s.yaml"
    tail = {"submit": "cluster: {wall_time: '0:00:00'}\n", "plan": "results: ''\n" if not extra else ""}
    path.write_text(STUDY + "sweep:\n  omega_rpm: [20, 40]\n" + tail.get(action, ""))
    code, err = run_main(capsys, monkeypatch, tmp_path, ["study", str(path), action, *extra])
    assert code == 2, err
    assert err.startswith("error: ") and words in err.splitlines()[0] and "Traceback" not in err, err
    assert not (tmp_path / "runs").exists()


def test_a_study_of_unbounded_patch_work_is_refused_by_plan_and_render_only(driver_cli, tmp_path):
    """The planner estimated this study's one run at tens of millions of hours, and plan accepted it."""
    path = tmp_path / "flow.yaml"
    path.write_text("study: flow\nscenario: drum\npreset: tribo-flow\n"
                    "base: {n_patches: 1000, coulomb_cutoff: 10, run_time: 1000}\nsweep: {omega_rpm: [30]}\n")
    proc = driver_cli("study", str(path), "plan", timeout=120)
    assert proc.returncode == 2 and "Traceback" not in proc.stderr, proc.stderr
    assert f"{path}:4: n_patches = 1000, coulomb_cutoff = 10 d: with 800 grains" in proc.stderr, proc.stderr
    proc = driver_cli("drum", "--preset", "tribo-flow", "--set", "n_patches=1000", "--set", "coulomb_cutoff=10",
                      "--set", "run_time=1000", "--render-only", "--out", "deck", timeout=120)
    assert proc.returncode == 2 and proc.stderr.count("\n") == 1 and "patch-force work" in proc.stderr, proc.stderr
    assert not (tmp_path / "deck").exists() and not (tmp_path / "runs").exists()


def test_a_1e9_point_study_is_refused_quickly_through_the_cli(driver_cli, tmp_path):
    path = tmp_path / "huge.yaml"
    path.write_text(STUDY + "sweep:\n" + "".join(f"  {name}: {{start: 0.1, stop: 0.9, num: 1000}}\n"
                                                  for name in ("mu", "restitution", "kt_ratio")))
    t0 = time.perf_counter()
    proc = driver_cli("study", str(path), "plan", timeout=60)
    assert time.perf_counter() - t0 < 30  # start-up included, on a loaded machine
    assert proc.returncode == 2 and "1,000,000,000 runs" in proc.stderr and f"{limits.MAX_STUDY_RUNS:,}" in proc.stderr
    assert "Traceback" not in proc.stderr and not (tmp_path / "runs").exists()


def test_study_file_duplicate_keys_and_recursive_aliases_are_refused(capsys, monkeypatch, tmp_path):
    path = tmp_path / "s.yaml"
    path.write_text(STUDY + "sweep:\n  omega_rpm: [20, 40]\n  omega_rpm: [30]\n")
    code, err = run_main(capsys, monkeypatch, tmp_path, ["study", str(path), "plan"])
    assert code == 2 and "duplicate key 'omega_rpm'" in err
    path.write_text(STUDY + "sweep:\n  omega_rpm: &a [20, *a]\n")
    code, err = run_main(capsys, monkeypatch, tmp_path, ["study", str(path), "plan"])
    assert code == 2 and "recursive YAML alias" in err and "Traceback" not in err


def test_render_only_warns_of_a_deck_whose_run_analyze_would_refuse(capsys, monkeypatch, tmp_path):
    """--render-only skips the analysis checks (a deck for speed runs or hand edits) but says so."""
    code, err = run_main(capsys, monkeypatch, tmp_path, ["drum", "--render-only", "--out", "deck",
                                                         "--set", "dump_interval=10"])
    assert code == 0 and (tmp_path / "deck" / "in.drum.lmp").is_file()
    assert err.startswith("warning: dump_interval = 10") and err.count("\n") == 1 and "analyze" in err, err
    code, err = run_main(capsys, monkeypatch, tmp_path, ["drum", "--render-only", "--no-analysis", "--out", "deck2",
                                                         "--set", "dump_interval=10"])
    assert code == 0 and err == "", err
