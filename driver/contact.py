"""Contact mechanics parameters of docs/model.md, "Contacts", mapped onto LAMMPS `granular` models.

The forces themselves are LAMMPS' (`pair_style granular`, `fix wall/gran/region`); this module
only derives what the deck needs: damping, rolling/twisting coefficients and the time step.
"""

from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass(frozen=True)
class ContactModel:
    k_n: float          # N/m
    restitution: float  # e
    kt_ratio: float     # k_t/k_n and eta_t/eta_n
    mu: float
    mu_roll: float
    mu_spin: float
    density: float      # kg/m^3

    def mass(self, radius: float) -> float:
        return 4.0 / 3.0 * math.pi * radius**3 * self.density

    def damping(self, m_eff: float) -> float:
        """eta_n = -2 ln(e) sqrt(m* k_n / (ln(e)^2 + pi^2)) (docs/model.md, "Contacts")."""
        if self.restitution >= 1.0:
            return 0.0
        ln_e = math.log(self.restitution)
        return -2.0 * ln_e * math.sqrt(m_eff * self.k_n / (ln_e**2 + math.pi**2))

    def contact_time(self, m_eff: float) -> float:
        """t_c = pi / sqrt(k_n/m* - (eta_n/(2 m*))^2) of a damped linear spring."""
        eta = self.damping(m_eff)
        return math.pi / math.sqrt(self.k_n / m_eff - (eta / (2.0 * m_eff)) ** 2)

    def time_step(self, smallest_radius: float, steps_per_contact: float) -> float:
        """dt = t_c / steps, t_c of two of the smallest grains (the shortest contact)."""
        m_eff = self.mass(smallest_radius) / 2.0
        return self.contact_time(m_eff) / steps_per_contact

    def lammps_coefficients(self, reference_radius: float) -> dict[str, float]:
        """Numbers for the deck's `pair_coeff * * hooke ...` line (named as in the deck).

        Rolling and twisting springs/dashpots follow the tangential ones (k_roll = k_t,
        gamma_roll = eta_t; twisting: 0.5 k_t R^2, 0.5 eta_t R^2 as in Marshall's model with the
        contact radius replaced by R), evaluated for two reference grains. LAMMPS' twisting
        limit mu_twist multiplies a force, so the dimensionless mu_spin becomes mu_spin * R.
        """
        m_eff = self.mass(reference_radius) / 2.0
        k_t = self.kt_ratio * self.k_n
        eta_t = self.kt_ratio * self.damping(m_eff)
        return {
            "kn": self.k_n,
            "restitution": self.restitution,
            "kt": k_t,
            "kt_ratio": self.kt_ratio,
            "mu": self.mu,
            "k_roll": k_t,
            "gamma_roll": eta_t,
            "mu_roll": self.mu_roll,
            "k_twist": 0.5 * k_t * reference_radius**2,
            "gamma_twist": 0.5 * eta_t * reference_radius**2,
            "mu_twist": self.mu_spin * reference_radius,
        }
