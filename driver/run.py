"""Running a rendered deck through the `lammps` Python module, on every MPI rank.

The deck is fed to LAMMPS command by command, exactly as `lmp -in deck` would read it, except
that each `run N` is executed in chunks (`run n start S stop S+N pre no post no`: fixes see the
whole run), so that rank 0 can show a progress bar between chunks. The deck itself stays a
plain LAMMPS input that runs unchanged under `lmp`.
"""

from __future__ import annotations

import re
import time
from contextlib import nullcontext
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

RUN_COMMAND = re.compile(r"^\s*run\s+(\S+)(\s+upto)?\s*$")


class RunStopped(Exception):
    """`should_stop()` asked the run to end (an interrupt): raised between commands / chunks, at the
    same point on every rank (should_stop is collective)."""


def deck_commands(text: str) -> list[str]:
    """Whole commands of a deck: `&` continuation lines joined, blank lines dropped."""
    commands, pending = [], ""
    for line in text.splitlines():
        stripped = line.rstrip()
        if stripped.endswith("&"):
            pending += stripped[:-1] + " "
            continue
        command = (pending + stripped).strip()
        pending = ""
        if command and not command.startswith("#"):
            commands.append(command)
    if pending.strip():
        commands.append(pending.strip())
    return commands


@dataclass
class RunProgress:
    """Rank 0's progress bar: steps done, simulated time, ETA (rich); silent when quiet."""

    total_steps: int
    dt: float
    quiet: bool = False

    def __post_init__(self):
        self._bar = None
        self._task = None
        self.done = 0

    def __enter__(self):
        if not self.quiet:
            from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn, TimeRemainingColumn

            self._bar = Progress(
                TextColumn("[bold]{task.description}"), BarColumn(), MofNCompleteColumn(),
                TextColumn("steps  t = {task.fields[sim_time]:.3f} s"), TimeElapsedColumn(), TextColumn("ETA"),
                TimeRemainingColumn(), transient=False,
            )
            self._bar.__enter__()
            self._task = self._bar.add_task("LAMMPS", total=self.total_steps, sim_time=0.0)
        return self

    def advance(self, steps: int) -> None:
        self.done += steps
        if self._bar is not None:
            self._bar.update(self._task, completed=min(self.done, self.total_steps), sim_time=self.done * self.dt)

    def __exit__(self, *exc):
        if self._bar is not None:
            self._bar.__exit__(*exc)
        return False


def _steps_of(lmp, argument: str) -> int | None:
    """The step count of `run ARG` (a number, or ${name}/v_name of an equal-style variable)."""
    match = re.fullmatch(r"\$\{(\w+)\}|v_(\w+)|\$(\w)", argument)
    if match:
        name = next(g for g in match.groups() if g)
        value = lmp.extract_variable(name)
        return None if value is None else int(round(value))
    try:
        return int(argument)
    except ValueError:
        return None


def execute_deck(lmp, text: str, progress: RunProgress | None = None, chunk: int | None = None,
                 should_stop: Callable[[], bool] | None = None) -> float:
    """Execute a deck on an existing instance (collective: every rank calls it). Returns loop seconds.

    `run N` and `run N upto` are chunked; a run that `fix halt` ends early (its chunk stops short
    of its last step) ends the whole run command, as it would under `lmp -in`, and the deck goes on.
    `should_stop` (collective, e.g. an allreduce of an interrupt flag) is asked before every run
    command and after every chunk; when it says so, RunStopped is raised.
    """
    loop_seconds = 0.0
    for command in deck_commands(text):
        match = RUN_COMMAND.match(command)
        if match and should_stop is not None and should_stop():
            raise RunStopped()
        steps = _steps_of(lmp, match.group(1)) if match else None
        if steps is None:
            lmp.command(command)
            continue
        start = int(lmp.get_thermo("step"))
        if match.group(2):  # upto: N is the last timestep, not a count
            steps = max(0, steps - start)
        size = chunk or max(200, steps // 100)
        done = 0
        t0 = time.perf_counter()
        while done < steps:
            n = min(size, steps - done)
            pre = "yes" if done == 0 else "no"
            lmp.command(f"run {n} start {start} stop {start + steps} pre {pre} post no")
            reached = int(lmp.get_thermo("step")) - start
            if progress is not None:
                progress.advance(reached - done)
            if reached < done + n:  # halted (fix halt) inside this chunk
                break
            done = reached
            if should_stop is not None and should_stop():
                raise RunStopped()
        loop_seconds += time.perf_counter() - t0
    return loop_seconds


def run_lammps(deck: Path, *, total_steps: int, dt: float, quiet: bool, comm, log_name: str = "log.lammps",
               should_stop: Callable[[], bool] | None = None) -> float:
    """Run `deck` in its folder on all ranks of `comm`; returns the wall time of the run loops."""
    import os

    from .lammps_env import new_lammps

    deck = Path(deck).resolve()
    here = os.getcwd()
    os.chdir(deck.parent)  # the deck's relative paths (data, dump, log) are its folder's
    try:
        lmp = new_lammps(["-screen", "none", "-log", log_name, "-nocite"], comm=comm)
        try:
            show = comm.Get_rank() == 0 and not quiet
            with (RunProgress(total_steps, dt, quiet=not show) if show else nullcontext()) as progress:
                return execute_deck(lmp, deck.read_text(), progress, should_stop=should_stop)
        finally:
            lmp.close()
    finally:
        os.chdir(here)
