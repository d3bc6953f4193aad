"""Parameter studies: `python -m driver study FILE {plan,run,submit,collect,plot}`.

The study file is read and expanded by study_spec.py (every run validated against the scenario
schema, errors as `FILE:LINE: reason`). Layout of the results folder (signac-like):

    RESULTS/index.json             the runs of the study and, after `run`, their states and errors
    RESULTS/<run_id>/request.yaml  the run's complete parameters (the --config of its command)
    RESULTS/<run_id>/point.json    its study, swept values, repeat and seed (never changes)
    RESULTS/<run_id>/launch.json   how and when it was last launched (command, git commit, job id)
    RESULTS/<run_id>/run.log       the run's output (local runs; batch logs are in RESULTS/batch/)
    RESULTS/<run_id>/run/          the driver's run folder: params.json, deck, log, dumps,
                                   status.json, summary.json (written last: complete)
    RESULTS/results.parquet|csv    `collect`: one row per run, parameters + results + provenance
    RESULTS/plots/*.png            `plot`

A run is re-run alone, exactly, with
    mpirun -np R python -m driver SCENARIO --preset none --config RESULTS/<id>/request.yaml --out RESULTS/<id>/run
Each run is its own process, so a failing run is recorded and the others go on; `run` and
`submit` skip complete runs (summary.json present) and redo the others, so a study killed
half-way resumes without losing a finished run.
"""

from __future__ import annotations

import argparse
import datetime as _dt
import json
import os
import shlex
import socket
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from .folders import write_text_atomic
from .session import SUMMARY, is_complete, write_json_atomic
from .study_spec import Run, Study, StudyError, format_wall, load_study, wall_seconds

REQUEST = "request.yaml"
POINT = "point.json"
LAUNCH = "launch.json"
RUN_LOG = "run.log"
RUN_SUBDIR = "run"
INDEX = "index.json"
TAIL_LINES = 15

# Speed used by `plan` when benchmarks/latest.json is absent: plain-LAMMPS drum rates measured on the
# 2-core development VM before the plugins existed (atom-steps/s, pair granular + rotating wall,
# 1000 disks in 2D, 760 grains in 3D, 2 ranks with `balance`), by (dimension, ranks); `./dev bench`
# writes measured ones to benchmarks/latest.json (docs/performance.md).
DEFAULT_RATES = {(2, 1): 4.2e6, (2, 2): 6.6e6, (3, 1): 3.3e6, (3, 2): 5.0e6}
# Patch electrostatics cost about 8x the plain granular step (a naive stand-alone C++ kernel, measured
# before the plugin; the plugin's measured cost is in docs/performance.md), so a run with tribo +
# coulomb is taken as 9x the plain cost until benchmarks measure it.
COULOMB_COST_FACTOR = 9.0
# Start-up of one run (MPI, LAMMPS, plugin load) plus its analysis: a few seconds at small sizes.
RUN_OVERHEAD_SECONDS = 5.0
# Environment variables of an MPI launch: a run started from a process that is itself under
# mpirun must not inherit them, or its own mpirun would join the parent's job.
MPI_ENV_PREFIXES = ("PMI_", "PMIX_", "HYDRA_", "MPIR_", "OMPI_", "MPICH_INTERFACE")


# ----------------------------------------------------------------------------------------------
# command line
# ----------------------------------------------------------------------------------------------

