"""Parameter studies (driver/study.py): study files, expansion, errors, batch scripts, theory, plots.

No simulation runs here (see test_study_run.py and test_study_slurm.py); every expectation is
computed in the test from the definitions (counts of the sweep, the model equations).
"""

from __future__ import annotations

import json
import math
import subprocess
import textwrap
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from driver.study_spec import StudyError, derive_seed, load_study

REPO = Path(__file__).resolve().parents[1]
STUDIES = REPO / "studies"

TINY = """\
study: tiny
scenario: drum
preset: granular2d
base:
  n_grains: 100
  drum_radius: 0.02
  settle_time: 0.1
  run_time: 0.3
  transient_time: 0.1
sweep:
  omega_rpm: [20, 40]
repeats: 2
"""


def cli(capsys, *args: str) -> tuple[int, str, str]:
    """The driver's command line in this process (fast); returns (exit code, stdout, stderr)."""
    from driver.cli import main

    code = main(list(args))
    out = capsys.readouterr()
    return code, out.out, out.err


def write(tmp_path: Path, text: str, name: str = "study.yaml") -> Path:
    path = tmp_path / name
    path.write_text(textwrap.dedent(text))
    return path


def line_of(path: Path, needle: str) -> int:
    return next(i for i, line in enumerate(path.read_text().splitlines(), 1) if needle in line)


# ----------------------------------------------------------------------------- shipped studies

@pytest.mark.parametrize("name, points, repeats", [
    ("cohesion_drum2d", 6 + 3 + 3, 5), ("tribo_drum3d", 7 + 3 + 2 + 4, 3), ("saturation", 11 * 2, 3)])
def test_shipped_studies_pass_plan_full_and_quick(capsys, tmp_path, name, points, repeats):
    path = STUDIES / f"{name}.yaml"
    study = load_study(path)
    assert len(study.runs) == points * repeats and study.n_points == points
    code, out, err = cli(capsys, "study", str(path), "plan", "--results", str(tmp_path / "res"))
    assert code == 0, err
    assert f"{points * repeats} runs = {points} points x {repeats} repeats" in out
    assert "core-hours" in out and len(out.splitlines()) == points * repeats + 4  # one line per run
    assert not (tmp_path / "res").exists()  # plan writes nothing
    code, out, err = cli(capsys, "study", str(path), "plan", "--quick", "--results", str(tmp_path / "res"))
    assert code == 0, err
    assert len(load_study(path, quick=True).runs) <= 8


def test_cohesion_study_spans_the_asked_ranges():
    study = load_study(STUDIES / "cohesion_drum2d.yaml")
    values = lambda k: sorted({r.swept[k] for r in study.runs})  # noqa: E731
    assert values("bond")[0] == 0 and values("bond")[-1] == 4
    assert values("omega_rpm") == [10, 30, 50, 70]
    assert values("mu")[0] == 0.1 and values("mu")[-1] == 0.9


def test_tribo_study_keeps_the_fill_and_the_q_max_to_dq_ratio():
    study = load_study(STUDIES / "tribo_drum3d.yaml")
    radii = sorted({r.resolved["radius"] for r in study.runs})
    assert radii[-1] == pytest.approx(2 * radii[0])
    assert {round(r.resolved["fill"], 12) for r in study.runs} == {0.5}
    counts = {r.resolved["radius"]: r.resolved["n_grains"] for r in study.runs}
    assert abs(counts[radii[0]] - 800) <= 5  # 800 grains at R_0 (README.md "The rotating drum", preset tribo-flow)
    assert [r.resolved["q_max"] / r.resolved["dq"] for r in study.runs] == pytest.approx([10.0] * len(study.runs))
    assert all(r.resolved["tribo"] and r.resolved["n_patches"] == 8 for r in study.runs)
    assert {r.resolved["p"] for r in study.runs} >= {0.0, 1.0}


# ----------------------------------------------------------------------------- expansion

def test_grid_zip_and_points_multiply(tmp_path):
    path = write(tmp_path, TINY.replace("  omega_rpm: [20, 40]\n", """\
  omega_rpm: {start: 10, stop: 70, num: 4}
  zip:
    mu: [0.3, 0.6]
    restitution: [0.8, 0.9]
  points:
    - {kt_ratio: 0.25, mu_roll: 0.01}
    - {kt_ratio: 0.3, mu_roll: 0.02}
    - {kt_ratio: 0.35, mu_roll: 0.03}
"""))
    study = load_study(path)
    assert len(study.runs) == 4 * 2 * 3 * 2
    assert sorted({r.swept["omega_rpm"] for r in study.runs}) == [10, 30, 50, 70]
    pairs = {(r.swept["mu"], r.swept["restitution"]) for r in study.runs}
    assert pairs == {(0.3, 0.8), (0.6, 0.9)}  # zipped, not crossed
    assert study.zip_partners("mu") == ["mu", "restitution"]
    assert len({r.run_id for r in study.runs}) == len(study.runs)


