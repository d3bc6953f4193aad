"""One run, start to finish: config -> run folder (deck, params, grains) -> LAMMPS -> analysis.

Bookkeeping of a run folder:
- params.json     resolved parameters + derived quantities (what the analysis reads)
- <deck>, initial.data, log.lammps, dump.lammpstrj
- status.json     {"state": "running" | "failed" | "complete", ranks, host, times, versions}
- summary.json    written last, atomically, by the analysis: its presence means "complete".
A folder with summary.json is never overwritten; a folder without one (a killed or failed
run) is redone from scratch.
"""

from __future__ import annotations

import datetime as _dt
import json
import os
import platform
import shutil
import socket
import time
from pathlib import Path
from typing import Any

from .config import ConfigError, GrainParameters
from .scenarios import Scenario

SUMMARY = "summary.json"
STATUS = "status.json"
PARAMS = "params.json"


def write_json_atomic(path: Path, data: Any) -> None:
    path = Path(path)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    tmp.write_text(json.dumps(data, indent=2, sort_keys=False, default=_jsonable) + "\n")
    os.replace(tmp, path)


def _jsonable(value: Any) -> Any:
    if hasattr(value, "tolist"):
        return value.tolist()
    raise TypeError(f"not JSON serialisable: {value!r}")


def is_complete(folder: Path) -> bool:
    return (Path(folder) / SUMMARY).is_file()


def check_out_folder(folder: Path | None) -> None:
    """Before any work: refuse to touch a folder that holds a finished run."""
    if folder is not None and is_complete(folder):
        raise ConfigError(f"--out {folder}: holds a finished run ({SUMMARY}); choose another folder")


def default_out_folder(scenario: str, preset: str | None) -> Path:
    stamp = _dt.datetime.now().strftime("%Y%m%d-%H%M%S")
    return Path("runs") / f"{scenario}-{preset or 'custom'}-{stamp}"


def prepare_folder(scenario: Scenario, params: GrainParameters, folder: Path, *, ranks: int) -> dict[str, Any]:
    """Rank 0: (re)create the folder of an unfinished run and write deck, params and grains."""
    from .render import render

    folder = Path(folder)
    if folder.exists():
        shutil.rmtree(folder)  # an unfinished run: its partial outputs must not mix with the new ones
    folder.mkdir(parents=True)
    derived = scenario.module.derived(params)
    resolved = {"scenario": scenario.name, **params.model_dump(), **derived}
    write_json_atomic(folder / PARAMS, resolved)
    deck = render(scenario.module.TEMPLATE, scenario.module.context(params))
    (folder / scenario.module.DECK_NAME).write_text(deck)
    scenario.module.write_initial_grains(params, folder)
    write_json_atomic(folder / STATUS, {"state": "running", **provenance(ranks)})
    return resolved


def provenance(ranks: int) -> dict[str, Any]:
    import importlib.metadata as md

    def version(name: str) -> str | None:
        try:
            return md.version(name)
        except md.PackageNotFoundError:
            return None

    return {
        "started": _dt.datetime.now().isoformat(timespec="seconds"),
        "host": socket.gethostname(),
        "ranks": ranks,
        "python": platform.python_version(),
        "tribodem": version("tribodem"),
        "lammps": version("lammps"),
    }


def finish_status(folder: Path, state: str, **extra: Any) -> None:
    status_path = Path(folder) / STATUS
    status = json.loads(status_path.read_text()) if status_path.exists() else {}
    status.update(state=state, finished=_dt.datetime.now().isoformat(timespec="seconds"), **extra)
    write_json_atomic(status_path, status)


def run_scenario(scenario: Scenario, params: GrainParameters, folder: Path | None, *, preset: str | None,
                 quiet: bool, analyze: bool = True) -> Path:
    """Collective over MPI world: every rank calls it with the same validated parameters."""
    from .lammps_env import mpi_comm
    from .run import run_lammps

    comm = mpi_comm()
    rank, ranks = comm.Get_rank(), comm.Get_size()
    folder = comm.bcast(Path(folder) if folder else default_out_folder(scenario.name, preset), root=0)
    error = None
    if rank == 0:
        try:
            resolved = prepare_folder(scenario, params, folder, ranks=ranks)
        except Exception as exc:  # e.g. an unwritable folder: every rank must stop
            error = f"cannot prepare {folder}: {exc}"
    error = comm.bcast(error, root=0)
    if error:
        raise RuntimeError(error)
    resolved = comm.bcast(resolved if rank == 0 else None, root=0)
    total = resolved.get("settle_steps", 0) + resolved.get("run_steps", 0)
    t0 = time.perf_counter()
    try:
        loop = run_lammps(scenario.deck_path(folder), total_steps=total, dt=resolved["dt"], quiet=quiet, comm=comm)
    except Exception as exc:
        if rank == 0:
            finish_status(folder, "failed", error=str(exc))
        raise
    wall = time.perf_counter() - t0
    comm.Barrier()
    if rank == 0:
        atom_steps = resolved.get("n_grains", 0) * total
        finish_status(folder, "simulated", wall_time=wall, loop_time=loop,
                      atom_steps_per_second=atom_steps / loop if loop > 0 else None)
        if analyze:
            analyze_folder(folder)
    comm.Barrier()
    return folder


def analyze_folder(folder: Path) -> dict[str, Any]:
    """Post-process a run folder (serial) with its scenario's analysis; summary.json comes last."""
    from .scenarios import SCENARIOS

    name = json.loads((Path(folder) / PARAMS).read_text())["scenario"]
    t0 = time.perf_counter()
    summary = SCENARIOS[name].analyze(Path(folder))
    finish_status(folder, "complete", analysis_time=time.perf_counter() - t0)
    return summary
