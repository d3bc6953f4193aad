"""Benchmark: atom-steps per second of the drum decks, on 1 and 2 MPI ranks.

    ./dev bench [--out benchmarks/latest.json] [--quick] [--repeat N] [--cases ...] [--flow-seeds N] [--carry-over]

Each case is rendered by the driver (`--render-only`), then run by the wheel's `lmp` under
`mpirun -np N`; the speed is atoms x steps / loop time of the rotation phase (the last `run`),
from LAMMPS' own "Loop time" line; the ranks are rebalanced by measured time (load_balance=time).
All cases run in one invocation, so the ratios reported
(cohesion / plain, tribocharging / none, 2 ranks / 1 rank) compare like with like on a shared,
noisy machine.

Tribocharging cases: the `tribo-mono` drum (3D, periodic axis, p = 0.5, 8 patches, hard patch
cut-off one diameter, Plummer softening) with 800 and 8000 grains (radius from fill = 0.5), with
tribocharging (fix tribo/patch + pair coul/patch) and without (tribo=false, the same grains and
contact model). With it, every patch starts saturated (`presaturate yes` added to the rendered
fix line: the driver has no parameter for it), the worst case for the patch forces (and the
cheapest for the charging fix, which skips the contacts of grains that cannot transfer any more);
`tribo8000_charging` is the multi-rate case starting uncharged, the charging fix's full cost, and
`tribo8000_charging_exact` the same with the patch forces every step. `tribo8000_mixed` is `_on` with
the mixed-precision kernel; after its measured run the deck computes the patch forces of its final
configuration with both kernels (`run 0`), and their difference is its error; `tribo8000_direct`
is `_on` with the direct kernels instead of the patch-pair list (`patchlist no`), `tribo8000_charging_exact_direct`
the same for `_charging_exact`; the multi-rate
cases report theirs from pair coul/patch's own measure (the held forces against the exact ones at
each refresh).

Flow cases (`flow_exact`, `flow_every10`, `flow_mixed`): what the approximate modes do to the
flow. The driver's tribo-mono drum as it stands, run and analysed for seeds 1..--flow-seeds (12),
two 1-rank runs at a time; the mean theta and sigma_mean over the seeds with their standard
errors, and per approximate mode the mean difference from the exact run of the same seed.
"""

from __future__ import annotations

import argparse
import datetime as dt
import json
import math
import os
import platform
import re
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

BIN = Path(sys.executable).parent
LOOP = re.compile(r"Loop time of ([\d.eE+-]+) on (\d+) procs for (\d+) steps with (\d+) atoms")
# pair coul/patch names the code of its patch forces (docs/pair_coul_patch.md, "Kernels")
KERNEL = re.compile(r"Pair coul/patch: patch forces by the (.+) kernel")

# name -> (preset, overrides): the default drums of the driver, rotation phase measured
CASES = {
    "drum2d_plain": ("granular2d", {}),
    "drum2d_cohesion": ("cohesion2d", {}),
    "drum3d_plain": ("granular3d", {}),
    "drum3d_cohesion": ("granular3d", {"bond": 2.0}),
}
# star grains (docs/grain_shape.md): the 2D plain drum with R/R_0 = 3/2 star clumps instead of disks
STAR_CASE, STAR_RATIO = "drum2d_stars", 1.5
CASES[STAR_CASE] = ("granular2d", {"shape": "star", "star_ratio": STAR_RATIO})
STAR_QUICK = {"n_grains": 200}  # --quick: a smaller bed (the cost per grain-step hardly depends on it)
TRIBO_GRAINS = (800, 8000)
MULTIRATE_EVERY = 10    # the multi-rate case: patch forces every K steps (pair coul/patch every K)
for _n in TRIBO_GRAINS:
    for _name, _tribo in (("on", {"tribo": "true"}), ("off", {"tribo": "false"}),
                          (f"every{MULTIRATE_EVERY}", {"tribo": "true", "coulomb_every": MULTIRATE_EVERY})):
        CASES[f"tribo{_n}_{_name}"] = ("tribo-mono", {"n_grains": _n, "radius": "null", "fill": 0.5, **_tribo})
