"""Star-shaped grains of the 2D drum as rigid clumps of overlapping spheres (docs/grain_shape.md).

A star of `spikes` spikes is the polygon whose 2 n vertices alternate between the outer radius R
(the tips) and the inner radius R_0 = R / ratio (the notches), at angles k pi / n. Its area is
n R R_0 sin(pi/n), its perimeter 2 n |tip - notch|; the circularity C is the perimeter of the
circle of the same area over the polygon's perimeter (docs/model.md "Grain shape").

The clump that stands for it in LAMMPS is one central sphere (the star's inscribed circle) and, on
each spike's axis, a chain of spheres inscribed in the spike (each one a little larger than the
inscribed circle, by half the height of the dip between two neighbours, so that the outline of the
chain runs along the spike's edges instead of inside them), down to a tip sphere whose edge is
the star's tip. The whole clump is then scaled so that the area of its outline (the union of the
spheres' disks in the plane) equals the star's area. The clump's outline area and perimeter are
exact (arcs of the circles, Green's theorem), so its circularity is reported against the star's.

Mass and inertia are those of the star polygon as a plate of thickness 4/3 R_eq (R_eq the radius
of the disk of the same area), so that a star and the disk grain of the same area have the same
mass, 4/3 pi R_eq^3 rho: LAMMPS would take them from the overlapping spheres otherwise.
Everything here is plain Python and numpy: the driver and the tests use it; LAMMPS gets the
numbers through the data file and the `fix rigid/small ... infile` file.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np

# the chain of spheres along a spike: centre spacing in local sphere radii, the tip sphere's radius
# in outer radii R (set once for all ratios: the outline's circularity is within 1.5 % of the star's
# for R/R_0 in [1, 2], see docs/grain_shape.md)
CHAIN_SPACING = 0.7
TIP_RADIUS = 0.05


def star_vertices(outer: float, ratio: float, spikes: int, angle: float = 0.0) -> np.ndarray:
    """The 2 n vertices (rows x, y) of the star, a tip at `angle` (rad), counter-clockwise."""
    k = np.arange(2 * spikes)
    phi = angle + k * math.pi / spikes
    r = np.where(k % 2 == 0, outer, outer / ratio)
    return np.column_stack([r * np.cos(phi), r * np.sin(phi)])


def polygon_area(vertices: np.ndarray) -> float:
    x, y = vertices.T
    return 0.5 * float(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))


def polygon_perimeter(vertices: np.ndarray) -> float:
    return float(np.sum(np.hypot(*(np.roll(vertices, -1, axis=0) - vertices).T)))


def polygon_second_moments(vertices: np.ndarray) -> tuple[float, float, float]:
    """(int x^2 dA, int y^2 dA, int x y dA) of a counter-clockwise polygon about the origin."""
    x0, y0 = vertices.T
    x1, y1 = np.roll(x0, -1), np.roll(y0, -1)
    cross = x0 * y1 - x1 * y0
    ixx = float(np.sum(cross * (x0 * x0 + x0 * x1 + x1 * x1))) / 12
    iyy = float(np.sum(cross * (y0 * y0 + y0 * y1 + y1 * y1))) / 12
    ixy = float(np.sum(cross * (x0 * y1 + 2 * x0 * y0 + 2 * x1 * y1 + x1 * y0))) / 24
    return ixx, iyy, ixy


def circularity(area: float, perimeter: float) -> float:
    """Perimeter of the circle of the same area over the perimeter."""
    return 2 * math.sqrt(math.pi * area) / perimeter


def outer_radius(equivalent_radius: float, ratio: float, spikes: int) -> float:
    """R of the star whose area is that of the disk of radius R_eq: n R^2 / ratio sin(pi/n) = pi R_eq^2."""
    return equivalent_radius * math.sqrt(math.pi * ratio / (spikes * math.sin(math.pi / spikes)))


def _covered_arcs(i: int, centres: np.ndarray, radii: np.ndarray) -> list[tuple[float, float]]:
    """Angular intervals (in [0, 2 pi)) of circle i inside another disk; [(0, 2 pi)] if i is inside one."""
    arcs = []
    for j in range(len(radii)):
        if j == i:
            continue
        dx, dy = centres[j] - centres[i]
        d = math.hypot(dx, dy)
        if d >= radii[i] + radii[j] or d + radii[j] <= radii[i]:
            continue  # apart, or j inside i: no part of circle i is covered by j
        if d + radii[i] <= radii[j]:
            return [(0.0, 2 * math.pi)]
        mid = math.atan2(dy, dx) % (2 * math.pi)
        half = math.acos((radii[i] ** 2 + d * d - radii[j] ** 2) / (2 * radii[i] * d))
        lo, hi = mid - half, mid + half
        for a, b in ((lo, hi), (lo + 2 * math.pi, hi + 2 * math.pi), (lo - 2 * math.pi, hi - 2 * math.pi)):
            a, b = max(a, 0.0), min(b, 2 * math.pi)
            if b > a:
                arcs.append((a, b))
    return arcs


def union_area_perimeter(centres: np.ndarray, radii: np.ndarray) -> tuple[float, float]:
    """Exact area and perimeter of the union of disks: the uncovered arcs of every circle are its
    boundary; area by Green's theorem, 1/2 closed integral of (x dy - y dx) over them."""
    area = perimeter = 0.0
    for i, r in enumerate(radii):
        cx, cy = centres[i]
        cursor = 0.0
        free = []
        for lo, hi in sorted(_covered_arcs(i, centres, radii)):
            if lo > cursor:
                free.append((cursor, lo))
            cursor = max(cursor, hi)
        if cursor < 2 * math.pi:
            free.append((cursor, 2 * math.pi))
        for t1, t2 in free:
            area += 0.5 * (r * r * (t2 - t1) + r * cx * (math.sin(t2) - math.sin(t1))
                           - r * cy * (math.cos(t2) - math.cos(t1)))
            perimeter += r * (t2 - t1)
    return area, perimeter


