"""A killed, interrupted or failed run never looks complete (issue 13): SIGINT / SIGTERM to a real
run, a LAMMPS error, an analysis error, `analyze` of an unfinished run, and corrupt dumps or
params.json - each ends with one line, a non-zero exit code and status.json saying why."""

from __future__ import annotations

import json
import math
import os
import signal
import shutil
import subprocess
import sys
import time
from pathlib import Path

import pytest

# a small plain 2D drum: dumps appear after ~1 s, the run would last many seconds more (it is interrupted)
SHORT = ["drum", "--preset", "granular2d", "--set", "n_grains=100", "--set", "drum_radius=0.02",
         "--set", "settle_time=0.1", "--set", "run_time=5", "--set", "transient_time=0.1", "--quiet"]


def status(folder: Path) -> dict:
    return json.loads((folder / "status.json").read_text())


def start(args: list[str], cwd: Path, mpirun: Path | None = None) -> subprocess.Popen:
    cmd = [sys.executable, "-P", "-m", "driver", *args]
    if mpirun:
        cmd = [str(mpirun), "-np", "2", *cmd]
    # a session of its own: the signal goes to the whole process group, as Ctrl-C in a terminal does
    return subprocess.Popen(cmd, cwd=cwd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True)


def wait_for_running(proc: subprocess.Popen, folder: Path, timeout: float = 120) -> None:
    deadline = time.time() + timeout
    while not ((folder / "dump.lammpstrj").exists() and status(folder).get("state") == "running"):
        assert proc.poll() is None, proc.communicate()
        assert time.time() < deadline, "the run did not start"
        time.sleep(0.1)


@pytest.mark.mpi
def test_ctrl_c_during_a_run_on_two_ranks_records_interrupted_and_exits_130(tmp_path, mpirun):
    proc = start([*SHORT, "--out", "run"], tmp_path, mpirun)
    folder = tmp_path / "run"
    try:
        wait_for_running(proc, folder)
        os.killpg(proc.pid, signal.SIGINT)
        out, err = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
    assert proc.returncode == 130, err
    assert "Traceback" not in err and err.count("\n") == 1, err
    assert err.startswith("interrupted (SIGINT) during the simulation: run is unfinished"), err
    s = status(folder)
    assert (s["state"], s["stage"]) == ("interrupted", "simulation") and s.get("simulation") != "finished"
    assert not (folder / "summary.json").exists()
    # analysing it must not make it look finished
    again = subprocess.run([sys.executable, "-P", "-m", "driver", "analyze", "run"], cwd=tmp_path,
                           capture_output=True, text=True, timeout=120)
    assert again.returncode == 2 and "did not finish (status interrupted)" in again.stderr, again.stderr
    assert again.stderr.count("\n") == 1 and not (folder / "summary.json").exists()
    assert status(folder)["state"] == "interrupted"
    # the same folder is the driver's own unfinished run: it is redone (here only rendered)
    redo = subprocess.run([sys.executable, "-P", "-m", "driver", *SHORT, "--render-only", "--out", "run"],
                          cwd=tmp_path, capture_output=True, text=True, timeout=120)
    assert redo.returncode == 0, redo.stderr
    assert status(folder)["state"] == "rendered" and not (folder / "dump.lammpstrj").exists()


def test_sigterm_records_interrupted_and_exits_143(tmp_path):
    proc = start([*SHORT, "--out", "run"], tmp_path)
    folder = tmp_path / "run"
    try:
        wait_for_running(proc, folder)
        proc.send_signal(signal.SIGTERM)
        out, err = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 143, err
    assert "Traceback" not in err and err.count("\n") == 1 and "SIGTERM" in err, err
    assert status(folder)["state"] == "interrupted" and not (folder / "summary.json").exists()


def test_a_lammps_error_ends_failed_with_the_reason(tmp_path, monkeypatch, capsys):
    """A real LAMMPS error (a deck command LAMMPS does not know), in this process on one rank."""
    import driver.render as render
    from driver.cli import main

    original = render.render
    monkeypatch.setattr(render, "render", lambda template, context: original(template, context).replace(
        "\nrun ", "\nbogus_command 1\nrun ", 1))
    monkeypatch.chdir(tmp_path)
    code = main([*SHORT, "--out", "run"])
    err = capsys.readouterr().err
    assert code == 1, err
    assert err.startswith("error: LAMMPS failed: ") and "bogus_command" in err and err.count("\n") == 1, err
    s = status(tmp_path / "run")
    assert (s["state"], s["stage"]) == ("failed", "simulation") and "bogus_command" in s["error"]
    assert s.get("simulation") != "finished" and not (tmp_path / "run" / "summary.json").exists()


# ----------------------------------------------------------------------------- analyze

