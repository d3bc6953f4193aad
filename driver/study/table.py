"""`collect` and `plot`: one table of a study's runs (parameters, results, provenance) and its plots."""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Any

from ..console import EXIT_FAILED, error
from ..session import SUMMARY
from .batch import SCHEDULERS
from .spec import Run, Study, StudyError
from .workspace import LAUNCH, RUN_LOG, RUN_SUBDIR, _read_json, run_state

# the table's columns of study bookkeeping (besides parameters, results and PROVENANCE), and the
# derived ones (_derived_columns); study files' plots are checked against these names too
BOOKKEEPING = ("study", "run_id", "point_id", "point_index", "repeat", "state", "error", "seed", "git_commit",
               "launched_via", "job", "log")
DERIVED = ("bond_q",)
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
        if isinstance(value, dict):  # e.g. Q_by_type: also one column per entry, Q_by_type.1, ...
            row.update({f"{key}.{k}": v for k, v in value.items() if not isinstance(v, (list, dict))})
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



def plot(study: Study, results: Path, args) -> int:
    if not results.is_dir():
        raise StudyError(f"plot: {results}: no results folder (run or submit the study first)")
    return draw_plots(study, results)


def draw_plots(study: Study, results: Path) -> int:
    """The table (as `collect`) and the study's figures of its complete runs in RESULTS/plots/
    (`plot`, and `run` at its end). An unfinished study's figures say so on themselves; the exit
    code is then 1, with one line, as it is when no figure could be drawn; else 0."""
    from analysis.study_plots import incomplete_note, study_figures

    table = collect_table(study, results)
    write_table(table, results)
    complete = table[table["state"] == "complete"]
    if complete.empty:
        raise StudyError(f"plot: no complete run in {results} yet")
    incomplete = incomplete_note(table, study.swept)
    written, notes = study_figures(study, complete, results, results / "plots", incomplete=incomplete)
    for note in notes:
        print(f"note: {note}", file=sys.stderr)
    name = study.settings.study
    print(f"study {name}: {len(complete)}/{len(table)} runs complete, {len(written)} plots in {results / 'plots'}")
    for path in written:
        print(f"  {path.name}")
    if not written:
        why = "the notes above say why" if notes else "its `plots` settings draw nothing for these runs"
        return error(f"study {name}: no plot drawn from {results} ({why})", EXIT_FAILED)
    if incomplete:
        return error(f"study {name} is incomplete: {len(complete)} of {len(table)} runs complete; its plots "
                     f"are marked INCOMPLETE (run the study again to finish it)", EXIT_FAILED)
    return 0
