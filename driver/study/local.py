"""`run`: the runs of a study on this machine, several at once, each its own MPI process."""

from __future__ import annotations

import ctypes
import datetime as _dt
import os
import shlex
import signal
import socket
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..console import EXIT_FAILED, Interrupted, Interrupts, error
from ..session import is_complete, write_json_atomic
from .plan import local_slots
from .spec import Run, Study
from .table import draw_plots
from .workspace import (INDEX, LAUNCH, RUN_LOG, RUN_SUBDIR, _read_json, child_environment, git_commit,
                        launch_command, local_mpirun, prepare_run, run_state, write_index)

TAIL_LINES = 15
# after SIGINT / SIGTERM: how long the running runs get to stop at their next chunk and record
# `interrupted` before their process groups are killed
STOP_WAIT = 60.0


@dataclass
class Active:
    run: Run
    proc: subprocess.Popen
    log: Any
    log_start: int    # where this launch's output begins in run.log
    started: float


def _tail(path: Path, start: int = 0, n: int = TAIL_LINES) -> str:
    """The last `n` non-empty lines of `path` from byte `start` on."""
    try:
        with open(path, "rb") as handle:
            handle.seek(start)
            text = handle.read().decode(errors="replace")
    except OSError:
        return ""
    lines = [line for line in text.splitlines() if line.strip()]
    return "\n".join(lines[-n:])


_PR_SET_PDEATHSIG = 1    # linux/prctl.h


def _stopped_with_the_study():
    """A `preexec_fn` for a run (Linux; None elsewhere): the kernel sends the run's mpirun SIGTERM
    when the study process ends, however it ends (SIGKILL included, which the study cannot forward),
    and the run then stops as on the study's own SIGTERM and records `interrupted`. libc is looked
    up here, in the study, so that the forked child only makes the call."""
    if not sys.platform.startswith("linux"):
        return None
    try:
        prctl = ctypes.CDLL(None, use_errno=True).prctl
    except (OSError, AttributeError):
        return None
    study_pid, term = os.getpid(), int(signal.SIGTERM)

    def arm() -> None:
        prctl(_PR_SET_PDEATHSIG, term, 0, 0, 0)
        if os.getppid() != study_pid:    # the study ended before the signal was armed
            os.kill(os.getpid(), term)

    return arm


def _launch(study: Study, run: Run, results: Path, commit: str | None) -> Active:
    folder = prepare_run(study, run, results)
    cmd = launch_command(study, folder, python=sys.executable, mpirun=local_mpirun(study.settings.ranks))
    launched = _dt.datetime.now().isoformat(timespec="seconds")
    write_json_atomic(folder / LAUNCH, {"via": "local", "state": "running", "host": socket.gethostname(),
                                        "launched": launched, "git_commit": commit, "command": shlex.join(cmd)})
    # appended, never truncated: the output of an earlier launch (e.g. the simulation of a run
    # that is now only analysed) stays, each launch under a header line
    log = open(folder / RUN_LOG, "a")
    log.write(f"== {launched}: {shlex.join(cmd)}\n")
    log.flush()
    # its own process group: a signal reaches it only through us (_stop, once), and it is stopped
    # as a whole (mpirun and its ranks); the group's id (= pid) is in launch.json
    proc = subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
                            env=child_environment(), cwd=folder, process_group=0,
                            preexec_fn=_stopped_with_the_study())
    write_json_atomic(folder / LAUNCH, {**_read_json(folder / LAUNCH), "pid": proc.pid})
    return Active(run, proc, log, log.tell(), time.perf_counter())


def _finish(active: Active, results: Path, stopped_by: int | None = None) -> dict[str, Any]:
    """The run's outcome (complete, failed, or interrupted when we stopped it with `stopped_by`),
    recorded in its launch.json."""
    active.log.close()
    folder = results / active.run.run_id
    launch = _read_json(folder / LAUNCH)
    wall = time.perf_counter() - active.started
    code = active.proc.returncode
    if code == 0 and is_complete(folder / RUN_SUBDIR):
        launch.update(state="complete", returncode=0, wall_time=wall)
        write_json_atomic(folder / LAUNCH, launch)
        return {"state": "complete", "wall_time": wall}
    if stopped_by is not None:
        state, reason = "interrupted", f"stopped by {signal.Signals(stopped_by).name} to the study"
    else:
        state, reason = "failed", _tail(folder / RUN_LOG, active.log_start) or f"exit code {code}"
    launch.update(state=state, returncode=code, wall_time=wall, error=reason)
    write_json_atomic(folder / LAUNCH, launch)
    return {"state": state, "returncode": code, "error": reason, "wall_time": wall}


