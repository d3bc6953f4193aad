"""`submit`: batch scripts of a study (Slurm job arrays, PBS arrays), written and submitted."""

from __future__ import annotations

import datetime as _dt
import shlex
import socket
import subprocess
import sys
from pathlib import Path

from ..session import write_json_atomic
from .plan import benchmark_rates, run_seconds
from .spec import Run, Study, StudyError, format_wall, wall_seconds
from .workspace import (LAUNCH, REQUEST, RUN_SUBDIR, _read_json, git_commit, local_mpirun, prepare_run, run_state,
                        write_index)

SCHEDULERS = {"slurm": ("slurm.sh.j2", ["sbatch", "--parsable"]), "pbs": ("pbs.sh.j2", ["qsub"])}


def batch_environment():
    """Jinja environment of the batch templates: every value through driver/shell.py's filters."""
    import jinja2

    from .. import shell
    from ..render import template_dir

    return shell.environment(jinja2.FileSystemLoader(str(template_dir())))


# the settings behind the context values, for the messages of shell.check_context
BATCH_LABELS = {"study_file": "the study file name", "results": "the results folder", "tasks_file": "the results folder",
                "log_dir": "the results folder", "slurm_output": "the results folder", "pbs_output": "the results folder",
                "venv": "cluster.venv", "setup": "cluster.setup", "modules": "cluster.modules",
                "python": "the Python interpreter path", "mpirun": "the mpirun path", "job_name": "study",
                "lmp": "cluster.lmp", "plugin_path": "cluster.plugin_path", "deck": "the scenario's deck"}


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
        "lmp": c.lmp, "plugin_path": c.plugin_path, "deck": study.scenario.module.DECK_NAME,
    }
    from ..shell import check_context

    # a newline in any value, a quote in a directive: refused, naming the setting
    check_context(context, BATCH_LABELS, directives=("job_name", "partition", "account", "memory", "wall_time",
                                                      "slurm_output", "pbs_output"))
    return context


def batch_scripts(study: Study, results: Path, todo: list[Run], scheduler: str) -> list[tuple[Path, str, Path, str]]:
    """(script path, script text, task list path, task list text) of each array job, rendered in
    memory: StudyError (naming the setting) if a value cannot go into a script safely."""
    from ..shell import UnsafeValue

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
    from ..folders import write_text_atomic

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
    from ..folders import claim_results

    scheduler = args.scheduler or study.settings.cluster.scheduler
    # unsafe values are refused before anything is written (the same values in every script)
    batch_scripts(study, results, study.runs, scheduler)
    with claim_results(results, study.settings.study):  # one `run` or `submit` at a time
        return _submit_unfinished(study, results, args, scheduler)


def _submit_unfinished(study: Study, results: Path, args, scheduler: str) -> int:
    """submit's work, in the locked results folder: the runs that are not complete."""
    import shutil

    states = {r.run_id: run_state(results / r.run_id) for r in study.runs}
    todo = [r for r in study.runs if states[r.run_id]["state"] != "complete"]
    if not todo:
        print(f"study {study.settings.study}: all {len(study.runs)} runs complete, nothing to submit")
        return 0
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
