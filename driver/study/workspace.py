"""The results folder of a study: file names, a run's request and state point, its state, the index."""

from __future__ import annotations

import datetime as _dt
import json
import os
import subprocess
import sys
from pathlib import Path
from typing import Any

from ..folders import awaits_analysis, write_text_atomic
from ..session import is_complete, write_json_atomic
from .spec import Run, Study

REQUEST = "request.yaml"
POINT = "point.json"
LAUNCH = "launch.json"
RUN_LOG = "run.log"
RUN_SUBDIR = "run"
INDEX = "index.json"
# Environment variables of an MPI launch: a run started from a process that is itself under
# mpirun must not inherit them, or its own mpirun would join the parent's job.
MPI_ENV_PREFIXES = ("PMI_", "PMIX_", "HYDRA_", "MPIR_", "OMPI_", "MPICH_INTERFACE")


def git_commit() -> str | None:
    """Commit of the toolkit's source checkout (with -dirty), or None when not in a git work tree."""
    root = Path(__file__).resolve().parents[2]
    try:
        head = subprocess.run(["git", "-C", str(root), "rev-parse", "HEAD"], capture_output=True, text=True,
                              timeout=10)
        if head.returncode != 0:
            return None
        dirty = subprocess.run(["git", "-C", str(root), "status", "--porcelain", "--untracked-files=no"],
                               capture_output=True, text=True, timeout=10).stdout.strip()
        return head.stdout.strip() + ("-dirty" if dirty else "")
    except (OSError, subprocess.SubprocessError):
        return None


def prepare_run(study: Study, run: Run, results: Path) -> Path:
    """Write the run's request.yaml and point.json (its state point; rewritten identical)."""
    import yaml

    folder = results / run.run_id
    folder.mkdir(parents=True, exist_ok=True)
    header = (f"# {study.settings.study}: run {run.run_id}, point {run.point_index}, repeat {run.repeat}\n"
              f"# re-run alone: python -m driver {study.scenario.name} --preset none --config {REQUEST} "
              f"--out {RUN_SUBDIR}\n")
    text = header + yaml.safe_dump(run.request, sort_keys=False)
    request = folder / REQUEST
    if not request.exists() or request.read_text() != text:
        write_text_atomic(request, text)
    write_json_atomic(folder / POINT, {
        "study": study.settings.study, "scenario": study.scenario.name, "run_id": run.run_id,
        "point_id": run.point_id, "point_index": run.point_index, "repeat": run.repeat, "seed": run.seed,
        "swept": run.swept, "ranks": study.settings.ranks,
    })
    return folder


def driver_command(study: Study, folder: Path, *, python: str, mpirun: list[str]) -> list[str]:
    return [*mpirun, python, "-P", "-m", "driver", study.scenario.name, "--preset", "none",
            "--config", str(folder / REQUEST), "--out", str(folder / RUN_SUBDIR), "--quiet"]


def analysis_command(folder: Path, *, python: str) -> list[str]:
    return [python, "-P", "-m", "driver", "analyze", str(folder / RUN_SUBDIR)]


def launch_command(study: Study, folder: Path, *, python: str, mpirun: list[str]) -> list[str]:
    """The command that finishes the run: only its analysis when its simulation finished already
    (a new run into that folder is refused: a finished simulation is never overwritten), else the
    whole run."""
    if awaits_analysis(folder / RUN_SUBDIR):
        return analysis_command(folder, python=python)
    return driver_command(study, folder, python=python, mpirun=mpirun)


def local_mpirun(ranks: int) -> list[str]:
    sibling = Path(sys.executable).parent / "mpirun"
    return [str(sibling) if sibling.exists() else "mpirun", "-np", str(ranks)]


def child_environment() -> dict[str, str]:
    return {k: v for k, v in os.environ.items() if not k.startswith(MPI_ENV_PREFIXES)}


def run_state(folder: Path) -> dict[str, Any]:
    """complete / failed / interrupted / incomplete / pending, with the error of a failed or
    interrupted run (interrupted: stopped by a signal, its own or the study's; redone by `run`),
    and `"simulation": "finished"` when only its analysis is left to do (launch_command)."""
    run_dir = folder / RUN_SUBDIR
    if is_complete(run_dir):
        return {"state": "complete"}
    left = {"simulation": "finished"} if awaits_analysis(run_dir) else {}
    status = _read_json(run_dir / "status.json")
    launch = _read_json(folder / LAUNCH)
    for record in (status, launch):
        if record.get("state") in ("failed", "interrupted"):
            return {"state": record["state"], "error": record.get("error"),
                    **({"returncode": record["returncode"]} if "returncode" in record else {}), **left}
    return {"state": "incomplete" if run_dir.exists() or launch else "pending", **left}


def _read_json(path: Path) -> dict:
    try:
        return json.loads(Path(path).read_text())
    except (OSError, ValueError):
        return {}


def write_index(study: Study, results: Path, states: dict[str, dict]) -> None:
    write_json_atomic(results / INDEX, {
        "study": study.settings.study, "file": str(Path(study.source.path).resolve()), "quick": study.quick,
        "scenario": study.scenario.name, "swept": study.swept, "repeats": study.settings.repeats,
        "updated": _dt.datetime.now().isoformat(timespec="seconds"),
        "runs": [{"run_id": r.run_id, "point_index": r.point_index, "repeat": r.repeat, "seed": r.seed,
                  "swept": r.swept, **states.get(r.run_id, {"state": "pending"})} for r in study.runs],
    })
