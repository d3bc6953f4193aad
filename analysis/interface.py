"""Free-surface interface of a drum run: angles of repose and fluctuation (README.md "Analysis").

Per analysed frame the cross-section is cut into bins along y of width one mean grain diameter
2R (bin edges at multiples of 2R, so the grid is symmetric about the drum axis), over
|y| <= R_d. In each bin the highest grain top z_i + R_i is the interface height h(y), and the
point (y_i, z_i + R_i) of that grain joins the interface cloud.

Fits (least squares z = a y + b through the cloud, angles in degrees, see geometry.py for the
mirrored-frame sign convention, theta > 0 for a surface rising towards the lifted side):
- theta: cloud points with |y| <= R_d / 2 (the central region);
- theta_top: the lifted side's half, 0 <= side * y <= R_d / 2 (upper half of the flowing layer);
- theta_bottom: the other half, -R_d / 2 <= side * y <= 0;
- delta_theta = theta_bottom - theta_top (> 0: convex interface, cohesion).

Fluctuation: sigma(y) is the standard deviation over frames (ddof = 1) of h in the bin, over
the frames where the bin has a grain; sigma* = sigma / R. The mean <sigma*> is taken over the
bins of the free surface, defined as the bins that
- have an interface in at least COVERAGE_MIN = 95 % of the frames ("(almost) every frame"), and
- whose mean interface lies at least one grain diameter below the drum wall above it (the wall
  height at the bin's outer edge). Bins beyond the end of the free surface on the lifted side
  are filled up to the wall; their "interface" is grains pressed against the wall, not a free
  surface, and its small fluctuation would bias <sigma*> low.
"""

from __future__ import annotations

import math

import numpy as np

from .dump import DrumMeasurement, cross_section
from .geometry import fit_line, lifted_side, repose_angle

COVERAGE_MIN = 0.95


def bin_edges(drum_radius: float, radius: float) -> np.ndarray:
    """Edges of the interface bins: width 2R, symmetric about y = 0, covering [-R_d, R_d]."""
    n_half = math.ceil(drum_radius / (2 * radius))
    return 2 * radius * np.arange(-n_half, n_half + 1, dtype=np.float64)