def synthetic_run(sd, folder: Path, **overrides) -> Path:
    params = sd.drum_params(**overrides)
    frames = sd.make_frames(params, lambda y: math.tan(math.radians(30)) * y - 0.004, None, 3)
    run = sd.write_run(folder, params, frames)
    (run / "status.json").write_text(json.dumps({"state": "simulated", "simulation": "finished"}))
    return run


def analyze(capsys, monkeypatch, cwd: Path, folder: str) -> tuple[int, str]:
    from driver.cli import main

    monkeypatch.chdir(cwd)
    code = main(["analyze", folder])
    return code, capsys.readouterr().err


def truncate(run: Path) -> None:
    lines = (run / "dump.lammpstrj").read_text().splitlines(keepends=True)
    (run / "dump.lammpstrj").write_text("".join(lines[:-40]))


def nan(run: Path) -> None:
    lines = (run / "dump.lammpstrj").read_text().splitlines(keepends=True)
    k = [i for i, line in enumerate(lines) if line.startswith("ITEM: ATOMS")][1] + 3
    fields = lines[k].split()
    fields[4] = "nan"
    lines[k] = " ".join(fields) + "\n"
    (run / "dump.lammpstrj").write_text("".join(lines))


@pytest.mark.parametrize("spoil, code, words", [
    (truncate, 1, "frame 3 (step 2000) is truncated"),
    (nan, 1, "frame 2 (step 1000): nan in column 'y'"),
    (lambda run: (run / "dump.lammpstrj").write_text(""), 1, "dump.lammpstrj: empty"),
    (lambda run: (run / "dump.lammpstrj").unlink(), 1, "dump.lammpstrj: missing"),
    (lambda run: (run / "dump.lammpstrj").write_text("garbage\n"), 1, "expected 'ITEM: TIMESTEP'"),
    (lambda run: (run / "params.json").write_text('{"scenario": "drum", '), 2, "params.json: not valid JSON"),
    (lambda run: (run / "params.json").write_text('[1, 2]'), 2, "params.json: must be a JSON object"),
    (lambda run: (run / "params.json").write_text('{"scenario": "drum", "dt": 1e-5, "drum_radius": NaN}'), 2,
     "drum_radius = nan: must be a finite number"),
    (lambda run: (run / "params.json").write_text('{"scenario": "lathe", "dt": 1e-5}'), 2, "scenario = 'lathe'"),
], ids=["truncated", "nan", "empty", "missing", "garbage", "bad-json", "not-an-object", "nan-param",
        "unknown-scenario"])
def test_corrupt_dumps_and_params_give_one_line_and_never_a_summary(synthetic_drum, tmp_path, capsys, monkeypatch,
                                                                    spoil, code, words):
    run = synthetic_run(synthetic_drum, tmp_path / "run")
    spoil(run)
    got, err = analyze(capsys, monkeypatch, tmp_path, "run")
    assert got == code, err
    assert err.startswith("error: ") and err.count("\n") == 1 and words in err, err
    assert not (run / "summary.json").exists()
    assert status(run)["state"] == ("failed" if code == 1 else "simulated")


def test_analyze_refuses_an_unfinished_run_and_writes_nothing(synthetic_drum, tmp_path, capsys, monkeypatch):
    run = synthetic_run(synthetic_drum, tmp_path / "run")
    for state in ({"state": "running"}, {"state": "failed", "stage": "simulation", "error": "x"},
                  {"state": "interrupted", "stage": "simulation"}, {"state": "rendered"}):
        (run / "status.json").write_text(json.dumps(state))
        before = sorted(os.listdir(run))
        code, err = analyze(capsys, monkeypatch, tmp_path, "run")
        assert code == 2 and f"did not finish (status {state['state']})" in err and err.count("\n") == 1, err
        assert json.loads((run / "status.json").read_text()) == state
        assert sorted(n for n in os.listdir(run) if n != ".tribodem-lock") == [n for n in before if n != ".tribodem-lock"]
    code, err = analyze(capsys, monkeypatch, tmp_path, str(tmp_path / "nothing"))
    assert code == 2 and "no such folder" in err


