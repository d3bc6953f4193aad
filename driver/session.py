"""One run, start to finish: config -> run folder (deck, params, grains) -> LAMMPS -> analysis.

Bookkeeping of a run folder (its ownership and lock: folders.py, docs/run_folders.md):
- .tribodem-run   the driver's marker: this folder is a run folder of the driver (scenario, claim)
- .tribodem-lock  flock'ed by the process working in the folder (released when it ends)
- params.json     resolved parameters + derived quantities (what the analysis reads)
- <deck>, initial.data, log.lammps, dump.lammpstrj, ...
- status.json     {"state": "rendered" | "running" | "simulated" | "complete" | "failed" | "interrupted",
                   "simulation": "finished" once LAMMPS completed, "stage" and "error" of a failure,
                   ranks, host, times, versions}
- summary.json    written last, atomically, by the analysis: its presence means "complete".
The analysis only ever runs on a folder whose simulation finished, so a killed, failed or
interrupted run can never gain a summary.json. A folder with summary.json is never overwritten;
the driver's own unfinished run folder is redone (its own files removed, nothing else).
"""

from __future__ import annotations

import datetime as _dt
import json
import math
import os
import platform
import socket
import time
from pathlib import Path
from typing import Any

from . import files
from .config import GrainParameters
from .console import EXIT_FAILED, EXIT_OK, EXIT_USAGE, ConfigError, Interrupted, Interrupts, RunFailed, error, \
    one_line
from .folders import PARAMS, STATUS, SUMMARY, OutPlan, claim, lock_run_folder, read_json, record_inputs, \
    hand_run_result, run_finished, simulation_finished, write_json_atomic, write_text_atomic
from .scenarios import Scenario

__all__ = ["SUMMARY", "STATUS", "PARAMS", "write_json_atomic", "is_complete", "run_scenario", "render_folder",
           "analyze_folder", "analyze_command", "simulation_finished"]


def is_complete(folder: Path) -> bool:
    return (Path(folder) / SUMMARY).is_file()


def default_out_folder(scenario: str, preset: str | None) -> Path:
    stamp = _dt.datetime.now().strftime("%Y%m%d-%H%M%S")
    base = Path("runs") / f"{scenario}-{preset or 'custom'}-{stamp}"
    folder, n = base, 1
    while folder.exists():
        n += 1
        folder = base.with_name(f"{base.name}-{n}")
    return folder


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
    status = read_json(Path(folder) / STATUS)
    status.update(state=state, finished=_dt.datetime.now().isoformat(timespec="seconds"), **extra)
    write_json_atomic(Path(folder) / STATUS, status)


def mark_simulating(folder: str | os.PathLike) -> None:
    """A batch task with the site's LAMMPS (templates/batch_lmp.j2) is about to run the deck it
    rendered: status `running` (stage simulation), as the driver's own runs say. A task killed in
    its simulation then leaves a folder the driver redoes, as after a killed driver run; with the
    status left at `rendered`, the deck's outputs would be taken for a run of the deck by hand,
    which a redo must not touch (folders.written_after_the_driver)."""
    folder = Path(folder)
    status = read_json(folder / STATUS)
    if status.get("state") != "rendered":
        raise ConfigError(f"{folder}: status {status.get('state', 'missing')!r}, not 'rendered': "
                          "only a folder the driver just rendered is marked as simulating")
    status.update(state="running", stage="simulation", via="site lmp",
                  started=_dt.datetime.now().isoformat(timespec="seconds"))
    write_json_atomic(folder / STATUS, status)


def _try_status(folder: Path, state: str, **extra: Any) -> None:
    """finish_status, but never fail (e.g. the disk is full): the first error is the one to report."""
    try:
        finish_status(folder, state, **extra)
    except Exception:
        pass


def prepare_folder(scenario: Scenario, params: GrainParameters, folder: Path, *, ranks: int,
                   state: str = "running") -> dict[str, Any]:
    """Rank 0, in a claimed folder: write deck, params, grains, then status.json."""
    from .render import render

    folder = Path(folder)
    write_json_atomic(folder / STATUS, {"state": "preparing", **provenance(ranks)})
    derived = scenario.module.derived(params)
    resolved = {"scenario": scenario.name, **params.model_dump(), **derived}
    write_json_atomic(folder / PARAMS, resolved)
    deck = render(scenario.module.TEMPLATE, scenario.module.context(params))
    write_text_atomic(folder / scenario.module.DECK_NAME, deck)
    before = set(os.listdir(folder))
    scenario.module.write_initial_grains(params, folder)
    record_inputs(folder, scenario.module.DECK_NAME, sorted(set(os.listdir(folder)) - before))
    write_json_atomic(folder / STATUS, {"state": state, **provenance(ranks)})
    return resolved