def add_parser(sub) -> None:
    """The `study` sub-command (called from cli.make_parser)."""
    p = sub.add_parser("study", help="parameter studies: plan, run, submit, collect, plot",
                       description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("file", type=Path, help="study file (.yaml/.yml/.toml)")
    p.add_argument("action", choices=["plan", "run", "submit", "collect", "plot"])
    p.add_argument("--quick", action="store_true", help="the file's small `quick:` variant")
    p.add_argument("--results", type=Path, help="results folder (overrides the file's `results`)")
    p.add_argument("--jobs", type=int, help="run: concurrent runs (default: floor(cores / ranks))")
    p.add_argument("--dry-run", action="store_true", help="submit: write the batch scripts, submit nothing")
    p.add_argument("--scheduler", choices=["slurm", "pbs"], help="submit: override cluster.scheduler")
    p.add_argument("--force", action="store_true", help="submit even if an earlier submission is still queued")
    p.add_argument("--quiet", action="store_true", help="no progress bar")


def main(args: argparse.Namespace) -> int:
    from .cli import fail, is_rank_zero

    if not is_rank_zero():
        return 0  # a study runs its own MPI jobs; a copy started by mpirun on other ranks does nothing
    try:
        study = load_study(args.file, quick=args.quick)
    except StudyError as exc:
        return fail(str(exc) + "\nnothing was run or submitted")
    from .config import ConfigError
    from .folders import check_results, claim_results

    action = {"plan": plan, "run": run_local, "submit": submit, "collect": collect, "plot": plot}[args.action]
    try:
        results = study.results_dir(args.results)
        if args.action in ("run", "submit"):
            results = check_results(results, study.settings.study, create=True)
        elif args.action in ("collect", "plot"):
            results = check_results(results, study.settings.study, create=False)
        else:
            results = Path(os.path.abspath(results)).resolve()
        if args.action == "run":  # submit claims it once its scripts are known to be safe
            claim_results(results, study.settings.study)
        return action(study, results, args)
    except ConfigError as exc:  # StudyError included
        return fail(str(exc))


# ----------------------------------------------------------------------------------------------
# plan: count, parameters and cost
# ----------------------------------------------------------------------------------------------

def benchmark_rates(path: Path | None = None) -> dict:
    """Cases of benchmarks/latest.json (source checkout, else the current folder), {} if none."""
    candidates = [path] if path else [Path(__file__).resolve().parents[1] / "benchmarks" / "latest.json",
                                      Path("benchmarks") / "latest.json"]
    for candidate in candidates:
        try:
            return json.loads(Path(candidate).read_text()).get("cases", {})
        except (OSError, ValueError):
            continue
    return {}


def run_rate(run: Run, ranks: int, cases: dict) -> tuple[float, str]:
    """(atom-steps/s, where the figure comes from) for a run on `ranks` ranks."""
    params = run.resolved
    dim = int(params.get("dimension", 3))
    case = f"drum{dim}d_{'cohesion' if params.get('bond', 0) > 0 else 'plain'}"
    measured = cases.get(case, {})
    if str(ranks) in measured:
        rate, origin = measured[str(ranks)]["atom_steps_per_second"], f"benchmarks:{case}/{ranks}"
    elif "1" in measured:  # more ranks than measured: assume ideal scaling from one rank
        rate, origin = measured["1"]["atom_steps_per_second"] * ranks, f"benchmarks:{case}/1 x {ranks}"
    else:  # the DEFAULT_RATES figures, for 1 and 2 ranks; beyond, ideal scaling from 2 ranks
        rate = DEFAULT_RATES[(2 if dim == 2 else 3, min(ranks, 2))] * max(1.0, ranks / 2)
        origin = "default (built-in rates)"
    if params.get("tribo") and params.get("coulomb"):
        rate /= COULOMB_COST_FACTOR
        origin += f" / {COULOMB_COST_FACTOR:g} (Coulomb)"
    return rate, origin


def run_seconds(run: Run, ranks: int, cases: dict) -> float:
    steps = run.resolved.get("settle_steps", 0) + run.resolved.get("run_steps", 0)
    return RUN_OVERHEAD_SECONDS + run.resolved.get("n_grains", 0) * steps / run_rate(run, ranks, cases)[0]


def local_slots(ranks: int, jobs: int | None = None) -> int:
    if jobs:
        return max(1, jobs)
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)
    return max(1, cores // ranks)


def _human(seconds: float) -> str:
    if seconds < 120:
        return f"{seconds:.0f} s"
    if seconds < 7200:
        return f"{seconds / 60:.1f} min"
    return f"{seconds / 3600:.1f} h"


def plan(study: Study, results: Path, args) -> int:
    s = study.settings
    cases = benchmark_rates()
    ranks = s.ranks
    secs = [run_seconds(r, ranks, cases) for r in study.runs]
    done = sum(is_complete(results / r.run_id / RUN_SUBDIR) for r in study.runs)
    slots = local_slots(ranks, args.jobs)
    origin = run_rate(study.runs[0], ranks, cases)[1]
    print(f"study {s.study}{' (quick)' if study.quick else ''}: scenario {s.scenario}, preset "
          f"{s.preset or study.scenario.default_preset}, {len(study.runs)} runs = {study.n_points} points "
          f"x {s.repeats} repeats, {ranks} rank(s) each")
    print(f"swept: {', '.join(study.swept)}; results: {results}; already complete: {done}")
    header = f"{'#':>4} {'run_id':<12} {'rep':>3} {'seed':>10} {'grains':>6} {'steps':>8} {'est.':>8}  parameters"
    print(header)
    for r, sec in zip(study.runs, secs):
        steps = r.resolved["settle_steps"] + r.resolved["run_steps"]
        values = " ".join(f"{k}={v}" for k, v in r.swept.items())
        print(f"{r.index:>4} {r.run_id:<12} {r.repeat:>3} {r.seed:>10} {r.resolved['n_grains']:>6} "
              f"{steps:>8} {_human(sec):>8}  {values}")
    total = sum(secs)
    print(f"estimated cost: {total * ranks / 3600:.3g} core-hours ({origin}, + {RUN_OVERHEAD_SECONDS:g} s a run); "
          f"locally, {slots} at once: "
          f"~{_human(total / slots)}; longest run {_human(max(secs))}")
    return 0


# ----------------------------------------------------------------------------------------------
# run folders
# ----------------------------------------------------------------------------------------------

def git_commit() -> str | None:
    """Commit of the toolkit's source checkout (with -dirty), or None when not in a git work tree."""
    root = Path(__file__).resolve().parents[1]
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


def local_mpirun(ranks: int) -> list[str]:
    sibling = Path(sys.executable).parent / "mpirun"
    return [str(sibling) if sibling.exists() else "mpirun", "-np", str(ranks)]


def child_environment() -> dict[str, str]:
    return {k: v for k, v in os.environ.items() if not k.startswith(MPI_ENV_PREFIXES)}


def run_state(folder: Path) -> dict[str, Any]:
    """complete / failed / incomplete / pending, with the error of a failed run."""
    run_dir = folder / RUN_SUBDIR
    if is_complete(run_dir):
        return {"state": "complete"}
    status = _read_json(run_dir / "status.json")
    if status.get("state") == "failed":
        return {"state": "failed", "error": status.get("error")}
    launch = _read_json(folder / LAUNCH)
    if launch.get("state") == "failed":
        return {"state": "failed", "error": launch.get("error"), "returncode": launch.get("returncode")}
    return {"state": "incomplete" if run_dir.exists() or launch else "pending"}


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


# ----------------------------------------------------------------------------------------------
# run: locally, several at once
# ----------------------------------------------------------------------------------------------

@dataclass
class Active:
    run: Run
    proc: subprocess.Popen
    log: Any
    started: float


def _tail(path: Path, n: int = TAIL_LINES) -> str:
    try:
        lines = [line for line in path.read_text(errors="replace").splitlines() if line.strip()]
    except OSError:
        return ""
    return "\n".join(lines[-n:])


def _launch(study: Study, run: Run, results: Path, commit: str | None) -> Active:
    folder = prepare_run(study, run, results)
    cmd = driver_command(study, folder, python=sys.executable, mpirun=local_mpirun(study.settings.ranks))
    write_json_atomic(folder / LAUNCH, {"via": "local", "state": "running", "host": socket.gethostname(),
                                        "launched": _dt.datetime.now().isoformat(timespec="seconds"),
                                        "git_commit": commit, "command": shlex.join(cmd)})
    log = open(folder / RUN_LOG, "w")
    proc = subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
                            env=child_environment(), cwd=folder)
    return Active(run, proc, log, time.perf_counter())


