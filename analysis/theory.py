"""Dimensionless numbers and models drawn beside the data (README.md "Analysis"; docs/model.md, "Bond numbers")."""

from __future__ import annotations

import math

import numpy as np


def froude(omega: float, drum_radius: float, gravity: float) -> float:
    """Drum Froude number Fr = omega^2 R_d / g (centripetal over gravitational acceleration)."""
    if gravity <= 0:
        raise ValueError(f"gravity must be > 0 m/s^2, got {gravity}")
    return omega**2 * drum_radius / gravity


def bond(params: dict) -> float:
    """Cohesive Bond number Bo = F_0 / (m g) of the reference grain, as resolved by the driver."""
    return float(params["bond"])


def aggregate_repose_tangent(friction: float, bond_number: float) -> float:
    """tan(theta_0) = mu (1 + F_c/W), F_c/W = sqrt(pi) Bo / (Bo + 2): repose angle of an aggregate."""
    return friction * (1.0 + math.sqrt(math.pi) * bond_number / (bond_number + 2.0))


def dury_theta(omega: float, drum_radius: float, friction: float, bond_number: float, viscosity_c: float) -> float:
    """Dynamic angle of repose (degrees) of the cohesive Dury et al. flowing-layer model.

    Solves (z')^3 - (z')^2 tan(theta_0) + z' + c omega (z^2 + y^2 - R_d^2) = tan(theta_0) at the
    drum centre (y = z = 0) for z' = tan(theta); c (s/m^2) is a granular viscosity fitted to data.
    At omega = 0 the root is z' = tan(theta_0); the root followed is the branch continuing it, the
    smallest real root >= tan(theta_0) (the cubic is increasing there for c omega >= 0).
    """
    t0 = aggregate_repose_tangent(friction, bond_number)
    forcing = viscosity_c * abs(omega) * drum_radius**2
    roots = np.roots([1.0, -t0, 1.0, -(t0 + forcing)])
    real = np.sort(roots[np.abs(roots.imag) <= 1e-9 * max(1.0, t0)].real)
    branch = real[real >= t0 - 1e-12]
    return math.degrees(math.atan(branch[0] if branch.size else real[-1]))
