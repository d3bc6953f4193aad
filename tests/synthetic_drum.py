"""Synthetic drum runs for the analysis tests: beds of known shape written as real LAMMPS dumps.

A bed is built as vertical columns of touching grains (radius r), one column per interface bin
(column centres at (k + 1/2) 2r, optionally jittered), stacked from the drum wall up to a given
surface z = f(y): the top grain of a column has its top exactly at f(y) (or touches the wall),
so the interface the analysis should find is known exactly. Cross-section coordinates (Y, Z) are
embedded as the driver's dumps do: 2D (x, y) = (Y, Z); 3D (x, y, z) = (axial, Y, Z) with several
copies of the bed along the axis x.

The dump is `dump custom` text with columns id type radius x y z vx vy vz, numbers written with
LAMMPS' default "%g" (6 significant digits), and a box whose lower corner is not at the origin,
so the MDAnalysis reading path (and its shift to the box corner) is exercised.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np


@dataclass
class Bed:
    """Grain centres (Y, Z) in the cross-section, radii, and which grain tops each column."""

    y: np.ndarray
    z: np.ndarray
    radius: np.ndarray
    is_top: np.ndarray

    @property
    def n(self) -> int:
        return self.y.size


def _column_top(surface, yc: float, inner: float, r: float) -> float:
    """Centre height of a column's top grain: its top on the surface, or touching the wall."""
    wall = math.sqrt(max(inner**2 - yc**2, 0.0))
    return min(float(surface(np.array([yc]))[0]) - r, wall)


def column_bed(surface: Callable[[np.ndarray], np.ndarray], drum_radius: float, r: float,
               jitter: float = 0.0, layers: int | None = None, rng: np.random.Generator | None = None) -> Bed:
    """Columns of grains filling the drum below `surface`; `layers` keeps only the top ones.

    The number of grains per column is fixed by the unjittered layout (a dump keeps its atom
    count); jitter then shifts each column's y uniformly in [-jitter, jitter] (keep it < r) and
    the column is restacked below the surface at its new y.
    """
    rng = rng or np.random.default_rng(0)
    inner = drum_radius - r  # grain centres stay inside the wall
    n_half = math.floor(inner / (2 * r))
    centres = 2 * r * (np.arange(-n_half, n_half) + 0.5)
    ys, zs, tops = [], [], []
    for yc, shift in zip(centres, rng.uniform(-jitter, jitter, centres.size)):
        wall = math.sqrt(inner**2 - yc**2)
        count = int(np.floor((_column_top(surface, yc, inner, r) + wall) / (2 * r) + 1e-9)) + 1
        if layers is not None:
            count = min(count, layers)
        if count <= 0:
            continue
        column = _column_top(surface, yc + shift, inner, r) - 2 * r * np.arange(count)
        ys.append(np.full(count, yc + shift))
        zs.append(column)
        tops.append(np.arange(count) == 0)
    y, z = np.concatenate(ys), np.concatenate(zs)
    return Bed(y=y, z=z, radius=np.full(y.size, r), is_top=np.concatenate(tops))


def embed(a: np.ndarray, b: np.ndarray, dimension: int, copies: int, spacing: float) -> np.ndarray:
    """(N*copies, 3) vectors from cross-section components (a, b) as the driver's dumps lay them out."""
    if dimension == 2:
        return np.column_stack([a, b, np.zeros_like(a)])
    axial = spacing * (np.arange(copies) - (copies - 1) / 2)
    return np.column_stack([np.repeat(axial, a.size), np.tile(a, copies), np.tile(b, copies)])