def _claim_and_prepare(scenario: Scenario, params: GrainParameters, plan: OutPlan, ranks: int, state: str):
    """(lock, resolved, None) or (lock|None, None, (exit code, message)); rank 0."""
    try:
        lock = claim(plan)
    except ConfigError as exc:
        return None, None, (EXIT_USAGE, str(exc))
    try:
        return lock, prepare_folder(scenario, params, plan.path, ranks=ranks, state=state), None
    except Exception as exc:  # a full disk, a vanished folder...
        reason = f"cannot write the run folder {plan.shown}: {one_line(exc)}"
        _try_status(plan.path, "failed", stage="prepare", error=reason)
        return lock, None, (EXIT_FAILED, reason)


def render_folder(scenario: Scenario, params: GrainParameters, plan: OutPlan) -> int:
    """--render-only (rank 0, no MPI): the run folder without running it; status "rendered"."""
    lock, _, problem = _claim_and_prepare(scenario, params, plan, ranks=1, state="rendered")
    try:
        if problem:
            return error(problem[1], problem[0])
        print(plan.path / scenario.module.DECK_NAME)
        return EXIT_OK
    finally:
        if lock is not None:
            lock.release()


def run_scenario(scenario: Scenario, params: GrainParameters, plan: OutPlan, *, quiet: bool,
                 analyze: bool = True) -> int:
    """Collective over MPI world: every rank calls it with the same validated parameters and plan
    (the folder is rank 0's). Returns the exit code, the same on every rank; prints one line."""
    from .lammps_env import mpi_comm
    from .run import RunStopped, run_lammps

    with Interrupts() as interrupts:
        comm = mpi_comm()
        rank, ranks = comm.Get_rank(), comm.Get_size()
        # every rank has finished its read-only check_out before rank 0 changes the folder (a
        # broadcast alone does not wait for the other ranks; matters where MPI started earlier,
        # e.g. several runs from one MPI program)
        comm.Barrier()
        plan = comm.bcast(plan, root=0)
        folder = plan.path
        lock = resolved = problem = None
        if rank == 0:
            lock, resolved, problem = _claim_and_prepare(scenario, params, plan, ranks, "running")
        problem, resolved = comm.bcast((problem, resolved), root=0)
        try:
            if problem:
                return error(problem[1], problem[0])
            total = resolved.get("settle_steps", 0) + resolved.get("run_steps", 0)

            def should_stop() -> bool:
                return bool(comm.allreduce(1 if interrupts.triggered else 0))

            t0 = time.perf_counter()
            outcome, detail, loop = "simulated", "", 0.0
            if should_stop():
                outcome = "interrupted"
            else:
                try:
                    loop = run_lammps(scenario.deck_path(folder), total_steps=total, dt=resolved["dt"], quiet=quiet,
                                      comm=comm, should_stop=should_stop)
                except RunStopped:
                    outcome = "interrupted"
                except Exception as exc:  # LAMMPS' errors (lost atoms, ...) arrive on every rank
                    outcome, detail = "failed", f"LAMMPS failed: {one_line(exc)}"
            signum = comm.bcast(interrupts.signum, root=0) or interrupts.signum
            if rank == 0:
                code = _record_simulation(folder, plan, outcome, detail, signum, resolved, total,
                                          time.perf_counter() - t0, loop)
                if code == EXIT_OK and analyze:
                    code = _analysis_step(folder, plan, interrupts)
            else:
                code = None
            wait_idle(comm)  # the other ranks sleep through rank 0's analysis instead of spinning in MPI
            code = comm.bcast(code, root=0)
            if rank == 0 and code == EXIT_OK and not quiet:
                print(f"run folder: {folder}")
            return code
        finally:
            if lock is not None:
                lock.release()


def wait_idle(comm, poll: float = 0.02) -> None:
    """A barrier that sleeps while it waits: MPI's own waits spin at full speed, which on a shared
    machine takes a core from other work for the whole of rank 0's analysis (seconds to minutes)."""
    request = comm.Ibarrier()
    while not request.Test():
        time.sleep(poll)


