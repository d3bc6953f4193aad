"""Command line: `python -m driver SCENARIO [options]`, `python -m driver analyze DIR`.

Parameters are parsed and validated before MPI or LAMMPS starts: a bad value gives a one-line
error naming the parameter and the allowed values, exit code 2, and nothing is written.
"""

from __future__ import annotations

import argparse
import os
import sys
import textwrap
from pathlib import Path

from .config import ConfigError, build, load_file, parse_assignments
from .scenarios import SCENARIOS, Scenario

EXIT_USAGE = 2


def is_rank_zero() -> bool:
    """Rank 0 of an MPI launch, read from the launcher's environment (MPI is not started yet)."""
    for name in ("PMI_RANK", "OMPI_COMM_WORLD_RANK", "PMIX_RANK", "SLURM_PROCID"):
        if name in os.environ:
            return os.environ[name] == "0"
    return True


def parameter_table(scenario: Scenario) -> str:
    rows = []
    for name, info in scenario.schema.model_fields.items():
        unit = (info.json_schema_extra or {}).get("unit", "-")
        default = f"{info.default:.6g}" if isinstance(info.default, float) else info.default
        rows.append(f"  {name:<18} {str(default):<12} [{unit}]  {info.description}")
    presets = []
    for name, values in scenario.presets.items():
        mark = " (default)" if name == scenario.default_preset else ""
        settings = ", ".join(f"{k}={v}" for k, v in values.items())
        presets.append(textwrap.fill(f"{name}{mark}: {settings}", width=100, initial_indent="  ", subsequent_indent="      "))
    return (
        "parameters (name, default, unit; set with --set name=value or in a --config file):\n"
        + "\n".join(rows)
        + "\n\npresets (applied over the defaults, before --config and --set):\n"
        + "\n".join(presets)
    )


def make_parser() -> argparse.ArgumentParser:
    scenario_lines = "\n".join(
        f"  {s.name:<10} {s.summary}\n  {'':<10} presets: {', '.join(s.presets)}" for s in SCENARIOS.values()
    )
    parser = argparse.ArgumentParser(
        prog="python -m driver",
        description="tribodem: DEM of (tribo)charged granular flows with LAMMPS. "
        "Run under MPI as `mpirun -np N python -m driver SCENARIO ...`.",
        epilog=f"scenarios:\n{scenario_lines}\n  analyze    re-run the analysis of a run folder"
               "\n  study      parameter studies from one file: plan, run, submit, collect, plot",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    sub = parser.add_subparsers(dest="command", metavar="SCENARIO")
    for scenario in SCENARIOS.values():
        p = sub.add_parser(scenario.name, help=scenario.summary, description=scenario.summary,
                           epilog=parameter_table(scenario), formatter_class=argparse.RawDescriptionHelpFormatter)
        p.add_argument("--preset", help=f"named parameter set (default: {scenario.default_preset}); "
                                        f"one of {', '.join(scenario.presets)}, or 'none' for the plain defaults")
        p.add_argument("--config", type=Path, help="YAML or TOML file of parameter = value")
        p.add_argument("--set", dest="assignments", action="append", default=[], metavar="KEY=VALUE",
                       help="set one parameter (repeatable); null clears n_grains, radius or fill")
        p.add_argument("--out", type=Path, help="run folder (default: runs/<scenario>-<preset>-<time>)")
        p.add_argument("--quiet", action="store_true", help="no progress bar (batch jobs)")
        p.add_argument("--no-analysis", action="store_true", help="stop after the simulation")
        p.add_argument("--render-only", action="store_true",
                       help="write the run folder (deck, parameters, grains) without running it")
    a = sub.add_parser("analyze", help="analyse a finished simulation folder again (summary + plots)")
    a.add_argument("folder", type=Path)
    from . import study

    study.add_parser(sub)
    return parser


def resolve_parameters(scenario: Scenario, args: argparse.Namespace):
    preset_name = None if args.preset == "none" else (args.preset or scenario.default_preset)
    layers = [scenario.preset(preset_name) if preset_name else {}]
    if args.config:
        layers.append(load_file(args.config))
    layers.append(parse_assignments(args.assignments))
    return build(scenario.schema, *layers).resolved(), preset_name


def fail(message: str) -> int:
    if is_rank_zero():
        print(f"error: {message}", file=sys.stderr)
    return EXIT_USAGE


def main(argv: list[str] | None = None) -> int:
    parser = make_parser()
    args = parser.parse_args(argv)
    if args.command is None:
        parser.print_help()
        return EXIT_USAGE
    if args.command == "study":
        from . import study

        return study.main(args)
    if args.command == "analyze":
        from .session import analyze_folder, is_complete

        if not (args.folder / "params.json").is_file():
            return fail(f"{args.folder}: not a run folder (no params.json)")
        analyze_folder(args.folder)
        return 0
    scenario = SCENARIOS[args.command]
    try:
        params, preset = resolve_parameters(scenario, args)
        from .session import check_out_folder

        check_out_folder(args.out)
    except ConfigError as exc:
        return fail(str(exc))
    from .session import prepare_folder, run_scenario

    if args.render_only:
        folder = args.out or Path("runs") / f"{scenario.name}-{preset or 'custom'}-deck"
        if is_rank_zero():
            prepare_folder(scenario, params, folder, ranks=1)
            print(folder / scenario.module.DECK_NAME)
        return 0
    folder = run_scenario(scenario, params, args.out, preset=preset, quiet=args.quiet, analyze=not args.no_analysis)
    if is_rank_zero() and not args.quiet:
        print(f"run folder: {folder}")
    return 0
