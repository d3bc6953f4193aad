"""A run folder's dump as an MDAnalysis Universe, the analysed frames, the cross-section.

A run folder holds `params.json` (resolved parameters; overlaid with the values the deck ran
with, `deck_values.json`, see deck_values.py) and `dump.lammpstrj` (LAMMPS
`dump custom` text, columns ``id type radius x y z vx vy vz ...``, SI units, all frames in one
file). MDAnalysis' LAMMPSDUMP reader assumes Angstrom/ps but converts nothing for dumps; we
still pass ``convert_units=False`` so the numbers stay SI, and pass ``dt`` (s) so that
``ts.time = step * dt`` is in seconds.

The stock reader shifts every frame so that the box's lower corner is at the origin; the drum
axis is at the origin of the simulation coordinates (README.md "Analysis"), so `DrumDumpReader` adds the
box's lower corner back and positions are the simulation's own.

Cross-section (README.md "Analysis": y horizontal, z vertical, origin on the drum axis):
2D runs (disks in the x-y plane, gravity -y): (y, z) = (x, y);
3D runs (drum axis along x, gravity -z): (y, z) = (y, z), x ignored.
"""

from __future__ import annotations

import json
import os
import warnings
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import MDAnalysis as mda
from MDAnalysis.analysis.base import AnalysisBase
from MDAnalysis.coordinates.LAMMPS import DumpReader

PARAMS_FILE = "params.json"
DUMP_FILE = "dump.lammpstrj"
REQUIRED_PARAMS = ("scenario", "dimension", "drum_radius", "radius", "omega", "gravity", "bond", "dt",
                   "analysis_start_step")

# Columns of the cross-section plane in a 3-vector, per dimension (see module docstring).
SECTION_COLUMNS = {2: (0, 1), 3: (1, 2)}


def read_params(run_dir: str | os.PathLike, scenario: str, required: tuple[str, ...]) -> dict:
    """The parameters a `scenario` run ran with: DIR/params.json (the request), checked for the
    keys an analysis needs, overlaid with the values the deck itself wrote when it started
    (DIR/deck_values.json, deck_values.py): a deck edited by hand is measured with its own values,
    and the result's `edited_in_deck` names what differs from the request."""
    from .deck_values import ran_parameters

    path = Path(run_dir) / PARAMS_FILE
    if not path.is_file():
        raise FileNotFoundError(f"no {PARAMS_FILE} in run folder {run_dir}")
    try:
        params = json.loads(path.read_text())
    except ValueError as exc:  # JSONDecodeError, UnicodeDecodeError
        raise ValueError(f"{path}: not valid JSON ({exc})") from None
    if not isinstance(params, dict):
        raise ValueError(f"{path}: not a JSON object of parameters")
    missing = [key for key in required if key not in params]
    if missing:
        raise ValueError(f"{path}: missing parameter(s) {', '.join(missing)}")
    if params["scenario"] != scenario:
        raise ValueError(f"{path}: scenario is {params['scenario']!r}; the {scenario} analysis needs {scenario!r}")
    return ran_parameters(params, run_dir)


@dataclass
class DumpFrame:
    """One frame of a LAMMPS `dump custom` text file: step and per-atom columns (float64)."""

    step: int
    columns: dict[str, np.ndarray]
    box: list[str] | None = None  # the frame's 4 header lines from ITEM: BOX BOUNDS on (kept verbatim)


def iter_dump_frames(path: str | os.PathLike) -> Iterator[DumpFrame]:
    """The frames of a LAMMPS dump custom text file one at a time (any atom count per frame, so
    runs that insert grains, the recoater's, read too); needs id, radius, x, y."""
    path = Path(path)
    with open(path, encoding="utf-8") as handle:
        line_no = 0
        while True:
            head = [handle.readline() for _ in range(9)]
            if not head[0]:
                return
            if not head[0].startswith("ITEM: TIMESTEP"):
                raise ValueError(f"{path}:{line_no + 1}: expected 'ITEM: TIMESTEP', got {head[0][:40]!r}")
            step, n = int(head[1]), int(head[3])
            header = head[8].split()
            if header[:2] != ["ITEM:", "ATOMS"]:
                raise ValueError(f"{path}:{line_no + 9}: expected 'ITEM: ATOMS ...'")
            names = header[2:]
            for needed in ("id", "radius", "x", "y"):
                if needed not in names:
                    raise ValueError(f"{path}: the dump has no {needed!r} column (has {' '.join(names)})")
            rows = [handle.readline() for _ in range(n)]
            data = np.loadtxt(rows, dtype=np.float64, ndmin=2).reshape(n, len(names))
            line_no += 9 + n
            yield DumpFrame(step, {name: data[:, c] for c, name in enumerate(names)}, [line.rstrip("\n") for line in head[4:8]])


def read_dump_frames(path: str | os.PathLike) -> list[DumpFrame]:
    """Every frame of a LAMMPS dump custom file (any atom count per frame); needs id, radius, x, y."""
    return list(iter_dump_frames(path))


