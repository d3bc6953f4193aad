"""Shared fixtures: a LAMMPS instance with the plugins, and running scripts under mpirun."""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

BIN = Path(sys.executable).parent
MPIRUN = BIN / "mpirun"


@pytest.fixture
def lmp():
    """A fresh serial-world LAMMPS instance with the tribodem plugins loaded."""
    from driver.lammps_env import new_lammps

    instance = new_lammps()
    yield instance
    instance.close()


def run_python_mpi(code: str, nprocs: int, cwd: Path, timeout: float = 300) -> subprocess.CompletedProcess:
    """Run Python `code` on `nprocs` MPI ranks (venv's mpirun); raise with its output on failure."""
    script = Path(cwd) / f"mpi_script_{nprocs}.py"
    script.write_text(textwrap.dedent(code))
    cmd = [str(MPIRUN), "-np", str(nprocs), sys.executable, str(script)]
    proc = subprocess.run(cmd, cwd=cwd, capture_output=True, text=True, timeout=timeout, env=os.environ.copy())
    if proc.returncode != 0:
        raise AssertionError(f"{' '.join(cmd)} failed ({proc.returncode}):\n{proc.stdout}\n{proc.stderr}")
    return proc


@pytest.fixture
def mpi_python(tmp_path):
    """Callable running a Python snippet under `mpirun -np N` in a temporary folder."""

    def runner(code: str, nprocs: int = 2, timeout: float = 300):
        return run_python_mpi(code, nprocs, tmp_path, timeout)

    return runner
