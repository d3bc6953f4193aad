"""Cross-section geometry of the drum: sense of rotation, line fits, chord and its perpendicular.

Coordinates are the cross-section's (y horizontal, z vertical, origin on the drum axis). The
drum turns at angular velocity omega about its axis (+omega: counter-clockwise seen from +axis),
so a point p = (y, z) of the drum moves at the solid-body velocity omega * (-z, y); the wall at
the bottom moves towards +y when omega > 0 and lifts the grains on the +y side.

Sign conventions (used by interface.py and velocity.py):
- side = sign(omega), +1 for omega == 0: the lifted side is side * y > 0. Angles are measured in
  the mirrored frame y' = side * y, so a free surface rising towards the lifted side has a
  positive angle whichever way the drum turns.
- the interface line z = a y + b has the unit normal n = (-a, 1) / sqrt(1 + a^2), pointing up,
  and the unit tangent t = -side * (1, a) / sqrt(1 + a^2), pointing downhill (from the lifted
  side down the free surface), the direction in which the flowing layer moves.
- s = p . n is the signed distance of p from the drum centre along the perpendicular to the
  chord (positive towards the free surface); the depth below the interface is d = s_M - s, with
  s_M = b / sqrt(1 + a^2) the distance of the chord's midpoint M.
- the solid-body velocity along t is (omega * (-z, y)) . t = |omega| * s (see `solid_body_parallel`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


def lifted_side(omega: float) -> int:
    """+1 if the drum lifts the grains on the +y side (omega >= 0), -1 if on the -y side."""
    return -1 if omega < 0 else 1


def fit_line(y: np.ndarray, z: np.ndarray) -> tuple[float, float]:
    """Least-squares line z = a y + b through the points; ValueError if fewer than 2 distinct y."""
    y = np.asarray(y, dtype=np.float64)
    z = np.asarray(z, dtype=np.float64)
    if y.size < 2 or np.ptp(y) == 0.0:
        raise ValueError(f"cannot fit a line through {y.size} point(s) with {np.unique(y).size} distinct y")
    y_mean, z_mean = y.mean(), z.mean()
    slope = float(np.sum((y - y_mean) * (z - z_mean)) / np.sum((y - y_mean) ** 2))
    return slope, float(z_mean - slope * y_mean)


def repose_angle(slope: float, side: int) -> float:
    """Angle (degrees) of a line of slope dz/dy, measured in the mirrored frame y' = side * y."""
    return math.degrees(math.atan(side * slope))


@dataclass(frozen=True)
class InterfaceAxes:
    """The chord cut by the interface line on the drum wall, and the axes attached to it."""

    slope: float
    intercept: float
    drum_radius: float
    side: int

    @property
    def normal(self) -> np.ndarray:
        """Unit normal of the interface, pointing up (positive z component)."""
        return np.array([-self.slope, 1.0]) / math.hypot(1.0, self.slope)

    @property
    def tangent(self) -> np.ndarray:
        """Unit tangent of the interface pointing downhill (away from the lifted side)."""
        return -self.side * np.array([1.0, self.slope]) / math.hypot(1.0, self.slope)

    @property
    def s_midpoint(self) -> float:
        """Signed distance of the chord's midpoint from the drum centre along the normal."""
        return self.intercept / math.hypot(1.0, self.slope)

    @property
    def midpoint(self) -> np.ndarray:
        """Chord midpoint M: the foot of the perpendicular from the drum centre to the line."""
        return self.s_midpoint * self.normal

    def chord_ends(self) -> np.ndarray:
        """The two intersections (y, z) of the line with the drum wall, shape (2, 2)."""
        half = math.sqrt(self.drum_radius**2 - self.s_midpoint**2)
        direction = np.array([1.0, self.slope]) / math.hypot(1.0, self.slope)
        return self.midpoint + np.outer([-half, half], direction)

    def __post_init__(self):
        if abs(self.s_midpoint) >= self.drum_radius:
            raise ValueError(f"the interface line z = {self.slope:.4g} y + {self.intercept:.4g} does not cut "
                             f"the drum wall (radius {self.drum_radius:.4g} m): no chord")

    def coordinates(self, y: np.ndarray, z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(u, s) of points: u along the downhill tangent from M, s along the normal from the centre."""
        t, n = self.tangent, self.normal
        s = y * n[0] + z * n[1]
        u = y * t[0] + z * t[1]  # M is on the normal through the centre, so M . t = 0
        return u, s

    def parallel(self, vy: np.ndarray, vz: np.ndarray) -> np.ndarray:
        """Velocity component along the downhill tangent."""
        t = self.tangent
        return vy * t[0] + vz * t[1]


def solid_body_parallel(omega: float, s: np.ndarray) -> np.ndarray:
    """Downhill-tangent component of the drum's solid-body velocity at distance s along the normal.

    v = omega * (-z, y); with p = s n + u t and t = -side (1, a)/sqrt(1+a^2), v . t = side*omega*s
    = |omega| s: the bed below the centre (s < 0) is carried uphill, the part above downhill.
    """
    return abs(omega) * np.asarray(s, dtype=np.float64)