def test_seeds_are_distinct_deterministic_and_stable_when_points_are_added(tmp_path):
    study = load_study(write(tmp_path, TINY))
    seeds = [r.seed for r in study.runs]
    assert len(set(seeds)) == len(seeds) and all(1 <= s < 2**31 for s in seeds)
    again = load_study(write(tmp_path, TINY, "copy.yaml"))
    assert [r.run_id for r in again.runs] == [r.run_id for r in study.runs]
    bigger = load_study(write(tmp_path, TINY.replace("[20, 40]", "[20, 30, 40]").replace("repeats: 2", "repeats: 3"),
                              "bigger.yaml"))
    assert {r.run_id for r in study.runs} <= {r.run_id for r in bigger.runs}
    point = {**study.settings.base, "omega_rpm": 20}
    assert study.runs[1].seed == derive_seed(study.settings.base_seed, point, 1)
    other_base = load_study(write(tmp_path, TINY + "base_seed: 99\n", "b.yaml"))
    assert not {r.seed for r in other_base.runs} & set(seeds)


def test_request_file_reproduces_the_run_exactly(tmp_path):
    from driver.config import build, load_file
    from driver.study import prepare_run

    study = load_study(write(tmp_path, TINY))
    run = study.runs[3]
    folder = prepare_run(study, run, tmp_path / "res")
    params = build(study.scenario.schema, load_file(folder / "request.yaml")).resolved()
    derived = study.scenario.module.derived(params)
    assert {"scenario": "drum", **params.model_dump(), **derived} == run.resolved
    assert json.loads((folder / "point.json").read_text())["seed"] == run.seed == params.seed


def test_toml_study_files_work_too(tmp_path):
    path = write(tmp_path, """\
        study = "tiny-toml"
        scenario = "drum"
        preset = "granular2d"
        repeats = 2
        [base]
        n_grains = 100
        drum_radius = 0.02
        [sweep]
        omega_rpm = [20, 40]
        mu = [0.5, -1.0]
        """, "study.toml")
    with pytest.raises(StudyError) as err:
        load_study(path)
    assert f"{path}:{line_of(path, 'mu = ')}:" in str(err.value) and "mu = -1.0" in str(err.value)
    load_study(write(tmp_path, path.read_text().replace("-1.0", "0.9"), "ok.toml"))


# ----------------------------------------------------------------------------- bad input

@pytest.mark.parametrize("edit, needle, reason", [
    (lambda t: t.replace("repeats: 2", "repeat: 2"), "repeat:", "unknown key 'repeat'"),
    (lambda t: t.replace("  omega_rpm: [20, 40]\n", "  omega_rpm: []\n"), "omega_rpm: []", "empty list"),
    (lambda t: t.replace("  omega_rpm: [20, 40]\n", ""), "sweep:", "sweep: empty"),
    (lambda t: t.replace("  omega_rpm: [20, 40]\n", "  omega_rmp: [20, 40]\n"), "omega_rmp",
     "unknown parameter 'omega_rmp' for drum"),
    (lambda t: t.replace("  n_grains: 100\n", "  n_grain: 100\n"), "n_grain:", "unknown parameter 'n_grain'"),
    (lambda t: t.replace("  omega_rpm: [20, 40]\n", "  omega_rpm:\n    - 20\n    - -5\n"), "- -5",
     "omega_rpm = -5: must be greater than or equal to 0"),
    (lambda t: t.replace("  n_grains: 100\n", "  n_grains: 100000\n"), "n_grains: 100000", "must be < 1"),
    (lambda t: t.replace("repeats: 2", "repeats: 0"), "repeats: 0", "greater than or equal to 1"),
    (lambda t: t.replace("scenario: drum", "scenario: drums"), "scenario:", "unknown scenario 'drums'"),
    (lambda t: t + "cluster: {wall_time: 3h}\n", "cluster:", "wall_time"),
    (lambda t: t + "cluster:\n  partiton: short\n", "partiton", "unknown key 'cluster.partiton'; allowed: scheduler"),
    (lambda t: t.replace("  omega_rpm: [20, 40]\n", "  omega_rpm: 20\n"), "omega_rpm: 20", "a single value"),
    (lambda t: t.replace("  omega_rpm: [20, 40]\n", "  zip: {mu: [0.1, 0.2], kt_ratio: [0.3]}\n"), "zip:",
     "differ in length"),
    (lambda t: t.replace("  omega_rpm: [20, 40]\n", "  seed: [1, 2]\n"), "seed: [1, 2]", "not sweepable"),
    (lambda t: t.replace("  omega_rpm: [20, 40]\n", "  n_grains: [50, 60]\n"), "n_grains: [50",
     "both in base"),
    # a 2D drum without tribocharging: its points would differ only in their seeds
    (lambda t: t.replace("  omega_rpm: [20, 40]\n", "  size_ratio: [1.5, 2]\n"), "size_ratio: [1.5",
     "size_ratio: swept, but it has no effect at any point (needs bidisperse = true)"),
    (lambda t: t.replace("  omega_rpm: [20, 40]\n", "  p: [0.2, 0.8]\n"), "p: [0.2", "needs tribo = true"),
])
def test_bad_study_files_are_rejected_at_plan_with_file_and_line(capsys, tmp_path, edit, needle, reason):
    path = write(tmp_path, edit(TINY))
    for action in ("plan", "submit", "run"):
        code, out, err = cli(capsys, "study", str(path), action, "--results", str(tmp_path / "res"))
        assert code == 2, out + err
        assert f"{path}:{line_of(path, needle)}:" in err, err
        assert reason in err, err
        assert "nothing was run or submitted" in err
    assert not (tmp_path / "res").exists()