def _record_simulation(folder: Path, plan: OutPlan, outcome: str, detail: str, signum: int | None,
                       resolved: dict, total: int, wall: float, loop: float) -> int:
    """Rank 0: status.json after the LAMMPS run; the exit code (0 = go on)."""
    if outcome == "interrupted":
        name = Interrupted(signum or 2)
        _try_status(folder, "interrupted", stage="simulation", error=f"{name} during the simulation")
        return error(f"interrupted ({name}) during the simulation: {plan.shown} is unfinished (status "
                     "interrupted); the same command redoes it", name.code, prefix="")
    if outcome == "failed":
        _try_status(folder, "failed", stage="simulation", error=detail)
        return error(f"{detail} (run folder {plan.shown}: status failed; log.lammps has the details)", EXIT_FAILED)
    atom_steps = resolved.get("n_grains", 0) * total
    try:
        finish_status(folder, "simulated", simulation="finished", wall_time=wall, loop_time=loop,
                      atom_steps_per_second=atom_steps / loop if loop > 0 else None)
    except Exception as exc:
        return error(f"cannot write {STATUS} in {plan.shown}: {one_line(exc)}", EXIT_FAILED)
    return EXIT_OK


def _analysis_step(folder: Path, plan: OutPlan, interrupts: Interrupts) -> int:
    """Rank 0, after a finished simulation: the analysis, interruptible at once (nothing collective)."""
    try:
        with interrupts.raising():
            analyze_folder(folder)
    except Interrupted as exc:
        _try_status(folder, "interrupted", stage="analysis", error=f"{exc} during the analysis")
        return error(f"interrupted ({exc}) during the analysis of {plan.shown}: the simulation is done; "
                     f"`python -m driver analyze {plan.shown}` finishes it", exc.code, prefix="")
    except ConfigError as exc:  # e.g. params.json unreadable: the run cannot be analysed
        _try_status(folder, "failed", stage="analysis", error=str(exc))
        return error(f"cannot analyse {plan.shown}: {exc}", EXIT_FAILED)
    except RunFailed as exc:
        return error(exc, EXIT_FAILED)
    return EXIT_OK


# ----------------------------------------------------------------------------------------------
# analysis
# ----------------------------------------------------------------------------------------------

def read_run_params(folder: Path) -> dict[str, Any]:
    """params.json of a run folder, checked: JSON, an object, a known scenario, every parameter
    valid for that scenario's schema and every number finite. ConfigError (one line) otherwise."""
    from .config import check_values
    from .scenarios import SCENARIOS

    path = Path(folder) / PARAMS
    if not path.is_file():
        raise ConfigError(f"{folder}: not a run folder (no {PARAMS})")
    try:
        params = json.loads(path.read_text(), parse_constant=lambda name: float(name))
    except UnicodeDecodeError:
        raise ConfigError(f"{path}: not a text file") from None
    except json.JSONDecodeError as exc:
        raise ConfigError(f"{path}: not valid JSON ({exc.msg} at line {exc.lineno})") from None
    except (ValueError, RecursionError) as exc:  # e.g. an integer of more than 4300 digits
        raise ConfigError(f"{path}: not valid JSON ({str(exc)[:120]})") from None
    except OSError as exc:
        raise ConfigError(f"{path}: cannot read it ({exc.strerror or exc})") from None
    if not isinstance(params, dict):
        raise ConfigError(f"{path}: must be a JSON object of parameters, got {type(params).__name__}")
    name = params.get("scenario")
    if name not in SCENARIOS:
        raise ConfigError(f"{path}: scenario = {name!r}: unknown; allowed: {', '.join(SCENARIOS)}")
    check_values(SCENARIOS[name].schema, params, str(path))
    for key in ("dt",):
        value = params.get(key)
        if not isinstance(value, (int, float)) or isinstance(value, bool) or not (math.isfinite(value) and value > 0):
            raise ConfigError(f"{path}: {key} = {value!r}: must be a finite number > 0")
    return params


def check_dumps(folder: Path, scenario: Scenario) -> None:
    """Every LAMMPS text dump of the folder is complete and finite (analysis.dump.check_dump), and
    the scenario's main dump exists and reaches the end of the run; ConfigError (one line) otherwise."""
    from analysis.dump import check_dump

    main = Path(folder) / scenario.module.DUMP_FILE
    if not main.is_file():
        raise ConfigError(f"{main}: missing (the run wrote no dump; nothing to analyse)")
    for dump in sorted(Path(folder).glob("*.lammpstrj")):
        try:
            extent = check_dump(dump)
        except ValueError as exc:
            raise ConfigError(one_line(exc)) from None
        except OSError as exc:
            raise ConfigError(f"{dump}: cannot read it ({exc.strerror or exc})") from None
        if dump == main:
            check_main_dump_reaches_the_end(folder, main, extent.last_step)


