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
    env = os.environ.copy()
    # the snippets import the shared helpers of tests/ (tribo_common.py), as pytest's pythonpath does
    env["PYTHONPATH"] = os.pathsep.join(p for p in (str(Path(__file__).parent), env.get("PYTHONPATH")) if p)
    proc = subprocess.run(cmd, cwd=cwd, capture_output=True, text=True, timeout=timeout, env=env)
    if proc.returncode != 0:
        raise AssertionError(f"{' '.join(cmd)} failed ({proc.returncode}):\n{proc.stdout}\n{proc.stderr}")
    return proc


@pytest.fixture
def mpi_python(tmp_path):
    """Callable running a Python snippet under `mpirun -np N` in a temporary folder."""

    def runner(code: str, nprocs: int = 2, timeout: float = 300):
        return run_python_mpi(code, nprocs, tmp_path, timeout)

    return runner


def run_driver(args: list[str], cwd: Path, nprocs: int | None = None, timeout: float = 600) -> subprocess.CompletedProcess:
    """`python -m driver ARGS` (under `mpirun -np nprocs` when given), from `cwd`."""
    cmd = [sys.executable, "-P", "-m", "driver", *args]
    if nprocs:
        cmd = [str(MPIRUN), "-np", str(nprocs), *cmd]
    return subprocess.run(cmd, cwd=cwd, capture_output=True, text=True, timeout=timeout)


@pytest.fixture
def driver_cli(tmp_path):
    """Callable running the driver's command line in a temporary folder."""

    def runner(*args: str, nprocs: int | None = None, timeout: float = 600):
        return run_driver(list(args), tmp_path, nprocs=nprocs, timeout=timeout)

    return runner


def finished_driver_run(tmp_path_factory, name: str, args: list[str], nprocs: int = 2) -> Path:
    """`python -m driver ARGS --quiet` on `nprocs` ranks into a fresh folder: the run folder, after
    checking that the run succeeded."""
    folder = tmp_path_factory.mktemp(name)
    out = run_driver([*args, "--quiet", "--out", "run"], folder, nprocs=nprocs)
    assert out.returncode == 0, out.stdout + out.stderr
    return folder / "run"


@pytest.fixture(scope="module")
def finished_run(tmp_path_factory):
    """Callable running `python -m driver ARGS --quiet` on 2 ranks into a fresh folder; returns
    the run folder, after checking that the run succeeded (module scope: one run per test file)."""

    def runner(name: str, args: list[str], nprocs: int = 2) -> Path:
        return finished_driver_run(tmp_path_factory, name, args, nprocs)

    return runner


def assert_rejected(proc: subprocess.CompletedProcess, parameter: str, folder: Path) -> None:
    """Bad input: exit 2, one line `error: PARAMETER = ...` on stderr, and no run folder written."""
    assert proc.returncode == 2, proc.stderr
    assert proc.stderr.startswith(f"error: {parameter} = "), proc.stderr
    assert proc.stderr.count("\n") == 1
    assert not Path(folder).exists()


@pytest.fixture(scope="session")
def rejected():
    """`assert_rejected` as a fixture (conftest is not importable under --import-mode=importlib)."""
    return assert_rejected


@pytest.fixture(scope="session")
def mpirun() -> Path:
    """The venv's mpirun (PyPI mpich)."""
    return MPIRUN


@pytest.fixture(scope="session")
def small_drum_args() -> list[str]:
    """Driver arguments of a short, small 2D cohesive drum: 300 grains, R_d = 30 R, 0.6 s of rotation."""
    return list(SMALL_DRUM_2D)


SMALL_DRUM_2D = ["--preset", "cohesion2d", "--set", "n_grains=300", "--set", "drum_radius=0.03",
                 "--set", "settle_time=0.25", "--set", "run_time=0.6", "--set", "transient_time=0.2",
                 "--set", "dump_interval=0.02"]


@pytest.fixture(scope="session")
def synthetic_drum():
    """The helper module tests/synthetic_drum.py (tests/ is not on sys.path under `python -P`)."""
    import importlib.util

    name = "tribodem_tests_synthetic_drum"
    if name not in sys.modules:
        spec = importlib.util.spec_from_file_location(name, Path(__file__).with_name("synthetic_drum.py"))
        module = importlib.util.module_from_spec(spec)
        sys.modules[name] = module  # dataclasses resolve their module through sys.modules
        spec.loader.exec_module(module)
    return sys.modules[name]


SHORT_TRIBO_RUN = ["drum", "--preset", "tribo-mono", "--set", "settle_time=0.1", "--set", "run_time=0.4",
                   "--set", "transient_time=0.1", "--set", "dump_interval=0.05", "--set", "movie=true"]


@pytest.fixture(scope="session")
def short_tribo_run(tmp_path_factory):
    """One real 0.5 s tribo-mono drum run on 2 ranks with `movie = true` (11 frames), shared by the
    movie, OVITO and notebook tests (session scope: made once)."""
    return finished_driver_run(tmp_path_factory, "short-tribo", SHORT_TRIBO_RUN)


STAR_BED = ["drum", "--preset", "granular2d", "--set", "shape=star", "--set", "star_ratio=1.5",
            "--set", "n_grains=24", "--set", "drum_radius=0.01", "--set", "settle_time=0.08",
            "--set", "run_time=0.1", "--set", "transient_time=0.04", "--set", "dump_interval=0.01",
            "--set", "tribo=true", "--set", "coulomb=false", "--set", "p=0.5", "--set", "n_patches=8"]


@pytest.fixture(scope="session")
def star_beds(tmp_path_factory) -> dict[int, Path]:
    """{ranks: run folder}: one real bed of 24 eight-spike stars (R/R_0 = 1.5) in a 2D drum that
    charge without patch forces (docs/grain_shape.md, "Tribocharging"), run on 1 and on 2 ranks;
    shared by test_grain_shape.py (clumps, dilatancy, packing) and test_star_tribo.py (charge)
    (session scope: made once)."""
    return {ranks: finished_driver_run(tmp_path_factory, f"stars{ranks}", STAR_BED, nprocs=ranks) for ranks in (1, 2)}
