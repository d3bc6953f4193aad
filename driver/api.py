"""The driver from Python (notebooks, scripts): the same runs as the command line, on top of it.

    import driver
    r = driver.run("drum", preset="cohesion2d", ranks=2, n_grains=300, run_time=1.0)
    r.summary["theta"], r.params["dt"]
    r.tables()["interface"]            # pandas DataFrames
    r.plots()                          # the run's PNGs
    driver.open_run("runs/old")        # a run folder made before
    s = driver.Study("studies/cohesion_drum2d.yaml", quick=True)
    s.plan(); s.run(); s.table()

`run()` checks the parameters and the run folder in this process with the command line's own
code (scenarios.py, folders.py), so bad input raises `DriverError` with the command line's
one-line message before anything starts, then runs `mpirun -np RANKS python -m driver SCENARIO
--preset ... --set name=value ... --out OUT --quiet` in a subprocess (MPI and LAMMPS never start
inside the notebook's kernel); a failed or interrupted run raises `RunError` with the driver's
message and exit code. Keyword parameters are the scenario's (`python -m driver SCENARIO --help`);
None clears one (`fill=None`), as `--set fill=null`.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path
from typing import Any

SUMMARY, PARAMS, STATUS = "summary.json", "params.json", "status.json"
# the tables of a run folder, by name: the CSVs of the analysis (any scenario) and the charge history
CHARGE_HISTORY = "charge.dat"


class DriverError(ValueError):
    """Bad input, refused as the command line refuses it (exit code 2); the message is its line."""

    code = 2


class RunError(RuntimeError):
    """The run failed (exit 1) or was interrupted (130, 143); `.code`, `.folder`, the message."""

    def __init__(self, message: str, code: int, folder: Path | None = None):
        super().__init__(message)
        self.code = code
        self.folder = folder


def _word(value: Any) -> str:
    """A parameter value as the command line's `--set name=value` reads it."""
    if value is None:
        return "null"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return repr(value)
    return str(value)


def _validated(scenario: str, preset: str | None, out: str | os.PathLike | None, params: dict[str, Any]):
    """(scenario, preset name, out folder) after the command line's checks; DriverError else."""
    from .config import ConfigError, parse_assignments
    from .folders import check_out
    from .scenarios import SCENARIOS
    from .session import default_out_folder

    if scenario not in SCENARIOS:
        raise DriverError(f"scenario = {scenario!r}: unknown; allowed: {', '.join(SCENARIOS)}")
    spec = SCENARIOS[scenario]
    try:
        name = None if preset == "none" else (spec.default_preset if preset is None else preset)
        layers = [spec.preset(name) if name else {}]
        layers.append(parse_assignments([f"{k}={_word(v)}" for k, v in params.items()]))
        spec.resolve(*layers)
        folder = Path(out) if out is not None else default_out_folder(scenario, name)
        check_out(folder, scenario)
    except ConfigError as exc:
        raise DriverError(str(exc)) from None
    return spec, name, folder


def driver_command(scenario: str, preset: str | None, folder: Path, params: dict[str, Any], ranks: int) -> list[str]:
    from .study.workspace import local_mpirun

    command = [*local_mpirun(ranks), sys.executable, "-P", "-m", "driver", scenario,
               "--preset", preset or "none", "--out", str(folder), "--quiet"]
    for key, value in params.items():
        command += ["--set", f"{key}={_word(value)}"]
    return command


def _last_line(text: str) -> str:
    lines = [line for line in text.strip().splitlines() if line.strip()]
    return lines[-1].removeprefix("error: ") if lines else ""


def run(scenario: str, preset: str | None = None, out: str | os.PathLike | None = None, ranks: int = 2,
        **params: Any) -> Run:
    """Run `scenario` as `mpirun -np RANKS python -m driver SCENARIO` would, and return its `Run`.

    preset: a preset name, None for the scenario's default, "none" for the plain defaults;
    out: the run folder (default runs/<scenario>-<preset>-<time>), the same rules as --out;
    params: the scenario's parameters (`--set name=value`). DriverError (bad input, nothing
    started) or RunError (the run failed; its folder keeps status.json and log.lammps)."""
    from .study.workspace import child_environment

    if not isinstance(ranks, int) or isinstance(ranks, bool) or not 1 <= ranks <= 4096:
        raise DriverError(f"ranks = {ranks!r}: must be a whole number from 1 to 4096")
    _, name, folder = _validated(scenario, preset, out, params)
    command = driver_command(scenario, name, folder, params, ranks)
    done = subprocess.run(command, capture_output=True, text=True, env=child_environment())
    if done.returncode == 2:
        raise DriverError(_last_line(done.stderr))
    if done.returncode != 0:
        raise RunError(_last_line(done.stderr) or f"the run ended with exit code {done.returncode}", done.returncode,
                       folder)
    return Run(folder)


