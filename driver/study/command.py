"""The `study` sub-command: its arguments and its dispatch to plan, run, submit, collect, plot."""

from __future__ import annotations

import argparse
import os
from pathlib import Path

from ..console import fail, is_rank_zero
from .batch import submit
from .local import run_local
from .plan import plan
from .spec import StudyError, load_study
from .table import collect, plot


def _description() -> str:
    from . import __doc__ as doc  # the package's docstring: the sub-command's --help

    return doc or ""


def add_parser(sub) -> None:
    """The `study` sub-command (called from cli.make_parser)."""
    p = sub.add_parser("study", help="parameter studies: plan, run, submit, collect, plot",
                       description=_description(), formatter_class=argparse.RawDescriptionHelpFormatter)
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
    if not is_rank_zero():
        return 0  # a study runs its own MPI jobs; a copy started by mpirun on other ranks does nothing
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
            claim_results(results, study.settings.study)
        return action(study, results, args)
    except ConfigError as exc:  # StudyError included
        return fail(str(exc))
