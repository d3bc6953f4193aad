"""Geometry of the inclined tube (docs/tube.md): where the dropped grains start."""

from __future__ import annotations

import math

import numpy as np

from .geometry import SITE_GAP, insertion_capacity, lattice_sites


def drop_zone(*, n_grains: int, tube_radius: float, radius: float) -> float:
    """Shortest axial length of the tube whose lattice sites (geometry.lattice_sites, 3D: close-
    packed cross-section layers, an even number of them) hold n_grains (m)."""
    layer_pair = 2 * SITE_GAP * 2 * radius * math.sqrt(2 / 3)
    capacity_per_pair = insertion_capacity(dimension=3, drum_radius=tube_radius, width=1.0001 * layer_pair,
                                           max_radius=radius)
    if capacity_per_pair == 0:
        raise ValueError(f"grains of radius {radius} m do not fit a tube of radius {tube_radius} m")
    zone = layer_pair * max(1, math.ceil(n_grains / capacity_per_pair))
    while insertion_capacity(dimension=3, drum_radius=tube_radius, width=zone, max_radius=radius) < n_grains:
        zone += layer_pair
    return zone


def drop_positions(*, n_grains: int, tube_radius: float, radius: float, upper_end: float,
                   rng: np.random.Generator) -> np.ndarray:
    """n_grains non-overlapping random positions in the drop zone just below the upper end cap
    (x = upper_end), jittered lattice sites as in the drum."""
    zone = drop_zone(n_grains=n_grains, tube_radius=tube_radius, radius=radius)
    sites, spacing = lattice_sites(dimension=3, drum_radius=tube_radius, width=zone, max_radius=radius)
    chosen = sites[rng.choice(len(sites), size=n_grains, replace=False)]
    jitter = (spacing - 2 * radius) / (2 * math.sqrt(3)) * 0.999
    shift = rng.uniform(-jitter, jitter, size=chosen.shape)
    out = chosen + shift
    # the highest grain 5 % of a radius clear of the upper end cap
    out[:, 0] += upper_end - 1.05 * radius - out[:, 0].max()
    return out
