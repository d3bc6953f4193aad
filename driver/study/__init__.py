"""Parameter studies: `python -m driver study FILE {plan,run,submit,collect,plot}`.

The study file is read and expanded by study_spec.py (every run validated against the scenario
schema, errors as `FILE:LINE: reason`). Layout of the results folder (signac-like):

    RESULTS/index.json             the runs of the study and, after `run`, their states and errors
    RESULTS/<run_id>/request.yaml  the run's complete parameters (the --config of its command)
    RESULTS/<run_id>/point.json    its study, swept values, repeat and seed (never changes)
    RESULTS/<run_id>/launch.json   how and when it was last launched (command, git commit, job id)
    RESULTS/<run_id>/run.log       the run's output (local runs, appended per launch; batch logs are in RESULTS/batch/)
    RESULTS/<run_id>/run/          the driver's run folder: params.json, deck, log, dumps,
                                   status.json, summary.json (written last: complete)
    RESULTS/results.parquet|csv    `collect`: one row per run, parameters + results + provenance
    RESULTS/plots/*.png            `plot`, and `run` at its end (marked INCOMPLETE while runs are missing)

A run is re-run alone, exactly, with
    mpirun -np R python -m driver SCENARIO --preset none --config RESULTS/<id>/request.yaml --out RESULTS/<id>/run
Each run is its own process, so a failing run is recorded and the others go on; `run` and
`submit` skip complete runs (summary.json present) and redo the others, so a study killed
half-way resumes without losing a finished run; a run whose simulation finished (its analysis
stopped, killed or failed) is only analysed. SIGINT / SIGTERM to `run` is forwarded to its
running runs (each its own process group), which are recorded `interrupted`; exit 130 / 143.
`run` and `submit` hold the lock of the results folder: one at a time (a second one: exit 2).
"""

from __future__ import annotations

from .batch import (BATCH_LABELS, SCHEDULERS, batch_context, batch_environment, batch_scripts, queued_jobs,
                    render_batch, submit, wall_time_of)
from .command import add_parser, main
from .local import TAIL_LINES, Active, headline, run_local
from .plan import (COULOMB_COST_FACTOR, DEFAULT_RATES, RUN_OVERHEAD_SECONDS, benchmark_rates, local_slots, plan,
                   run_rate, run_seconds)
from .spec import Run, Study, StudyError, format_wall, load_study, wall_seconds
from .table import PROVENANCE, collect, collect_table, plot, run_row, write_table
from .workspace import (INDEX, LAUNCH, MPI_ENV_PREFIXES, POINT, REQUEST, RUN_LOG, RUN_SUBDIR, child_environment,
                        driver_command, git_commit, local_mpirun, prepare_run, run_state, write_index)

__all__ = [
    "BATCH_LABELS", "SCHEDULERS", "batch_context", "batch_environment", "batch_scripts", "queued_jobs",
    "render_batch", "submit", "wall_time_of",
    "add_parser", "main",
    "TAIL_LINES", "Active", "headline", "run_local",
    "COULOMB_COST_FACTOR", "DEFAULT_RATES", "RUN_OVERHEAD_SECONDS", "benchmark_rates", "local_slots", "plan",
    "run_rate", "run_seconds",
    "Run", "Study", "StudyError", "format_wall", "load_study", "wall_seconds",
    "PROVENANCE", "collect", "collect_table", "plot", "run_row", "write_table",
    "INDEX", "LAUNCH", "MPI_ENV_PREFIXES", "POINT", "REQUEST", "RUN_LOG", "RUN_SUBDIR", "child_environment",
    "driver_command", "git_commit", "local_mpirun", "prepare_run", "run_state", "write_index",
]