def _finish(active: Active, results: Path) -> dict[str, Any]:
    active.log.close()
    folder = results / active.run.run_id
    launch = _read_json(folder / LAUNCH)
    wall = time.perf_counter() - active.started
    code = active.proc.returncode
    if code == 0 and is_complete(folder / RUN_SUBDIR):
        launch.update(state="complete", returncode=0, wall_time=wall)
        write_json_atomic(folder / LAUNCH, launch)
        return {"state": "complete", "wall_time": wall}
    error = _tail(folder / RUN_LOG) or f"exit code {code}"
    launch.update(state="failed", returncode=code, wall_time=wall, error=error)
    write_json_atomic(folder / LAUNCH, launch)
    return {"state": "failed", "returncode": code, "error": error, "wall_time": wall}


def run_local(study: Study, results: Path, args) -> int:
    results.mkdir(parents=True, exist_ok=True)
    states = {r.run_id: run_state(results / r.run_id) for r in study.runs}
    todo = [r for r in study.runs if states[r.run_id]["state"] != "complete"]
    for run in study.runs:
        if states[run.run_id]["state"] == "complete":
            _mark_complete(results / run.run_id)
    slots = local_slots(study.settings.ranks, args.jobs)
    skipped = len(study.runs) - len(todo)
    print(f"study {study.settings.study}: {len(study.runs)} runs, {skipped} already complete, {len(todo)} to run, "
          f"{slots} at once ({study.settings.ranks} rank(s) each); results: {results}", flush=True)
    write_index(study, results, states)
    commit = git_commit()
    failed = 0
    with _StudyProgress(len(todo), quiet=args.quiet) as bar:
        pending, active = list(todo), []
        try:
            while pending or active:
                while pending and len(active) < slots:
                    run = pending.pop(0)
                    active.append(_launch(study, run, results, commit))
                    states[run.run_id] = {"state": "running"}
                time.sleep(0.2)
                for a in [a for a in active if a.proc.poll() is not None]:
                    active.remove(a)
                    states[a.run.run_id] = _finish(a, results)
                    if states[a.run.run_id]["state"] == "failed":
                        failed += 1
                        bar.note(f"run {a.run.run_id} ({_label(a.run)}) failed: "
                                 f"{headline(states[a.run.run_id]['error'])}")
                    write_index(study, results, states)
                    bar.advance(failed)
        except BaseException:
            for a in active:  # our own children only
                a.proc.terminate()
            for a in active:
                a.proc.wait(timeout=30)
                a.log.close()
                states[a.run.run_id] = {"state": "incomplete"}
            write_index(study, results, states)
            raise
    complete = sum(s["state"] == "complete" for s in states.values())
    print(f"done: {complete}/{len(study.runs)} complete, {failed} failed"
          + (f" (errors in {results / INDEX})" if failed else ""))
    return 1 if failed else 0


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


