"""Studies run for real, locally: kill and resume, failures recorded, collect, plot.

Tiny 2D drums (100-150 grains, under half a second of rotation), each run its own process.
"""

from __future__ import annotations

import json
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
import pytest

from driver.study_spec import load_study

REPO = Path(__file__).resolve().parents[1]
TINY = """\
study: tiny-run
scenario: drum
preset: granular2d
base:
  n_grains: 100
  drum_radius: 0.02
  settle_time: 0.1
  run_time: 0.3
  transient_time: 0.1
  dump_interval: 0.04
sweep:
  omega_rpm: [20, 40]
repeats: 2
results: res
plots: {results: [theta, sigma_mean]}
"""


def study_cmd(path: Path, *args: str) -> list[str]:
    return [sys.executable, "-P", "-m", "driver", "study", str(path), *args]


def summaries(results: Path) -> dict[str, bytes]:
    return {p.parents[1].name: p.read_bytes() for p in results.glob("*/run/summary.json")}


def run_groups(results: Path) -> list[int]:
    """The process groups of the study's runs (each run is its own group; launch.json has its id)."""
    launches = [json.loads(p.read_text()) for p in results.glob("*/launch.json")]
    return [launch["pid"] for launch in launches if "pid" in launch]


def kill_study(proc: subprocess.Popen, results: Path) -> None:
    """SIGKILL to the study's process group and to those of its runs (as a lost machine would)."""
    for group in [proc.pid, *run_groups(results)]:
        try:
            os.killpg(group, signal.SIGKILL)
        except ProcessLookupError:
            pass
    proc.wait(timeout=30)


def descendants(pid: int) -> set[int]:
    """Every process below `pid` now (children, their children, ...), from /proc."""
    parents: dict[int, int] = {}
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        parents[int(stat.parent.name)] = int(fields[1])
    found, todo = set(), [pid]
    while todo:
        parent = todo.pop()
        children = {p for p, pp in parents.items() if pp == parent} - found
        found |= children
        todo.extend(children)
    return found


def alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"


