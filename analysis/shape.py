"""Star grains of a 2D drum (docs/grain_shape.md): body centres, the bed's area, dilatancy, packing.

The dump of a star run (shape = star) has one line per sphere of the clumps, with its molecule ID
`mol` (one per star). The outline of a star is the union of its spheres' disks: the interface of
the outlines is the existing InterfaceAnalysis over the spheres; `CentreInterface` is the same
analysis over the stars' centres (the mean of a clump's sphere centres, its centre of mass by the
clump's n-fold symmetry), each topped by one equivalent radius R.

The bed's area S is measured on an occupancy grid of the outlines (cells of R/8): a cell is full
when its centre lies inside a sphere of any star. The region outside the drum is added as full,
the grid is closed morphologically with a disk of radius R (which fills the pores between touching
grains and the gaps at the wall, not the free surface's shape), the outside removed again, the
holes left (pores larger than R) filled, and S is the area of the largest connected part (grains thrown above the bed are
left out). The same measure in both states: dilatancy = <S(moving frames)> / S(rest), the rest
frame being the last one before the drum starts turning; packing_fraction_rest = the area of the
outlines in that bed / S(rest).
"""

from __future__ import annotations

import math

import numpy as np
from scipy import ndimage

from .dump import cross_section
from .interface import InterfaceAnalysis

CELLS_PER_RADIUS = 8