# ----------------------------------------------------------------------------------------------
# submit: batch scripts (Slurm job arrays, PBS arrays)
# ----------------------------------------------------------------------------------------------

SCHEDULERS = {"slurm": ("slurm.sh.j2", ["sbatch", "--parsable"]), "pbs": ("pbs.sh.j2", ["qsub"])}


def batch_environment():
    """Jinja environment of the batch templates: every value through driver/shell.py's filters."""
    import jinja2

    from . import shell
    from .render import template_dir

    return shell.environment(jinja2.FileSystemLoader(str(template_dir())))


# the settings behind the context values, for the messages of shell.check_context
BATCH_LABELS = {"study_file": "the study file name", "results": "the results folder", "tasks_file": "the results folder",
                "log_dir": "the results folder", "slurm_output": "the results folder", "pbs_output": "the results folder",
                "venv": "cluster.venv", "setup": "cluster.setup", "modules": "cluster.modules",
                "python": "the Python interpreter path", "mpirun": "the mpirun path", "job_name": "study"}


def wall_time_of(study: Study, runs: list[Run]) -> str:
    setting = study.settings.cluster.wall_time
    if setting != "auto":
        return setting
    longest = max(run_seconds(r, study.settings.ranks, benchmark_rates()) for r in runs)
    return format_wall(3 * longest + 600)  # a slower cluster node and the analysis fit in the margin


