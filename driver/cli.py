"""Command line: `python -m driver SCENARIO [options]`, `python -m driver analyze DIR`.

Parameters and the run folder are checked before MPI or LAMMPS starts: bad input gives a
one-line error naming the parameter and the allowed values, exit code 2, and nothing is written.
Exit codes (console.py): 0 done, 1 the run or its analysis failed, 2 bad input / refused,
130 interrupted (Ctrl-C), 143 terminated (SIGTERM).
"""

from __future__ import annotations

import argparse
import sys
import textwrap
from pathlib import Path

from .config import ConfigError, load_file, parse_assignments, range_text
from .console import EXIT_OK, EXIT_USAGE, Interrupted, error, fail, is_rank_zero
from .scenarios import SCENARIOS, Scenario

EXIT_USAGE = EXIT_USAGE  # re-exported (older imports)
fail = fail  # re-exported: now in console.py


class OneLineParser(argparse.ArgumentParser):
    """argparse, but a usage error is one line `error: ...` (rank 0 only) and exit code 2."""

    def error(self, message: str):
        error(f"{message} (see {self.prog} --help)")
        raise SystemExit(EXIT_USAGE)


def parameter_table(scenario: Scenario) -> str:
    rows = []
    for name, info in scenario.schema.model_fields.items():
        unit = (info.json_schema_extra or {}).get("unit", "-")
        default = f"{info.default:.6g}" if isinstance(info.default, float) else info.default
        interval = range_text(info)
        rows.append(f"  {name:<18} {str(default):<12} [{unit}]  {info.description}"
                    + (f"; range {interval}" if interval else ""))
    presets = []
    for name, values in scenario.presets.items():
        mark = " (default)" if name == scenario.default_preset else ""
        settings = ", ".join(f"{k}={v}" for k, v in values.items())
        presets.append(textwrap.fill(f"{name}{mark}: {settings}", width=100, initial_indent="  ", subsequent_indent="      "))
    return (
        "parameters (name, default, unit, meaning and allowed range; set with --set name=value or in a --config "
        "file; every number must be finite and in its range):\n"
        + "\n".join(rows)
        + "\n\npresets (applied over the defaults, before --config and --set):\n"
        + "\n".join(presets)
        + "\n\nrun folders (--out): a new or empty folder, or this driver's own unfinished run of the same scenario "
          "(redone: only its own files are removed); a finished run, foreign files or a folder in use are refused "
          "(docs/run_folders.md)"
    )