@pytest.fixture(scope="module")
def resumed(tmp_path_factory):
    """The tiny study killed (SIGKILL, whole process group) after its first finished run, then run again."""
    folder = tmp_path_factory.mktemp("study")
    path = folder / "tiny.yaml"
    path.write_text(TINY)
    results = folder / "res"
    proc = subprocess.Popen(study_cmd(path, "run", "--jobs", "1", "--quiet"), cwd=folder, start_new_session=True,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.time() + 120
    try:
        while not summaries(results) and time.time() < deadline and proc.poll() is None:
            time.sleep(0.1)
    finally:
        kill_study(proc, results)  # the study and the run it had started
    before = summaries(results)
    rerun = subprocess.run(study_cmd(path, "run", "--quiet"), cwd=folder, capture_output=True, text=True, timeout=300)
    return {"path": path, "results": results, "before": before, "rerun": rerun, "study": load_study(path)}


def test_a_killed_study_resumes_without_redoing_finished_runs(resumed):
    before, rerun = resumed["before"], resumed["rerun"]
    assert 1 <= len(before) < 4, "the kill should come after the first run and before the last"
    assert rerun.returncode == 0, rerun.stdout + rerun.stderr
    assert f"{len(before)} already complete, {4 - len(before)} to run" in rerun.stdout
    after = summaries(resumed["results"])
    assert set(after) == {r.run_id for r in resumed["study"].runs}
    assert all(after[k] == v for k, v in before.items())  # finished runs untouched
    index = json.loads((resumed["results"] / "index.json").read_text())
    assert [r["state"] for r in index["runs"]] == ["complete"] * 4
    # `run` draws the study's figures at its end, as `plot` does
    assert "2 plots in" in rerun.stdout, rerun.stdout
    for name in ("theta_vs_omega_rpm.png", "sigma_mean_vs_omega_rpm.png"):
        assert (resumed["results"] / "plots" / name).stat().st_size > 5000
        assert png_description(resumed["results"] / "plots" / name) == ""  # complete: no INCOMPLETE mark


def test_every_run_folder_can_be_rerun_alone(resumed):
    run = resumed["study"].runs[0]
    folder = resumed["results"] / run.run_id
    params = json.loads((folder / "run" / "params.json").read_text())
    assert params == json.loads(json.dumps(run.resolved))  # the resolved parameters of the plan
    assert (folder / "run" / "in.drum.lmp").is_file() and (folder / "request.yaml").is_file()
    launch = json.loads((folder / "launch.json").read_text())
    assert f"--config {folder / 'request.yaml'}" in launch["command"] and launch["state"] == "complete"


def test_collect_makes_one_table_with_parameters_results_and_provenance(resumed):
    out = subprocess.run(study_cmd(resumed["path"], "collect"), cwd=resumed["path"].parent, capture_output=True,
                         text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    table = pd.read_csv(resumed["results"] / "results.csv")
    study = resumed["study"]
    assert len(table) == 4 and set(table["state"]) == {"complete"}
    assert sorted(table["seed"]) == sorted(r.seed for r in study.runs)
    assert sorted(table["omega_rpm"]) == [20, 20, 40, 40]
    for column in ("theta", "sigma_mean", "delta_theta", "lammps_version", "git_commit", "host", "ranks",
                   "wall_time", "toolkit_version", "n_grains", "dt", "point_id"):
        assert column in table, column
    assert table["theta"].map(math.isfinite).all() and (table["ranks"] == 1).all()
    assert table["lammps_version"].notna().all() and (table["wall_time"] > 0).all()
    for row in table.itertuples():
        summary = json.loads((resumed["results"] / row.run_id / "run" / "summary.json").read_text())
        assert row.theta == pytest.approx(summary["theta"])
    assert table.groupby("point_id").size().tolist() == [2, 2]
    # every column is one a study's plots may name (spec._check_plotted_names): the declarations hold
    from driver.study.spec import _table_columns

    known = _table_columns(study.scenario, study.runs)
    assert [c for c in table if c not in known and not study.scenario.is_result(c.removeprefix("summary."))] == []
    pytest.importorskip("pyarrow")
    parquet = pd.read_parquet(resumed["results"] / "results.parquet")
    assert parquet["theta"].tolist() == pytest.approx(table["theta"].tolist())


def test_plot_draws_each_result_against_each_swept_parameter(resumed):
    out = subprocess.run(study_cmd(resumed["path"], "plot"), cwd=resumed["path"].parent, capture_output=True,
                         text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    for name in ("theta_vs_omega_rpm.png", "sigma_mean_vs_omega_rpm.png"):
        assert (resumed["results"] / "plots" / name).stat().st_size > 5000


def test_a_failing_run_is_recorded_and_the_others_go_on(tmp_path):
    # a settings combination that cannot give a result (e.g. dump_interval 5 s) is now refused at `plan`
    # (issue 13), so this run fails otherwise: its run folder holds a file of the user's, which the
    # driver refuses to touch
    path = tmp_path / "fail.yaml"
    path.write_text(TINY.replace("study: tiny-run", "study: fail").replace("repeats: 2", "repeats: 1"))
    runs = {r.swept["omega_rpm"]: r for r in load_study(path).runs}
    subprocess.run(study_cmd(path, "submit", "--dry-run"), cwd=tmp_path, capture_output=True, check=True, timeout=120)
    blocked = tmp_path / "res" / runs[40].run_id / "run"  # the study's results folder exists now: a file in it
    blocked.mkdir(parents=True)
    (blocked / "notes.txt").write_text("mine\n")
    out = subprocess.run(study_cmd(path, "run", "--quiet"), cwd=tmp_path, capture_output=True, text=True, timeout=300)
    assert out.returncode == 1 and "1 failed" in out.stdout, out.stdout + out.stderr
    index = json.loads((tmp_path / "res" / "index.json").read_text())
    states = {r["swept"]["omega_rpm"]: r for r in index["runs"]}
    assert states[20]["state"] == "complete"
    assert states[40]["state"] == "failed" and "did not write" in states[40]["error"]
    assert (blocked / "notes.txt").read_text() == "mine\n"
    good = states[20]["run_id"]
    stamp = (tmp_path / "res" / good / "run" / "summary.json").stat().st_mtime_ns
    again = subprocess.run(study_cmd(path, "run", "--quiet"), cwd=tmp_path, capture_output=True, text=True,
                           timeout=300)
    assert "1 already complete, 1 to run" in again.stdout and again.returncode == 1
    assert (tmp_path / "res" / good / "run" / "summary.json").stat().st_mtime_ns == stamp
    subprocess.run(study_cmd(path, "collect"), cwd=tmp_path, capture_output=True, timeout=120)
    table = pd.read_csv(tmp_path / "res" / "results.csv")
    failed = table[table["state"] == "failed"]
    assert len(failed) == 1 and "did not write" in failed["error"].iloc[0]


def has_cohesion_style() -> bool:
    from driver.lammps_env import new_lammps

    lmp = new_lammps(["-log", "none", "-screen", "none"])
    try:
        return bool(lmp.has_style("pair", "cohesion/bond"))
    finally:
        lmp.close()


def test_quick_cohesion_study_runs_and_plots_theta_with_the_dury_fit(tmp_path):
    if not has_cohesion_style():
        pytest.skip("pair cohesion/bond is not in the built plugin yet")
    path = REPO / "studies" / "cohesion_drum2d.yaml"
    results = tmp_path / "res"
    out = subprocess.run(study_cmd(path, "run", "--quick", "--quiet", "--results", str(results)), cwd=tmp_path,
                         capture_output=True, text=True, timeout=900)  # 6 tiny runs; a loaded machine is slow
    assert out.returncode == 0, out.stdout + out.stderr
    out = subprocess.run(study_cmd(path, "plot", "--quick", "--results", str(results)), cwd=tmp_path,
                         capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    plots = results / "plots"
    for name in ("vs_omega_theta.png", "vs_bond_theta.png", "vs_bond_sigma_mean.png", "vs_bond_delta_theta.png",
                 "sigma_star_profile_by_bond.png", "u_rot_m_s_profile_by_bond.png"):
        assert (plots / name).stat().st_size > 5000, name
    fits = pd.read_csv(plots / "dury_fit.csv")
    assert sorted(fits["bond"]) == [2] and (fits["c"] >= 0).all()  # theta(omega) at Bo 2
    table = pd.read_csv(results / "results.csv")
    assert len(table) == 6 and set(table["state"]) == {"complete"}
    assert sorted(table["cohesion_force"].unique())[0] == 0.0  # Bo = 0 runs have no cohesion


def study_in_its_runs(tmp_path: Path, name: str) -> tuple[subprocess.Popen, Path, set[int]]:
    """A two-run study started in a session of its own, returned once both runs are in their
    simulation, with every process seen below it so far."""
    path = tmp_path / f"{name}.yaml"
    path.write_text(TINY.replace("study: tiny-run", f"study: {name}").replace("repeats: 2", "repeats: 1")
                    .replace("run_time: 0.3", "run_time: 20"))
    results = tmp_path / "res"
    proc = subprocess.Popen(study_cmd(path, "run", "--jobs", "2", "--quiet"), cwd=tmp_path, start_new_session=True,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    seen: set[int] = set()
    deadline = time.time() + 180
    try:
        while len(list(results.glob("*/run/dump.lammpstrj"))) < 2:  # both runs are in their simulation
            assert proc.poll() is None, proc.communicate()
            assert time.time() < deadline, "the runs did not start"
            seen |= descendants(proc.pid)
            time.sleep(0.2)
        seen |= descendants(proc.pid)
    except BaseException:
        clean_up(proc, results, seen, tmp_path)
        raise
    return proc, results, seen


def clean_up(proc: subprocess.Popen, results: Path, seen: set[int], tmp_path: Path) -> None:
    kill_study(proc, results)
    for pid in seen:  # only this test's own processes (their command names its folder)
        try:
            if alive(pid) and str(tmp_path).encode() in Path(f"/proc/{pid}/cmdline").read_bytes():
                os.kill(pid, signal.SIGKILL)
        except (OSError, ProcessLookupError):
            pass  # it ended meanwhile


def assert_runs_interrupted(results: Path) -> None:
    index = json.loads((results / "index.json").read_text())
    for r in index["runs"]:
        folder = results / r["run_id"]
        assert not (folder / "run" / "summary.json").exists()
        assert json.loads((folder / "run" / "status.json").read_text())["state"] == "interrupted"


def test_sigterm_stops_the_study_and_its_runs_and_records_them_interrupted(tmp_path):
    """SIGTERM to `study run` while its two runs are running: it forwards the signal, waits for them,
    records them interrupted and exits 143; no process of it is left running."""
    proc, results, seen = study_in_its_runs(tmp_path, "stop")
    try:
        proc.send_signal(signal.SIGTERM)
        out, err = proc.communicate(timeout=180)
    finally:
        clean_up(proc, results, seen, tmp_path)
    assert proc.returncode == 143, out + err
    assert err.count("\n") == 1 and err.startswith("interrupted (SIGTERM): study stop: 2 running run(s) stopped"), err
    assert seen and not [pid for pid in seen if alive(pid)], "a process of the study outlived it"
    index = json.loads((results / "index.json").read_text())
    assert [r["state"] for r in index["runs"]] == ["interrupted", "interrupted"], index
    assert_runs_interrupted(results)
    for r in index["runs"]:
        assert json.loads((results / r["run_id"] / "launch.json").read_text())["state"] == "interrupted"


def test_the_runs_of_a_sigkilled_study_stop_and_record_interrupted(tmp_path):
    """SIGKILL to the study process alone (its runs are in process groups of their own, which it
    cannot forward the signal to): the kernel's parent-death signal stops each run as a SIGTERM
    would, so no process of the study outlives it and each run records `interrupted`."""
    proc, results, seen = study_in_its_runs(tmp_path, "killed")
    try:
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=30)
        deadline = time.time() + 120
        while [pid for pid in seen if alive(pid)] and time.time() < deadline:
            time.sleep(0.2)
        survivors = [pid for pid in seen if alive(pid)]
    finally:
        clean_up(proc, results, seen, tmp_path)
    assert seen and not survivors, "a run of the killed study went on"
    assert_runs_interrupted(results)


def blocked_study(tmp_path: Path, name: str, omegas: str, blocked: list[int]) -> tuple[Path, dict]:
    """A tiny one-repeat study whose runs at the `blocked` omega_rpm values fail: their run folder
    holds a file of the user's, which the driver refuses to touch."""
    path = tmp_path / f"{name}.yaml"
    path.write_text(TINY.replace("study: tiny-run", f"study: {name}").replace("repeats: 2", "repeats: 1")
                    .replace("omega_rpm: [20, 40]", f"omega_rpm: {omegas}"))
    runs = {r.swept["omega_rpm"]: r for r in load_study(path).runs}
    subprocess.run(study_cmd(path, "submit", "--dry-run"), cwd=tmp_path, capture_output=True, check=True, timeout=120)
    for omega in blocked:
        folder = tmp_path / "res" / runs[omega].run_id / "run"
        folder.mkdir(parents=True)
        (folder / "notes.txt").write_text("mine\n")
    return path, runs


def png_description(path: Path) -> str:
    from PIL import Image

    with Image.open(path) as image:
        return image.text.get("Description", "")


def test_plot_of_an_incomplete_study_marks_its_figures_and_exits_1(tmp_path):
    path, runs = blocked_study(tmp_path, "part", "[20, 30, 40]", blocked=[40])
    subprocess.run(study_cmd(path, "run", "--quiet"), cwd=tmp_path, capture_output=True, timeout=300)
    plots = tmp_path / "res" / "plots"
    out = subprocess.run(study_cmd(path, "plot"), cwd=tmp_path, capture_output=True, text=True, timeout=120)
    assert out.returncode == 1, out.stdout + out.stderr
    last = out.stderr.strip().splitlines()[-1]
    assert last.startswith("error: study part is incomplete: 2 of 3 runs complete"), out.stderr
    figure = plots / "theta_vs_omega_rpm.png"
    assert figure.stat().st_size > 5000
    assert png_description(figure) == "INCOMPLETE: 2 of 3 runs complete; missing: omega_rpm=40 (1 run)"
    assert png_description(plots / "sigma_mean_vs_omega_rpm.png").startswith("INCOMPLETE: 2 of 3")


def test_a_one_point_study_plots_its_repeats(tmp_path):
    path = tmp_path / "one.yaml"
    path.write_text(TINY.replace("study: tiny-run", "study: one").replace("omega_rpm: [20, 40]", "omega_rpm: [20]"))
    out = subprocess.run(study_cmd(path, "run", "--quiet"), cwd=tmp_path, capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stdout + out.stderr
    out = subprocess.run(study_cmd(path, "plot"), cwd=tmp_path, capture_output=True, text=True, timeout=120)
    assert out.returncode == 0 and "2/2 runs complete, 2 plots" in out.stdout, out.stdout + out.stderr
    for name in ("theta_repeats.png", "sigma_mean_repeats.png"):
        assert (tmp_path / "res" / "plots" / name).stat().st_size > 5000, name


def one_run_study(tmp_path: Path, name: str, extra: str = "", run_time: float = 0.3) -> tuple[Path, Path]:
    """A tiny study of one run (one point, one repeat) in `tmp_path`: (its file, its results folder)."""
    path = tmp_path / f"{name}.yaml"
    path.write_text(TINY.replace("study: tiny-run", f"study: {name}").replace("repeats: 2", "repeats: 1")
                    .replace("omega_rpm: [20, 40]", "omega_rpm: [20]").replace("run_time: 0.3", f"run_time: {run_time}")
                    + extra)
    return path, tmp_path / "res"


def wait_for_status(results: Path, state: str, proc: subprocess.Popen, timeout: float = 120) -> None:
    deadline = time.time() + timeout
    while not any(json.loads(p.read_text() or "{}").get("state") == state
                  for p in results.glob("*/run/status.json") if p.stat().st_size):
        assert proc.poll() is None and time.time() < deadline, f"the run never reached {state!r}"
        time.sleep(0.01)


def stop_during_the_analysis(path: Path, results: Path, how: str) -> None:
    """`study run` of `path`, stopped while its run is analysing: SIGINT to the study (it forwards
    it), or SIGKILL to the run's process group and then to the study's (as a lost machine would)."""
    proc = subprocess.Popen(study_cmd(path, "run", "--quiet"), cwd=path.parent, start_new_session=True,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        wait_for_status(results, "analyzing", proc)
        if how == "SIGINT":
            proc.send_signal(signal.SIGINT)
            out, err = proc.communicate(timeout=120)
            assert proc.returncode == 130, out + err
        else:
            for group in [*run_groups(results), proc.pid]:
                os.killpg(group, signal.SIGKILL)
            proc.wait(timeout=30)
    finally:
        kill_study(proc, results)


@pytest.mark.parametrize("how, left", [("SIGINT", "interrupted"), ("SIGKILL", "analyzing")])
def test_a_run_stopped_during_its_analysis_is_finished_by_the_study_without_simulating_again(tmp_path, how, left):
    path, results = one_run_study(tmp_path, "stopped")
    stop_during_the_analysis(path, results, how)
    run = next(results.glob("*/run"))
    status = json.loads((run / "status.json").read_text())
    assert status["state"] == left and status["simulation"] == "finished" and not (run / "summary.json").exists()
    dump = (run / "dump.lammpstrj").stat().st_mtime_ns
    again = subprocess.run(study_cmd(path, "run", "--quiet"), cwd=tmp_path, capture_output=True, text=True,
                           timeout=300)
    assert again.returncode == 0, again.stdout + again.stderr
    assert "1 to run (1 of them only to analyse: simulation finished)" in again.stdout, again.stdout
    index = json.loads((results / "index.json").read_text())
    assert [r["state"] for r in index["runs"]] == ["complete"]
    assert json.loads((run / "status.json").read_text())["state"] == "complete"
    assert (run / "summary.json").is_file() and (results / "plots" / "theta_repeats.png").stat().st_size > 5000
    assert (run / "dump.lammpstrj").stat().st_mtime_ns == dump  # not simulated again
    log = (run.parent / "run.log").read_text()
    launches = [line for line in log.splitlines() if line.startswith("== ")]
    assert len(launches) == 2 and " -m driver analyze " in launches[1], log  # the first launch's output stays


def study_results_in_use(text: str) -> bool:
    return "error: results folder " in text and "in use by another `study run` or `submit`" in text


def test_a_second_study_command_on_the_same_results_folder_is_refused_and_the_first_completes(tmp_path):
    path, results = one_run_study(tmp_path, "twice", run_time=2)
    first = subprocess.Popen(study_cmd(path, "run", "--quiet"), cwd=tmp_path, start_new_session=True,
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        wait_for_status(results, "running", first)
        second = [subprocess.Popen(study_cmd(path, *action), cwd=tmp_path, stdout=subprocess.PIPE,
                                   stderr=subprocess.PIPE, text=True) for action in (["run"], ["submit", "--dry-run"])]
        refusals = [(p.wait(timeout=60), *p.communicate()) for p in second]
        assert first.poll() is None, "the first study ended before the second command was tried"
        out, err = first.communicate(timeout=300)
    finally:
        kill_study(first, results)
    for code, stdout, stderr in refusals:
        assert code == 2 and study_results_in_use(stderr) and stderr.count("\n") == 1, stdout + stderr
    assert first.returncode == 0, out + err
    index = json.loads((results / "index.json").read_text())
    assert [r["state"] for r in index["runs"]] == ["complete"]
    log = next(results.glob("*/run.log")).read_text()
    assert log.count("\n== ") == 0 and "error" not in log, log  # one launch, its own output only
    assert not (results / "batch").exists()  # the refused submit wrote nothing


STAND_IN_LMP = "#!/bin/sh\ntouch \"$0.called\"\nexit 1\n"


@pytest.mark.parametrize("scheduler, site_lmp", [("slurm", False), ("slurm", True), ("pbs", False)])
def test_a_batch_task_of_a_run_whose_simulation_finished_only_analyses_it(tmp_path, scheduler, site_lmp):
    """A run simulated with --no-analysis (as one whose analysis was stopped or killed), submitted
    again: its task (the script run by bash, as the scheduler would) analyses it, neither rendering
    nor simulating it again (a stand-in site `lmp` that must never be called)."""
    lmp = tmp_path / "lmp"
    lmp.write_text(STAND_IN_LMP)
    lmp.chmod(0o755)
    path, results = one_run_study(tmp_path, "batch", f"cluster:\n  lmp: {lmp}\n" if site_lmp else "")
    submit = study_cmd(path, "submit", "--dry-run", "--scheduler", scheduler)
    subprocess.run(submit, cwd=tmp_path, capture_output=True, check=True, timeout=120)
    folder = next(results.glob("*/request.yaml")).parent
    simulate = [sys.executable, "-P", "-m", "driver", "drum", "--preset", "none", "--config", "request.yaml",
                "--out", "run", "--no-analysis", "--quiet"]
    subprocess.run(simulate, cwd=folder, capture_output=True, check=True, timeout=300)
    dump = (folder / "run" / "dump.lammpstrj").stat().st_mtime_ns
    subprocess.run(submit, cwd=tmp_path, capture_output=True, check=True, timeout=120)
    env = {**os.environ, "SLURM_ARRAY_TASK_ID": "0", "SLURM_ARRAY_JOB_ID": "7", "PBS_ARRAY_INDEX": "0"}
    task = subprocess.run(["bash", str(results / "batch" / f"{scheduler}_0.sh")], cwd=tmp_path, env=env,
                          capture_output=True, text=True, timeout=300)
    assert task.returncode == 0, task.stdout + task.stderr
    assert "analysed: run/summary.json" in task.stdout and (folder / "run" / "summary.json").is_file()
    assert (folder / "run" / "dump.lammpstrj").stat().st_mtime_ns == dump
    assert not (tmp_path / "lmp.called").exists()


KILLED_THEN_REAL_LMP = """#!/bin/sh
# the first call acts as a site lmp killed in its simulation (the deck had started: its first
# command writes deck_finished.json as unfinished, and LAMMPS its log); later calls run the deck
if [ ! -e "$0.killed" ]; then
  touch "$0.killed"
  echo '{{"finished": false}}' > deck_finished.json
  echo 'LAMMPS (killed)' > log.lammps
  exit 137
fi
exec {real} "$@"
"""


def test_a_batch_task_killed_in_its_simulation_is_redone_when_resubmitted(tmp_path):
    """A task with the site's lmp (cluster.lmp) killed while the deck runs, submitted again: the
    folder says its simulation was running (not `rendered`, which would make the deck's outputs
    look like a run by hand that a redo must not touch), so the new task renders it again,
    simulates and analyses it."""
    lmp = tmp_path / "lmp"
    lmp.write_text(KILLED_THEN_REAL_LMP.format(real=Path(sys.executable).parent / "lmp"))
    lmp.chmod(0o755)
    path, results = one_run_study(tmp_path, "killed_task", f"cluster:\n  lmp: {lmp}\n")
    submit = study_cmd(path, "submit", "--dry-run", "--scheduler", "slurm")
    env = {**os.environ, "SLURM_ARRAY_TASK_ID": "0", "SLURM_ARRAY_JOB_ID": "7"}
    tasks = []
    for _ in range(2):
        subprocess.run(submit, cwd=tmp_path, capture_output=True, check=True, timeout=120)
        tasks.append(subprocess.run(["bash", str(results / "batch" / "slurm_0.sh")], cwd=tmp_path, env=env,
                                    capture_output=True, text=True, timeout=300))
    run = next(results.glob("*/run"))
    assert tasks[0].returncode == 137, tasks[0].stdout + tasks[0].stderr
    assert tasks[1].returncode == 0, tasks[1].stdout + tasks[1].stderr
    assert (run / "summary.json").is_file() and json.loads((run / "status.json").read_text())["state"] == "complete"
