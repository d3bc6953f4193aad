"""`plan`: the runs of a study, their parameters and their estimated cost."""

from __future__ import annotations

import json
import os
from pathlib import Path

from ..limits import patch_work_scale
from ..session import is_complete
from .spec import Run, Study
from .workspace import RUN_SUBDIR

# Speed used by `plan` when benchmarks/latest.json is absent: plain-LAMMPS drum rates measured on the
# 2-core development VM before the plugins existed (atom-steps/s, pair granular + rotating wall,
# 1000 disks in 2D, 760 grains in 3D, 2 ranks with `balance`), by (dimension, ranks); `./dev bench`
# writes measured ones to benchmarks/latest.json (docs/performance.md).
DEFAULT_RATES = {(2, 1): 4.2e6, (2, 2): 6.6e6, (3, 1): 3.3e6, (3, 2): 5.0e6}
# Patch electrostatics cost about 8x the plain granular step (a naive stand-alone C++ kernel, measured
# before the plugin; the plugin's measured cost is in docs/performance.md), so a run with tribo +
# coulomb is taken as 9x the plain cost until benchmarks measure it.
COULOMB_COST_FACTOR = 9.0
# benchmarks/latest.json cases of the tribocharged 800-grain drum, by (coulomb, coulomb_every > 1);
# where measured they replace the plain drum rate (and the factor above)
TRIBO_CASES = {(True, False): "tribo800_on", (True, True): "tribo800_every10", (False, False): "tribo800_off",
               (False, True): "tribo800_off"}
# Start-up of one run (MPI, LAMMPS, plugin load) plus its analysis: a few seconds at small sizes.
RUN_OVERHEAD_SECONDS = 5.0
# the patch forces' share of a tribo + coulomb step where the benchmark lacks the plain drum
COULOMB_SHARE = 0.75


def benchmark_rates(path: Path | None = None) -> dict:
    """Cases of benchmarks/latest.json (source checkout, else the current folder), {} if none."""
    candidates = [path] if path else [Path(__file__).resolve().parents[2] / "benchmarks" / "latest.json",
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
    tribo_case = TRIBO_CASES[(bool(params.get("coulomb")), int(params.get("coulomb_every", 1)) > 1)]
    if params.get("tribo") and tribo_case in cases:  # the benchmarked tribocharged drum (800 grains)
        case = tribo_case
    measured = cases.get(case, {})
    if str(ranks) in measured:
        rate, origin = measured[str(ranks)]["atom_steps_per_second"], f"benchmarks:{case}/{ranks}"
    elif "1" in measured:  # more ranks than measured: assume ideal scaling from one rank
        rate, origin = measured["1"]["atom_steps_per_second"] * ranks, f"benchmarks:{case}/1 x {ranks}"
    else:  # the DEFAULT_RATES figures, for 1 and 2 ranks; beyond, ideal scaling from 2 ranks
        rate = DEFAULT_RATES[(2 if dim == 2 else 3, min(ranks, 2))] * max(1.0, ranks / 2)
        origin = "default (built-in rates)"
    if params.get("tribo") and params.get("coulomb") and case != tribo_case:
        rate /= COULOMB_COST_FACTOR
        origin += f" / {COULOMB_COST_FACTOR:g} (Coulomb)"
    if params.get("tribo") and params.get("coulomb"):
        scale = patch_work_scale(params)
        if scale != 1.0:  # the patch share of the step grows (or shrinks) with the patch pairs
            plain = cases.get(TRIBO_CASES[(False, False)], {}).get(str(ranks), {}).get("atom_steps_per_second")
            share = 1.0 - rate / plain if case == tribo_case and plain and plain > rate else COULOMB_SHARE
            rate /= (1.0 - share) + share * scale
            origin += f" x patch work {scale:.3g}"
    return rate, origin


def run_seconds(run: Run, ranks: int, cases: dict) -> float:
    steps = run.resolved.get("settle_steps", 0) + run.resolved.get("run_steps", 0)
    atoms = run.resolved.get("n_grains", 0) * run.resolved.get("spheres_per_grain", 1)  # a star: K spheres
    return RUN_OVERHEAD_SECONDS + atoms * steps / run_rate(run, ranks, cases)[0]


def local_slots(ranks: int, jobs: int | None = None) -> int:
    if jobs:  # --jobs: 1 to MAX_JOBS (command._jobs)
        return jobs
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)
    return max(1, cores // ranks)


def _human(seconds: float) -> str:
    if seconds < 120:
        return f"{seconds:.0f} s"
    if seconds < 7200:
        return f"{seconds / 60:.1f} min"
    return f"{seconds / 3600:.1f} h"


def core_hours(study: Study, cases: dict | None = None) -> float:
    """Planned cost of the whole study: the sum over its runs of estimated seconds x ranks, in hours."""
    cases = benchmark_rates() if cases is None else cases
    ranks = study.settings.ranks
    return sum(run_seconds(r, ranks, cases) for r in study.runs) * ranks / 3600


def plan_total(costs: list[tuple[str, int, float]]) -> None:
    """The table of several studies' planned costs (file, runs, core-hours) and their total."""
    total = sum(c for _, _, c in costs)
    print(f"\n{'study file':<36} {'runs':>6} {'core-hours':>11} {'share':>6}")
    for name, runs, cost in sorted(costs, key=lambda c: -c[2]):
        print(f"{name:<36} {runs:>6} {cost:>11.3g} {100 * cost / total if total else 0:>5.0f}%")
    print(f"{'total':<36} {sum(r for _, r, _ in costs):>6} {total:>11.3g}")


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