def solid_body(omega: float, y: np.ndarray, z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Cross-section velocity of the drum's solid-body rotation: omega * (-z, y)."""
    return -omega * z, omega * y


@dataclass
class Frame:
    step: int
    y: np.ndarray
    z: np.ndarray
    vy: np.ndarray
    vz: np.ndarray
    radius: np.ndarray


def write_dump(path: Path, frames: list[Frame], dimension: int, drum_radius: float, copies: int = 3) -> None:
    """Write frames as a LAMMPS `dump custom id type radius x y z vx vy vz` text file."""
    lines = []
    for frame in frames:
        spacing = 2 * frame.radius.max()
        pos = embed(frame.y, frame.z, dimension, copies, spacing)
        vel = embed(frame.vy, frame.vz, dimension, copies, 0.0)
        if dimension == 3:
            vel[:, 0] = 0.0
        radius = np.tile(frame.radius, 1 if dimension == 2 else copies)
        n = radius.size
        half = 1.1 * drum_radius
        axial = spacing * copies
        bounds = ([(-half, half), (-half, half), (-spacing, spacing)] if dimension == 2
                  else [(-axial, axial), (-half, half), (-half, half)])
        lines += ["ITEM: TIMESTEP", str(frame.step), "ITEM: NUMBER OF ATOMS", str(n),
                  "ITEM: BOX BOUNDS ff ff ff" if dimension == 3 else "ITEM: BOX BOUNDS ff ff pp"]
        lines += [f"{lo:g} {hi:g}" for lo, hi in bounds]
        lines.append("ITEM: ATOMS id type radius x y z vx vy vz")
        # Shuffle the atom order: LAMMPS writes atoms in no particular order.
        order = np.random.default_rng(frame.step).permutation(n)
        for i in order:
            p, v = pos[i], vel[i]
            lines.append(f"{i + 1} 1 {radius[i]:g} {p[0]:g} {p[1]:g} {p[2]:g} {v[0]:g} {v[1]:g} {v[2]:g}")
    path.write_text("\n".join(lines) + "\n")


def drum_params(**overrides) -> dict:
    """A params.json for a synthetic drum run (SI units); override any key."""
    params = {"scenario": "drum", "dimension": 2, "drum_radius": 0.04, "radius": 0.001, "omega_rpm": 10.0,
              "gravity": 9.81, "bond": 0.0, "dt": 1e-5, "dump_every": 1000, "rotate_start_step": 0,
              "analysis_start_step": 0, "n_grains": 0}
    params.update(overrides)
    params.setdefault("omega", params["omega_rpm"] * 2 * math.pi / 60)
    return params


def write_run(run_dir: Path, params: dict, frames: list[Frame], copies: int = 3) -> Path:
    """A run folder: params.json + dump.lammpstrj."""
    run_dir.mkdir(parents=True, exist_ok=True)
    params = dict(params, n_grains=int(frames[0].radius.size * (1 if params["dimension"] == 2 else copies)))
    (run_dir / "params.json").write_text(json.dumps(params, indent=2))
    write_dump(run_dir / "dump.lammpstrj", frames, params["dimension"], params["drum_radius"], copies)
    return run_dir


@dataclass
class Flow:
    """Velocity field of a synthetic bed: solid-body rotation plus a layer sliding downhill."""

    omega: float
    slope: float
    intercept: float
    layer_depth: float = 0.0  # grains whose centre is shallower than this slide
    slide_speed: float = 0.0  # extra speed along the downhill tangent (m/s)

    def axes(self):
        """Downhill unit tangent, upward unit normal and the chord midpoint's distance s_M."""
        norm = math.hypot(1.0, self.slope)
        side = -1 if self.omega < 0 else 1
        tangent = -side * np.array([1.0, self.slope]) / norm
        normal = np.array([-self.slope, 1.0]) / norm
        return tangent, normal, self.intercept / norm

    def depth(self, y, z):
        _, normal, s_mid = self.axes()
        return s_mid - (y * normal[0] + z * normal[1])

    def velocity(self, y, z):
        vy, vz = solid_body(self.omega, y, z)
        tangent, _, _ = self.axes()
        sliding = self.depth(y, z) < self.layer_depth
        return vy + sliding * self.slide_speed * tangent[0], vz + sliding * self.slide_speed * tangent[1]


def make_frames(params: dict, surface: Callable, flow: Flow | None, n_frames: int, first_step: int = 0,
                height_noise: float = 0.0, jitter: float = 0.0, layers: int | None = None, seed: int = 1) -> list[Frame]:
    """Frames of a bed below `surface`, columns re-jittered each frame, top grains' heights noised.

    height_noise: std of a Gaussian shift of each column's top grain, independent per frame.
    """
    rng = np.random.default_rng(seed)
    r = params["radius"]
    frames = []
    for k in range(n_frames):
        bed = column_bed(surface, params["drum_radius"], r, jitter=jitter, layers=layers, rng=rng)
        z = bed.z + bed.is_top * rng.normal(0.0, height_noise, bed.n) if height_noise else bed.z
        vy, vz = flow.velocity(bed.y, z) if flow else (np.zeros(bed.n), np.zeros(bed.n))
        frames.append(Frame(first_step + k * params["dump_every"], bed.y, z, vy, vz, bed.radius))
    return frames