# the charging phase at the largest size: like _every<K> but starting uncharged (no presaturate), so
# the charging fix does all its work (saturated grains cannot transfer: their contacts are skipped)
CHARGING = f"tribo{TRIBO_GRAINS[-1]}_charging"
CASES[CHARGING] = ("tribo-mono", {**CASES[f"tribo{TRIBO_GRAINS[-1]}_every{MULTIRATE_EVERY}"][1]})
# the same charging phase with the patch forces exact every step (K = 1)
CHARGING_EXACT = f"tribo{TRIBO_GRAINS[-1]}_charging_exact"
CASES[CHARGING_EXACT] = ("tribo-mono", {**CASES[f"tribo{TRIBO_GRAINS[-1]}_on"][1]})
# exact every step with the mixed-precision kernel (pair coul/patch precision mixed); its error against
# the double kernel is measured on the configuration the run ends with (ACCURACY)
MIXED = f"tribo{TRIBO_GRAINS[-1]}_mixed"
CASES[MIXED] = ("tribo-mono", {**CASES[f"tribo{TRIBO_GRAINS[-1]}_on"][1], "coulomb_precision": "mixed"})
# exact every step with the direct kernels instead of the patch-pair list (`patchlist no` added to the
# rendered pair_style line: the driver has no parameter for it): the default's speed-up against them,
# saturated (_on against _direct: the list) and charging (_charging_exact against
# _charging_exact_direct: the default's choice between the two while the grains charge)
DIRECT = f"tribo{TRIBO_GRAINS[-1]}_direct"
CASES[DIRECT] = ("tribo-mono", {**CASES[f"tribo{TRIBO_GRAINS[-1]}_on"][1]})
CHARGING_DIRECT = f"{CHARGING_EXACT}_direct"
CASES[CHARGING_DIRECT] = ("tribo-mono", {**CASES[CHARGING_EXACT][1]})
UNCHARGED = (CHARGING, CHARGING_EXACT, CHARGING_DIRECT)
PAIR_COUL_PATCH = re.compile(r"^(pair_style\s+hybrid/overlay\s.*coul/patch .*)$", re.MULTILINE)
# what the approximate modes do to the flow: the driver's tribo-mono drum as it stands (100 grains,
# 6 s), run and analysed once per mode and seed, two 1-rank runs at a time; theta and sigma_mean
# of summary.json, and per approximate mode its paired difference from the exact runs of the same seeds
FLOW_CASES = {"flow_exact": {}, f"flow_every{MULTIRATE_EVERY}": {"coulomb_every": MULTIRATE_EVERY},
              "flow_mixed": {"coulomb_precision": "mixed"}}
FLOW_OBSERVABLES = ("theta", "sigma_mean")
FLOW_QUICK = {"settle_time": 0.1, "run_time": 0.5, "transient_time": 0.1}
# tribo-mono's charges are for its 2 mm grains; the smaller grains of these drums get the same
# surface charge density (dq, q_max proportional to R^2: a material's saturation density)
TRIBO_MONO_RADIUS, TRIBO_MONO_DQ = 0.002, 4e-11
TIMING = {"settle_time": 0.15, "run_time": 0.4, "transient_time": 0.1}
QUICK = {"settle_time": 0.05, "run_time": 0.1, "transient_time": 0.02}
# tribocharging drums: small grains (dt ~ 1e-5 s at 8000 grains), so short physical times: the
# grains (inserted all over the drum) have mostly fallen into the lower half after 0.05 s, and the
# rotation phase measured is ~2000 steps at both sizes (the larger grains have the larger dt)
TRIBO_TIMING = {"settle_time": 0.05, "transient_time": 0.001}
TRIBO_RUN_TIME = {800: 0.06, 8000: 0.02}
TRIBO_QUICK = {"settle_time": 0.005, "run_time": 0.002, "transient_time": 0.0005}
# every case rebalances its ranks by measured time (the driver's load_balance=time: the faster
# multi-rank setting; the default, by atom counts, repeats runs exactly but leaves the dense bed's
# rank ~12 % more pair work in the drum)
BALANCE = {"load_balance": "time"}
FIX_TRIBO = re.compile(r"^(fix\s+\S+\s+\S+\s+tribo/patch)", re.MULTILINE)