def _spike_chain(outer: float, ratio: float, spikes: int) -> tuple[float, list[tuple[float, float]]]:
    """Radius of the central sphere and (distance, radius) of the spheres along one spike's axis."""
    half = math.pi / spikes
    notch = np.array([math.cos(half), math.sin(half)]) * outer / ratio
    tip = np.array([outer, 0.0])
    length = float(np.linalg.norm(tip - notch))
    edge = (tip - notch) / length
    sin_tip = abs(edge[1])  # sine of the tip's half-angle
    # the inscribed circle: distance from the centre to the edge segment
    t = min(max(float(np.dot(-notch, edge)), 0.0), length)
    central = float(np.linalg.norm(notch + t * edge))
    # a chain sphere at spacing s r rises above the inscribed radius by the dip between two of them
    grow = 1.0 / math.cos(math.asin(min(CHAIN_SPACING / 2, 0.99)))
    inscribed = lambda x: max((outer - x) * sin_tip * grow, TIP_RADIUS * outer)  # noqa: E731
    x_tip = outer * (1 - TIP_RADIUS)
    chain = []
    x = max(outer - central / sin_tip, 0.0)
    while True:
        x += CHAIN_SPACING * inscribed(x)
        if x >= x_tip:
            break
        chain.append((x, inscribed(x)))
    chain.append((x_tip, TIP_RADIUS * outer))
    return central, chain


