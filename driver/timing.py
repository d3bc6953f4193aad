"""Durations to step counts, shared by the scenario modules."""

from __future__ import annotations


def steps(duration: float, dt: float) -> int:
    """The whole number of time steps (at least 1) closest to `duration` seconds."""
    return max(1, round(duration / dt))