def test_the_command_line_reports_a_bad_file_on_stderr_with_exit_2(driver_cli, tmp_path):
    path = write(tmp_path, TINY.replace("  omega_rpm: [20, 40]\n", "  omega_rpm: [20, -40]\n"))
    out = driver_cli("study", str(path), "submit", "--results", str(tmp_path / "res"))
    assert out.returncode == 2 and out.stderr.startswith(f"error: {path}:{line_of(path, '-40')}: omega_rpm = -40")
    assert not (tmp_path / "res").exists()


def test_points_that_are_one_run_once_validated_are_refused_with_one_line(driver_cli, tmp_path):
    """40, "4e1" and 40.0 were three runs of the same parameters (their seeds hash the written values)."""
    path = write(tmp_path, TINY.replace("  omega_rpm: [20, 40]\n", '  omega_rpm: [40, "4e1", 40.0, 20]\n'))
    out = driver_cli("study", str(path), "plan")
    assert out.returncode == 2 and "Traceback" not in out.stderr, out.stderr
    errors = [line for line in out.stderr.splitlines() if "same run" in line]
    assert errors == [f"error: {path}:{line_of(path, '4e1')}: sweep: points 0, 1, 2 are the same run once validated "
                      "(omega_rpm = 40.0; as written: omega_rpm=40 / omega_rpm='4e1' / omega_rpm=40.0); "
                      "give each point once"], out.stderr
    zipped = TINY.replace("  omega_rpm: [20, 40]\n", '  zip: {omega_rpm: [20, 20], mu: [0.5, "5e-1"]}\n')
    with pytest.raises(StudyError, match="points 0, 1 are the same run once validated"):
        load_study(write(tmp_path, zipped, "zipped.yaml"))
    load_study(write(tmp_path, TINY.replace("  omega_rpm: [20, 40]\n", '  omega_rpm: [40, "4.5e1"]\n'), "ok.yaml"))


def test_a_parameter_in_effect_at_some_points_may_be_swept(tmp_path):
    points = ("  points:\n    - {bidisperse: false, size_ratio: 1.0}\n"
              "    - {bidisperse: true, size_ratio: 1.2}\n")
    study = load_study(write(tmp_path, TINY.replace("  omega_rpm: [20, 40]\n", points)))
    assert [r.swept["size_ratio"] for r in study.runs] == [1.0, 1.0, 1.2, 1.2]


def test_every_bad_point_is_reported_once(tmp_path):
    path = write(tmp_path, TINY.replace("  omega_rpm: [20, 40]\n", "  mu:\n    - -1\n    - 0.5\n    - -2\n"))
    with pytest.raises(StudyError) as err:
        load_study(path)
    lines = str(err.value).splitlines()
    assert len(lines) == 2  # two bad values, their repeats not repeated
    assert lines[0].startswith(f"{path}:{line_of(path, '- -1')}:") and lines[1].startswith(f"{path}:{line_of(path, '- -2')}:")