def batch_context(study: Study, results: Path, tasks_file: Path, n_tasks: int, part: int, wall: str) -> dict:
    c = study.settings.cluster
    own_env = c.venv is None and not c.modules  # no environment given: the one `submit` runs in
    mpirun = (local_mpirun(1)[0] if own_env else "mpirun") if c.launcher == "mpirun" else "srun"
    seconds = wall_seconds(wall)
    log_dir = str(results / "batch" / "logs")
    mem = ""
    if c.memory:
        mem = f":mem={c.memory}{'b' if c.memory[-1] in 'KMGT' else 'mb'}"
    context = {
        "job_name": f"{study.settings.study}-{part}" if part else study.settings.study,
        "study_file": str(Path(study.source.path).resolve()), "results": str(results),
        "n_tasks": n_tasks, "max_concurrent": c.max_concurrent, "partition": c.partition, "account": c.account,
        "array": f"0-{n_tasks - 1}" + (f"%{c.max_concurrent}" if c.max_concurrent else ""),
        "wall_time": wall, "wall_seconds": seconds,
        "pbs_walltime": f"{seconds // 3600}:{seconds % 3600 // 60:02d}:{seconds % 60:02d}",
        "memory": c.memory, "ranks": study.settings.ranks,
        "pbs_select": f"select=1:ncpus={study.settings.ranks}:mpiprocs={study.settings.ranks}{mem}",
        "modules": c.modules, "venv": c.venv, "setup": c.setup, "tasks_file": str(tasks_file),
        "log_dir": log_dir, "slurm_output": f"{log_dir}/%A_%a.out", "pbs_output": f"{log_dir}/",
        "launcher": c.launcher, "mpirun": mpirun,
        "python": sys.executable if own_env else "python3", "scenario": study.scenario.name,
        "request": REQUEST, "run_subdir": RUN_SUBDIR,
    }
    from .shell import check_context

    # a newline in any value, a quote in a directive: refused, naming the setting
    check_context(context, BATCH_LABELS, directives=("job_name", "partition", "account", "memory", "wall_time",
                                                      "slurm_output", "pbs_output"))
    return context


def batch_scripts(study: Study, results: Path, todo: list[Run], scheduler: str) -> list[tuple[Path, str, Path, str]]:
    """(script path, script text, task list path, task list text) of each array job, rendered in
    memory: StudyError (naming the setting) if a value cannot go into a script safely."""
    from .shell import UnsafeValue

    template_name, _ = SCHEDULERS[scheduler]
    batch = results / "batch"
    size = study.settings.cluster.max_array_size
    wall = wall_time_of(study, todo)
    template = batch_environment().get_template(template_name)
    out = []
    for part, start in enumerate(range(0, len(todo), size)):
        chunk = todo[start:start + size]
        tasks = batch / f"tasks_{part}.txt"
        try:
            text = template.render(**batch_context(study, results, tasks, len(chunk), part, wall))
        except UnsafeValue as exc:
            raise StudyError(f"submit: {exc}") from None
        out.append((batch / f"{scheduler}_{part}.sh", text, tasks, "".join(f"{results / r.run_id}\n" for r in chunk)))
    return out


def render_batch(study: Study, results: Path, todo: list[Run], scheduler: str) -> list[Path]:
    """Write RESULTS/batch/<scheduler>_<part>.sh and its task list; returns the scripts."""
    from .folders import write_text_atomic

    rendered = batch_scripts(study, results, todo, scheduler)
    (results / "batch" / "logs").mkdir(parents=True, exist_ok=True)
    scripts = []
    for script, text, tasks, task_lines in rendered:
        write_text_atomic(tasks, task_lines)
        write_text_atomic(script, text)
        script.chmod(0o755)
        scripts.append(script)
    return scripts