def render(case: str, folder: Path, quick: bool) -> Path:
    preset, overrides = CASES[case]
    tribo = case.startswith("tribo")
    if tribo:
        timing = TRIBO_QUICK if quick else {**TRIBO_TIMING, "run_time": TRIBO_RUN_TIME[overrides["n_grains"]]}
    else:
        timing = QUICK if quick else TIMING
    settings = {**overrides, **timing, **BALANCE, **(STAR_QUICK if quick and case == STAR_CASE else {})}
    if tribo:
        # the grain radius follows from the fill: render once to learn it, then scale the charges
        radius = json.loads((render_deck(preset, settings, folder) / "params.json").read_text())["radius"]
        dq = TRIBO_MONO_DQ * (radius / TRIBO_MONO_RADIUS) ** 2
        shutil.rmtree(folder)
        settings.update(dq=f"{dq:.6g}", q_max=f"{10 * float(f'{dq:.6g}'):.6g}")
    deck = render_deck(preset, settings, folder) / "in.drum.lmp"
    if tribo and overrides["tribo"] == "true" and case not in UNCHARGED:
        text, count = FIX_TRIBO.subn(r"\1 presaturate yes", deck.read_text())
        if count != 1:
            raise RuntimeError(f"{case}: expected one fix tribo/patch command in {deck}, found {count}")
        deck.write_text(text)
    if case == MIXED:
        deck.write_text(deck.read_text() + accuracy_epilogue(deck.read_text()))
    if case in (DIRECT, CHARGING_DIRECT):
        text, count = PAIR_COUL_PATCH.subn(r"\1 patchlist no", deck.read_text())
        if count != 1:
            raise RuntimeError(f"{case}: expected one pair_style with coul/patch in {deck}, found {count}")
        deck.write_text(text)
    return deck


# after the measured run: the patch forces alone (no gravity, walls, contacts) of the final configuration
# with both kernels, one file each; `run 0` moves nothing, so both see the same grains
ACCURACY = {"mixed": "forces_mixed.txt", "double": "forces_double.txt"}
COUL_PATCH = re.compile(r"^pair_style\s+hybrid/overlay\s.*?coul/patch (\S+ .*?)(?: precision \S+)?$", re.MULTILINE)


def accuracy_epilogue(text: str) -> str:
    args = COUL_PATCH.search(text).group(1)
    fixes = [f for f in ("rebalance", "drum_wall", "gravity", "integrate") if re.search(rf"^fix\s+{f}\s", text, re.M)]
    lines = ["", "# benchmark: patch forces of the final configuration with both kernels (benchmarks/run.py)"]
    lines += [f"unfix {f}" for f in fixes]
    for precision, out in ACCURACY.items():
        lines += [f"pair_style coul/patch {args} precision {precision}", "pair_coeff * *", "run 0 post no",
                  f"write_dump all custom {out} id fx fy fz tqx tqy tqz modify sort id"]
    return "\n".join(lines) + "\n"


def kernel_error(folder: Path) -> dict:
    """Mixed against double kernel on one configuration: RMS over grains and largest grain error of
    the patch force and torque, both relative to the RMS force (torque) of the double kernel."""
    import numpy as np

    mixed, double = (np.loadtxt(folder / out, skiprows=9) for out in ACCURACY.values())
    errors = {}
    for name, cols in (("force", slice(1, 4)), ("torque", slice(4, 7))):
        diff = np.linalg.norm(mixed[:, cols] - double[:, cols], axis=1)
        scale = np.sqrt(np.mean(np.sum(double[:, cols] ** 2, axis=1)))
        errors[f"{name}_error_rms"] = float(np.sqrt(np.mean(diff ** 2)) / scale)
        errors[f"{name}_error_max"] = float(diff.max() / scale)
    return errors


def render_deck(preset: str, settings: dict, folder: Path) -> Path:
    args = [sys.executable, "-P", "-m", "driver", "drum", "--preset", preset, "--render-only", "--out", str(folder)]
    for key, value in settings.items():
        args += ["--set", f"{key}={value}"]
    subprocess.run(args, check=True, capture_output=True, text=True)
    return folder