def highest_per_bin(y: np.ndarray, top: np.ndarray, edges: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per bin, the highest `top` and the y of the grain that has it; NaN where the bin is empty.

    O(N): one np.maximum.at pass for the maxima, one pass to pick the grain at the maximum.
    """
    n_bins = edges.size - 1
    index = np.floor((y - edges[0]) / (edges[1] - edges[0])).astype(np.int64)
    inside = (index >= 0) & (index < n_bins)
    index, y, top = index[inside], y[inside], top[inside]
    height = np.full(n_bins, -np.inf)
    np.maximum.at(height, index, top)
    at_max = top == height[index]
    y_top = np.full(n_bins, np.nan)
    y_top[index[at_max]] = y[at_max]  # ties (equal tops): any one of them
    height[~np.isfinite(height)] = np.nan
    return height, y_top


def wall_height(y_outer: np.ndarray, drum_radius: float) -> np.ndarray:
    """Height of the drum wall above the centre at |y| = y_outer (0 beyond the wall)."""
    return np.sqrt(np.clip(drum_radius**2 - y_outer**2, 0.0, None))


class InterfaceAnalysis(DrumMeasurement):
    """Interface cloud, theta, theta_top, theta_bottom and sigma*(y) of a drum run.

    Parameters: `universe` (from dump.open_run), `params` (the run's params.json: drum_radius,
    radius, omega, dimension). Run with ``.run(frames=analysis_frames(universe, params))``.

    Results (lengths in m, angles in degrees):
    - bin_edges (n_bins + 1), bin_centers (n_bins);
    - heights, cloud_y: (n_frames, n_bins) interface height and y of the top grain, NaN if empty;
    - coverage (n_bins): fraction of frames with an interface in the bin;
    - sigma, sigma_star (n_bins); free_surface (n_bins, bool): bins used for sigma_mean;
    - sigma_mean = <sigma*>, n_sigma_bins;
    - fits: {"theta"|"theta_top"|"theta_bottom": {"slope", "intercept", "angle", "y_range", "n_points"}};
    - theta, theta_top, theta_bottom, delta_theta; side (+1/-1, geometry.lifted_side);
    - missing: {result: why it is NaN} of the fits and means a degenerate bed does not allow (a bed too
      small to reach a region: theta_top, theta_bottom, ..., delta_theta; no free-surface bin: sigma_mean).
    """

    def __init__(self, universe, params: dict, **kwargs):
        super().__init__(universe, params, **kwargs)
        self.side = lifted_side(self.omega)
        if not (self.radius > 0 and self.drum_radius > 2 * self.radius):
            raise ValueError(f"need 0 < radius < drum_radius / 2, got radius={self.radius}, "
                             f"drum_radius={self.drum_radius}")

    def _prepare(self):
        self.results.bin_edges = bin_edges(self.drum_radius, self.radius)
        n_bins = self.results.bin_edges.size - 1
        self.results.heights = np.full((self.n_frames, n_bins), np.nan)
        self.results.cloud_y = np.full((self.n_frames, n_bins), np.nan)
        self.results.steps = np.zeros(self.n_frames, dtype=np.int64)

    def _single_frame(self):
        y, z = cross_section(self._atoms.positions, self.dimension)
        top = z + self._ts.data["radius"]
        height, y_top = highest_per_bin(y, top, self.results.bin_edges)
        self.results.heights[self._frame_index] = height
        self.results.cloud_y[self._frame_index] = y_top
        self.results.steps[self._frame_index] = self._ts.data["step"]

    def _conclude(self):
        res = self.results
        edges = res.bin_edges
        res.bin_centers = 0.5 * (edges[:-1] + edges[1:])
        res.missing = {}
        self._fit_angles()
        self._fluctuation()
        res.theta = res.fits["theta"]["angle"]
        res.theta_top = res.fits["theta_top"]["angle"]
        res.theta_bottom = res.fits["theta_bottom"]["angle"]
        res.delta_theta = res.theta_bottom - res.theta_top
        halves = [name for name in ("theta_top", "theta_bottom") if name in res.missing]
        if halves:
            res.missing["delta_theta"] = f"{' and '.join(halves)} not measured"
        if not res.n_sigma_bins:
            res.missing["sigma_mean"] = (f"no free-surface bin (an interface in >= {COVERAGE_MIN:.0%} of the "
                                         "frames, below the wall) in the analysed frames")
        res.side = self.side

    def _fit_angles(self):
        """Line fits through the cloud over the central region and each half of it."""
        half = self.drum_radius / 2
        valid = np.isfinite(self.results.heights)
        y = self.results.cloud_y[valid]
        z = self.results.heights[valid]
        lifted = self.side * y  # y in the mirrored frame
        regions = {"theta": (-half, half), "theta_top": (0.0, half), "theta_bottom": (-half, 0.0)}
        fits = {}
        for name, (lo, hi) in regions.items():
            chosen = (lifted >= lo) & (lifted <= hi)
            y_range = tuple(sorted((self.side * lo + 0.0, self.side * hi + 0.0)))  # + 0.0: no -0.0
            fits[name] = {"slope": math.nan, "intercept": math.nan, "angle": math.nan, "y_range": y_range,
                          "n_points": int(chosen.sum())}
            try:
                slope, intercept = fit_line(y[chosen], z[chosen])
            except ValueError as exc:  # a bed too small to reach the region: not measured, and why
                self.results.missing[name] = (f"no interface line over y in [{y_range[0] * 1e3:.3g}, "
                                              f"{y_range[1] * 1e3:.3g}] mm: {exc} in the analysed frames")
                continue
            fits[name].update(slope=slope, intercept=intercept, angle=repose_angle(slope, self.side))
        self.results.fits = fits

    def _fluctuation(self):
        """sigma(y), sigma*(y), coverage, the free-surface bins and <sigma*>."""
        res = self.results
        heights = res.heights
        counts = np.isfinite(heights).sum(axis=0)
        res.coverage = counts / max(self.n_frames, 1)
        sigma = np.full(heights.shape[1], np.nan)
        enough = counts >= 2
        sigma[enough] = np.nanstd(heights[:, enough], axis=0, ddof=1)
        res.sigma = sigma
        res.sigma_star = sigma / self.radius
        mean_height = np.full(heights.shape[1], np.nan)
        seen = counts > 0
        mean_height[seen] = np.nanmean(heights[:, seen], axis=0)
        res.mean_height = mean_height
        outer = np.maximum(np.abs(res.bin_edges[:-1]), np.abs(res.bin_edges[1:]))
        below_wall = mean_height <= wall_height(outer, self.drum_radius) - 2 * self.radius
        res.free_surface = (res.coverage >= COVERAGE_MIN) & below_wall & enough
        res.n_sigma_bins = int(res.free_surface.sum())
        res.sigma_mean = float(np.mean(res.sigma_star[res.free_surface])) if res.n_sigma_bins else math.nan

    def cloud(self) -> tuple[np.ndarray, np.ndarray]:
        """The interface cloud as flat arrays (y, z) over all frames and bins."""
        valid = np.isfinite(self.results.heights)
        return self.results.cloud_y[valid], self.results.heights[valid]
