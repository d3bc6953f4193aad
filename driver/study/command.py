"""The `study` sub-command: its arguments and its dispatch to plan, run, submit, collect, plot."""

from __future__ import annotations

import argparse
import os
from pathlib import Path

from ..console import fail, is_rank_zero
from .batch import submit
from .local import run_local
from .plan import core_hours, plan, plan_total
from .spec import StudyError, load_study
from .table import collect, plot


ACTIONS = ("plan", "run", "submit", "collect", "plot")


def _description() -> str:
    from . import __doc__ as doc  # the package's docstring: the sub-command's --help

    return doc or ""


MAX_JOBS = 1024  # concurrent local runs: each is its own process (or mpirun)


def _jobs(text: str) -> int:
    """--jobs: an integer from 1 to MAX_JOBS (argparse reports the error in one line, exit 2)."""
    try:
        jobs = int(text)
    except ValueError:
        jobs = 0
    if not 1 <= jobs <= MAX_JOBS:
        raise argparse.ArgumentTypeError(f"{text!r}: must be an integer from 1 to {MAX_JOBS}")
    return jobs


def _results(text: str) -> Path:
    """--results: a folder name (an empty one would silently mean the current folder)."""
    if not text.strip():
        raise argparse.ArgumentTypeError(f"{text!r}: must name a folder")
    return Path(text)


def add_parser(sub) -> None:
    """The `study` sub-command (called from cli.make_parser)."""
    p = sub.add_parser("study", help="parameter studies: plan, run, submit, collect, plot",
                       description=_description(), formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("words", nargs="+", metavar="FILE ACTION | ACTION FILE...",
                   help="a study file (.yaml/.yml/.toml) and one of " + ", ".join(ACTIONS)
                   + "; `plan` also takes several files (ACTION first) and prints their total cost")
    p.add_argument("--quick", action="store_true", help="the file's small `quick:` variant")
    p.add_argument("--results", type=_results, help="results folder (overrides the file's `results`)")
    p.add_argument("--jobs", type=_jobs, help=f"run: concurrent runs, 1 to {MAX_JOBS} (default: floor(cores / ranks))")
    p.add_argument("--dry-run", action="store_true", help="submit: write the batch scripts, submit nothing")
    p.add_argument("--scheduler", choices=["slurm", "pbs"], help="submit: override cluster.scheduler")
    p.add_argument("--force", action="store_true", help="submit even if an earlier submission is still queued")
    p.add_argument("--quiet", action="store_true", help="no progress bar")


def _files_and_action(words: list[str]) -> tuple[list[Path], str]:
    """(files, action) of `FILE ACTION` or `ACTION FILE [FILE ...]` (several files: plan only)."""
    if words[0] in ACTIONS and len(words) >= 2:
        action, files = words[0], words[1:]
    elif len(words) == 2 and words[1] in ACTIONS:
        action, files = words[1], words[:1]
    else:
        raise StudyError(f"study: give FILE ACTION or ACTION FILE...; ACTION is one of {', '.join(ACTIONS)} "
                         f"(got {' '.join(words)})")
    if len(files) > 1 and action != "plan":
        raise StudyError(f"study {action}: one study file at a time (several files: plan only)")
    return [Path(f) for f in files], action


def _plan_several(files: list[Path], args: argparse.Namespace) -> int:
    """plan of each file, then the table of their costs and the total."""
    if args.results is not None:
        return fail("study plan: --results applies to one study file, not several")
    studies = []
    for path in files:  # every file validated before anything is printed
        try:
            studies.append(load_study(path, quick=args.quick))
        except StudyError as exc:
            return fail(str(exc) + "\nnothing was run or submitted")
    costs = []
    for path, study in zip(files, studies):
        plan(study, Path(os.path.abspath(study.results_dir())).resolve(), args)
        print()
        costs.append((path.name, len(study.runs), core_hours(study)))
    plan_total(costs)
    return 0


def main(args: argparse.Namespace) -> int:
    if not is_rank_zero():
        return 0  # a study runs its own MPI jobs; a copy started by mpirun on other ranks does nothing
    try:
        files, args.action = _files_and_action(args.words)
    except StudyError as exc:
        return fail(str(exc))
    if len(files) > 1:
        return _plan_several(files, args)
    args.file = files[0]
    try:
        study = load_study(args.file, quick=args.quick)
    except StudyError as exc:
        return fail(str(exc) + "\nnothing was run or submitted")
    from ..config import ConfigError
    from ..folders import check_results, claim_results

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
            with claim_results(results, study.settings.study):  # one `run` or `submit` at a time
                return action(study, results, args)
        return action(study, results, args)
    except ConfigError as exc:  # StudyError included
        return fail(str(exc))