def speed(deck: Path, ranks: int) -> dict:
    cmd = [str(BIN / "mpirun"), "-np", str(ranks), str(BIN / "lmp"), "-in", deck.name, "-log", "log.lammps", "-screen", "none"]
    subprocess.run(cmd, cwd=deck.parent, check=True, capture_output=True, text=True)
    log = (deck.parent / "log.lammps").read_text()
    # the measured run: the last one with steps (the accuracy check's `run 0` comes after it)
    seconds, procs, steps, atoms = [m for m in LOOP.findall(log) if int(m[2]) > 0][-1]
    seconds, steps, atoms = float(seconds), int(steps), int(atoms)
    result = {"ranks": ranks, "atoms": atoms, "steps": steps, "loop_seconds": seconds,
              "atom_steps_per_second": atoms * steps / seconds}
    kernel = KERNEL.search(log)
    if kernel:
        result["kernel"] = kernel.group(1)
    if "c_coul_multirate[2]" in log:
        thermo = last_thermo(log)
        result.update({measure: thermo[column] for column, measure, _ in MULTIRATE_ERRORS if column in thermo})
    if (deck.parent / ACCURACY["mixed"]).exists():
        result.update(kernel_error(deck.parent))
    return result


# the multi-rate's measures (pair coul/patch's vector, docs/pair_coul_patch.md): at each refresh the held
# forces against the exact ones of the same configuration, i.e. the error at the end of a hold;
# (thermo column, key in the case's result, accuracy key of the ratios, named as the mixed kernel's)
MULTIRATE_ERRORS = (("c_coul_multirate[2]", "force_change_mean", "force_error_rms"),
                    ("c_coul_multirate[3]", "torque_change_mean", "torque_error_rms"),
                    ("c_coul_multirate[4]", "force_change_max_mean", "force_error_max"),
                    ("c_coul_multirate[5]", "torque_change_max_mean", "torque_error_max"))


def flow_runs(cases: list[str], seeds: int, quick: bool, tmp: Path) -> dict:
    """theta and sigma_mean of tribo-mono for each flow case and seed 1..seeds (FLOW_CASES)."""
    from concurrent.futures import ThreadPoolExecutor

    jobs = [(case, seed) for case in cases for seed in range(1, seeds + 1)]

    def run(job):
        case, seed = job
        folder = tmp / f"{case}_seed{seed}"
        settings = {**FLOW_CASES[case], "seed": seed, **(FLOW_QUICK if quick else {})}
        args = [sys.executable, "-P", "-m", "driver", "drum", "--preset", "tribo-mono", "--out", str(folder)]
        for key, value in settings.items():
            args += ["--set", f"{key}={value}"]
        proc = subprocess.run(args, capture_output=True, text=True)
        if proc.returncode != 0:  # one failed run costs its values, not the benchmark's other results
            print(f"{case} seed {seed}: the run failed (exit {proc.returncode}):\n{proc.stderr[-2000:]}",
                  file=sys.stderr, flush=True)
            return {name: None for name in FLOW_OBSERVABLES}, True, False
        summary = json.loads((folder / "summary.json").read_text())
        # `precision mixed` on a CPU without AVX2 runs the double kernel (with this warning)
        fallback = "precision mixed needs AVX2 or AVX-512" in (folder / "log.lammps").read_text()
        return {name: summary.get(name) for name in FLOW_OBSERVABLES}, False, fallback

    with ThreadPoolExecutor(max_workers=2) as pool:
        outcomes = dict(zip(jobs, pool.map(run, jobs)))
    results = {}
    for case in cases:
        per_seed = [outcomes[(case, seed)] for seed in range(1, seeds + 1)]
        results[case] = {"preset": "tribo-mono", "settings": FLOW_CASES[case], "seeds": list(range(1, seeds + 1)),
                         **{name: [values[name] for values, _, _ in per_seed] for name in FLOW_OBSERVABLES},
                         "failed_seeds": [seed for seed, (_, failed, _) in enumerate(per_seed, start=1) if failed],
                         "double_kernel_fallback": any(fallback for _, _, fallback in per_seed)}
        print(f"{case:<18} " + ", ".join(f"{name} {flow_mean(results[case][name])[0]:.4g}" for name in FLOW_OBSERVABLES),
              flush=True)
    return results


def flow_mean(values: list) -> tuple[float, float, float]:
    """Mean, its standard error and the standard deviation of the finite values (None or nan: a run
    without the value); nan where there are too few."""
    import numpy as np

    v = np.array([x for x in values if finite(x)], dtype=float)
    nan = float("nan")
    if len(v) < 2:
        return (float(v[0]) if len(v) else nan), nan, nan
    sd = float(v.std(ddof=1))
    return float(v.mean()), sd / float(np.sqrt(len(v))), sd


def finite(x) -> bool:
    return x is not None and math.isfinite(x)