def test_a_failing_analysis_ends_failed_with_the_reason_through_the_cli(synthetic_drum, tmp_path):
    run = synthetic_run(synthetic_drum, tmp_path / "run", analysis_start_step=10**6)  # no frame to analyse
    proc = subprocess.run([sys.executable, "-P", "-m", "driver", "analyze", "run"], cwd=tmp_path,
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 1, proc.stderr
    assert proc.stderr.startswith("error: analysis failed: ValueError: no dump frame at or after") and \
        proc.stderr.count("\n") == 1 and "Traceback" not in proc.stderr, proc.stderr
    s = status(run)
    assert (s["state"], s["stage"]) == ("failed", "analysis") and "no dump frame" in s["error"]
    assert not (run / "summary.json").exists()


def test_a_killed_run_of_the_deck_by_hand_is_not_analysed(tmp_path):
    """A finished simulation whose deck is then run again by hand (`lmp -in`) and killed holds the
    killed run's truncated dump: `analyze` refuses it (the deck's first command marks it unfinished)
    and writes nothing; run to its end, the same deck is analysed."""
    tiny = ["drum", "--preset", "granular2d", "--set", "n_grains=30", "--set", "drum_radius=0.01",
            "--set", "settle_time=0.05", "--set", "transient_time=0.1", "--set", "run_time=0.3", "--quiet"]
    first = subprocess.run([sys.executable, "-P", "-m", "driver", *tiny, "--no-analysis", "--out", "run"],
                           cwd=tmp_path, capture_output=True, text=True, timeout=300)
    assert first.returncode == 0, first.stderr
    folder = tmp_path / "run"
    marker = folder / "deck_finished.json"
    assert json.loads(marker.read_text())["finished"] is True
    lmp = Path(sys.executable).parent / "lmp"
    hand = subprocess.Popen([str(lmp), "-in", "in.drum.lmp", "-screen", "none"], cwd=folder, start_new_session=True)
    try:
        deadline = time.time() + 60
        while json.loads(marker.read_text() or "{}").get("finished") is not False:
            assert hand.poll() is None and time.time() < deadline, "the deck did not mark itself started"
            time.sleep(0.02)
    finally:
        os.killpg(hand.pid, signal.SIGKILL)
        hand.wait(timeout=30)
    before = sorted(os.listdir(folder))
    proc = subprocess.run([sys.executable, "-P", "-m", "driver", "analyze", "run"], cwd=tmp_path,
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2 and proc.stderr.count("\n") == 1, proc.stderr
    assert "a later run of its deck by hand did not reach its end" in proc.stderr, proc.stderr
    assert sorted(n for n in os.listdir(folder)) == before and not (folder / "summary.json").exists()
    done = subprocess.run([str(lmp), "-in", "in.drum.lmp", "-screen", "none"], cwd=folder, timeout=300)
    assert done.returncode == 0
    proc = subprocess.run([sys.executable, "-P", "-m", "driver", "analyze", "run"], cwd=tmp_path,
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    assert status(folder)["state"] == "complete" and (folder / "summary.json").is_file()


@pytest.fixture(scope="module")
def analysed_drum(tmp_path_factory) -> Path:
    """A real tiny drum run (20 grains, 0.4 s), simulated and analysed."""
    folder = tmp_path_factory.mktemp("analysed") / "run"
    proc = subprocess.run([sys.executable, "-P", "-m", "driver", "drum", "--set", "n_grains=20", "--set", "run_time=0.4",
                           "--set", "transient_time=0.1", "--set", "settle_time=0.05", "--set", "dump_interval=0.05",
                           "--quiet", "--out", str(folder)], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0 and (folder / "summary.json").is_file(), proc.stderr
    return folder


def cut_last_frames(dump: Path, n: int) -> None:
    """Drops the last n whole frames, as an interrupted copy of the file would."""
    text = dump.read_text()
    starts = [i for i in range(len(text)) if text.startswith("ITEM: TIMESTEP", i)]
    dump.write_text(text[:starts[-n]])


def test_a_failed_reanalysis_leaves_no_summary_and_whole_frames_cut_off_are_refused(analysed_drum, tmp_path, capsys,
                                                                                   monkeypatch):
    """An analysed run whose dump then lost its last frames (whole frames: every frame left is
    complete) is refused by `analyze`: the deck recorded the step it ended at and the frame interval
    (deck_finished.json, deck_values.json), so the dump's last frame must be at the last multiple of
    it; the folder is then failed, and its old summary.json is gone (a failed folder never looks
    complete)."""
    run = tmp_path / "run"
    shutil.copytree(analysed_drum, run)
    cut_last_frames(run / "dump.lammpstrj", 3)
    code, err = analyze(capsys, monkeypatch, tmp_path, "run")
    assert code == 1 and err.count("\n") == 1 and "frames are missing from its end" in err, err
    end = json.loads((run / "deck_finished.json").read_text())["step"]
    assert f"the deck ran to step {end}" in err, err
    assert status(run)["state"] == "failed" and not (run / "summary.json").exists()
    cut = tmp_path / "cut"    # a frame cut mid-way (the check before this one) leaves no summary either
    shutil.copytree(analysed_drum, cut)
    truncate(cut)
    code, err = analyze(capsys, monkeypatch, tmp_path, "cut")
    assert code == 1 and "is truncated" in err and not (cut / "summary.json").exists(), err


def test_the_untouched_copy_of_an_analysed_run_analyses_again(analysed_drum, tmp_path, capsys, monkeypatch):
    run = tmp_path / "run"
    shutil.copytree(analysed_drum, run)
    code, err = analyze(capsys, monkeypatch, tmp_path, "run")
    assert code == 0, err
    assert status(run)["state"] == "complete" and (run / "summary.json").is_file()
