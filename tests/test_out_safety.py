"""Run folders are never lost (issue 13): --out against finished runs and foreign files, the lock of
a folder in use (one process per folder, not stuck after a kill), and no temporary files left when
the disk fills up. driver/folders.py holds the rules; docs/run_folders.md describes them."""

from __future__ import annotations

import errno
import hashlib
import json
import os
import resource
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

from driver import folders

SMALL_RUN = ["drum", "--preset", "cohesion2d", "--set", "n_grains=300", "--set", "drum_radius=0.03",
             "--set", "settle_time=0.2", "--set", "run_time=0.3", "--set", "transient_time=0.1",
             "--set", "dump_interval=0.02", "--quiet"]


def snapshot(folder: Path) -> dict[str, str]:
    out = {}
    for root, dirs, files in os.walk(folder):
        for name in dirs:
            out[os.path.relpath(Path(root) / name, folder) + "/"] = ""
        for name in files:
            path = Path(root) / name
            out[os.path.relpath(path, folder)] = hashlib.sha256(path.read_bytes()).hexdigest()
    return out


def run_folder(folder: Path, *, scenario: str = "drum", finished: bool) -> Path:
    """A run folder as the driver leaves it: marker, params, status, a dump (and summary.json if finished)."""
    folder.mkdir(parents=True)
    (folder / folders.MARKER).write_text(json.dumps({"tool": "tribodem", "scenario": scenario}))
    (folder / "params.json").write_text(json.dumps({"scenario": scenario, "dt": 1e-5}))
    (folder / "status.json").write_text(json.dumps({"state": "complete" if finished else "running"}))
    (folder / "dump.lammpstrj").write_text("ITEM: TIMESTEP\n0\n")
    if finished:
        (folder / "summary.json").write_text(json.dumps({"theta": 30.0}))
    return folder


def render(folder: Path, out: str, *extra: str) -> tuple[int, str]:
    """`python -m driver drum --render-only --out OUT` in this process, from `folder`."""
    from driver.cli import main

    here = os.getcwd()
    os.chdir(folder)
    try:
        import contextlib
        import io

        err = io.StringIO()
        with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
            code = main(["drum", "--preset", "tribo-mono", *extra, "--render-only", "--out", out])
        return code, err.getvalue()
    finally:
        os.chdir(here)


# ----------------------------------------------------------------------------- --out through the CLI

@pytest.mark.parametrize("out, cwd", [(".", "work"), ("", "work"), ("..", "work/empty"), ("runs", "work")],
                         ids=["dot", "empty", "dotdot", "parent-of-a-finished-run"])