def check_main_dump_reaches_the_end(folder: Path, main: Path, last_step: int) -> None:
    """The main dump (a frame every dump_every steps to the deck's end, templates/base.lmp.j2) holds
    the frame of the last multiple of dump_every before the step the deck ended at: whole frames
    cut off its end (an interrupted copy) would otherwise pass for a shorter run. Folders whose
    deck did not record its last step are not checked."""
    end = read_json(Path(folder) / files.DECK_FINISHED).get("step")
    every = read_json(Path(folder) / files.DECK_VALUES).get("dump_every")
    if not all(isinstance(v, int) and not isinstance(v, bool) and v > 0 for v in (end, every)):
        return
    expected = end - end % every
    if last_step != expected:
        raise ConfigError(f"{main}: its last frame is step {last_step}, but the deck ran to step {end} with a frame "
                          f"every {every} steps, so the last frame is step {expected}: frames are missing from its end "
                          "(cut short, e.g. an interrupted copy); copy the dump again or rerun")


def analyze_folder(folder: Path) -> dict[str, Any]:
    """Post-process a run folder (serial, rank 0, folder locked by the caller) with its scenario's
    analysis; summary.json comes last. Only a folder whose simulation finished is analysed.
    Raises ConfigError (not analysable: nothing written) or RunFailed (status failed, reason)."""
    from .scenarios import SCENARIOS

    folder = Path(folder)
    status = read_json(folder / STATUS)
    if not run_finished(folder):
        state = status.get("state", "unknown (no status.json)")
        if hand_run_result(folder) is False:
            state += ", and a later run of its deck by hand did not reach its end"
        raise ConfigError(f"{folder}: its simulation did not finish (status {state}); an unfinished run is not "
                          "analysed: run it again with the same command")
    params = read_run_params(folder)
    scenario = SCENARIOS[params["scenario"]]
    (folder / SUMMARY).unlink(missing_ok=True)  # a summary exists only if this analysis succeeds
    try:
        check_dumps(folder, scenario)
    except ConfigError as exc:
        _try_status(folder, "failed", stage="analysis", error=str(exc))
        raise RunFailed(f"cannot analyse {folder}: {exc}") from None
    finish_status(folder, "analyzing", simulation="finished")
    t0 = time.perf_counter()
    try:
        if params.get("movie"):  # `--set movie=true`: the movie first, so that summary.json stays the last file
            from .movie import movie_at_end

            movie_at_end(folder)
        summary = scenario.analyze(folder)
    except Exception as exc:
        (folder / SUMMARY).unlink(missing_ok=True)
        reason = f"analysis failed: {type(exc).__name__}: {one_line(exc)}"
        _try_status(folder, "failed", stage="analysis", error=reason)
        raise RunFailed(f"{reason} (run folder {folder}: status failed)") from None
    except BaseException:
        (folder / SUMMARY).unlink(missing_ok=True)
        raise
    finish_status(folder, "complete", analysis_time=time.perf_counter() - t0)
    return summary


def analyze_command(folder: Path) -> int:
    """`python -m driver analyze DIR`: lock, check, analyse; the exit code (one line on failure)."""
    folder = Path(folder)
    if not folder.is_dir():
        return error(f"{folder}: {'not a folder' if folder.exists() else 'no such folder'}")
    if not (folder / PARAMS).is_file():
        return error(f"{folder}: not a run folder (no {PARAMS})")
    if not (folder / STATUS).is_file():
        return error(f"{folder}: not a run folder of the driver (no {STATUS})")
    try:
        lock = lock_run_folder(folder)
    except ConfigError as exc:
        return error(exc)
    with lock, Interrupts() as interrupts:
        try:
            with interrupts.raising():
                analyze_folder(folder)
        except Interrupted as exc:
            _try_status(folder, "interrupted", stage="analysis", error=f"{exc} during the analysis")
            return error(f"interrupted ({exc}) during the analysis of {folder}; it has no summary", exc.code,
                         prefix="")
        except ConfigError as exc:
            return error(exc)
        except RunFailed as exc:
            return error(exc, EXIT_FAILED)
    print(f"analysed: {folder / SUMMARY}")
    return EXIT_OK
