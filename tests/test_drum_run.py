"""A real, short 2D cohesive drum through the command line on 2 MPI ranks, end to end."""

from __future__ import annotations

import json
import math
import signal
import subprocess
import sys
import time

import pytest

SUMMARY_KEYS = ("theta", "theta_top", "theta_bottom", "delta_theta", "sigma_mean", "froude", "bond", "n_frames")
PLOTS = ("snapshot.png", "interface.png", "sigma.png", "velocity_profile.png")


@pytest.fixture(scope="module")
def drum_run(finished_run, small_drum_args):
    return finished_run("drum", ["drum", *small_drum_args])


@pytest.mark.mpi
def test_run_folder_holds_deck_params_log_dumps_summary_and_plots(drum_run):
    for name in ("in.drum.lmp", "params.json", "initial.data", "log.lammps", "dump.lammpstrj", "status.json", *PLOTS):
        assert (drum_run / name).is_file(), name
    status = json.loads((drum_run / "status.json").read_text())
    assert status["state"] == "complete" and status["ranks"] == 2
    summary = json.loads((drum_run / "summary.json").read_text())
    for key in SUMMARY_KEYS:
        assert key in summary and math.isfinite(summary[key]), key
    params = json.loads((drum_run / "params.json").read_text())
    assert summary["bond"] == params["bond"] == 2.0
    assert summary["froude"] == pytest.approx(params["omega"] ** 2 * params["drum_radius"] / 9.81)


@pytest.mark.mpi
def test_the_drum_turned_and_the_bed_is_inclined(drum_run):
    summary = json.loads((drum_run / "summary.json").read_text())
    # half a second at 30 rpm lifts a cohesive bed well above flat, on the +y side
    assert 10 < summary["theta"] < 70
    assert summary["n_frames"] >= 15


@pytest.mark.mpi
def test_a_finished_run_is_never_overwritten(drum_run, driver_cli):
    before = (drum_run / "summary.json").read_bytes()
    out = driver_cli("drum", "--out", str(drum_run))
    assert out.returncode == 2 and "finished run" in out.stderr
    assert (drum_run / "summary.json").read_bytes() == before


@pytest.mark.mpi
def test_the_rendered_deck_runs_under_the_wheels_lmp(drum_run, tmp_path, mpirun):
    """The deck in a run folder is a plain LAMMPS input: `mpirun -np 2 lmp -in deck` runs it, and
    runs it the same way twice (the ranks' rebalancing depends on the grains only, not on timing)."""
    import shutil

    finals = []
    for attempt in ("a", "b"):
        folder = tmp_path / attempt
        folder.mkdir()
        for name in ("in.drum.lmp", "initial.data"):
            shutil.copy(drum_run / name, folder / name)
        deck = (folder / "in.drum.lmp").read_text()
        # shorten it by editing the variables at the top, as a user would (the rotation phase spans
        # two rebalancings, every 200 steps), and save the end state to full precision
        deck = deck.replace("variable        run_steps      equal", "variable        run_steps      equal 400 #")
        deck = deck.replace("variable        settle_steps   equal", "variable        settle_steps   equal 200 #")
        deck += "write_dump all custom final.dump id x y z vx vy vz modify sort id format float %.17g\n"
        (folder / "in.drum.lmp").write_text(deck)
        out = subprocess.run([str(mpirun), "-np", "2", str(mpirun.parent / "lmp"), "-in", "in.drum.lmp"], cwd=folder,
                             capture_output=True, text=True, timeout=300)
        assert out.returncode == 0, out.stdout[-2000:] + out.stderr
        assert "cohesion/bond" in deck and "Loop time" in out.stdout
        finals.append((folder / "final.dump").read_text())
    assert finals[0] == finals[1]


@pytest.mark.mpi
def test_a_killed_run_leaves_no_summary_and_is_redone(driver_cli, tmp_path, mpirun, small_drum_args):
    cmd = [str(mpirun), "-np", "2", sys.executable, "-P", "-m", "driver", "drum", *small_drum_args, "--quiet",
           "--out", "killed"]
    proc = subprocess.Popen(cmd, cwd=tmp_path, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    folder = tmp_path / "killed"
    deadline = time.time() + 120
    while not (folder / "dump.lammpstrj").exists() and time.time() < deadline:
        time.sleep(0.2)
    time.sleep(1.0)
    proc.send_signal(signal.SIGKILL)
    proc.wait(timeout=60)
    subprocess.run(["pkill", "-9", "-f", "--", "--out killed"], check=False)
    assert not (folder / "summary.json").exists()
    assert json.loads((folder / "status.json").read_text())["state"] == "running"
    # the same command again redoes the unfinished run
    shorter = [a.replace("run_time=0.6", "run_time=0.3").replace("transient_time=0.2", "transient_time=0.1")
               for a in small_drum_args]  # (a parameter given twice would be refused)
    out = driver_cli("drum", *shorter, "--quiet", "--out", "killed", nprocs=2)
    assert out.returncode == 0, out.stderr
    assert (folder / "summary.json").exists()
