"""Theory drawn beside study results: the cohesive Dury fit of theta(omega), the charged Bond
number Bo_q, and the saturation charge of patch tribocharging.

- README.md "Analysis": tan(theta_0) = mu (1 + F_c/W), F_c/W = sqrt(pi) Bo/(Bo+2),
  and (z')^3 - (z')^2 tan(theta_0) + z' + c omega (z^2 + y^2 - R_d^2) = tan(theta_0) at y = z = 0
  (the cubic itself is solved by analysis.theory.dury_theta); c is fitted here.
- docs/model.md, "Bond numbers": Bo_q = k_e q_max^2 / (r_c^2 m g) f(p), f(p) = p (p < 1/2), 1 - p (p >= 1/2).
- docs/model.md, "Saturation charge": |Q|_inf = q_max (total number of patches) 2 min(p, 1 - p).
"""

from __future__ import annotations

import math

import numpy as np

from .theory import aggregate_repose_tangent, dury_theta

K_E = 8.9875517923e9  # N m^2 C^-2 (docs/model.md, "Units and symbols")


# ---------------------------------------------------------------------------- cohesive Dury model

def dury_viscosity_of_point(theta_deg: float, omega: float, drum_radius: float, friction: float,
                            bond_number: float) -> float:
    """The c (s/m^2) for which the model gives exactly theta at omega (rad/s).

    At y = z = 0 the cubic factorises: (1 + z'^2)(z' - tan theta_0) = c omega R_d^2, so
    c = (1 + tan^2 theta)(tan theta - tan theta_0) / (omega R_d^2); negative below theta_0.
    """
    if omega <= 0:
        raise ValueError(f"omega must be > 0 rad/s to infer c, got {omega}")
    t = math.tan(math.radians(theta_deg))
    t0 = aggregate_repose_tangent(friction, bond_number)
    return (1 + t * t) * (t - t0) / (omega * drum_radius**2)


def _loss(c: float, omega: np.ndarray, theta: np.ndarray, drum_radius: float, friction: float, bond: float) -> float:
    model = np.array([dury_theta(w, drum_radius, friction, bond, c) for w in omega])
    return float(np.sum((model - theta) ** 2))


def fit_dury_viscosity(omega, theta_deg, drum_radius: float, friction: float, bond_number: float) -> dict:
    """Least-squares c >= 0 (in theta, degrees) of the cohesive Dury model to theta(omega).

    omega in rad/s, theta in degrees (means over repeats), one friction and Bond number for the
    series. Returns {"c": s/m^2, "rms_deg": residual, "theta_0": repose angle of the aggregate}.
    The per-point inverse (dury_viscosity_of_point) brackets the optimum; a golden-section search
    on log c refines it (the loss is smooth and has one minimum in c for increasing data).
    """
    omega = np.asarray(omega, float)
    theta = np.asarray(theta_deg, float)
    keep = np.isfinite(omega) & np.isfinite(theta) & (omega > 0)
    omega, theta = omega[keep], theta[keep]
    if omega.size == 0:
        raise ValueError("no finite theta at omega > 0 to fit")
    theta_0 = math.degrees(math.atan(aggregate_repose_tangent(friction, bond_number)))
    guesses = [dury_viscosity_of_point(t, w, drum_radius, friction, bond_number) for w, t in zip(omega, theta)]
    positive = [g for g in guesses if g > 0]
    if not positive:  # every point at or below theta_0: the model's best is no rate dependence
        c = 0.0
    else:
        lo, hi = math.log(min(positive) / 10), math.log(max(positive) * 10)
        f = lambda x: _loss(math.exp(x), omega, theta, drum_radius, friction, bond_number)  # noqa: E731
        grid = np.linspace(lo, hi, 41)
        best = int(np.argmin([f(x) for x in grid]))
        a, b = grid[max(best - 1, 0)], grid[min(best + 1, grid.size - 1)]
        golden = (math.sqrt(5) - 1) / 2
        for _ in range(60):
            x1, x2 = b - golden * (b - a), a + golden * (b - a)
            if f(x1) < f(x2):
                b = x2
            else:
                a = x1
        c = math.exp((a + b) / 2)
        if _loss(0.0, omega, theta, drum_radius, friction, bond_number) <= f((a + b) / 2):
            c = 0.0
    rms = math.sqrt(_loss(c, omega, theta, drum_radius, friction, bond_number) / omega.size)
    return {"c": c, "rms_deg": rms, "theta_0": theta_0}