def queued_jobs(scheduler: str, jobs: list[str]) -> list[str]:
    """Those of `jobs` the scheduler still lists (queued or running); [] if it cannot tell."""
    if not jobs:
        return []
    cmd = (["squeue", "--noheader", "--format=%F", "--jobs", ",".join(jobs)] if scheduler == "slurm"
           else ["qstat", *jobs])
    try:
        out = subprocess.run(cmd, capture_output=True, text=True, timeout=60)
    except (OSError, subprocess.SubprocessError):
        return []
    listed = out.stdout.split()
    return [job for job in jobs if any(word.startswith(job) for word in listed)]


def submit(study: Study, results: Path, args) -> int:
    import shutil

    scheduler = args.scheduler or study.settings.cluster.scheduler
    states = {r.run_id: run_state(results / r.run_id) for r in study.runs}
    todo = [r for r in study.runs if states[r.run_id]["state"] != "complete"]
    if not todo:
        print(f"study {study.settings.study}: all {len(study.runs)} runs complete, nothing to submit")
        return 0
    batch_scripts(study, results, todo, scheduler)  # refuses unsafe values before anything is written
    from .folders import claim_results

    claim_results(results, study.settings.study)
    for run in todo:
        prepare_run(study, run, results)
    write_index(study, results, states)
    scripts = render_batch(study, results, todo, scheduler)
    command = SCHEDULERS[scheduler][1]
    print(f"study {study.settings.study}: {len(todo)} runs to do ({len(study.runs) - len(todo)} complete) "
          f"in {len(scripts)} {scheduler} array job(s):")
    for script in scripts:
        print(f"  {script}")
    if args.dry_run:
        print(f"dry run: nothing submitted (submit with: {shlex.join(command)} SCRIPT)")
        return 0
    if shutil.which(command[0]) is None:
        raise StudyError(f"submit: `{command[0]}` not found (is {scheduler} installed here?); "
                         "the scripts are written, use --dry-run to only write them")
    submissions = _read_json(results / "batch" / "submissions.json").get("jobs", [])
    busy = queued_jobs(scheduler, [s["job"] for s in submissions if s.get("scheduler") == scheduler])
    if busy and not args.force:
        raise StudyError(f"submit: job(s) {', '.join(busy)} of an earlier submit of this study are still queued or "
                         "running; wait for them (then submit again to redo what failed), or use --force")
    commit = git_commit()
    for part, script in enumerate(scripts):
        out = subprocess.run([*command, str(script)], capture_output=True, text=True, cwd=results, timeout=120)
        if out.returncode != 0:
            raise StudyError(f"submit: {shlex.join(command)} {script} failed: {out.stderr.strip() or out.stdout}")
        job = out.stdout.strip().split(";")[0]
        print(f"  submitted {script.name}: job {job}")
        submissions.append({"job": job, "script": str(script), "scheduler": scheduler,
                            "submitted": _dt.datetime.now().isoformat(timespec="seconds")})
        size = study.settings.cluster.max_array_size
        for task, run in enumerate(todo[part * size:(part + 1) * size]):
            write_json_atomic(results / run.run_id / LAUNCH, {
                "via": scheduler, "job": job, "task": task, "host": socket.gethostname(), "git_commit": commit,
                "launched": _dt.datetime.now().isoformat(timespec="seconds"), "script": str(script)})
    write_json_atomic(results / "batch" / "submissions.json", {"jobs": submissions})
    print(f"when they are done: python -m driver study {study.source.path} collect")
    return 0


# ----------------------------------------------------------------------------------------------
# collect: one table
# ----------------------------------------------------------------------------------------------

PROVENANCE = {"tribodem": "toolkit_version", "lammps": "lammps_version", "host": "host", "ranks": "ranks",
              "wall_time": "wall_time", "loop_time": "loop_time", "started": "started", "finished": "finished",
              "python": "python_version", "atom_steps_per_second": "atom_steps_per_second"}