def test_quick_overrides_base_and_sweep(tmp_path):
    path = write(tmp_path, TINY + "quick:\n  base: {n_grains: 80}\n  sweep: {omega_rpm: [30]}\n  repeats: 1\n")
    study = load_study(path, quick=True)
    assert len(study.runs) == 1 and study.runs[0].resolved["n_grains"] == 80
    assert study.runs[0].resolved["drum_radius"] == 0.02  # the rest of base kept
    assert study.results_dir().name.endswith("-quick")
    with pytest.raises(StudyError, match="no `quick:`"):
        load_study(write(tmp_path, TINY, "noquick.yaml"), quick=True)
    bad = write(tmp_path, TINY + "quick:\n  sweep: {omega_rpm: [-3]}\n", "badquick.yaml")
    with pytest.raises(StudyError) as err:
        load_study(bad, quick=True)
    assert f"{bad}:{line_of(bad, '[-3]')}:" in str(err.value)


# ----------------------------------------------------------------------------- cost

def test_plan_cost_comes_from_the_benchmark_figures(tmp_path):
    from driver.study import RUN_OVERHEAD_SECONDS, run_rate, run_seconds

    run = load_study(write(tmp_path, TINY)).runs[0]
    cases = {"drum2d_plain": {"1": {"atom_steps_per_second": 2.0e6}}}
    rate, origin = run_rate(run, 1, cases)
    assert rate == 2.0e6 and "benchmarks:drum2d_plain/1" in origin
    steps = run.resolved["settle_steps"] + run.resolved["run_steps"]
    assert run_seconds(run, 1, cases) == pytest.approx(RUN_OVERHEAD_SECONDS + 100 * steps / 2.0e6)
    assert run_rate(run, 2, cases)[0] == 4.0e6  # ideal scaling beyond the measured ranks
    assert run_rate(run, 1, {})[1].startswith("default")


def test_plan_cost_grows_with_the_patch_pairs(tmp_path):
    """A tribocharged run's estimate follows its patch work: n_patches^2 and the reach of the cut-off
    against the benchmarked drum's 8 patches and one diameter (the Coulomb share of the step from
    the benchmark's tribo800_on against tribo800_off)."""
    from driver.study import run_rate

    cases = {"tribo800_on": {"1": {"atom_steps_per_second": 1.0e6}},
             "tribo800_off": {"1": {"atom_steps_per_second": 4.0e6}}}
    base = TINY.replace("preset: granular2d", "preset: tribo-mono").replace("n_grains: 100", "n_grains: 100\n  n_patches: 8")

    def rate(**extra):
        text = base.replace("  n_patches: 8", "\n".join(f"  {k}: {v}" for k, v in {"n_patches": 8, **extra}.items()))
        return run_rate(load_study(write(tmp_path, text, "tribo.yaml")).runs[0], 1, cases)

    measured, origin = rate()
    assert measured == 1.0e6 and "patch work" not in origin
    many, origin = rate(n_patches=32)  # 16x the patch pairs; the patch forces are 3/4 of the step
    assert many == pytest.approx(1.0e6 / (0.25 + 0.75 * 16)) and "patch work 16" in origin
    far, _ = rate(coulomb_cutoff=3.0)  # reach 2 R (1 + c): (4 / 2)^3 = 8x the neighbours
    assert far == pytest.approx(1.0e6 / (0.25 + 0.75 * 8))


# ----------------------------------------------------------------------------- batch scripts

def test_submit_dry_run_writes_a_slurm_array_and_submits_nothing(capsys, tmp_path):
    path = write(tmp_path, TINY + textwrap.dedent("""\
        cluster:
          partition: short
          account: proj42
          wall_time: "01:30:00"
          memory: 2G
          modules: [gcc/12, openmpi]
          venv: /opt/venvs/tribo dem
          setup: ["export OMP_NUM_THREADS=1"]
          max_concurrent: 3
        """))
    code, out, err = cli(capsys, "study", str(path), "submit", "--dry-run", "--results", str(tmp_path / "res"))
    assert code == 0, err
    script = (tmp_path / "res" / "batch" / "slurm_0.sh").read_text()
    for expected in ("#SBATCH --array=0-3%3", "#SBATCH --partition=short", "#SBATCH --account=proj42",
                     "#SBATCH --time=01:30:00", "#SBATCH --mem=2G", "#SBATCH --ntasks=1", "module load gcc/12",
                     "source '/opt/venvs/tribo dem/bin/activate'", "export OMP_NUM_THREADS=1",
                     "-m driver drum --preset none --config request.yaml --out run --quiet"):
        assert expected in script, expected
    assert subprocess.run(["bash", "-n", "-c", script]).returncode == 0
    tasks = (tmp_path / "res" / "batch" / "tasks_0.txt").read_text().split()
    study = load_study(path)
    assert tasks == [str((tmp_path / "res" / r.run_id).resolve()) for r in study.runs]
    assert all((Path(t) / "request.yaml").is_file() for t in tasks)
    assert "dry run" in out and not (tmp_path / "res" / "batch" / "submissions.json").exists()


