"""How a run of each scenario is looked at in a picture (snapshots and movie frames, plots.py):
the plane of view, the line of sight of 3D runs, the machine's outline and the extent.

- drum: the cross-section (README.md "Analysis": y horizontal, z vertical; 2D: the x-y plane),
  3D runs projected along the drum axis x, seen from +x; the wall and the sense of rotation.
- tube: the side view (x along the tube, z), seen from -y; the tube's outline. Gravity is tilted
  in the deck, not the tube, so the tube lies horizontal in the picture (docs/tube.md).
- recoater: the machine's x-y plane; the container walls and the floor of the current pass.
Lengths are drawn in mm.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from matplotlib.patches import Rectangle

MM = 1e3


@dataclass(frozen=True)
class View:
    scenario: str
    axes: tuple[int, int]   # position columns drawn horizontally and vertically
    depth: int | None       # the column along the line of sight (3D runs), None in 2D
    toward_viewer: int      # +1: the viewer sits on +depth, -1: on -depth
    xlabel: str
    ylabel: str

    def project(self, positions: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(horizontal, vertical) picture coordinates (m) of (N, 3) positions, float64."""
        return positions[:, self.axes[0]].astype(np.float64), positions[:, self.axes[1]].astype(np.float64)

    def order(self, positions: np.ndarray) -> np.ndarray:
        """Drawing order: the grains farthest from the viewer first, so nearer ones cover them."""
        if self.depth is None:
            return np.arange(len(positions))
        return np.argsort(self.toward_viewer * positions[:, self.depth], kind="stable")

    def facing(self, points: np.ndarray, centres: np.ndarray) -> np.ndarray:
        """(N, k) mask of surface points (N, k, 3) on the half of their grain facing the viewer."""
        finite = np.isfinite(points[..., 0])
        if self.depth is None:
            return finite
        return finite & (self.toward_viewer * (points[..., self.depth] - centres[:, None, self.depth]) >= 0)


def view_of(params: dict) -> View:
    """The View of a run from its params.json."""
    scenario = params["scenario"]
    if scenario == "drum":
        if int(params["dimension"]) == 2:
            return View("drum", (0, 1), None, 1, "y (mm), horizontal", "z (mm), vertical")
        return View("drum", (1, 2), 0, 1, "y (mm), horizontal", "z (mm), vertical")
    if scenario == "tube":
        return View("tube", (0, 2), 1, -1, "x (mm) along the tube, lower end cap at 0", "z (mm)")
    if scenario == "recoater":
        return View("recoater", (0, 1), None, 1, "x (mm) along the container", "y (mm)")
    raise ValueError(f"scenario = {scenario!r}: no picture view; allowed: drum, tube, recoater")


def extent(params: dict, grain_box: tuple[float, float, float, float] | None = None) -> tuple[float, float, float, float]:
    """(x0, x1, y0, y1) of the picture in m: the machine, and for the recoater also the grains
    (its heap and stages lie outside the container); grain_box = the grains' bounding box."""
    scenario = params["scenario"]
    if scenario == "drum":
        rd = float(params["drum_radius"])
        return -1.15 * rd, 1.2 * rd, -1.15 * rd, 1.15 * rd
    if scenario == "tube":
        length, rt = float(params["tube_length"]), float(params["tube_radius"])
        margin = 0.1 * rt
        return -margin, length + margin, -rt - margin, rt + margin
    d = float(params["diameter"])
    box = [-2 * d, float(params["container_length"]) + 2 * d, -float(params["container_depth"]) - d, 3 * d]
    if grain_box is not None:
        box = [min(box[0], grain_box[0] - d), max(box[1], grain_box[1] + d),
               min(box[2], grain_box[2] - d), max(box[3], grain_box[3] + d)]
    return tuple(box)  # type: ignore[return-value]


def draw_outline(ax, params: dict, step: int) -> None:
    """The machine at `step`, on mm axes: drum wall and rotation, tube walls, recoater container."""
    scenario = params["scenario"]
    if scenario == "drum":
        from .plots import _drum_axes

        _drum_axes(ax, float(params["drum_radius"]), float(params["omega"]))
        return
    if scenario == "tube":
        length, rt = float(params["tube_length"]) * MM, float(params["tube_radius"]) * MM
        ax.add_patch(Rectangle((0.0, -rt), length, 2 * rt, fill=False, color="black", linewidth=1.5))
        ax.axvline(float(params["cup_x"]) * MM, color="0.4", linestyle="--", linewidth=0.8)
        return
    length, depth = float(params["container_length"]) * MM, float(params["container_depth"]) * MM
    d = float(params["diameter"]) * MM
    levels = params.get("floor_levels") or [0.0]
    passes = int(params.get("pass_steps") or 0)
    floor = levels[min(len(levels) - 1, int(step) // passes)] if passes else levels[0]
    # the banks' faces are the container's sides, their tops the stages; the floor of this pass
    for side in (-1, 1):
        x = 0.0 if side < 0 else length
        ax.plot([x + side * 30 * d, x, x], [0.0, 0.0, -depth], color="black", linewidth=1.2)
    ax.plot([0.0, length], [float(floor) * MM] * 2, color="saddlebrown", linewidth=1.2)