@dataclass(frozen=True)
class DumpExtent:
    frames: int
    last_step: int


def check_dump(path: str | os.PathLike) -> DumpExtent:
    """The number of frames of a LAMMPS `dump custom` text file and the step of its last, after
    checking every frame: the header items, the atom count, the box, and n_atoms lines of as many
    finite numbers as there are columns. ValueError (one line, naming the file, frame and step) for
    an empty file, a truncated frame (a killed writer, a full disk), a non-number, or a NaN /
    infinite value."""
    path = Path(path)
    if path.stat().st_size == 0:
        raise ValueError(f"{path}: empty (no frame)")
    frames = 0
    with open(path, encoding="utf-8", errors="replace") as handle:
        line_no = 0

        def read(expect: str | None = None) -> str:
            nonlocal line_no
            text = handle.readline()
            line_no += 1
            if not text:
                raise ValueError(f"{path}: frame {frames + 1} is truncated at line {line_no} "
                                 f"(the file ends inside the frame header: a killed or failed writer?)")
            if expect is not None and not text.startswith(expect):
                raise ValueError(f"{path}: line {line_no}: expected '{expect}', got {text.strip()[:40]!r} "
                                 "(not a LAMMPS text dump, or corrupt)")
            return text

        def number(text: str, kind=int):
            try:
                return kind(text)
            except ValueError:
                raise ValueError(f"{path}: line {line_no}: {text.strip()[:40]!r} is not a number (corrupt dump)") from None

        while True:
            head = handle.readline()
            line_no += 1
            if not head:
                break
            while head.startswith(("ITEM: UNITS", "ITEM: TIME")) and not head.startswith("ITEM: TIMESTEP"):
                read()  # its value
                head = read()
            if not head.startswith("ITEM: TIMESTEP"):
                raise ValueError(f"{path}: line {line_no}: expected 'ITEM: TIMESTEP', got {head.strip()[:40]!r} "
                                 "(not a LAMMPS text dump, or corrupt)")
            step = number(read())
            read("ITEM: NUMBER OF ATOMS")
            n_atoms = number(read())
            if n_atoms < 0:
                raise ValueError(f"{path}: line {line_no}: negative atom count {n_atoms}")
            read("ITEM: BOX BOUNDS")
            box = [number(read(), lambda t: [float(v) for v in t.split()]) for _ in range(3)]
            if not all(2 <= len(row) <= 3 and all(np.isfinite(row)) for row in box):
                raise ValueError(f"{path}: frame {frames + 1} (step {step}): bad box bounds (not finite numbers)")
            columns = read("ITEM: ATOMS").split()[2:]
            if not columns:
                raise ValueError(f"{path}: frame {frames + 1} (step {step}): no columns after ITEM: ATOMS")
            block = [handle.readline() for _ in range(n_atoms)]
            present = sum(1 for text in block if text)
            cut = bool(block) and bool(block[-1]) and not block[-1].endswith("\n")  # the file ends mid-line
            if present < n_atoms or (cut and len(block[-1].split()) != len(columns)):
                short = " (the last one cut short)" if cut else ""
                raise ValueError(f"{path}: frame {frames + 1} (step {step}) is truncated: {present} of {n_atoms} atom "
                                 f"lines{short} (a killed or failed writer?)")
            try:
                values = np.array(" ".join(block).split(), dtype=np.float64)
            except ValueError:
                raise ValueError(f"{path}: frame {frames + 1} (step {step}): a value is not a number (corrupt dump)") \
                    from None
            if values.size != n_atoms * len(columns):
                raise ValueError(f"{path}: frame {frames + 1} (step {step}): {values.size} values where {n_atoms} atoms "
                                 f"x {len(columns)} columns are expected (truncated or corrupt)")
            table = values.reshape(n_atoms, len(columns))
            bad = ~np.isfinite(table)
            if bad.any():
                row, col = np.argwhere(bad)[0]
                raise ValueError(f"{path}: frame {frames + 1} (step {step}): {table[row, col]} in column "
                                 f"'{columns[col]}' of atom line {row + 1} (NaN or infinite values: the run blew up?)")
            line_no += n_atoms
            frames += 1
    if frames == 0:
        raise ValueError(f"{path}: empty (no frame)")
    return DumpExtent(frames, step)


def load_params(run_dir: str | os.PathLike) -> dict:
    """Read DIR/params.json of a drum run and check the keys the analysis needs."""
    params = read_params(run_dir, "drum", REQUIRED_PARAMS)
    section_columns(params["dimension"])  # validates dimension
    return params


def section_columns(dimension: int) -> tuple[int, int]:
    """Indices of (y, z) of the cross-section inside a 3-vector, for dimension 2 or 3."""
    try:
        return SECTION_COLUMNS[int(dimension)]
    except (KeyError, TypeError, ValueError):
        raise ValueError(f"dimension is {dimension!r}; allowed values: 2, 3") from None