@dataclass(frozen=True)
class StarClump:
    """One star shape (of R_eq = 1) and its clump: sphere offsets and radii in the body frame."""

    ratio: float
    spikes: int
    outer: float            # R / R_eq of the star polygon
    offsets: np.ndarray     # (K, 2) sphere centres, body frame, in R_eq (a tip on +x)
    radii: np.ndarray       # (K,) sphere radii, in R_eq
    star_area: float        # in R_eq^2 (= pi)
    star_perimeter: float
    clump_area: float
    clump_perimeter: float
    polar_moment: float     # int r^2 dA of the star polygon, in R_eq^4
    scale: float            # the factor the chain of inscribed spheres was scaled by to the star's area

    @property
    def star_circularity(self) -> float:
        return circularity(self.star_area, self.star_perimeter)

    @property
    def clump_circularity(self) -> float:
        return circularity(self.clump_area, self.clump_perimeter)

    @property
    def n_spheres(self) -> int:
        return len(self.radii)

    @property
    def reach(self) -> float:
        """The farthest point of the clump from its centre, in R_eq."""
        return float(np.max(np.hypot(*self.offsets.T) + self.radii))

    def report(self) -> dict:
        """The shape's numbers for params.json (lengths in R_eq)."""
        return {key: value if isinstance(value, int) else float(value) for key, value in {
            "star_outer_radius": self.outer, "star_inner_radius": self.outer / self.ratio,
            "star_area": self.star_area, "clump_area": self.clump_area,
            "clump_area_error": self.clump_area / self.star_area - 1,
            "circularity": self.star_circularity, "clump_circularity": self.clump_circularity,
            "clump_circularity_error": self.clump_circularity / self.star_circularity - 1,
            "spheres_per_grain": self.n_spheres, "clump_reach": self.reach, "clump_scale": self.scale,
        }.items()}

    def contact_mass_fraction(self) -> float:
        """m_eff / m of a contact at the clump's reach, tangential to it: 1 / (1 + m reach^2 / I_zz).
        The time step is set by it (a star's tip is lighter to push than its whole mass)."""
        return 1.0 / (1.0 + self.reach**2 * self.star_area / self.polar_moment)

    def body(self, radius: float, density: float) -> dict:
        """Mass and inertia (body frame, SI) of a star of R_eq = radius: a plate of the star's outline,
        thickness 4/3 R_eq (the mass of the sphere of radius R_eq), docs/model.md "Grain shape"."""
        thickness = 4 / 3 * radius
        area = self.star_area * radius**2
        mass = density * area * thickness
        polar = self.polar_moment * radius**4 * density * thickness  # I_zz
        in_plane = polar / 2 + mass * thickness**2 / 12  # I_xx = I_yy: n-fold symmetry (n >= 3)
        return {"mass": mass, "ixx": in_plane, "iyy": in_plane, "izz": polar}


def star_clump(ratio: float, spikes: int) -> StarClump:
    """The clump of a star of R_eq = 1 (area pi), its outline scaled to the star's area."""
    outer = outer_radius(1.0, ratio, spikes)
    central, chain = _spike_chain(outer, ratio, spikes)
    offsets, radii = [(0.0, 0.0)], [central]
    for k in range(spikes):
        phi = 2 * math.pi * k / spikes
        for x, r in chain:
            offsets.append((x * math.cos(phi), x * math.sin(phi)))
            radii.append(r)
    offsets_a, radii_a = np.array(offsets), np.array(radii)
    vertices = star_vertices(outer, ratio, spikes)
    star_area = polygon_area(vertices)
    area, perimeter = union_area_perimeter(offsets_a, radii_a)
    scale = math.sqrt(star_area / area)
    offsets_a, radii_a = offsets_a * scale, radii_a * scale
    ixx, iyy, _ = polygon_second_moments(vertices)
    return StarClump(ratio=ratio, spikes=spikes, outer=outer, offsets=offsets_a, radii=radii_a,
                     star_area=star_area, star_perimeter=polygon_perimeter(vertices),
                     clump_area=area * scale**2, clump_perimeter=perimeter * scale, polar_moment=ixx + iyy,
                     scale=scale)


@functools.lru_cache(maxsize=16)
def cached_clump(ratio: float, spikes: int) -> StarClump:
    return star_clump(ratio, spikes)


def rotated(offsets: np.ndarray, angle: float) -> np.ndarray:
    c, s = math.cos(angle), math.sin(angle)
    return offsets @ np.array([[c, s], [-s, c]])
