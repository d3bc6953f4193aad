"""Movies of a run folder's dump frames (README.md "Movies"): every frame of the scenario's main
dump drawn by plots.grain_picture, the drawing of snapshot.png, and encoded to MP4 (H.264, the
ffmpeg inside the imageio-ffmpeg wheel) or, where ffmpeg cannot run, to an animated GIF.

Colours: `charge` (grain net charge, diverging, symmetric about 0), `speed`, `type`, `layer`
(recoater: the pass after which the grain first lay in the container). The colour scale is fixed
over the whole movie (the largest |q| or |v| of all frames), so colours compare across frames.
`patches` (tribo runs) regenerates every frame's donor and acceptor patches from the fix's
per-atom columns of the dump (charge.patches_of_frame). `slice_d` (3D drums) keeps the grains
within slice_d/2 grain diameters of the drum's axial middle x = 0.
"""

from __future__ import annotations

import json
import os
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from typing import TYPE_CHECKING

if TYPE_CHECKING:  # the CLI imports this module for its option names: MDAnalysis only when rendering
    from .dump import DumpFrame

DUMP_FILE = "dump.lammpstrj"   # every scenario's main dump (driver/<scenario>.py DUMP_FILE)
PARAMS_FILE = "params.json"

COLOURS = ("charge", "speed", "type", "layer")
MAX_FPS = 120
DEFAULT_FPS = 10
DEFAULT_DPI = 100


class MovieError(ValueError):
    """A movie that cannot be made from this folder with these options (one line)."""


@dataclass(frozen=True)
class MovieOptions:
    colour: str | None = None      # None: charge for charged runs, else speed
    fps: int = DEFAULT_FPS
    patches: bool = False
    slice_d: float | None = None   # 3D drums: slab thickness in grain diameters
    dpi: int = DEFAULT_DPI
    steps: tuple[int, ...] | None = None  # only these dump steps (None: every frame)


def run_params(run_dir: Path) -> dict:
    """params.json of any scenario's run, overlaid with the deck's own values (dump.read_params),
    with the recoater's geometry in metres (recoater.load_params)."""
    try:
        scenario = json.loads((run_dir / PARAMS_FILE).read_text()).get("scenario")
    except (OSError, ValueError) as exc:
        raise MovieError(f"{run_dir}: no readable {PARAMS_FILE} ({exc})") from None
    if scenario == "recoater":
        from .recoater import load_params

        return load_params(run_dir)
    from .dump import read_params

    return read_params(run_dir, scenario, ("scenario", "dt"))


def check_options(params: dict, first: DumpFrame, options: MovieOptions) -> str:
    """The colour to use, after checking the options against the run; MovieError else."""
    columns = first.columns
    colour = options.colour or ("charge" if "q" in columns else "speed")
    if colour not in COLOURS:
        raise MovieError(f"--color {colour}: unknown; allowed: {', '.join(COLOURS)}")
    if not 1 <= options.fps <= MAX_FPS:
        raise MovieError(f"--fps {options.fps}: must be a whole number from 1 to {MAX_FPS}")
    if not 20 <= options.dpi <= 600:
        raise MovieError(f"--dpi {options.dpi}: must be from 20 to 600")
    if colour == "charge" and "q" not in columns:
        raise MovieError("--color charge: this run carries no charge (tribo = false); allowed here: speed, type"
                         + (", layer" if params["scenario"] == "recoater" else ""))
    if colour == "speed" and "vx" not in columns:
        raise MovieError("--color speed: the dump has no vx vy vz columns")
    if colour == "layer" and params["scenario"] != "recoater":
        raise MovieError(f"--color layer: only for recoater runs (this is a {params['scenario']} run); "
                         "allowed: charge, speed, type")
    if options.patches and params.get("charging", "patch") != "patch":
        raise MovieError(f"--patches: a {params['charging']} run has no patches (one charge per grain: use --color charge)")
    from lammps_plugins.patch_physics import output_columns

    if options.patches and f"f_tribo[{output_columns().patch0 + 1}]" not in columns:  # the patch charges
        raise MovieError("--patches: the dump has no fix tribo/patch columns (a tribo = true run is needed, made "
                         "by this version of the driver)")
    if options.slice_d is not None:
        if params["scenario"] != "drum" or int(params["dimension"]) != 3:
            raise MovieError("--slice: only for 3D drums (the slab about the axial middle)")
        if not 0 < options.slice_d <= 1e4:
            raise MovieError(f"--slice {options.slice_d}: must be > 0 grain diameters")
    return colour


def _speed(frame: DumpFrame) -> np.ndarray:
    c = frame.columns
    return np.sqrt(c["vx"] ** 2 + c["vy"] ** 2 + c["vz"] ** 2)


def colouring_for(colour: str, frames: list[DumpFrame], params: dict, run_dir: Path) -> Callable:
    """frame -> plots.Colouring, with one scale for all frames."""
    from . import plots

    if colour == "speed":
        top = max(float(_speed(f).max(initial=0.0)) for f in frames)
        return lambda f: plots.speed_colouring(_speed(f), top)
    if colour == "charge":
        top = max(float(np.abs(f.columns["q"]).max(initial=0.0)) for f in frames)
        return lambda f: plots.charge_colouring(f.columns["q"], top)
    if colour == "type":
        n = int(max(f.columns["type"].max(initial=1) for f in frames))
        return lambda f: plots.category_colouring(f.columns["type"], n, "atom type")
    from .recoater import deposit_layer, open_layers

    universe, _ = open_layers(run_dir)
    layer_of = dict(zip(universe.atoms.ids.tolist(), deposit_layer(universe, float(params["container_length"]))))
    n = len(params["layer_dumps"])
    return lambda f: plots.category_colouring(
        np.array([layer_of.get(int(i), 0) for i in f.columns["id"]]), n, "layer (0: not spread)")