def cross_section(vectors: np.ndarray, dimension: int) -> tuple[np.ndarray, np.ndarray]:
    """(y, z) cross-section components of an (N, 3) array of positions or velocities, float64."""
    iy, iz = section_columns(dimension)
    return vectors[:, iy].astype(np.float64), vectors[:, iz].astype(np.float64)


class DrumDumpReader(DumpReader):
    """LAMMPS dump reader that keeps the simulation's coordinates (no shift to the box corner).

    Positions in ``ts.positions`` are those written by LAMMPS; ``ts.data["box_lo"]`` is the box's
    lower corner and ``ts.data["step"]`` the timestep. No ``format`` attribute: the class is not
    registered in MDAnalysis' global reader table and is only used when passed explicitly.
    """

    def _read_next_timestep(self):
        # Peek at the frame header for the box's lower corner, then let the stock reader parse it.
        if self.ts.frame + 1 >= len(self):
            return super()._read_next_timestep()  # raises EOFError past the last frame
        start = self._file.tell()
        box_lo = _read_box_lo(self._file)
        self._file.seek(start)
        ts = super()._read_next_timestep()
        ts.positions += box_lo.astype(ts.positions.dtype)
        ts.data["box_lo"] = box_lo
        return ts

    def steps(self) -> np.ndarray:
        """Timestep of every frame, read from the frame headers only (cheap)."""
        n_frames = self.n_frames  # builds the frame offsets
        steps = np.empty(n_frames, dtype=np.int64)
        with mda.lib.util.anyopen(self.filename) as handle:
            for frame, offset in enumerate(self._offsets):
                handle.seek(offset)
                handle.readline()  # ITEM: TIMESTEP
                steps[frame] = int(handle.readline())
        return steps


def _read_box_lo(handle) -> np.ndarray:
    """Lower corner of the box from a frame header (same triclinic convention as DumpReader)."""
    for _ in range(5):  # ITEM: TIMESTEP, step, ITEM: NUMBER OF ATOMS, n, ITEM: BOX BOUNDS
        header = handle.readline()
    bounds = np.array([handle.readline().split() for _ in range(3)], dtype=np.float64)
    lo = bounds[:, 0].copy()
    if bounds.shape[1] == 3 and "xy" in header:  # triclinic: bounding box -> box origin
        xy, xz, yz = bounds[:, 2]
        lo[0] -= min(0.0, xy, xz, xy + xz)
        lo[1] -= min(0.0, yz)
    return lo


def open_run(run_dir: str | os.PathLike) -> tuple[mda.Universe, dict]:
    """Open DIR/dump.lammpstrj as a Universe (SI units, time = step * dt) and read its params."""
    run_dir = Path(run_dir)
    params = load_params(run_dir)
    dump = run_dir / DUMP_FILE
    if not dump.is_file():
        raise FileNotFoundError(f"no {DUMP_FILE} in run folder {run_dir}")
    with warnings.catch_warnings():
        # The dump has no masses or elements; the analysis needs neither.
        warnings.filterwarnings("ignore", message="Guessed all Masses")
        universe = mda.Universe(str(dump), topology_format="LAMMPSDUMP", format=DrumDumpReader,
                                additional_columns=["radius"] + (["mol"] if params.get("shape") == "star" else []),
                                dt=float(params["dt"]), convert_units=False)
    if "radius" not in universe.trajectory.ts.data:
        raise ValueError(f"{dump}: the dump has no 'radius' column (expected columns id type radius x y z vx vy vz)")
    if not universe.trajectory.ts.has_velocities:
        raise ValueError(f"{dump}: the dump has no vx vy vz columns (expected columns id type radius x y z vx vy vz)")
    return universe, params


def analysis_frames(universe: mda.Universe, params: dict) -> np.ndarray:
    """Indices of the frames at or after params['analysis_start_step']; ValueError if none.

    A truncated last frame (run killed while dumping) is not counted: MDAnalysis' frame index
    only keeps frames whose n_atoms + 9 lines are all present.
    """
    steps = universe.trajectory.steps()
    start = int(params["analysis_start_step"])
    frames = np.flatnonzero(steps >= start)
    if frames.size == 0:
        last = int(steps.max()) if steps.size else None
        raise ValueError(f"no dump frame at or after analysis_start_step={start} "
                         f"(the dump's {steps.size} frame(s) end at step {last})")
    return frames


class DrumMeasurement(AnalysisBase):
    """Base of the drum measurements: the trajectory, its atoms and the drum geometry of params."""

    def __init__(self, universe: mda.Universe, params: dict, **kwargs):
        super().__init__(universe.trajectory, **kwargs)
        self._atoms = universe.atoms
        self.drum_radius = float(params["drum_radius"])
        self.radius = float(params["radius"])
        self.dimension = int(params["dimension"])
        self.omega = float(params["omega"])
