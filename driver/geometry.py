"""Drum geometry: how many grains fill it, and non-overlapping random initial positions.

`fill` is the fraction of the drum (cross-section area in 2D, volume in 3D) that the settled bed
occupies, taking the bed's packing fraction as BED_PACKING (random close packing of disks in
2D, poured random packing of spheres in 3D). Grains are inserted on the sites of a lattice
whose spacing exceeds the largest diameter, a random subset of the sites, each jittered at
random by less than half the gap: no two grains overlap, and the positions are random.
"""

from __future__ import annotations

import math

import numpy as np

BED_PACKING = {2: 0.82, 3: 0.60}
SITE_GAP = 1.05  # lattice spacing / largest diameter
# the shallowest bed with a free surface: one full layer of (mean) grains at the drum's centre, and a
# surface across the central half of the drum (|y| <= R_d / 2, where the analysis fits the angle of
# repose): a chord at sqrt(3)/2 R_d from the axis, a bed 1 - sqrt(3)/2 = 0.134 R_d deep
FREE_SURFACE_LAYERS = 1.0
FREE_SURFACE_DEPTH = 1.0 - math.sqrt(3) / 2


def _grain_measure(dimension: int, radius: float, bidisperse: bool, size_ratio: float, polydispersity: float = 0.0) -> float:
    """Mean area (2D: disk cross-section) or volume (3D) of one grain."""
    if bidisperse:
        factor = (1 + size_ratio**dimension) / 2
    else:  # radii uniform in R(1 +- p): <(1+u)^2> = 1 + p^2/3, <(1+u)^3> = 1 + p^2
        factor = 1 + polydispersity**2 / 3 if dimension == 2 else 1 + polydispersity**2
    unit = math.pi if dimension == 2 else 4 / 3 * math.pi
    return unit * radius**dimension * factor


def _drum_measure(dimension: int, drum_radius: float, width: float) -> float:
    return math.pi * drum_radius**2 * (1.0 if dimension == 2 else width)


def drum_fill(*, dimension, drum_radius, width, n_grains, radius, bidisperse, size_ratio, polydispersity=0.0) -> float:
    bed = n_grains * _grain_measure(dimension, radius, bidisperse, size_ratio, polydispersity) / BED_PACKING[dimension]
    return bed / _drum_measure(dimension, drum_radius, width)


def segment_fraction(depth: float) -> float:
    """Fraction of a circle's area below a chord `depth` (in radii, 0 to 2) above its lowest point."""
    angle = 2 * math.acos(1 - min(max(depth, 0.0), 2.0))
    return (angle - math.sin(angle)) / (2 * math.pi)


def bed_depth(fill: float) -> float:
    """Depth (in drum radii) at the centre of a flat bed filling `fill` of the drum's cross-section
    (of its volume in 3D: the same fraction of every cross-section): segment_fraction inverted."""
    low, high = 0.0, 2.0
    for _ in range(60):  # bisection to 2^-59 of the diameter
        mid = (low + high) / 2
        low, high = (mid, high) if segment_fraction(mid) < fill else (low, mid)
    return low


def drum_count(*, dimension, drum_radius, width, fill, radius, bidisperse, size_ratio, polydispersity=0.0) -> int:
    bed = fill * BED_PACKING[dimension] * _drum_measure(dimension, drum_radius, width)
    n = round(bed / _grain_measure(dimension, radius, bidisperse, size_ratio, polydispersity))
    return max(n + (n % 2 if bidisperse else 0), 2 if bidisperse else 1)


def drum_radius_from_count(*, dimension, drum_radius, width, fill, n_grains, bidisperse, size_ratio, polydispersity=0.0) -> float:
    bed = fill * BED_PACKING[dimension] * _drum_measure(dimension, drum_radius, width)
    per_grain = _grain_measure(dimension, 1.0, bidisperse, size_ratio, polydispersity)
    return (bed / (n_grains * per_grain)) ** (1 / dimension)