def run_row(study: Study, run: Run, results: Path) -> dict[str, Any]:
    """One table row: study bookkeeping, every parameter, the summary, provenance."""
    folder = results / run.run_id
    run_dir = folder / RUN_SUBDIR
    params = _read_json(run_dir / "params.json") or run.resolved
    summary = _read_json(run_dir / SUMMARY)
    status = _read_json(run_dir / "status.json")
    launch = _read_json(folder / LAUNCH)
    state = run_state(folder)
    row: dict[str, Any] = {"study": study.settings.study, "run_id": run.run_id, "point_id": run.point_id,
                           "point_index": run.point_index, "repeat": run.repeat, "state": state["state"],
                           "error": state.get("error")}
    row.update(params)
    row["seed"] = run.seed
    for key, value in summary.items():
        if key in params and params[key] == value:
            continue  # the summary echoes this parameter
        row[f"summary.{key}" if key in params else key] = value
    for key, column in PROVENANCE.items():
        row[column] = status.get(key)
    row["ranks"] = status.get("ranks", study.settings.ranks)
    row["git_commit"] = launch.get("git_commit")
    row["launched_via"] = launch.get("via")
    row["job"] = launch.get("job")
    row["log"] = str(_log_of(results, folder, launch))
    row.update(_derived_columns(params))
    return {k: (json.dumps(v) if isinstance(v, (list, dict)) else v) for k, v in row.items()}


def _log_of(results: Path, folder: Path, launch: dict) -> Path:
    """The run's output: run.log of a local run, the scheduler's log of a batch task."""
    if launch.get("via") in SCHEDULERS and launch.get("job") is not None:
        job, task = str(launch["job"]).split(".")[0], launch.get("task", 0)
        matches = sorted((results / "batch" / "logs").glob(f"{job}*{task}*"))
        exact = [m for m in matches if m.name in (f"{job}_{task}.out", f"{job}.{task}.OU")]
        if exact or matches:
            return (exact or matches)[0]
    return folder / RUN_LOG


def _derived_columns(params: dict) -> dict[str, Any]:
    from analysis.study_theory import charged_bond_number

    if not all(k in params for k in ("q_max", "p", "coulomb_cutoff", "radius", "density", "gravity")):
        return {}  # a scenario without patch charges
    return {"bond_q": charged_bond_number(params)}


def collect_table(study: Study, results: Path):
    import pandas as pd

    return pd.DataFrame([run_row(study, r, results) for r in study.runs])


def write_table(table, results: Path) -> list[Path]:
    from analysis.io import atomic_path, write_csv_atomic

    written = [results / "results.csv"]
    write_csv_atomic(written[0], table)
    try:
        with atomic_path(results / "results.parquet") as tmp:
            table.to_parquet(tmp, index=False)
        written.append(results / "results.parquet")
    except ImportError as exc:
        print(f"warning: results.parquet not written ({exc}); install pyarrow", file=sys.stderr)
    return written


def collect(study: Study, results: Path, args) -> int:
    if not results.is_dir():
        raise StudyError(f"collect: {results}: no results folder (run or submit the study first)")
    table = collect_table(study, results)
    written = write_table(table, results)
    counts = table["state"].value_counts().to_dict()
    print(f"study {study.settings.study}: {len(table)} runs: "
          + ", ".join(f"{n} {state}" for state, n in sorted(counts.items())))
    for path in written:
        print(f"  {path}")
    return 0 if counts.get("complete", 0) == len(table) else 1


# ----------------------------------------------------------------------------------------------
# plot
# ----------------------------------------------------------------------------------------------

def plot(study: Study, results: Path, args) -> int:
    from analysis.study_plots import study_figures

    if not results.is_dir():
        raise StudyError(f"plot: {results}: no results folder (run or submit the study first)")
    table = collect_table(study, results)
    write_table(table, results)
    complete = table[table["state"] == "complete"]
    if complete.empty:
        raise StudyError(f"plot: no complete run in {results} yet")
    written, notes = study_figures(study, complete, results, results / "plots")
    for note in notes:
        print(f"note: {note}", file=sys.stderr)
    print(f"study {study.settings.study}: {len(complete)}/{len(table)} runs complete, {len(written)} plots in "
          f"{results / 'plots'}")
    for path in written:
        print(f"  {path.name}")
    return 0