def make_parser() -> argparse.ArgumentParser:
    scenario_lines = "\n".join(
        f"  {s.name:<10} {s.summary}\n  {'':<10} presets: {', '.join(s.presets)}" for s in SCENARIOS.values()
    )
    parser = OneLineParser(
        prog="python -m driver",
        description="tribodem: DEM of (tribo)charged granular flows with LAMMPS. "
        "Run under MPI as `mpirun -np N python -m driver SCENARIO ...`.",
        epilog=f"scenarios:\n{scenario_lines}\n  analyze    re-run the analysis of a run folder"
               "\n  study      parameter studies from one file: plan, run, submit, collect, plot"
               "\n  movie      render a run folder's dump frames to a movie (MP4 / GIF)"
               "\n\nexit codes: 0 done, 1 run or analysis failed, 2 bad input (nothing done), 130 interrupted, "
               "143 terminated",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    sub = parser.add_subparsers(dest="command", metavar="SCENARIO")
    for scenario in SCENARIOS.values():
        p = sub.add_parser(scenario.name, help=scenario.summary, description=scenario.summary,
                           epilog=parameter_table(scenario), formatter_class=argparse.RawDescriptionHelpFormatter)
        p.add_argument("--preset", action=Once, help=f"named parameter set (default: {scenario.default_preset}); "
                                        f"one of {', '.join(scenario.presets)}, or 'none' for the plain defaults")
        p.add_argument("--config", type=Path, action=Once, help="YAML or TOML file of parameter = value")
        p.add_argument("--set", dest="assignments", action="append", default=[], metavar="KEY=VALUE",
                       help="set one parameter (repeatable); null clears n_grains, radius or fill")
        p.add_argument("--out", action=Once, help="run folder: new, empty, or this driver's own unfinished run "
                                     "(default: runs/<scenario>-<preset>-<time>)")
        p.add_argument("--quiet", action="store_true", help="no progress bar (batch jobs)")
        p.add_argument("--no-analysis", action="store_true", help="stop after the simulation")
        p.add_argument("--render-only", action="store_true",
                       help="write the run folder (deck, parameters, grains) without running it")
    a = sub.add_parser("analyze", help="analyse a finished simulation folder again (summary + plots)")
    a.add_argument("folder", type=Path)
    from . import movie, study

    study.add_parser(sub)
    movie.add_parser(sub)
    return parser


class Once(argparse.Action):
    """An option that may be given once: a second --preset / --config / --out is refused, not
    silently taking the place of the first (argparse's default)."""

    def __call__(self, parser, namespace, values, option_string=None):
        earlier = getattr(namespace, self.dest, None)
        if earlier is not None:
            raise argparse.ArgumentError(self, f"given twice ({str(earlier)!r}, then {str(values)!r}); give it once")
        setattr(namespace, self.dest, values)


def resolve_parameters(scenario: Scenario, args: argparse.Namespace, *, analysis: bool = True):
    if args.preset == "none":
        preset_name = None
    else:
        preset_name = scenario.default_preset if args.preset is None else args.preset
        scenario.preset(preset_name)  # an unknown (or empty) name is refused here
    layers = [scenario.preset(preset_name) if preset_name else {}]
    if args.config:
        layers.append(load_file(args.config))
    layers.append(parse_assignments(args.assignments))
    # what the user set, for the warning of settings without effect: not the preset's values, nor a
    # file that sets every parameter (a record such as a study run's request.yaml, not typed settings)
    given = {name for layer in layers[1:] if set(layer) < set(scenario.schema.model_fields) for name in layer}
    return scenario.resolve(*layers, analysis=analysis), preset_name, given


def warn_of_inert(params, given: set[str]) -> None:
    """One `warning:` line naming the parameters the user set, away from their defaults, that have
    no effect here."""
    inert, fields = params.inert(), type(params).model_fields
    dropped = [f"{name} (needs {inert[name]})" for name in sorted(given)
               if name in inert and getattr(params, name) != fields[name].default]
    if dropped:
        error("set, but without effect in this run: " + ", ".join(dropped), prefix="warning: ")


def warn_if_not_analysable(scenario: Scenario, params) -> None:
    """--render-only skips the checks of what the analysis needs (the deck may be meant for speed
    runs or hand edits); a deck whose run `analyze` would refuse is still rendered, with a warning."""
    from .scenarios import check_run

    try:
        check_run(scenario, params, analysis=True)
    except ConfigError as exc:
        error(f"{exc}; the deck is rendered, but `python -m driver analyze` would refuse its run "
              "(--no-analysis: a deck not meant to be analysed)", prefix="warning: ")


def main(argv: list[str] | None = None) -> int:
    try:
        return _main(argv)
    except (KeyboardInterrupt, Interrupted) as exc:
        code = exc.code if isinstance(exc, Interrupted) else 130
        name = str(exc) if isinstance(exc, Interrupted) else "SIGINT"
        return error(f"interrupted ({name})", code, prefix="")


def _main(argv: list[str] | None) -> int:
    parser = make_parser()
    args = parser.parse_args(argv)
    if args.command is None:
        parser.print_help()
        return EXIT_USAGE
    if args.command == "study":
        from . import study

        return study.main(args)
    if args.command == "movie":
        from . import movie

        return movie.main(args)
    if args.command == "analyze":
        if not is_rank_zero():
            return EXIT_OK
        from .session import analyze_command

        return analyze_command(args.folder)
    scenario = SCENARIOS[args.command]
    from .folders import check_out
    from .session import default_out_folder

    try:
        params, preset, given = resolve_parameters(scenario, args,
                                                   analysis=not (args.no_analysis or args.render_only))
        if args.out is None:
            out = default_out_folder(scenario.name, preset) if not args.render_only else \
                Path("runs") / f"{scenario.name}-{preset or 'custom'}-deck"
        else:
            out = args.out
        plan = check_out(out, scenario.name)  # read-only, every rank, before MPI starts
    except ConfigError as exc:
        return error(exc)
    warn_of_inert(params, given)  # rank 0 prints it
    if args.render_only:
        if not is_rank_zero():
            return EXIT_OK
        from .session import render_folder

        if not args.no_analysis:
            warn_if_not_analysable(scenario, params)

        return render_folder(scenario, params, plan)
    from .session import run_scenario

    return run_scenario(scenario, params, plan, quiet=args.quiet, analyze=not args.no_analysis)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
