"""`python -m driver movie RUN_DIR [--color charge|speed|type|layer] [--fps N] [--patches] ...`:
a movie of a run folder's dump frames (analysis/movie.py), with a progress bar; and the movie a
run makes at its end when `movie = true` (session.analyze_folder).

Bad options and folders that cannot give the movie: one line, exit code 2, nothing written. The
movie is written atomically; an existing file is replaced only when it is a movie of the driver's
own run folder (its default name), never another file.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from .console import EXIT_FAILED, EXIT_OK, EXIT_USAGE, error, one_line


def add_parser(sub) -> None:
    from analysis.movie import COLOURS, DEFAULT_DPI, DEFAULT_FPS

    p = sub.add_parser("movie", help="render a run folder's dump frames to a movie (MP4, GIF without ffmpeg)",
                       description="Render the dump frames of a run folder (any scenario) to MP4 (H.264, the "
                                   "ffmpeg of the imageio-ffmpeg wheel; GIF where it cannot run): the machine's "
                                   "outline, grains to scale, a colour bar, the time of each frame. 3D drums are "
                                   "projected along their axis.")
    p.add_argument("folder", type=Path, help="run folder (its simulation finished)")
    p.add_argument("--color", choices=COLOURS, help="grain colour: charge (default of charged runs; diverging, "
                                                    "nC), speed (default otherwise), type, layer (recoater)")
    p.add_argument("--fps", type=int, default=DEFAULT_FPS, help=f"frames per second (default {DEFAULT_FPS})")
    p.add_argument("--patches", action="store_true", help="draw the donor (red) and acceptor (blue) patches "
                                                          "facing the viewer (tribo runs)")
    p.add_argument("--slice", type=float, metavar="D", help="3D drums: only the slab of D grain diameters "
                                                            "about the axial middle")
    p.add_argument("--dpi", type=int, default=DEFAULT_DPI, help=f"pixels per inch (default {DEFAULT_DPI})")
    p.add_argument("--out", type=Path, help="movie file, .mp4 or .gif (default: FOLDER/movie_<color>.mp4)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")


def check_folder(folder: Path) -> dict:
    """A run folder whose simulation finished, with valid parameters and deck values and complete,
    finite dumps (the checks of `analyze`: session.read_run_params, check_dumps); its parameters, or
    ConfigError."""
    from analysis.deck_values import read_deck_values

    from .config import ConfigError
    from .folders import PARAMS, STATUS, read_json, run_finished
    from .scenarios import SCENARIOS
    from .session import check_dumps, read_run_params

    if not folder.is_dir():
        raise ConfigError(f"{folder}: {'not a folder' if folder.exists() else 'no such folder'}")
    if not (folder / PARAMS).is_file():
        raise ConfigError(f"{folder}: not a run folder (no {PARAMS})")
    status = read_json(folder / STATUS)
    if not run_finished(folder):
        raise ConfigError(f"{folder}: its simulation did not finish (status {status.get('state', 'unknown')}); "
                          "a movie is made of finished runs only")
    params = read_run_params(folder)
    check_dumps(folder, SCENARIOS[params["scenario"]])
    try:
        read_deck_values(folder)
    except ValueError as exc:
        raise ConfigError(f"cannot make a movie of {folder}: {one_line(exc)}") from None
    return params


def check_target(folder: Path, out: Path) -> None:
    """The movie must not replace a file the driver did not write: an existing `out` is replaced
    only when it is a movie_* file of the driver's own run folder; ConfigError else."""
    from .config import ConfigError
    from .folders import MARKER

    if not out.parent.is_dir():
        raise ConfigError(f"--out {out}: its folder does not exist")
    if not out.exists():
        return
    own = out.resolve().parent == folder.resolve() and (folder / MARKER).is_file() and out.name.startswith("movie_")
    if not own:
        raise ConfigError(f"--out {out}: exists; a movie never replaces a file the driver did not make "
                          "(choose a new name)")


def render(folder: Path, out: Path, options, quiet: bool) -> Path:
    """Render with a progress bar on the terminal (rich), unless quiet."""
    from analysis.movie import make_movie

    if quiet:
        return make_movie(folder, out, options)
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeRemainingColumn

    with Progress(TextColumn("[bold]movie"), BarColumn(), MofNCompleteColumn(), TextColumn("frames"),
                  TimeRemainingColumn()) as bar:
        task = bar.add_task("movie", total=None)
        return make_movie(folder, out, options, progress=lambda done, total: bar.update(task, completed=done,
                                                                                        total=total))


def main(args: argparse.Namespace) -> int:
    from analysis.movie import MovieError, MovieOptions, default_movie_path

    from .config import ConfigError
    from .console import is_rank_zero

    if not is_rank_zero():
        return EXIT_OK
    folder = Path(args.folder)
    try:
        params = check_folder(folder)
        colour = args.color or ("charge" if params.get("tribo") else "speed")
        out = args.out or default_movie_path(folder, colour)
        check_target(folder, out)
        options = MovieOptions(colour=colour, fps=args.fps, patches=args.patches, slice_d=args.slice, dpi=args.dpi)
        path = render(folder, out, options, args.quiet)
    except (ConfigError, MovieError) as exc:
        return error(exc, EXIT_USAGE)
    except (OSError, RuntimeError) as exc:
        return error(f"movie of {folder} failed: {one_line(exc)}", EXIT_FAILED)
    print(f"movie: {path}")
    return EXIT_OK


def movie_at_end(folder: Path) -> Path:
    """`movie = true`: the movie with the default options, quietly (within the run's analysis)."""
    from analysis.movie import MovieOptions, make_movie

    return make_movie(folder, None, MovieOptions())