def body_centres(positions: np.ndarray, mol: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(ids, (n, 3) centres): the mean position of each molecule's spheres, ids ascending."""
    ids, index = np.unique(mol.astype(np.int64), return_inverse=True)
    counts = np.bincount(index).astype(np.float64)
    centres = np.column_stack([np.bincount(index, weights=positions[:, k]) / counts for k in range(3)])
    return ids, centres


class CentreInterface(InterfaceAnalysis):
    """InterfaceAnalysis of the stars' centres, each one R high (the molecule column `mol`)."""

    def _single_frame(self):
        _, centres = body_centres(self._atoms.positions.astype(np.float64), self._ts.data["mol"])
        y, z = cross_section(centres, self.dimension)
        from .interface import highest_per_bin

        height, y_top = highest_per_bin(y, z + self.radius, self.results.bin_edges)
        self.results.heights[self._frame_index] = height
        self.results.cloud_y[self._frame_index] = y_top
        self.results.steps[self._frame_index] = self._ts.data["step"]


def occupancy(y: np.ndarray, z: np.ndarray, radii: np.ndarray, *, half_width: float, cell: float) -> np.ndarray:
    """Boolean grid over [-half_width, half_width]^2 (rows z, columns y): cells whose centre is inside a
    disk. O(disks x cells per disk): each disk marks the cells of its own bounding square only."""
    n = int(math.ceil(2 * half_width / cell))
    grid = np.zeros((n, n), dtype=bool)
    reach = int(math.ceil(float(np.max(radii)) / cell)) + 1
    offsets = np.arange(-reach, reach + 1)
    oy, oz = np.meshgrid(offsets, offsets, indexing="xy")
    oy, oz = oy.ravel(), oz.ravel()
    iy = np.floor((y + half_width) / cell).astype(np.int64)
    iz = np.floor((z + half_width) / cell).astype(np.int64)
    for start in range(0, len(y), 4096):  # in blocks: memory of (block x stencil) only
        sl = slice(start, start + 4096)
        cy = iy[sl, None] + oy[None, :]
        cz = iz[sl, None] + oz[None, :]
        centre_y = (cy + 0.5) * cell - half_width
        centre_z = (cz + 0.5) * cell - half_width
        inside = (centre_y - y[sl, None]) ** 2 + (centre_z - z[sl, None]) ** 2 <= radii[sl, None] ** 2
        inside &= (cy >= 0) & (cy < n) & (cz >= 0) & (cz < n)
        grid[cz[inside], cy[inside]] = True
    return grid


def _closing(full: np.ndarray, radius_cells: float) -> np.ndarray:
    """Morphological closing with a disk of radius_cells, through two Euclidean distance transforms
    (O(cells), whatever the radius): dilation = within the radius of a full cell, erosion = farther
    than the radius from an empty one; beyond the grid counts as full."""
    dilated = ndimage.distance_transform_edt(~full) <= radius_cells
    return ndimage.distance_transform_edt(dilated) > radius_cells


def bed_area(y: np.ndarray, z: np.ndarray, radii: np.ndarray, *, drum_radius: float, radius: float) -> tuple[float, float]:
    """(S, area of the outlines inside S) of one frame, m^2 (module docstring)."""
    cell = radius / CELLS_PER_RADIUS
    closing = CELLS_PER_RADIUS  # a disk of radius R
    half = drum_radius + (closing + 2) * cell
    grains = occupancy(y, z, radii, half_width=half, cell=cell)
    n = grains.shape[0]
    centre = (np.arange(n) + 0.5) * cell - half
    inside = centre[None, :] ** 2 + centre[:, None] ** 2 <= drum_radius**2
    closed = _closing(grains | ~inside, closing)
    # holes after the outside is removed again: the space above the bed opens onto it, the pores do not
    bed = ndimage.binary_fill_holes(closed & inside)
    labels, count = ndimage.label(bed)
    if count == 0:
        return 0.0, 0.0
    sizes = np.bincount(labels.ravel())[1:]
    largest = labels == (int(np.argmax(sizes)) + 1)
    return float(largest.sum()) * cell**2, float((largest & grains).sum()) * cell**2


def bed_measures(universe, params: dict, frames: np.ndarray) -> dict:
    """dilatancy, packing_fraction_rest, bed_area_rest, bed_area_moving (mean) of a star run."""
    steps = universe.trajectory.steps()
    rest_candidates = np.flatnonzero(steps <= int(params["rotate_start_step"]))
    if rest_candidates.size == 0:
        raise ValueError("no dump frame before the drum starts turning: the bed at rest is not measured")
    dimension = int(params["dimension"])

    def measure(frame: int) -> tuple[float, float]:
        ts = universe.trajectory[int(frame)]
        y, z = cross_section(universe.atoms.positions, dimension)
        return bed_area(y, z, ts.data["radius"].astype(np.float64), drum_radius=float(params["drum_radius"]),
                        radius=float(params["radius"]))

    rest, grains_rest = measure(rest_candidates[-1])
    moving = np.array([measure(f)[0] for f in frames])
    return {"dilatancy": float(moving.mean() / rest), "dilatancy_std": float(moving.std(ddof=1) / rest)
            if moving.size > 1 else math.nan, "packing_fraction_rest": grains_rest / rest,
            "bed_area_rest": rest, "bed_area_moving": float(moving.mean()), "rest_step": int(steps[rest_candidates[-1]])}


def star_outlines(universe, params: dict, frame: int) -> list[np.ndarray]:
    """The star polygons of `frame` (rows y, z per star), from each clump's centre, its size (its central
    sphere's radius) and its turn (the direction of its first chain sphere, atom IDs as written)."""
    from driver.star import cached_clump, star_vertices

    clump = cached_clump(float(params["star_ratio"]), int(params["star_spikes"]))
    ts = universe.trajectory[int(frame)]
    order = np.argsort(universe.atoms.ids)
    positions = universe.atoms.positions[order].astype(np.float64)
    radii = ts.data["radius"][order].astype(np.float64)
    k = clump.n_spheres
    n = len(order) // k
    y, z = cross_section(positions, int(params["dimension"]))
    y, z, radii = y[: n * k].reshape(n, k), z[: n * k].reshape(n, k), radii[: n * k].reshape(n, k)
    size = radii[:, 0] / clump.radii[0]
    angle = np.arctan2(z[:, 1] - z[:, 0], y[:, 1] - y[:, 0]) - math.atan2(clump.offsets[1, 1], clump.offsets[1, 0])
    return [star_vertices(clump.outer * s, clump.ratio, clump.spikes, a) + (cy, cz)
            for s, a, cy, cz in zip(size, angle, y[:, 0], z[:, 0])]