def test_pbs_script_and_auto_wall_time(capsys, tmp_path):
    from driver.study import run_seconds, benchmark_rates

    path = write(tmp_path, TINY + "cluster: {scheduler: pbs, partition: workq}\n")
    code, out, err = cli(capsys, "study", str(path), "submit", "--dry-run", "--results", str(tmp_path / "res"))
    assert code == 0, err
    script = (tmp_path / "res" / "batch" / "pbs_0.sh").read_text()
    assert "#PBS -J 0-3" in script and "#PBS -q workq" in script and "PBS_ARRAY_INDEX" in script
    assert subprocess.run(["bash", "-n", "-c", script]).returncode == 0
    longest = max(run_seconds(r, 1, benchmark_rates()) for r in load_study(path).runs)
    seconds = math.ceil(3 * longest + 600)
    assert f"#PBS -l walltime={seconds // 3600}:{seconds % 3600 // 60:02d}:{seconds % 60:02d}" in script


def test_batch_templates_refuse_missing_variables():
    import jinja2

    from driver.study import batch_environment

    for name in ("slurm.sh.j2", "pbs.sh.j2"):
        with pytest.raises(jinja2.UndefinedError):
            batch_environment().get_template(name).render(job_name="x")


# ----------------------------------------------------------------------------- theory

def test_dury_fit_recovers_the_viscosity_of_model_data():
    from analysis.study_theory import dury_curve, dury_viscosity_of_point, fit_dury_viscosity
    from analysis.theory import aggregate_repose_tangent

    drum_radius, mu, bond, c_true = 0.05, 0.6, 2.0, 350.0
    omega = np.array([10, 30, 50, 70]) * 2 * math.pi / 60
    theta = dury_curve(omega, drum_radius, mu, bond, c_true)
    # the model equation holds at every point: (1 + z'^2)(z' - tan theta_0) = c omega R_d^2
    t, t0 = np.tan(np.radians(theta)), aggregate_repose_tangent(mu, bond)
    assert (1 + t**2) * (t - t0) == pytest.approx(c_true * omega * drum_radius**2, rel=1e-9)
    assert dury_viscosity_of_point(theta[1], omega[1], drum_radius, mu, bond) == pytest.approx(c_true, rel=1e-9)
    noisy = theta + np.array([0.4, -0.3, 0.2, -0.1])
    fit = fit_dury_viscosity(omega, noisy, drum_radius, mu, bond)
    assert fit["c"] == pytest.approx(c_true, rel=0.1)
    assert fit["rms_deg"] < 0.4
    assert fit["theta_0"] == pytest.approx(math.degrees(math.atan(mu * (1 + math.sqrt(math.pi) * bond / (bond + 2)))))
    flat = fit_dury_viscosity(omega, np.full(4, fit["theta_0"] - 2), drum_radius, mu, bond)
    assert flat["c"] == 0.0  # data below theta_0: no rate dependence is the best the model does


def test_charged_bond_number_and_saturation_charge():
    from analysis.study_theory import charged_bond_number, saturation_charge, total_patches

    params = {"radius": 1e-3, "coulomb_cutoff": 1.0, "density": 2500.0, "q_max": 4e-10, "gravity": 9.81, "p": 0.25}
    mass = 4 / 3 * math.pi * 1e-9 * 2500
    expected = 8.9875517923e9 * (4e-10) ** 2 / ((2e-3) ** 2 * mass * 9.81) * 0.25
    assert charged_bond_number(params) == pytest.approx(expected, rel=1e-12)
    assert charged_bond_number({**params, "p": 0.75}) == pytest.approx(expected)  # f(p) = 1 - p above 1/2
    assert charged_bond_number({**params, "p": 1.0}) == 0.0
    mono = {"n_patches": 8, "n_grains": 100, "bidisperse": False, "size_ratio": 2.0}
    assert total_patches(mono) == 800
    assert total_patches({**mono, "bidisperse": True}) == 50 * 8 + 50 * 32
    assert saturation_charge([0, 0.25, 0.5, 1], 4e-10, 800) == pytest.approx([0, 1.6e-7, 3.2e-7, 0])