def flow_ratios(results: dict) -> dict:
    """flow_<observable>_<mode> (mean over seeds), _sem (its standard error) and _sd (the seeds'
    standard deviation); for each approximate mode the mean difference from the exact run of the
    same seed, flow_effect_<observable>_<mode>, and its _sem."""
    ratios = {}
    exact = results.get("flow_exact")
    for case, run in results.items():
        if case not in FLOW_CASES:
            continue
        mode = case.removeprefix("flow_")
        for name in FLOW_OBSERVABLES:
            mean, sem, sd = flow_mean(run[name])
            ratios.update({f"flow_{name}_{mode}": mean, f"flow_{name}_sem_{mode}": sem, f"flow_{name}_sd_{mode}": sd})
            if exact is None or case == "flow_exact":
                continue
            paired = dict(zip(exact["seeds"], exact[name]))
            diffs = [v - paired[seed] for seed, v in zip(run["seeds"], run[name]) if finite(v) and finite(paired.get(seed))]
            ratios[f"flow_effect_{name}_{mode}"], ratios[f"flow_effect_{name}_sem_{mode}"], _ = flow_mean(diffs)
    return ratios


def fastest(runs: list[dict]) -> dict:
    """The fastest run, with the speeds of all (their spread shows how noisy the machine was)."""
    best = max(runs, key=lambda run: run["atom_steps_per_second"])
    return {**best, "repeats": len(runs), "atom_steps_per_second_all": [run["atom_steps_per_second"] for run in runs]}


def measure_rounds(decks: dict[str, Path], repeat: int) -> dict:
    """Every case on 1 and 2 ranks, `repeat` rounds through all cases (so that a slow stretch of
    the shared machine hits the cases of a ratio alike, not one case's every repeat); the
    fastest run of each case and rank count."""
    runs: dict = {case: {1: [], 2: []} for case in decks}
    rounds = max(1, repeat)
    for round_ in range(rounds):
        for case, deck in decks.items():
            for ranks in (1, 2):
                runs[case][ranks].append(speed(deck, ranks))
            if round_ == rounds - 1:
                line = ", ".join(f"{r} rank(s): {fastest(v)['atom_steps_per_second'] / 1e6:.2f} M atom-steps/s"
                                 for r, v in runs[case].items())
                print(f"{case:<18} {line}", flush=True)
    return {case: {str(r): fastest(v) for r, v in by_rank.items()} for case, by_rank in runs.items()}


def last_thermo(log: str) -> dict:
    """The last thermo line of the last run, by column name."""
    run = log[:[m.start() for m in LOOP.finditer(log) if int(m.group(3)) > 0][-1]]
    header = run.rindex("   Step")
    names = run[header:].splitlines()[0].split()
    rows = [line.split() for line in run[header:].splitlines()[1:] if line.split()]
    numeric = [row for row in rows if len(row) == len(names) and row[0].isdigit()]
    return dict(zip(names, map(float, numeric[-1])))


def carry_over(report: dict, old: dict) -> None:
    """The cases and ratios of `old` that `report` lacks, listed under carried_over (a ratio is carried
    over whole, from the run it was measured in, never recomputed from cases of two runs)."""
    cases = [case for case in old.get("cases", {}) if case not in report["cases"]]
    ratios = [key for key in old.get("ratios", {}) if key not in report["ratios"]]
    # the old file's own record, without what this run measured again
    previous = pruned(old.get("carried_over", {}), set(report["cases"]), set(report["ratios"]))
    report["cases"].update({case: old["cases"][case] for case in cases})
    report["ratios"].update({key: old["ratios"][key] for key in ratios})
    # what the old file had carried over itself (at any depth) keeps its own date
    old_cases, old_ratios = carried_names(previous)
    report["carried_over"] = {
        "date": old.get("machine", {}).get("date"), "repeat": old.get("repeat"),
        "cases": [c for c in cases if c not in old_cases],
        "ratios": [k for k in ratios if k not in old_ratios],
        **({"earlier": previous} if previous else {})}


def pruned(carried: dict, cases: set, ratios: set) -> dict:
    """A carried_over record and its earlier ones without the given cases and ratios."""
    if not carried:
        return {}
    out = {**carried, "cases": [c for c in carried.get("cases", []) if c not in cases],
           "ratios": [k for k in carried.get("ratios", []) if k not in ratios]}
    earlier = pruned(carried.get("earlier", {}), cases, ratios)
    if earlier:
        out["earlier"] = earlier
    else:
        out.pop("earlier", None)
    return out


