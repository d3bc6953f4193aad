"""Flow regime of a drum run from its velocity field and the bed's shape (docs/regime.md).

Per analysed frame, in the cross-section (y, z; 3D runs projected), with the speed scale
U = |omega| R_d of the wall (floored at 0.05 sqrt(g R) for a drum at rest):
- f_wall: fraction of grains moving with the wall, |v - omega x r| < TOL_V U;
- the rigid-body motion of the whole bed fitted by least squares (v = V + Omega x (r - r_c)),
  its spin ratio Omega / omega and f_rigid, the fraction of grains within TOL_V U of it;
- f_airborne: grains more than AIR_GAP R away from every other grain and from the wall;
- coverage: fraction of ANGLE_SECTORS angular sectors of the wall with a grain within 2 grain
  diameters of it.
Over the run: the fraction of quiet frames (f_wall >= 1 - QUIET_FLOW), and, from the interface
analysis, the bulge of the mean free surface: the largest distance between its cubic and its
straight-line fit over the free-surface bins.

The regime (first rule that holds, medians over frames unless said otherwise):
1. centrifuging: coverage >= RING_COVERAGE and f_wall >= RIGID_MIN;
2. a rigid bed (f_rigid >= RIGID_MIN) that does not turn with the drum:
   aggregate if Omega/omega >= SPIN_AGGREGATE (a body turning about its own centre faster than
   the drum, as a ball rolling on the wall), slipping if Omega/omega <= SPIN_SLIP (a block the
   wall slides under);
3. cataracting: mean f_airborne >= AIRBORNE_MIN;
4. slumping: quiet frames >= QUIET_FRAMES_MIN of the frames (the bed turns with the wall between
   avalanches);
5. cascading: bulge >= max(BULGE_MIN R_d, 2 R); else rolling.
theta_valid: the angles and <sigma*> measure a flowing layer: rolling, cascading, and slumping
with at least one avalanche frame (f_wall < 1 - QUIET_FLOW) in the analysed window.
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd

from .dump import DrumMeasurement, cross_section

REGIMES = ("slipping", "slumping", "rolling", "cascading", "cataracting", "centrifuging", "aggregate")
FLOWING = ("slumping", "rolling", "cascading")
TOL_V = 0.2             # of omega R_d: the flowing layer returns what the wall lifts, faster than omega R_d
RIGID_MIN = 0.9         # a rigid bed: 90 % of the grains follow one rigid-body motion
SPIN_AGGREGATE = 1.3    # Omega / omega of a body spinning about its own centre (ball on the wall: R_d / a)
SPIN_SLIP = 0.7         # Omega / omega of a block the wall slides under (0 for a bed at rest)
AIR_GAP = 1.0           # grain radii of free space around an airborne grain
AIRBORNE_MIN = 0.05     # fraction of airborne grains of a cataracting bed
ANGLE_SECTORS = 36
RING_COVERAGE = 0.9     # a centrifuged ring covers (almost) the whole wall
QUIET_FLOW = 0.05       # a quiet frame: fewer than 5 % of the grains move relative to the wall
QUIET_FRAMES_MIN = 0.2  # slumping: at least a fifth of the frames between avalanches
BULGE_MIN = 0.04        # of R_d: the mean surface's deviation from a line (2 R in the 2D drum, R_d = 50 R)


def speed_scale(omega: float, drum_radius: float, radius: float, gravity: float = 9.81) -> float:
    return max(abs(omega) * drum_radius, 0.05 * math.sqrt(gravity * radius))


def rigid_fit(y, z, vy, vz) -> tuple[float, np.ndarray]:
    """(Omega, residual speeds) of the least-squares rigid-body motion of the grains."""
    dy, dz = y - y.mean(), z - z.mean()
    uy, uz = vy - vy.mean(), vz - vz.mean()
    inertia = float(np.sum(dy * dy + dz * dz))
    spin = float(np.sum(dy * uz - dz * uy)) / inertia if inertia > 0 else 0.0
    return spin, np.hypot(uy + spin * dz, uz - spin * dy)


def airborne_fraction(positions: np.ndarray, radii: np.ndarray, y, z, drum_radius: float) -> float:
    """Fraction of grains with more than AIR_GAP of their radius free around them (other grains, wall)."""
    from scipy.spatial import cKDTree

    if radii.size < 2:
        return 0.0
    dist, index = cKDTree(positions).query(positions, k=2)
    gap = dist[:, 1] - radii - radii[index[:, 1]]
    wall_gap = drum_radius - np.hypot(y, z) - radii
    return float(np.mean(np.minimum(gap, wall_gap) > AIR_GAP * radii))


def wall_coverage(y, z, radii, drum_radius: float) -> float:
    near = np.hypot(y, z) >= drum_radius - 5 * radii  # centre within 2 diameters of the wall (+ R)
    sectors = np.floor((np.arctan2(z[near], y[near]) + math.pi) / (2 * math.pi) * ANGLE_SECTORS).astype(int)
    return np.unique(np.clip(sectors, 0, ANGLE_SECTORS - 1)).size / ANGLE_SECTORS


def surface_bulge(bin_centers, mean_height, free_surface) -> float:
    """Largest distance (m) between the cubic and the line fitted to the mean free surface; nan if < 5 bins."""
    keep = np.asarray(free_surface, bool) & np.isfinite(mean_height)
    y, h = np.asarray(bin_centers)[keep], np.asarray(mean_height)[keep]
    if y.size < 5:
        return math.nan
    cubic = np.polyval(np.polyfit(y, h, 3), y)
    line = np.polyval(np.polyfit(y, h, 1), y)
    return float(np.max(np.abs(cubic - line)))


class RegimeAnalysis(DrumMeasurement):
    """Per-frame regime measures (results.table: frame, step, f_wall, f_rigid, spin_ratio, airborne, coverage)."""

    def __init__(self, universe, params: dict, **kwargs):
        super().__init__(universe, params, **kwargs)
        self.scale = speed_scale(self.omega, self.drum_radius, self.radius, float(params.get("gravity", 9.81)))

    def _prepare(self):
        self._rows = []

    def _single_frame(self):
        positions = self._atoms.positions.astype(np.float64)
        y, z = cross_section(positions, self.dimension)
        vy, vz = cross_section(self._atoms.velocities, self.dimension)
        radii = np.asarray(self._ts.data["radius"], dtype=np.float64)
        tol = TOL_V * self.scale
        relative = np.hypot(vy + self.omega * z, vz - self.omega * y)  # v - omega x r
        spin, residual = rigid_fit(y, z, vy, vz)
        self._rows.append({
            "frame": self._ts.frame, "step": int(self._ts.data["step"]),
            "f_wall": float(np.mean(relative < tol)), "f_rigid": float(np.mean(residual < tol)),
            "spin_ratio": spin / self.omega if self.omega else math.nan,
            "airborne": airborne_fraction(positions, radii, y, z, self.drum_radius),
            "coverage": wall_coverage(y, z, radii, self.drum_radius),
        })

    def _conclude(self):
        self.results.table = pd.DataFrame(self._rows)


def classify(table: pd.DataFrame, bulge: float, drum_radius: float, radius: float) -> dict:
    """The regime and the measures it was decided on (summary.json keys), from RegimeAnalysis' table."""
    med = table.median(numeric_only=True)
    quiet = table["f_wall"] >= 1 - QUIET_FLOW
    measures = {
        "regime_f_wall": float(med["f_wall"]), "regime_f_rigid": float(med["f_rigid"]),
        "regime_spin_ratio": float(med["spin_ratio"]), "regime_airborne": float(table["airborne"].mean()),
        "regime_wall_coverage": float(med["coverage"]), "regime_quiet_frames": float(quiet.mean()),
        "regime_surface_bulge_over_Rd": bulge / drum_radius if math.isfinite(bulge) else None,
        "regime_frames": int(len(table)),
    }
    spin = measures["regime_spin_ratio"]
    if measures["regime_wall_coverage"] >= RING_COVERAGE and measures["regime_f_wall"] >= RIGID_MIN:
        regime = "centrifuging"
    elif measures["regime_f_rigid"] >= RIGID_MIN and spin >= SPIN_AGGREGATE:
        regime = "aggregate"
    elif measures["regime_f_rigid"] >= RIGID_MIN and spin <= SPIN_SLIP:
        regime = "slipping"
    elif measures["regime_airborne"] >= AIRBORNE_MIN:
        regime = "cataracting"
    elif measures["regime_quiet_frames"] >= QUIET_FRAMES_MIN:
        regime = "slumping"
    elif math.isfinite(bulge) and bulge >= max(BULGE_MIN * drum_radius, 2 * radius):
        regime = "cascading"
    else:
        regime = "rolling"
    valid = regime in ("rolling", "cascading") or (regime == "slumping" and bool((~quiet).any()))
    return {"flow_regime": regime, "theta_valid": valid, **measures}


def flow_regime(universe, params: dict, frames, interface) -> tuple[dict, pd.DataFrame]:
    """(summary entries, per-frame table) of a drum run; `interface` an InterfaceAnalysis already run."""
    analysis = RegimeAnalysis(universe, params).run(frames=frames)
    res = interface.results
    bulge = surface_bulge(res.bin_centers, res.mean_height, res.free_surface)
    return classify(analysis.results.table, bulge, float(params["drum_radius"]), float(params["radius"])), \
        analysis.results.table