def run_local(study: Study, results: Path, args) -> int:
    results.mkdir(parents=True, exist_ok=True)
    states = {r.run_id: run_state(results / r.run_id) for r in study.runs}
    todo = [r for r in study.runs if states[r.run_id]["state"] != "complete"]
    for run in study.runs:
        if states[run.run_id]["state"] == "complete":
            _mark_complete(results / run.run_id)
    slots = local_slots(study.settings.ranks, args.jobs)
    skipped = len(study.runs) - len(todo)
    only_analysis = sum(states[r.run_id].get("simulation") == "finished" for r in todo)
    print(f"study {study.settings.study}: {len(study.runs)} runs, {skipped} already complete, {len(todo)} to run"
          + (f" ({only_analysis} of them only to analyse: simulation finished)" if only_analysis else "")
          + f", {slots} at once ({study.settings.ranks} rank(s) each); results: {results}", flush=True)
    write_index(study, results, states)
    commit = git_commit()
    failed = 0
    with Interrupts() as interrupts, _StudyProgress(len(todo), quiet=args.quiet) as bar:
        pending: list[Run] = list(todo)
        active: list[Active] = []
        stopped = 0
        try:
            while (pending or active) and not interrupts.triggered:
                while pending and len(active) < slots and not interrupts.triggered:
                    run = pending.pop(0)
                    active.append(_launch(study, run, results, commit))
                    states[run.run_id] = {"state": "running"}
                time.sleep(0.2)
                for a in [a for a in active if a.proc.poll() is not None]:
                    active.remove(a)
                    failed += _record(a, results, states, bar)
                    write_index(study, results, states)
                    bar.advance(failed)
            if interrupts.signum is not None:
                stopped = _stop(active, results, states, interrupts.signum)
                write_index(study, results, states)
        except BaseException:  # an error of our own: our children stop with us, never orphaned
            _stop(active, results, states, signal.SIGTERM)
            write_index(study, results, states)
            raise
    if interrupts.signum is not None:
        return _interrupted_message(study, results, states, interrupts.signum, stopped)
    complete = sum(s["state"] == "complete" for s in states.values())
    print(f"done: {complete}/{len(study.runs)} complete, {failed} failed"
          + (f" (errors in {results / INDEX})" if failed else ""), flush=True)
    if not complete:
        return error(f"study {study.settings.study}: no run complete, so no plots", EXIT_FAILED)
    return max(1 if failed else 0, draw_plots(study, results))  # the study's figures, as `study plot`


def _record(active: Active, results: Path, states: dict, bar: "_StudyProgress") -> int:
    """The state of a finished run into `states`; 1 if it failed (its error noted), else 0."""
    state = states[active.run.run_id] = _finish(active, results)
    if state["state"] != "failed":
        return 0
    bar.note(f"run {active.run.run_id} ({_label(active.run)}) failed: {headline(state['error'])}")
    return 1


def _signal_group(proc: subprocess.Popen, signum: int) -> None:
    """`signum` to the run's process group (mpirun and its ranks), if it still exists."""
    try:
        os.killpg(proc.pid, signum)
    except (ProcessLookupError, PermissionError):
        pass


def _stop(active: list[Active], results: Path, states: dict, signum: int, wait: float = STOP_WAIT) -> int:
    """Forward `signum` to every running run, wait for them (at most `wait` s, then SIGKILL), and
    record each: complete if it finished anyway, else interrupted (launch.json and `states`); the
    number of runs stopped."""
    for a in active:
        _signal_group(a.proc, signum)
    deadline = time.monotonic() + wait
    for a in active:
        try:
            a.proc.wait(timeout=max(0.0, deadline - time.monotonic()))
        except subprocess.TimeoutExpired:
            _signal_group(a.proc, signal.SIGKILL)
            a.proc.wait()
        _signal_group(a.proc, signal.SIGKILL)  # a rank left behind by its mpirun
        states[a.run.run_id] = _finish(a, results, stopped_by=signum)
    stopped = sum(states[a.run.run_id]["state"] == "interrupted" for a in active)
    active.clear()
    return stopped


def _interrupted_message(study: Study, results: Path, states: dict, signum: int, stopped: int) -> int:
    complete = sum(s["state"] == "complete" for s in states.values())
    name = Interrupted(signum)
    return error(f"interrupted ({name}): study {study.settings.study}: {stopped} running run(s) stopped "
                 f"(interrupted), {complete}/{len(study.runs)} complete; no further run started; "
                 f"the same command resumes it ({results / INDEX})", name.code, prefix="")


def _mark_complete(folder: Path) -> None:
    """A run that finished after its launcher was killed: its launch record says so too."""
    launch = _read_json(folder / LAUNCH)
    if launch and launch.get("state") != "complete":
        launch["state"] = "complete"
        write_json_atomic(folder / LAUNCH, launch)


def headline(error: str) -> str:
    """The telling line of a run's error output: the last one that names an error."""
    lines = [line.strip() for line in error.splitlines() if line.strip()]
    named = [line for line in lines if "error" in line.lower() or "exception" in line.lower()]
    return (named or lines or ["(no output)"])[-1]


def _label(run: Run) -> str:
    return ", ".join(f"{k}={v}" for k, v in run.swept.items()) + f", repeat {run.repeat}"


class _StudyProgress:
    """One progress bar for the whole study (runs finished / to do, failures), rich, on stderr."""

    def __init__(self, total: int, quiet: bool):
        self.total, self.quiet, self.done = total, quiet, 0

    def __enter__(self):
        self._bar = None
        if not self.quiet and self.total:
            from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn, \
                TimeRemainingColumn

            self._bar = Progress(TextColumn("[bold]study"), BarColumn(), MofNCompleteColumn(), TextColumn("runs"),
                                 TextColumn("{task.fields[failed]} failed"), TimeElapsedColumn(), TextColumn("ETA"),
                                 TimeRemainingColumn())
            self._bar.__enter__()
            self._task = self._bar.add_task("study", total=self.total, failed=0)
        return self

    def advance(self, failed: int) -> None:
        self.done += 1
        if self._bar is not None:
            self._bar.update(self._task, completed=self.done, failed=failed)

    def note(self, text: str) -> None:
        if self._bar is not None:
            self._bar.console.print(text, markup=False)
        else:
            print(text, file=sys.stderr, flush=True)

    def __exit__(self, *exc):
        if self._bar is not None:
            self._bar.__exit__(*exc)
        return False