def carried_names(carried: dict) -> tuple[set, set]:
    """Every case and ratio a carried_over record lists, its earlier records' included."""
    cases, ratios = set(), set()
    while carried:
        cases |= set(carried.get("cases", []))
        ratios |= set(carried.get("ratios", []))
        carried = carried.get("earlier", {})
    return cases, ratios


def multirate_errors(run: dict, name: str) -> dict:
    """The accuracy keys of a multi-rate case (its error at the end of a hold; MULTIRATE_ERRORS)."""
    return {f"{key}_{name}": run[measure] for _, measure, key in MULTIRATE_ERRORS if measure in run}


def star_ratios(results: dict, rate) -> dict:
    """The star bed's cost per grain-step (and per simulated second) relative to the disks'."""
    if STAR_CASE not in results or "drum2d_plain" not in results:
        return {}
    from driver.star import cached_clump

    clump = cached_clump(STAR_RATIO, 8)
    per_grain = rate("drum2d_plain", 1) / (rate(STAR_CASE, 1) / clump.n_spheres)
    dt_ratio = clump.contact_mass_fraction() ** 0.5  # dt ~ sqrt(m_eff): driver/config.py time_step_radius
    return {"star_spheres_per_grain": clump.n_spheres, "star_grain_step_cost_over_disks": per_grain,
            "star_time_step_over_disks": dt_ratio, "star_cost_per_simulated_second_over_disks": per_grain / dt_ratio,
            "speedup_2ranks_" + STAR_CASE: rate(STAR_CASE, 2) / rate(STAR_CASE, 1)}


def machine() -> dict:
    return {"host": platform.node(), "cpus": os.cpu_count(), "processor": platform.processor() or platform.machine(),
            "cpu_model": cpu_model(), "python": platform.python_version(),
            "date": dt.datetime.now().isoformat(timespec="seconds")}