def grain_box(frames: list[DumpFrame], params: dict) -> tuple[float, float, float, float]:
    """Bounding box (m) of the grains of all frames in the picture plane."""
    from .views import view_of

    view = view_of(params)
    lo, hi = np.full(2, np.inf), np.full(2, -np.inf)
    for f in frames:
        xyz = positions_of(f)
        for k, axis in enumerate(view.axes):
            lo[k], hi[k] = min(lo[k], xyz[:, axis].min(initial=np.inf)), max(hi[k], xyz[:, axis].max(initial=-np.inf))
    return float(lo[0]), float(hi[0]), float(lo[1]), float(hi[1])


def positions_of(frame: DumpFrame) -> np.ndarray:
    c = frame.columns
    return np.column_stack([c["x"], c["y"], c.get("z", np.zeros_like(c["x"]))])


def select(frame: DumpFrame, keep: np.ndarray) -> DumpFrame:
    from .dump import DumpFrame

    return DumpFrame(frame.step, {name: values[keep] for name, values in frame.columns.items()})


def frame_image(frame: DumpFrame, params: dict, colouring: Callable, options: MovieOptions, limits, size,
                cache: dict) -> np.ndarray:
    """One movie frame as an (H, W, 3) uint8 image: plots.grain_picture, the snapshot's drawing."""
    from . import plots

    extra = ""
    if options.slice_d is not None:
        keep = np.abs(frame.columns["x"]) <= 0.5 * options.slice_d * 2 * float(params["radius"])
        frame = select(frame, keep)
        extra = f", slab |x| <= {options.slice_d / 2:g} d"
    patches = None
    if options.patches:
        from .charge import patches_of_frame

        patches = patches_of_frame(frame.columns, params, cache)
    fig, ax = plots.grain_picture(positions_of(frame), frame.columns["radius"], colouring(frame), params, frame.step,
                                  plots.frame_title(params, frame.step, len(frame.columns["id"]), extra),
                                  patches=patches, limits=limits, size=size)
    if patches is not None:
        ax.legend(loc="upper left", fontsize="small")
    fig.set_dpi(options.dpi)
    fig.canvas.draw()
    return np.asarray(fig.canvas.buffer_rgba())[..., :3].copy()


def ffmpeg_available() -> bool:
    try:
        import imageio_ffmpeg

        return os.access(imageio_ffmpeg.get_ffmpeg_exe(), os.X_OK)
    except (ImportError, RuntimeError, OSError):
        return False


def default_movie_path(run_dir: Path, colour: str) -> Path:
    return Path(run_dir) / f"movie_{colour}.{'mp4' if ffmpeg_available() else 'gif'}"


def _writer(path: Path, fps: int):
    import imageio.v2 as imageio

    if path.suffix == ".mp4":
        # H.264 in yuv420p plays everywhere; frames are made even-sized (see picture_pixels)
        return imageio.get_writer(path, format="FFMPEG", mode="I", fps=fps, codec="libx264", quality=8,
                                  pixelformat="yuv420p", macro_block_size=2)
    return imageio.get_writer(path, format="GIF", mode="I", duration=1000.0 / fps, loop=0)


def even_size(params: dict, dpi: int) -> tuple[float, float]:
    """The picture size (inches) rounded so that width and height are even pixel counts (H.264)."""
    from .plots import picture_size

    w, h = picture_size(params)
    return 2 * round(w * dpi / 2) / dpi, 2 * round(h * dpi / 2) / dpi


def make_movie(run_dir: str | os.PathLike, out: str | os.PathLike | None = None,
               options: MovieOptions = MovieOptions(), progress: Callable[[int, int], None] | None = None) -> Path:
    """Render the frames of DIR's main dump to `out` (default DIR/movie_<colour>.mp4, .gif without
    ffmpeg; an .mp4 or .gif name chooses the format); written atomically. Returns the path.
    MovieError (one line) for options the run cannot give. `progress(done, total)` after each frame."""
    from .dump import iter_dump_frames
    from .io import atomic_path
    from .views import extent

    run_dir = Path(run_dir)
    dump = run_dir / DUMP_FILE
    if not dump.is_file():
        raise MovieError(f"{run_dir}: no {DUMP_FILE} (not a run folder, or its run wrote no frame)")
    params = run_params(run_dir)
    frames = [f for f in iter_dump_frames(dump) if options.steps is None or f.step in options.steps]
    if not frames:
        raise MovieError(f"{dump}: no frame" + (f" at steps {list(options.steps)}" if options.steps else ""))
    colour = check_options(params, frames[0], options)
    path = Path(out) if out is not None else default_movie_path(run_dir, colour)
    if path.suffix not in (".mp4", ".gif"):
        raise MovieError(f"--out {path}: must end in .mp4 or .gif")
    if path.suffix == ".mp4" and not ffmpeg_available():
        raise MovieError(f"--out {path}: no ffmpeg here (imageio-ffmpeg missing); use a .gif name")
    colouring = colouring_for(colour, frames, params, run_dir)
    limits = None if params["scenario"] == "drum" else extent(params, grain_box(frames, params))
    size = even_size(params, options.dpi)
    cache: dict = {}
    with atomic_path(path) as tmp:
        writer = _writer(tmp, options.fps)
        try:
            for k, image in enumerate(_images(frames, params, colouring, options, limits, size, cache)):
                writer.append_data(image)
                if progress is not None:
                    progress(k + 1, len(frames))
        finally:
            writer.close()
    return path


def _images(frames, params, colouring, options, limits, size, cache) -> Iterator[np.ndarray]:
    for frame in frames:
        yield frame_image(frame, params, colouring, options, limits, size, cache)