# ----------------------------------------------------------------------------- plots

def synthetic_table(study) -> pd.DataFrame:
    """Results with a known mean per point: theta from the Dury model + noise, one row per run."""
    from analysis.study_theory import dury_curve

    rng = np.random.default_rng(0)
    rows = []
    for r in study.runs:
        base = dury_curve([r.resolved["omega"]], r.resolved["drum_radius"], r.resolved["mu"], r.resolved["bond"], 300)
        rows.append({**r.resolved, "run_id": r.run_id, "point_id": r.point_id, "repeat": r.repeat,
                     "state": "complete", "theta": base[0] + rng.normal(0, 0.5), "sigma_mean": 0.5 + 0.1 * r.repeat})
    return pd.DataFrame(rows)


def test_point_means_average_over_repeats(tmp_path):
    from analysis.study_plots import point_means

    study = load_study(write(tmp_path, TINY))
    table = synthetic_table(study)
    points = point_means(table, "omega_rpm", "sigma_mean", [])
    assert len(points) == 2 and list(points["n"]) == [2, 2]
    assert points["mean"].tolist() == pytest.approx([0.55, 0.55])
    assert points["std"].tolist() == pytest.approx([np.std([0.5, 0.6], ddof=1)] * 2)


def test_study_figures_write_pngs_and_the_dury_fit(tmp_path):
    from analysis.study_plots import study_figures

    path = write(tmp_path, TINY.replace("  omega_rpm: [20, 40]\n", "  omega_rpm: [10, 30, 50, 70]\n  bond: [0, 2]\n")
                 .replace("preset: granular2d", "preset: granular2d\nplots: {results: [theta, sigma_mean, Q_transferred], "
                                                "theory: [dury]}"))
    study = load_study(path)
    written, notes = study_figures(study, synthetic_table(study), tmp_path, tmp_path / "plots")
    names = {p.name for p in written}
    assert {"theta_vs_omega_rpm.png", "theta_vs_bond.png", "sigma_mean_vs_omega_rpm.png", "dury_fit.csv"} <= names
    assert any("'Q_transferred'" in n for n in notes)  # a result of tribocharged runs only
    assert all((tmp_path / "plots" / n).stat().st_size > 5000 for n in names if n.endswith(".png"))
    fits = pd.read_csv(tmp_path / "plots" / "dury_fit.csv")
    assert sorted(fits["bond"]) == [0, 2]
    assert fits["c"].to_numpy() == pytest.approx([300, 300], rel=0.25)  # the c the data were made with


@pytest.mark.parametrize("plots, key, name", [
    ("{results: [theta, thetaa]}", "plots.results", "thetaa"),
    ("{figures: [{x: omega_rpm, y: [sigma_men]}]}", "plots.figures.y", "sigma_men"),
    ("{figures: [{x: omega, y: [theta], series: [bnod]}]}", "plots.figures.series", "bnod"),
    ("{figures: [{x: omega_rmp, y: [theta]}]}", "plots.figures.x", "omega_rmp"),
])
def test_an_unknown_plotted_name_is_refused_before_anything_runs(tmp_path, capsys, plots, key, name):
    path = write(tmp_path, TINY + f"plots: {plots}\n")
    line = line_of(path, "plots:")
    for action in ("plan", "run"):
        code, out, err = cli(capsys, "study", str(path), action)
        assert code == 2 and out == "", (out, err)
        first = err.splitlines()[0]
        assert first.startswith(f"error: {path}:{line}: {key}: '{name}' is not a column of the drum results"), err
        assert "allowed: the results theta, theta_top" in first and "or a parameter of drum" in first
        assert "nothing was run" in err and len(err.strip().splitlines()) == 2
    assert not (tmp_path / "runs").exists()


def test_plotted_names_may_be_results_samples_parameters_and_derived_columns(tmp_path):
    plots = ("{results: [theta, Q_by_type.1, n_transfers], samples: [{name: q_end, y: Q_abs}], "
             "figures: [{x: bond_q, y: [q_end, flow_regime], series: [seed]}, {x: omega, y: [summary.bond]}]}")
    load_study(write(tmp_path, TINY + f"plots: {plots}\n"))  # no error