def cpu_model() -> str:
    """The CPU's model name (Linux), which decides the kernel of the patch forces and their speed."""
    try:
        with open("/proc/cpuinfo") as cpuinfo:
            for line in cpuinfo:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return "unknown"


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--out", type=Path, default=Path("benchmarks/latest.json"))
    parser.add_argument("--quick", action="store_true", help="very short runs (checks the benchmark itself)")
    parser.add_argument("--cases", nargs="*", default=[*CASES, *FLOW_CASES], choices=[*CASES, *FLOW_CASES])
    parser.add_argument("--flow-seeds", type=int, default=12,
                        help="seeds per flow case (the effect of the approximate modes on tribo-mono's flow)")
    parser.add_argument("--repeat", type=int, default=1,
                        help="N rounds through all cases, keeping each case's fastest run (the least disturbed on a shared machine)")
    parser.add_argument("--carry-over", action="store_true",
                        help="keep, from the existing --out file, the cases and ratios this run does not measure "
                             "(listed under carried_over with their date; every ratio comes from one run)")
    args = parser.parse_args(argv)
    if args.flow_seeds < 0:
        parser.error(f"--flow-seeds: a number of seeds >= 0 (0: no flow cases), not {args.flow_seeds}")
    with tempfile.TemporaryDirectory(prefix="tribodem-bench-") as tmp:
        decks = {case: render(case, Path(tmp) / case, args.quick) for case in args.cases if case in CASES}
        results = measure_rounds(decks, args.repeat)
        flow = [case for case in args.cases if case in FLOW_CASES]
        if flow and args.flow_seeds > 0:
            results.update(flow_runs(flow, args.flow_seeds, args.quick, Path(tmp)))
    rate = lambda case, r: results[case][str(r)]["atom_steps_per_second"]  # noqa: E731
    ratios = {}
    for dim in ("2d", "3d"):
        plain, coh = f"drum{dim}_plain", f"drum{dim}_cohesion"
        if plain in results and coh in results:
            ratios[f"cohesion_over_plain_{dim}"] = rate(plain, 1) / rate(coh, 1)  # cost ratio, 1 rank
        for case in (plain, coh):
            if case in results:
                ratios[f"speedup_2ranks_{case}"] = rate(case, 2) / rate(case, 1)
    n = TRIBO_GRAINS[-1]
    for grains in TRIBO_GRAINS:
        on, off = f"tribo{grains}_on", f"tribo{grains}_off"
        if on in results and off in results:
            key = "tribo_over_plain" if grains == n else f"tribo_over_plain_{grains}"
            ratios[key] = rate(off, 1) / rate(on, 1)  # cost ratio, 1 rank
        every = f"tribo{grains}_every{MULTIRATE_EVERY}"
        if every in results and off in results:
            suffix = "" if grains == n else f"_{grains}"
            ratios[f"tribo_over_plain_every{MULTIRATE_EVERY}{suffix}"] = rate(off, 1) / rate(every, 1)
            ratios[f"force_change_every{MULTIRATE_EVERY}{suffix}"] = results[every]["1"]["force_change_mean"]
            ratios.update(multirate_errors(results[every]["1"], f"every{MULTIRATE_EVERY}{suffix}"))
        if grains == n and CHARGING in results and off in results:
            ratios["tribo_over_plain_charging"] = rate(off, 1) / rate(CHARGING, 1)
        for listed, direct, phase in ((on, DIRECT, ""), (CHARGING_EXACT, CHARGING_DIRECT, "_charging")):
            if grains == n and direct in results and listed in results:
                for ranks in (1, 2):
                    suffix = "" if ranks == 1 else "_2ranks"
                    ratios[f"patchlist_speedup{phase}{suffix}"] = rate(listed, ranks) / rate(direct, ranks)
        for case, key in ((CHARGING_EXACT, "charging_exact"), (MIXED, "mixed"), (DIRECT, "direct"),
                          (CHARGING_DIRECT, "charging_direct")):
            if grains == n and case in results:
                if off in results:
                    ratios[f"tribo_over_plain_{key}"] = rate(off, 1) / rate(case, 1)
                ratios[f"speedup_2ranks_{grains}_{key}"] = rate(case, 2) / rate(case, 1)
        if grains == n and MIXED in results:
            for name in ("force", "torque"):
                for stat in ("rms", "max"):
                    ratios[f"{name}_error_{stat}_mixed"] = results[MIXED]["1"][f"{name}_error_{stat}"]
        for case, key in ((on, f"speedup_2ranks_{grains}"), (off, f"speedup_2ranks_{grains}_off"),
                          (every, f"speedup_2ranks_{grains}_every{MULTIRATE_EVERY}")):
            if case in results:
                ratios[key] = rate(case, 2) / rate(case, 1)
    ratios.update(star_ratios(results, rate))
    ratios.update(flow_ratios(results))
    notes = {
        "stars": f"{STAR_CASE}: drum2d_plain with shape=star, star_ratio={STAR_RATIO:g} (one clump of K spheres per "
                 "grain); star_grain_step_cost_over_disks = time per grain-step of the stars / of the disks, 1 rank "
                 "(each star is K atoms); star_time_step_over_disks = dt of the stars / of the disks (their "
                 "smaller effective contact mass); star_cost_per_simulated_second_over_disks = the two combined.",
        "tribo": "tribo<N>_on/off: preset tribo-mono with n_grains=N, radius from fill=0.5, dq and q_max = 10 dq "
                 "scaled from tribo-mono's by (R / 2 mm)^2 (the same surface charge density); _on has fix "
                 "tribo/patch (p=0.5, 8 patches) + pair coul/patch (hard cut-off 1 diameter, soften/radius 0.5) "
                 "with 'presaturate yes' added to the rendered fix line (every patch charged at q_max: the worst "
                 "case for the patch forces; the fix then skips every contact, no grain can transfer), _off is "
                 "tribo=false, _every<K> is _on with the multi-rate update (coulomb_every=K), _charging is "
                 "_every<K> starting uncharged (the charging fix's full work; tribo_over_plain_charging). "
                 "tribo_over_plain = cost ratio on/off at the largest N, 1 rank (tribo_over_plain_every<K>: with "
                 "the multi-rate update; force_change_every<K>: its mean RMS change of the patch forces between "
                 "refreshes relative to their RMS over the measured run, 1 rank); speedup_2ranks_<N>[_every<K>] "
                 "= tribocharging on, 2 ranks over 1. _charging_exact: the charging phase (uncharged start) "
                 "with the patch forces exact every step (K = 1). _mixed: _on with the mixed-precision kernel "
                 "(coulomb_precision=mixed, pair coul/patch precision mixed); _direct: _on with the direct kernels "
                 "instead of the patch-pair list ('patchlist no' added to the pair_style line; "
                 "patchlist_speedup[_2ranks] = speed of _on / speed of _direct, 1 [2] ranks; "
                 "_charging_exact_direct: _charging_exact with the direct kernels, "
                 "patchlist_speedup_charging[_2ranks] = speed of _charging_exact (the default: the direct "
                 "kernels while charging until half the patches are charged, then the list of all patches) / "
                 "of _charging_exact_direct); "
                 "{force,torque}_error_{rms,max}_mixed: "
                 "its error against the double kernel on the configuration the 1-rank run ends with (patch "
                 "forces alone), RMS over grains and largest grain, relative to the RMS patch force (torque). "
                 "{force,torque}_error_{rms,max}_every<K>: the multi-rate's error at the end of a hold (at each "
                 "refresh the held forces against the exact ones of the same configuration; mean over the "
                 "refreshes of the measured run, 1 rank; averaged over the hold it is between a half and two "
                 "thirds of it). A run with patch forces lists the kernel that computed them (`kernel`: avx2 "
                 "patch-pair list or generic patch-pair list for the double forces; with the direct kernels "
                 "avx512, avx2 or generic; avx512 mixed-precision or avx2 mixed-precision).",
        "flow": "flow_<mode>: the driver's tribo-mono drum as it stands (100 grains of 2 mm, 6 s at 60 rpm), run "
                "and analysed for seeds 1..--flow-seeds, 1 rank; mode exact (double kernel every step), "
                f"every{MULTIRATE_EVERY} (coulomb_every={MULTIRATE_EVERY}), mixed (coulomb_precision=mixed). "
                "flow_<obs>_<mode>: mean over the seeds of summary.json's theta (deg) or sigma_mean, with its "
                "standard error flow_<obs>_sem_<mode> and the seeds' standard deviation flow_<obs>_sd_<mode>; "
                "flow_effect_<obs>_<mode>: mean over the seeds of (approximate - exact, same seed), with its "
                "standard error. Each flow case lists failed_seeds (runs that failed, left out) and "
                "double_kernel_fallback (mixed ran the double kernel: no AVX2).",
    }
    report = {"machine": machine(), "quick": args.quick, "repeat": args.repeat, "cases": results, "ratios": ratios,
              "notes": notes}
    if args.carry_over and args.out.exists():
        carry_over(report, json.loads(args.out.read_text()))
    args.out.parent.mkdir(parents=True, exist_ok=True)
    tmp_out = args.out.with_suffix(".tmp")
    tmp_out.write_text(json.dumps(report, indent=2) + "\n")
    tmp_out.replace(args.out)
    for key, value in ratios.items():
        print(f"{key:<36} {value:.3g}")
    print(f"written: {args.out}")
    if any(case in results for case in FLOW_CASES):
        figure = args.out.with_name(args.out.stem + "_flow.png")
        flow_figure({case: results[case] for case in FLOW_CASES if case in results}, figure)
        print(f"written: {figure}")
    return 0


