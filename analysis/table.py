"""The tidy table of a set of runs: one row per analysed run, its parameters and its results.

(studies/README.md, "The results folder".) A run counts once its summary.json exists, which
summary.analyze_run writes last; folders without one (not run, still running, or whose analysis
failed) are left out. Where a parameter and a result share a name, the result wins.
"""

from __future__ import annotations

import json
import os
from collections.abc import Iterable
from pathlib import Path

import pandas as pd

from .dump import PARAMS_FILE
from .summary import SUMMARY_FILE


def run_table(run_dirs: Iterable[str | os.PathLike]) -> pd.DataFrame:
    """A DataFrame with a `run_dir` column, every params.json key and every summary.json key."""
    rows = []
    for run_dir in map(Path, run_dirs):
        summary = run_dir / SUMMARY_FILE
        if not summary.is_file():
            continue
        params = json.loads((run_dir / PARAMS_FILE).read_text())
        rows.append({"run_dir": str(run_dir), **params, **json.loads(summary.read_text())})
    return pd.DataFrame(rows)
