"""Shared fixtures: a LAMMPS instance with the plugins, and running scripts under mpirun."""

from __future__ import annotations

import fcntl
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

BIN = Path(sys.executable).parent
MPIRUN = BIN / "mpirun"


# ---- two tests at a time (pytest-xdist, `-n 2` in pyproject.toml) ----
# A test that keeps both cores busy (MPI on 2 ranks, a study running two runs at once, a build
# with two jobs, two analysing processes) runs alone: MPICH's ranks busy-wait, and a rank that
# shares its core with another test's process runs several times slower. Every test holds the
# machine shared; such a test holds it whole from the moment it starts the command (or, marked
# `mpi` or `whole_machine`, from its start) to its end. A readers-writer lock on a file of this
# session (flock), with a turnstile so that a test waiting for the whole machine is not overtaken.
# With `-n 0` the tests run one at a time in one process and nothing is locked.

class MachineLock:
    def __init__(self, path: Path):
        self.main = open(path, "a")
        self.turnstile = open(f"{path}.turnstile", "a")
        self.mode: int | None = None

    def _take(self, mode: int) -> None:
        fcntl.flock(self.turnstile, fcntl.LOCK_EX)
        fcntl.flock(self.main, mode)
        fcntl.flock(self.turnstile, fcntl.LOCK_UN)
        self.mode = mode

    def share(self) -> None:
        self._take(fcntl.LOCK_SH)

    def whole(self) -> None:
        if self.mode != fcntl.LOCK_EX:
            fcntl.flock(self.main, fcntl.LOCK_UN)    # (a held share would block the upgrade)
            self._take(fcntl.LOCK_EX)

    def release(self) -> None:
        fcntl.flock(self.main, fcntl.LOCK_UN)
        self.mode = None


MACHINE: MachineLock | None = None


def uses_both_cores(args) -> bool:
    """Whether a command line keeps two cores busy: mpirun -np N >= 2, a study's `run` (two runs at
    once by default), a build, a shell script (a batch script or a docs example: mpirun inside)."""
    argv = [str(a) for a in args] if isinstance(args, (list, tuple)) else str(args).split()
    names = [Path(a).name for a in argv]
    for flag in ("-np", "-n"):
        if flag in argv and any(n in ("mpirun", "mpiexec") for n in names):
            k = argv.index(flag)
            return k + 1 < len(argv) and argv[k + 1].isdigit() and int(argv[k + 1]) >= 2
    if "driver" in argv and "study" in argv and "run" in argv:
        return True
    if "bash" in names or "sh" in names:
        return "-n" not in argv    # (`bash -n`: a syntax check)
    return "cmake" in names and "--build" in argv or "pip" in names or "dev" in names


def pytest_configure(config):
    global MACHINE
    run_id = os.environ.get("PYTEST_XDIST_TESTRUNUID")
    if not run_id:
        return
    MACHINE = MachineLock(Path(os.environ.get("TMPDIR", "/tmp")) / f"tribodem-tests-{run_id}.lock")
    popen_init = subprocess.Popen.__init__

    def init(self, args, *rest, **kwargs):
        if uses_both_cores(args):
            MACHINE.whole()
        popen_init(self, args, *rest, **kwargs)

    subprocess.Popen.__init__ = init


def pytest_unconfigure(config):
    if MACHINE is not None:    # (both workers opened the files at their start)
        for path in (Path(MACHINE.main.name), Path(MACHINE.turnstile.name)):
            path.unlink(missing_ok=True)


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_protocol(item, nextitem):
    if MACHINE is None:
        yield
        return
    MACHINE.share()
    if item.get_closest_marker("mpi") or item.get_closest_marker("whole_machine"):
        MACHINE.whole()
    try:
        yield
    finally:
        MACHINE.release()


# the session fixtures made once and shared by several files: those files' tests go to one worker
SHARED_RUNS = ("short_tribo_run", "star_beds")


def pytest_collection_modifyitems(config, items):
    """xdist groups (`--dist loadgroup`): a file's tests run on one worker (its module fixtures are
    made once), together with the other files that share one of SHARED_RUNS."""
    group = {}
    for item in items:
        shared = next((name for name in SHARED_RUNS if name in item.fixturenames), None)
        if shared:
            group[item.path] = shared
    for item in items:
        item.add_marker(pytest.mark.xdist_group(group.get(item.path, item.path.name)))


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