def flow_figure(flow: dict, path: Path) -> None:
    """theta and sigma_mean of every flow run, one column per mode, with the mean and its standard error."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(FLOW_OBSERVABLES), figsize=(4.2 * len(FLOW_OBSERVABLES), 3.6),
                             constrained_layout=True)
    labels = [case.removeprefix("flow_") for case in flow]
    for ax, name in zip(axes, FLOW_OBSERVABLES):
        for k, run in enumerate(flow.values()):
            values = [v for v in run[name] if finite(v)]
            ax.plot([k] * len(values), values, "o", alpha=0.5, color=f"C{k}")
            mean, sem, _ = flow_mean(run[name])
            ax.errorbar([k + 0.25], [mean], yerr=[sem], fmt="s", color="k", capsize=4)
        ax.set_xticks(range(len(labels)), labels)
        ax.set_xlim(-0.5, len(labels) - 0.5)
        ax.set_ylabel({"theta": "theta (deg)"}.get(name, name))
        ax.set_title(f"{name}: runs and mean ± s.e.", fontsize=10)
    seeds = max(len(run["seeds"]) for run in flow.values())
    fig.suptitle(f"tribo-mono drum, {seeds} seeds per mode (benchmarks/run.py flow cases)", fontsize=10)
    fig.savefig(path, dpi=110)
    plt.close(fig)


if __name__ == "__main__":
    raise SystemExit(main())