def open_run(path: str | os.PathLike) -> Run:
    """The run folder at `path` (made by the driver: it has params.json); DriverError else."""
    folder = Path(path)
    if not (folder / PARAMS).is_file():
        raise DriverError(f"{folder}: not a run folder (no {PARAMS})")
    return Run(folder)


class Run:
    """A run folder: its parameters, state, summary, tables and plots (read when asked)."""

    def __init__(self, folder: str | os.PathLike):
        self.folder = Path(folder)

    def __repr__(self) -> str:
        return f"Run({str(self.folder)!r}, {self.status.get('state', 'unknown')})"

    def _json(self, name: str) -> dict[str, Any]:
        path = self.folder / name
        return json.loads(path.read_text()) if path.is_file() else {}

    @property
    def params(self) -> dict[str, Any]:
        """params.json: the resolved parameters and the derived quantities (time step, steps, ...)."""
        return self._json(PARAMS)

    @property
    def status(self) -> dict[str, Any]:
        return self._json(STATUS)

    @property
    def complete(self) -> bool:
        return (self.folder / SUMMARY).is_file()

    @property
    def summary(self) -> dict[str, Any]:
        """summary.json, the results; RunError when the run has none (unfinished or failed)."""
        if not self.complete:
            state = self.status.get("state", "unknown")
            raise RunError(f"{self.folder}: no {SUMMARY} (status {state}): the run is not complete", 1, self.folder)
        return self._json(SUMMARY)

    def tables(self) -> dict[str, Any]:
        """pandas DataFrames by name: every CSV of the analysis (drum: interface, interface_cloud,
        velocity_profile; tube: grains; recoater: layers, ...) and, for charged runs, the charge
        history `charge` (charge.dat with named columns and the time in s)."""
        import pandas as pd

        tables = {path.stem: pd.read_csv(path) for path in sorted(self.folder.glob("*.csv"))}
        if (self.folder / CHARGE_HISTORY).is_file():
            from analysis.charge import read_charge_log

            tables["charge"] = read_charge_log(self.folder, self.params)
        return tables

    def plots(self) -> list[Path]:
        """The run's PNG plots (display one in a notebook with IPython.display.Image(path))."""
        return sorted(self.folder.glob("*.png"))

    def show(self, name: str = "snapshot.png"):
        """A plot of the run as an IPython image (for a notebook cell)."""
        from IPython.display import Image

        return Image(filename=str(self.folder / name))

    def movie(self, out: str | os.PathLike | None = None, **options: Any) -> Path:
        """A movie of the run's frames (analysis/movie.py MovieOptions: colour, fps, patches, slice_d, dpi)."""
        from analysis.movie import MovieOptions, make_movie

        return make_movie(self.folder, out, MovieOptions(**options))


class Study:
    """A parameter study file (studies/README.md), driven from Python.

    plan(): the runs (one row each: run_id, repeat, seed, swept values, estimated seconds);
    run(): `python -m driver study FILE run` (resumes: complete runs are kept), RunError if a
    run failed; table(): the results table (`collect`), one row per run."""

    def __init__(self, file: str | os.PathLike, quick: bool = False, results: str | os.PathLike | None = None):
        from .study import StudyError, load_study

        self.file = Path(file)
        self.quick = quick
        try:
            self.spec = load_study(self.file, quick=quick)
        except StudyError as exc:
            raise DriverError(str(exc)) from None
        self.results = Path(os.path.abspath(self.spec.results_dir(Path(results) if results else None)))

    def plan(self):
        import pandas as pd

        from .study import benchmark_rates, run_seconds

        cases = benchmark_rates()
        return pd.DataFrame([{"run_id": r.run_id, "point": r.point_index, "repeat": r.repeat, "seed": r.seed,
                              **r.swept, "estimated_s": run_seconds(r, self.spec.settings.ranks, cases)}
                             for r in self.spec.runs])

    def _command(self, action: str, *extra: str) -> subprocess.CompletedProcess:
        from .study.workspace import child_environment

        command = [sys.executable, "-P", "-m", "driver", "study", str(self.file), action, "--results",
                   str(self.results), "--quiet", *(["--quick"] if self.quick else []), *extra]
        return subprocess.run(command, capture_output=True, text=True, env=child_environment())

    def run(self, jobs: int | None = None):
        """Run the study's runs here (each its own mpirun); its table when every run completed."""
        done = self._command("run", *(["--jobs", str(jobs)] if jobs else []))
        if done.returncode == 2:
            raise DriverError(_last_line(done.stderr))
        if done.returncode != 0:
            raise RunError(_last_line(done.stderr) or f"the study ended with exit code {done.returncode}",
                           done.returncode, self.results)
        return self.table()

    def table(self):
        """One row per run: parameters, results, provenance (`study collect`'s table)."""
        from .study import collect_table

        return collect_table(self.spec, self.results)

    def runs(self) -> list[Run]:
        from .study import RUN_SUBDIR

        return [Run(self.results / r.run_id / RUN_SUBDIR) for r in self.spec.runs]