def test_out_never_touches_finished_runs_or_foreign_files(driver_cli, tmp_path, out, cwd):
    work = tmp_path / "work"
    run_folder(work / "runs" / "old", finished=True)
    (work / "notes.txt").write_text("mine\n")
    (work / "empty").mkdir()
    before = snapshot(tmp_path)
    cmd = [sys.executable, "-P", "-m", "driver", *SMALL_RUN, "--out", out]
    proc = subprocess.run(cmd, cwd=tmp_path / cwd, capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2, proc.stdout + proc.stderr
    assert proc.stderr.startswith("error: --out ") and proc.stderr.count("\n") == 1, proc.stderr
    assert snapshot(tmp_path) == before  # nothing removed, nothing written


@pytest.mark.parametrize("make, words", [
    (lambda f: run_folder(f, finished=True), "holds a finished run"),
    (lambda f: (f.mkdir(), (f / "thesis.tex").write_text("x")), "files the driver did not write"),
    (lambda f: (run_folder(f, finished=False), (f / "notes.txt").write_text("x")), "also files the driver did not"),
    (lambda f: (run_folder(f, finished=False), (f / "sub").mkdir()), "also files the driver did not"),
    (lambda f: (run_folder(f, finished=False), (f / "initial.data").unlink(missing_ok=True),
                (f / "initial.data").symlink_to(f.parent / "precious")), "also files the driver did not"),
    (lambda f: run_folder(f, scenario="tube", finished=False), "unfinished 'tube' run"),
    (lambda f: (f.mkdir(), (f / "params.json").write_text("{}")), "without the driver's marker"),
    (lambda f: f.write_text("a file"), "exists and is not a folder"),
], ids=["finished", "foreign", "own+foreign", "own+subfolder", "own+symlink", "other-scenario", "no-marker", "file"])
def test_a_folder_that_is_not_the_drivers_own_unfinished_run_is_refused(tmp_path, make, words):
    (tmp_path / "precious").write_text("do not overwrite\n")
    make(tmp_path / "target")
    before = snapshot(tmp_path)
    code, err = render(tmp_path, "target")
    assert code == 2 and err.startswith("error: --out target: ") and err.count("\n") == 1, err
    assert words in err, err
    assert snapshot(tmp_path) == before


def test_the_drivers_own_unfinished_run_is_redone_removing_only_its_own_files(tmp_path):
    folder = run_folder(tmp_path / "run", finished=False)
    (folder / "charge.dat").write_text("old\n")
    (folder / ".dump.lammpstrj.123.tmp").write_text("partial")
    code, err = render(tmp_path, "run")
    assert code == 0, err
    names = set(os.listdir(folder))
    assert {"in.drum.lmp", "params.json", "initial.data", "status.json", folders.MARKER} <= names
    assert not names & {"dump.lammpstrj", "charge.dat", ".dump.lammpstrj.123.tmp"}  # the old run's outputs
    assert json.loads((folder / "status.json").read_text())["state"] == "rendered"
    assert json.loads((folder / "params.json").read_text())["n_grains"] == 100
    # an empty folder is taken too; the folder itself is never removed
    (tmp_path / "empty").mkdir()
    assert render(tmp_path, "empty")[0] == 0 and (tmp_path / "empty" / "in.drum.lmp").is_file()


def test_a_deck_edited_by_hand_is_never_replaced_by_a_redo(tmp_path):
    """The README invites editing a rendered deck: rendering (or running) into that folder again is
    refused while the deck differs from the one the driver wrote, and nothing is touched."""
    assert render(tmp_path, "run")[0] == 0
    folder = tmp_path / "run"
    assert render(tmp_path, "run")[0] == 0  # unchanged: the driver's own unfinished run, redone
    deck = folder / "in.drum.lmp"
    deck.write_text(deck.read_text().replace("variable        mu             equal", "variable        mu   equal"))
    before = snapshot(folder)
    code, err = render(tmp_path, "run")
    assert code == 2 and err.count("\n") == 1, err
    assert "holds a deck edited since the driver wrote it (in.drum.lmp)" in err and "lmp -in in.drum.lmp" in err, err
    assert snapshot(folder) == before


def test_a_finished_run_stays_finished_after_a_refused_rerun(tmp_path):
    folder = run_folder(tmp_path / "run", finished=True)
    before = snapshot(folder)
    assert render(tmp_path, "run")[0] == 2
    assert render(tmp_path, str(folder))[0] == 2
    assert snapshot(folder) == before


# ----------------------------------------------------------------------------- one process per folder

HOLDER = """
import sys, time
from driver.folders import check_out, claim
lock = claim(check_out(sys.argv[1], "drum"))
print("locked", flush=True)
time.sleep(120)
"""


def test_a_folder_in_use_is_refused_and_a_killed_holder_leaves_no_stale_lock(tmp_path):
    holder = subprocess.Popen([sys.executable, "-P", "-c", HOLDER, "run"], cwd=tmp_path, stdout=subprocess.PIPE,
                              text=True)
    try:
        assert holder.stdout.readline().strip() == "locked"
        t0 = time.perf_counter()
        code, err = render(tmp_path, "run")
        assert code == 2 and "in use by another run" in err and f"pid {holder.pid}" in err, err
        assert time.perf_counter() - t0 < folders.LOCK_WAIT + 5
        assert not (tmp_path / "run" / "in.drum.lmp").exists()
    finally:
        holder.send_signal(signal.SIGKILL)
        holder.wait(timeout=30)
    code, err = render(tmp_path, "run")  # the kernel dropped the killed holder's lock
    assert code == 0, err


@pytest.mark.mpi
def test_two_runs_into_one_folder_one_is_refused(tmp_path):
    """Two real `python -m driver` runs into the same --out: the second is refused with exit 2 while
    the first runs, and the folder holds the first run's files only (the first is then stopped by
    Ctrl-C, which releases the folder)."""
    long = ["drum", "--preset", "granular2d", "--set", "n_grains=100", "--set", "drum_radius=0.02",
            "--set", "settle_time=0.1", "--set", "run_time=5", "--set", "transient_time=0.1", "--quiet",
            "--no-analysis"]
    first = subprocess.Popen([sys.executable, "-P", "-m", "driver", *long, "--set", "seed=11", "--out", "shared"],
                             cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.time() + 120
        status = tmp_path / "shared" / "status.json"
        while not (status.exists() and folders.read_json(status).get("state") == "running"):
            assert first.poll() is None and time.time() < deadline, first.communicate()
            time.sleep(0.1)
        second = subprocess.run([sys.executable, "-P", "-m", "driver", *long, "--set", "seed=22", "--out", "shared"],
                                cwd=tmp_path, capture_output=True, text=True, timeout=120)
        assert first.poll() is None  # refused because the first holds the folder, not because it ended
        assert second.returncode == 2, second.stderr
        assert "in use by another run" in second.stderr and second.stderr.count("\n") == 1, second.stderr
        first.send_signal(signal.SIGINT)
        out, err = first.communicate(timeout=120)
    finally:
        if first.poll() is None:
            first.kill()
    assert first.returncode == 130, err
    shared = tmp_path / "shared"
    assert json.loads((shared / "params.json").read_text())["seed"] == 11  # params, data and deck: the first run's
    assert (shared / "initial.data").read_text().startswith("tribodem drum: 100 grains, seed 11\n")
    assert "#   seed               11\n" in (shared / "in.drum.lmp").read_text()
    assert json.loads((shared / "status.json").read_text())["state"] == "interrupted"
    code, err = render(tmp_path, "shared")  # released: the unfinished run can be redone
    assert code == 0, err


# ----------------------------------------------------------------------------- full disk

def test_a_full_disk_leaves_no_temporary_files_and_a_failed_status(tmp_path):
    """RLIMIT_FSIZE makes writes beyond 20 kB fail (EFBIG) as a full disk would (ENOSPC)."""
    def limit():
        resource.setrlimit(resource.RLIMIT_FSIZE, (20_000, 20_000))

    proc = subprocess.run([sys.executable, "-P", "-m", "driver", "drum", "--preset", "cohesion2d", "--render-only",
                           "--out", "run"], cwd=tmp_path, preexec_fn=limit, capture_output=True, text=True, timeout=120)
    assert proc.returncode == 1, proc.stderr
    assert proc.stderr.startswith("error: cannot write the run folder run: ") and proc.stderr.count("\n") == 1
    names = os.listdir(tmp_path / "run")
    assert not [n for n in names if ".tmp" in n], names
    status = json.loads((tmp_path / "run" / "status.json").read_text())
    assert status["state"] == "failed" and "File too large" in status["error"]


def test_atomic_writers_remove_their_temporary_file_on_any_error(tmp_path, monkeypatch):
    from analysis.io import write_json_atomic as analysis_write

    def full(*args, **kwargs):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(os, "replace", full)
    with pytest.raises(OSError, match="No space"):
        folders.write_text_atomic(tmp_path / "a.json", "{}")
    with pytest.raises(OSError, match="No space"):
        analysis_write(tmp_path / "b.json", {"x": 1})
    assert os.listdir(tmp_path) == []


def test_the_lock_file_is_released_when_the_holder_ends(tmp_path):
    folder = tmp_path / "f"
    folder.mkdir()
    with folders.FolderLock(folder):
        with pytest.raises(folders.ConfigError, match="in use by another run"):
            folders.FolderLock(folder, wait=0.2)
        with pytest.raises(folders.ConfigError) as refused:  # analyze: the folder is named, it has no --out
            folders.lock_run_folder(folder)
        assert str(refused.value).startswith(f"{folder}: in use by another run"), refused.value
    with folders.FolderLock(folder, wait=0.2):
        pass
    code = textwrap.dedent(f"""
        from driver.folders import FolderLock
        FolderLock({str(folder)!r}, wait=0)
        print('ok')
    """)
    assert subprocess.run([sys.executable, "-P", "-c", code], capture_output=True, text=True).stdout.strip() == "ok"


# ----------------------------------------------------------------------------- finished simulations, edited inputs

TINY_RUN = ["drum", "--preset", "granular2d", "--set", "n_grains=30", "--set", "drum_radius=0.01",
            "--set", "settle_time=0.05", "--set", "transient_time=0.1", "--set", "run_time=0.3", "--quiet"]


def test_a_finished_simulation_not_yet_analysed_is_never_redone(tmp_path):
    """`--no-analysis` leaves a finished simulation without summary.json: running into that folder
    again (other values) is refused, nothing touched; `analyze` still takes it."""
    from driver.cli import main

    cmd = [sys.executable, "-P", "-m", "driver", *TINY_RUN, "--no-analysis", "--out", "run"]
    first = subprocess.run(cmd, cwd=tmp_path, capture_output=True, text=True, timeout=300)
    assert first.returncode == 0, first.stderr
    folder = tmp_path / "run"
    before = snapshot(folder)
    again = subprocess.run([*cmd, "--set", "omega_rpm=10"], cwd=tmp_path, capture_output=True, text=True, timeout=120)
    assert again.returncode == 2 and again.stderr.count("\n") == 1, again.stderr
    assert "holds a finished simulation, not analysed yet" in again.stderr, again.stderr
    assert snapshot(folder) == before
    code, err = render(tmp_path, "run")
    assert code == 2 and "holds a finished simulation" in err, err
    assert snapshot(folder) == before


def test_an_input_edited_by_hand_is_never_replaced_by_a_redo(tmp_path):
    """The grains' data file is the user's once edited, as the deck is."""
    assert render(tmp_path, "run")[0] == 0
    folder = tmp_path / "run"
    data = folder / "initial.data"
    data.write_text(data.read_text() + "\n# my grains\n")
    before = snapshot(folder)
    code, err = render(tmp_path, "run")
    assert code == 2 and err.count("\n") == 1, err
    assert "holds an input edited since the driver wrote it (initial.data)" in err, err
    assert snapshot(folder) == before


@pytest.mark.parametrize("state", ["interrupted", "failed", "rendered"])
def test_files_written_after_the_drivers_last_status_are_never_removed_by_a_redo(tmp_path, state):
    """An interrupted, failed or rendered run ends with the driver's last status.json: a file named
    like the driver's own but written later (the user's table, a figure for a paper, a hand run's
    dump) is not the driver's, so the redo is refused and nothing is touched."""
    folder = run_folder(tmp_path / "run", finished=False)
    (folder / "status.json").write_text(json.dumps({"state": state}))
    last = (folder / "status.json").stat().st_mtime_ns
    for name in ("my_fit.csv", "paper_figure.png"):
        (folder / name).write_text("mine\n")
        os.utime(folder / name, ns=(last + 10**9, last + 10**9))
    before = snapshot(folder)
    code, err = render(tmp_path, "run")
    assert code == 2 and err.count("\n") == 1, err
    assert "files written since the driver last worked in it" in err and "'my_fit.csv'" in err, err
    assert snapshot(folder) == before
    for name in ("my_fit.csv", "paper_figure.png"):  # as old as the status: the driver's, redone
        os.utime(folder / name, ns=(last, last))
    code, err = render(tmp_path, "run")
    assert code == 0, err
    assert not (folder / "my_fit.csv").exists()