def grain_radii(n_grains: int, radius: float, *, bidisperse: bool, size_ratio: float, polydispersity: float,
                rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """Radii and atom types (1 = small / only, 2 = large)."""
    if bidisperse:
        types = np.repeat([1, 2], [n_grains - n_grains // 2, n_grains // 2])
        return np.where(types == 1, radius, size_ratio * radius), types
    radii = radius * (1 + polydispersity * rng.uniform(-1.0, 1.0, n_grains))
    return radii, np.ones(n_grains, dtype=int)


def _triangular(reach: float, a: float) -> np.ndarray:
    """Points of a triangular lattice of spacing a within a disk of radius reach (rows of 2)."""
    h = a * math.sqrt(3) / 2
    rows = np.arange(-math.floor(reach / h), math.floor(reach / h) + 1)
    cols = np.arange(-math.floor(reach / a) - 1, math.floor(reach / a) + 2)
    jj, ii = np.meshgrid(rows, cols, indexing="ij")
    u = a * (ii + 0.5 * (jj % 2))
    v = h * jj
    keep = u**2 + v**2 <= reach**2
    return np.column_stack([u[keep], v[keep]])


def box_cells(*, dimension: int, drum_radius: float, width: float, max_radius: float) -> float:
    """Grain-sized cells (edge 2 R_max) of a drum's simulation box, arithmetically: an upper bound of
    the insertion lattice sites and the scale of LAMMPS' neighbour bins (checked against
    limits.MAX_SITES before anything is allocated)."""
    d = 2 * max_radius
    section = (2.04 * drum_radius / d + 2) ** 2
    return section * (1.0 if dimension == 2 else width / d + 2)


def lattice_sites(*, dimension: int, drum_radius: float, width: float, max_radius: float) -> tuple[np.ndarray, float]:
    """Sites (rows of x, y, z) inside the drum at least one grain clear of the wall, and spacing.

    A triangular lattice in the cross-section (x-y in 2D, y-z in 3D); in 3D, such layers are
    stacked along the axis x in (-W/2, W/2) as in hexagonal close packing (every other layer
    shifted, layer spacing >= a sqrt(2/3)), an even number of them so that periodic images
    keep the spacing.
    """
    from .limits import MAX_SITES, check, lattice_site_estimate

    estimate = lattice_site_estimate(dimension=dimension, drum_radius=drum_radius, width=width, max_radius=max_radius)
    check("lattice", f"of radius {drum_radius:.4g} m for grains of radius {max_radius:.4g} m", estimate, MAX_SITES,
          "has sites:")  # the callers check the box first and name the parameter; this is the last guard
    a = SITE_GAP * 2 * max_radius
    reach = drum_radius - 1.05 * max_radius
    if dimension == 2:
        section = _triangular(reach, a)
        return np.column_stack([section, np.zeros(len(section))]), a
    n_axial = max(1, math.floor(width / (a * math.sqrt(2 / 3))))
    n_axial -= n_axial % 2 if n_axial > 1 else 0
    a_axial = width / n_axial
    layers = []
    for k in range(n_axial):
        shift = np.array([a / 2, a / (2 * math.sqrt(3))]) * (k % 2)
        section = _triangular(reach + a, a) + shift
        section = section[np.hypot(*section.T) <= reach]
        layers.append(np.column_stack([np.full(len(section), -width / 2 + a_axial * (k + 0.5)), section]))
    return np.vstack(layers), a


def insertion_capacity(**kwargs) -> int:
    return len(lattice_sites(**kwargs)[0])


def random_positions(n_grains: int, *, dimension: int, drum_radius: float, width: float, max_radius: float,
                     rng: np.random.Generator) -> np.ndarray:
    """n_grains non-overlapping random positions (a random subset of jittered lattice sites)."""
    sites, spacing = lattice_sites(dimension=dimension, drum_radius=drum_radius, width=width, max_radius=max_radius)
    if n_grains > len(sites):
        raise ValueError(f"{n_grains} grains do not fit: at most {len(sites)} can be inserted")
    chosen = sites[rng.choice(len(sites), size=n_grains, replace=False)]
    # a displacement of at most j per axis moves a grain by at most j sqrt(d): keep two of them apart
    jitter = (spacing - 2 * max_radius) / (2 * math.sqrt(dimension)) * 0.999
    shift = rng.uniform(-jitter, jitter, size=chosen.shape)
    if dimension == 2:
        shift[:, 2] = 0.0
    return chosen + shift
