"""What the driver tells its user, and how it ends: one line per problem, a fixed set of exit codes.

- exit 0: done; 1: a run or its analysis failed (the reason is in status.json and on stderr);
  2: bad input or a refused folder (nothing was done); 130: interrupted by SIGINT (Ctrl-C);
  143: terminated by SIGTERM (e.g. a batch system's time limit). Never a traceback for these.
- `Interrupts`: SIGINT / SIGTERM set a flag instead of raising inside LAMMPS, so that every MPI
  rank stops at the same point (the run loop checks the flag collectively between chunks) and
  the run folder can be marked "interrupted" before the process ends.
"""

from __future__ import annotations

import os
import signal
import sys
from contextlib import contextmanager
from typing import Literal

EXIT_OK = 0
EXIT_FAILED = 1
EXIT_USAGE = 2
EXIT_SIGINT = 130
EXIT_SIGTERM = 143
SIGNAL_EXIT: dict[int, int] = {signal.SIGINT: EXIT_SIGINT, signal.SIGTERM: EXIT_SIGTERM}


class ConfigError(ValueError):
    """A problem a user can fix (a parameter, a file, a folder); printed on one line, exit code 2."""


class RunFailed(RuntimeError):
    """A run or its analysis failed; the reason is recorded in status.json; exit code 1."""


class Interrupted(BaseException):
    """SIGINT / SIGTERM arrived; `code` is the exit code (130 / 143)."""

    def __init__(self, signum: int):
        super().__init__(signal.Signals(signum).name)
        self.signum = signum
        self.code = SIGNAL_EXIT.get(signum, 128 + signum)


def is_rank_zero() -> bool:
    """Rank 0 of an MPI launch, read from the launcher's environment (MPI is not started yet)."""
    for name in ("PMI_RANK", "OMPI_COMM_WORLD_RANK", "PMIX_RANK", "SLURM_PROCID"):
        if name in os.environ:
            return os.environ[name] == "0"
    return True


def one_line(text: object) -> str:
    """A message squeezed onto one line (the first non-empty line of multi-line text, control
    characters shown escaped)."""
    lines = [line.strip() for line in str(text).splitlines() if line.strip()]
    line = lines[0] if lines else str(text).strip() or "(no message)"
    if len(lines) > 1:
        line += " ..."
    return "".join(c if c.isprintable() else repr(c)[1:-1] for c in line)


def error(message: object, code: int = EXIT_USAGE, *, prefix: str = "error: ") -> int:
    """Print `error: MESSAGE` (one line, rank 0 only) on stderr and return `code`."""
    if is_rank_zero():
        print(f"{prefix}{one_line(message)}", file=sys.stderr, flush=True)
    return code


class Interrupts:
    """SIGINT and SIGTERM recorded as a flag (`signum`) while active, instead of raising.

    `raising()` switches back to raising `Interrupted` at once (for phases that run on one rank
    only, e.g. the analysis, where nothing waits in a collective call)."""

    SIGNALS = (signal.SIGINT, signal.SIGTERM)

    def __init__(self):
        self.signum: int | None = None
        self._raise = False
        self._saved = {}

    def _handler(self, signum, frame):
        if self.signum is None:
            self.signum = signum
        if self._raise:
            raise Interrupted(signum)

    def __enter__(self) -> "Interrupts":
        for sig in self.SIGNALS:
            try:
                self._saved[sig] = signal.signal(sig, self._handler)
            except ValueError:  # not the main thread: leave the handlers alone
                pass
        return self

    def __exit__(self, *exc) -> Literal[False]:
        for sig, handler in self._saved.items():
            signal.signal(sig, handler)
        return False

    @property
    def triggered(self) -> bool:
        return self.signum is not None

    def check(self) -> None:
        """Raise `Interrupted` if a signal arrived."""
        if self.signum is not None:
            raise Interrupted(self.signum)

    @contextmanager
    def raising(self):
        self.check()
        self._raise = True
        try:
            yield self
        finally:
            self._raise = False


def fail(message: str) -> int:
    """`error: MESSAGE` on stderr (rank 0), exit code 2: for study files, whose message may list
    several problems, one `FILE:LINE: reason` per line (everything else uses console.error)."""
    if is_rank_zero():
        print(f"error: {message}", file=sys.stderr, flush=True)
    return EXIT_USAGE
