"""A real Slurm: `submit` a tiny study as a job array, wait for it, `collect`, check the table.

Needs a running single-node Slurm (`.ci/setup-slurm.sh` starts one on localhost as root); skips,
saying why, where `sbatch`/`sinfo` are missing or no node is idle.
"""

from __future__ import annotations

import json
import math
import re
import shutil
import subprocess
import sys
import time

import pandas as pd
import pytest

from driver.study_spec import load_study

pytestmark = pytest.mark.whole_machine    # Slurm runs the study's jobs outside this process tree

TIMEOUT = 150  # seconds for the whole array (two ~2 s runs; the cluster is this machine)

STUDY = """\
study: slurm-tiny
scenario: drum
preset: granular2d
base:
  n_grains: 100
  drum_radius: 0.02
  settle_time: 0.1
  run_time: 0.25
  transient_time: 0.08
  dump_interval: 0.04
sweep:
  omega_rpm: [25, 45]
repeats: 1
ranks: 1
results: res
cluster:
  wall_time: "00:05:00"
  setup: ["echo study task starting", "sleep 3"]   # keeps the job queued while submit is tried again
"""


def idle_slurm() -> str | None:
    """None when a node is idle, else why the test cannot run."""
    for tool in ("sbatch", "sinfo", "squeue"):
        if shutil.which(tool) is None:
            return f"Slurm is not installed here (no `{tool}`); run `bash .ci/setup-slurm.sh` as root"
    out = subprocess.run(["sinfo", "--noheader", "--format=%t"], capture_output=True, text=True, timeout=30)
    if out.returncode != 0:
        return f"Slurm is not running (sinfo: {out.stderr.strip()}); run `bash .ci/setup-slurm.sh` as root"
    if not re.search(r"^(idle|mix)", out.stdout, re.M):
        return f"no idle Slurm node (sinfo states: {' '.join(out.stdout.split()) or 'none'})"
    return None


def wait_for(job: str, timeout: float) -> None:
    deadline = time.time() + timeout
    while time.time() < deadline:
        out = subprocess.run(["squeue", "--noheader", "--jobs", job], capture_output=True, text=True, timeout=30)
        if out.returncode == 0 and not out.stdout.strip():
            return
        time.sleep(1)
    subprocess.run(["scancel", job], check=False)  # our own job only
    raise AssertionError(f"job {job} still queued or running after {timeout} s")


def test_submit_a_job_array_to_slurm_then_collect(tmp_path):
    reason = idle_slurm()
    if reason:
        pytest.skip(reason)
    path = tmp_path / "study.yaml"
    path.write_text(STUDY)
    cmd = [sys.executable, "-P", "-m", "driver", "study", str(path)]
    out = subprocess.run([*cmd, "submit"], cwd=tmp_path, capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stdout + out.stderr
    job = re.search(r"submitted slurm_0\.sh: job (\d+)", out.stdout).group(1)
    script = (tmp_path / "res" / "batch" / "slurm_0.sh").read_text()
    assert "#SBATCH --array=0-1" in script and "#SBATCH --time=00:05:00" in script
    twice = subprocess.run([*cmd, "submit"], cwd=tmp_path, capture_output=True, text=True, timeout=120)
    assert twice.returncode == 2 and f"job(s) {job}" in twice.stderr, twice.stdout + twice.stderr
    wait_for(job, TIMEOUT)

    # both tasks ran under Slurm, each in its own run folder
    study = load_study(path)
    results = tmp_path / "res"
    logs = sorted((results / "batch" / "logs").glob(f"{job}_*.out"))
    assert [p.name for p in logs] == [f"{job}_0.out", f"{job}_1.out"]
    assert all("study task starting" in p.read_text() for p in logs)
    out = subprocess.run([*cmd, "collect"], cwd=tmp_path, capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stdout + out.stderr + "\n".join(p.read_text()[-2000:] for p in logs)
    table = pd.read_csv(results / "results.csv")
    assert len(table) == 2 and set(table["state"]) == {"complete"}
    assert sorted(table["omega_rpm"]) == [25, 45]
    assert set(table["launched_via"]) == {"slurm"} and set(table["job"].astype(str)) == {job}
    assert sorted(table["seed"]) == sorted(r.seed for r in study.runs)
    assert table["theta"].map(math.isfinite).all() and (table["wall_time"] > 0).all()
    assert table["log"].map(lambda p: p.endswith((f"{job}_0.out", f"{job}_1.out"))).all()
    for row in table.itertuples():
        status = json.loads((results / row.run_id / "run" / "status.json").read_text())
        assert status["state"] == "complete" and status["ranks"] == 1

    # submitting again submits nothing: every run is complete
    again = subprocess.run([*cmd, "submit"], cwd=tmp_path, capture_output=True, text=True, timeout=120)
    assert again.returncode == 0 and "nothing to submit" in again.stdout
