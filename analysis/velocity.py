"""Velocity profile across the flowing layer of a drum run (README.md "Analysis").

Given the fitted interface line z = a y + b (InterfaceAnalysis' theta fit), the line cuts the
drum wall in a chord; the perpendicular to the chord through its midpoint M passes through the
drum centre. Along that perpendicular a slab one mean grain diameter 2R wide (|u| <= R, u the
coordinate along the interface measured from M) is cut into square cells one diameter deep,
cell k covering depths d in [2R k, 2R (k + 1)) below the interface (k < 0: above it), over the
whole chord-perpendicular diameter of the drum. Grains are assigned by their centre.

Per cell, the velocity component parallel to the interface (along the downhill tangent t of
geometry.py, positive in the direction the flowing layer slides) is averaged over all grains
that were in the cell in all analysed frames (u_lab). The rotating-frame velocity subtracts
the solid-body velocity |omega| s (geometry.solid_body_parallel), s the signed distance from
the drum centre along the perpendicular (positive towards the free surface): grains moving with
the drum read 0, the flowing layer > 0, and grains slipping back on the wall < 0. The solid-body
term is taken at each grain's own s rather than at the cell centre, so that a bed in solid-body
rotation reads exactly 0 (the cell-centre value would differ by up to |omega| R).

Depths are also reported normalised by the drum radius, d / R_d. In 3D runs the slab spans the
whole drum length (the axial coordinate is ignored).
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd

from .dump import DrumMeasurement, cross_section
from .geometry import InterfaceAxes, lifted_side, solid_body_parallel


def depth_edges(s_midpoint: float, drum_radius: float, radius: float) -> np.ndarray:
    """Cell edges in depth d = s_M - s, width 2R, aligned on the interface, covering the drum."""
    width = 2 * radius
    k_lo = math.floor((s_midpoint - drum_radius) / width)
    k_hi = math.ceil((s_midpoint + drum_radius) / width)
    return width * np.arange(k_lo, k_hi + 1, dtype=np.float64)


class VelocityProfile(DrumMeasurement):
    """Mean interface-parallel velocity vs depth below the interface, lab and rotating frame.

    Parameters: `universe`, `params` (drum_radius, radius, omega, dimension), and the interface
    line `slope`, `intercept` (dz/dy and z at y = 0, m), e.g. InterfaceAnalysis' theta fit.

    Results (SI units):
    - axes: the geometry.InterfaceAxes (chord, tangent, normal);
    - depth_edges, depth (cell centres, m), depth_over_Rd, s (cell centre distance from the centre);
    - n_samples: grain-frames per cell; u_lab, u_rot: mean parallel velocity (NaN if no sample);
    - u_rot_frame_std: standard deviation over frames of each frame's cell mean;
    - table(): a pandas DataFrame of the cells with samples;
    - missing: why there is no profile (no interface line through the drum: a bed too small to fit
      one; or no grain in the slab), else None; then no cell, and table() is empty.
    """

    def __init__(self, universe, params: dict, slope: float, intercept: float, **kwargs):
        super().__init__(universe, params, **kwargs)
        self.axes, self.missing = None, None
        if not (math.isfinite(slope) and math.isfinite(intercept)):
            self.missing = "no interface line (theta not measured)"
            return
        try:
            self.axes = InterfaceAxes(float(slope), float(intercept), self.drum_radius, lifted_side(self.omega))
        except ValueError as exc:  # the fitted line misses the drum
            self.missing = str(exc)

    def _prepare(self):
        if self.axes is None:  # nothing to measure along: no cell
            edges = np.zeros(1)
        else:
            edges = depth_edges(self.axes.s_midpoint, self.drum_radius, self.radius)
        n_cells = edges.size - 1
        self.results.depth_edges = edges
        self._sum_lab = np.zeros(n_cells)
        self._sum_rot = np.zeros(n_cells)
        self._count = np.zeros(n_cells, dtype=np.int64)
        self._frame_rot = np.full((self.n_frames, n_cells), np.nan)

    def _single_frame(self):
        if self.axes is None:
            return
        y, z = cross_section(self._atoms.positions, self.dimension)
        vy, vz = cross_section(self._atoms.velocities, self.dimension)
        u, s = self.axes.coordinates(y, z)
        depth = self.axes.s_midpoint - s
        edges = self.results.depth_edges
        cell = np.floor((depth - edges[0]) / (2 * self.radius)).astype(np.int64)
        chosen = (np.abs(u) <= self.radius) & (cell >= 0) & (cell < edges.size - 1)
        cell = cell[chosen]
        v_lab = self.axes.parallel(vy[chosen], vz[chosen])
        v_rot = v_lab - solid_body_parallel(self.omega, s[chosen])
        n_cells = edges.size - 1
        count = np.bincount(cell, minlength=n_cells)
        sum_rot = np.bincount(cell, weights=v_rot, minlength=n_cells)
        self._count += count
        self._sum_lab += np.bincount(cell, weights=v_lab, minlength=n_cells)
        self._sum_rot += sum_rot
        with np.errstate(invalid="ignore", divide="ignore"):
            self._frame_rot[self._frame_index] = np.where(count > 0, sum_rot / np.maximum(count, 1), np.nan)

    def _conclude(self):
        res = self.results
        edges = res.depth_edges
        res.axes = self.axes
        res.depth = 0.5 * (edges[:-1] + edges[1:])
        res.depth_over_Rd = res.depth / self.drum_radius
        res.s = (self.axes.s_midpoint if self.axes is not None else math.nan) - res.depth
        res.n_samples = self._count
        if self.missing is None and not self._count.any():
            self.missing = "no grain in the slab along the interface's perpendicular in the analysed frames"
        seen = self._count > 0
        res.u_lab = np.where(seen, self._sum_lab / np.maximum(self._count, 1), np.nan)
        res.u_rot = np.where(seen, self._sum_rot / np.maximum(self._count, 1), np.nan)
        frames_seen = np.isfinite(self._frame_rot).sum(axis=0)
        std = np.full(edges.size - 1, np.nan)
        several = frames_seen >= 2
        std[several] = np.nanstd(self._frame_rot[:, several], axis=0, ddof=1)
        res.u_rot_frame_std = std

    def table(self) -> pd.DataFrame:
        """Cells that held at least one grain, top (shallowest) first."""
        res = self.results
        frame = pd.DataFrame({
            "depth_m": res.depth, "depth_over_Rd": res.depth_over_Rd, "s_m": res.s,
            "u_lab_m_s": res.u_lab, "u_rot_m_s": res.u_rot, "u_rot_frame_std_m_s": res.u_rot_frame_std,
            "n_samples": res.n_samples,
        })
        return frame[frame["n_samples"] > 0].reset_index(drop=True)