def dury_curve(omega, drum_radius: float, friction: float, bond_number: float, c: float) -> np.ndarray:
    """theta (degrees) of the model at each omega (rad/s)."""
    return np.array([dury_theta(float(w), drum_radius, friction, bond_number, c) for w in np.asarray(omega, float)])


# ---------------------------------------------------------------------------- charges

def donor_factor(p: float) -> float:
    """f(p) of docs/model.md, "Bond numbers": p below one half, 1 - p from one half on."""
    if not 0 <= p <= 1:
        raise ValueError(f"p must be in [0, 1], got {p}")
    return p if p < 0.5 else 1 - p


def charged_bond_number(params: dict) -> float:
    """Bo_q = k_e q_max^2 / (r_c^2 m g) f(p) of the reference (small) grain; docs/model.md, "Bond numbers".

    r_c, the patch cut-off distance, is coulomb_cutoff grain diameters (2 R each) as in the deck.
    """
    radius = float(params["radius"])
    r_c = float(params["coulomb_cutoff"]) * 2 * radius
    mass = 4 / 3 * math.pi * radius**3 * float(params["density"])
    q_max = float(params["q_max"])
    return K_E * q_max**2 / (r_c**2 * mass * float(params["gravity"])) * donor_factor(float(params["p"]))


def total_patches(params: dict) -> int:
    """Patches of all grains: n each, or n and n (R_L/R_S)^2 (constant patch area) half and half."""
    n, count = int(params["n_patches"]), int(params["n_grains"])
    if not params.get("bidisperse"):
        return n * count
    large = count // 2
    return (count - large) * n + large * int(round(n * float(params["size_ratio"]) ** 2))


def saturation_charge(p, q_max: float, patches: int):
    """|Q|_inf = q_max N_patches 2 min(p, 1 - p) (C), docs/model.md, "Saturation charge"; p scalar or array."""
    p = np.asarray(p, float)
    return q_max * patches * 2 * np.minimum(p, 1 - p)


# ---------------------------------------------------------------------------- bi-disperse size classes

def class_patches(params: dict) -> tuple[int, int]:
    """(P_S, P_L): patches of the small (type 1) and the large (type 2) grains, as total_patches counts them."""
    n, count = int(params["n_patches"]), int(params["n_grains"])
    large = count // 2
    return (count - large) * n, large * int(round(n * float(params["size_ratio"]) ** 2))


def class_saturation(p, q_max: float, class_patch_count: int):
    """|Q|_inf of one size class, q_max P_i 2 min(p, 1 - p): docs/model.md, "Bi-disperse net charge"."""
    return saturation_charge(p, q_max, class_patch_count)


def small_net_bounds_from_counts(positive, q_max: float, d_s, a_s, d_l, a_l):
    """Counting bounds (lower, upper) on the net charge Q_S of the small grains (C) when the donors
    hold `positive` in all (= |Q| / 2) and the acceptors -positive: the small donors hold
    Pos_S in [max(0, positive - q_max D_L), min(q_max D_S, positive)], the small acceptors
    Neg_S in [max(0, positive - q_max A_L), min(q_max A_S, positive)], Q_S = Pos_S - Neg_S.
    Holds at every time; docs/model.md, "Bi-disperse net charge"."""
    lower = np.maximum(0, positive - q_max * d_l) - np.minimum(q_max * a_s, positive)
    upper = np.minimum(q_max * d_s, positive) - np.maximum(0, positive - q_max * a_l)
    return lower, upper


def small_net_bounds(p, q_max: float, small: int, large: int) -> tuple[np.ndarray, np.ndarray]:
    """The bounds at saturation (donors hold q_max min(D, A)) with the expected counts D_i = p P_i,
    A_i = (1 - p) P_i; Q_L = -Q_S."""
    p = np.asarray(p, float)
    positive = q_max * np.minimum(p, 1 - p) * (small + large)
    return small_net_bounds_from_counts(positive, q_max, p * small, (1 - p) * small, p * large, (1 - p) * large)


def small_net_sd(p, q_max: float, small: int, large: int):
    """Standard deviation of Q_S from the binomial donor draws, q_max sqrt(m/(1-m) P_S P_L / P), m = min(p, 1-p)."""
    m = np.minimum(np.asarray(p, float), 1 - np.asarray(p, float))
    return q_max * np.sqrt(m / (1 - m) * small * large / (small + large))
