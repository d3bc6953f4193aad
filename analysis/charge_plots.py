"""Plots of the charge analysis: |Q|(t) and net charge per type with the theory, the histogram of
grain charges, and a snapshot of the grains with their donor (red) and acceptor (blue) patches."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import numpy as np  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402

NANO = 1e9  # plots in nC
TYPE_NAMES = {1: "small", 2: "large"}


def _type_label(t: int, params: dict) -> str:
    return f"type {t} ({TYPE_NAMES[t]})" if params.get("bidisperse") else "all grains"


def charge_vs_time(log, params: dict, summary: dict):
    fig = Figure(figsize=(7, 6.5))  # not pyplot: nothing stays open after the figure is saved
    top, bottom = fig.subplots(2, 1, sharex=True)
    t = log["time"].to_numpy()
    top.plot(t, log["Q_abs"] * NANO, color="k", label="|Q| = sum of |q| over all patches")
    top.axhline(summary["Q_transferred_theory"] * NANO, color="tab:red", ls="--",
                label=r"theory $|Q|_\infty = q_{max}\,(\sum n)\,2\min(p,1-p)$")
    if np.isfinite(summary["saturation_time"]):
        top.axvline(summary["saturation_time"], color="gray", ls=":",
                    label=f"95 % of final |Q| at t = {summary['saturation_time']:.2f} s")
    top.set_ylabel("transferred charge |Q| (nC)")
    top.set_title(f"Tribocharging: p = {params['p']:g}, q_max = {params['q_max'] * NANO:.3g} nC, "
                  f"{params['n_grains']} grains")
    top.legend(fontsize=8, loc="lower right")
    for k in range(1, 3) if params.get("bidisperse") else ():
        bottom.plot(t, log[f"Q_net_type{k}"] * NANO, label=f"net charge, {_type_label(k, params)}")
    bottom.plot(t, log["Q_net"] * NANO, color="k", lw=0.8, label="net charge, all grains")
    bottom.axhline(0.0, color="tab:red", ls="--", lw=1, label="theory: total stays 0 (grain-grain transfers)")
    bottom.set_xlabel("time t (s)")
    bottom.set_ylabel("net charge Q (nC)")
    bottom.legend(fontsize=8)
    fig.tight_layout()
    return fig


def grain_charge_histogram(patches, params: dict):
    q = patches.net * NANO
    return charge_histogram(q, patches.types, params, "grain net charge Q_i (nC)",
                            f"Grain charges at the end of the run (mean {q.mean():.3g} nC, std {q.std():.3g} nC)")


def charge_histogram(q, types, params: dict, xlabel: str, title: str):
    """Histogram of grain charges q (nC), one colour per atom type."""
    fig = Figure(figsize=(6.5, 4.2))
    ax = fig.subplots()
    span = max(np.abs(q).max(), 1e-12)
    bins = np.linspace(-span, span, 31)
    for t in np.unique(types):
        ax.hist(q[types == t], bins=bins, alpha=0.6, label=_type_label(int(t), params))
    ax.axvline(0, color="k", lw=0.8)
    ax.set_xlabel(xlabel)
    ax.set_ylabel("number of grains")
    ax.set_title(title)
    ax.legend(fontsize=8)
    fig.tight_layout()
    return fig


def patch_snapshot(patches, params: dict, step: int = 0):
    """Cross-section: grains coloured by net charge; their patches on the visible side as dots,
    red for donors and blue for acceptors, the dot size growing with |q| (plots.grain_picture)."""
    from .plots import charge_colouring, grain_picture

    fig, ax = grain_picture(patches.centres, patches.radii, charge_colouring(patches.net), params, step,
                            "Grains (colour: net charge) and their patches at the end\n(dot size: |q| / q_max)",
                            patches=patches)
    ax.legend(loc="upper left", fontsize=8)
    return fig


MODEL_NAMES = {"condenser": "condenser (work functions)", "trapped": "trapped electrons"}


def model_charge_vs_time(log, params: dict, summary: dict):
    """|Q| and the net charge per type against time for a one-charge-per-grain model, with the
    model's saturation value (or its bound) where it has one (analysis/charge_models.py)."""
    fig = Figure(figsize=(7, 6.5))
    top, bottom = fig.subplots(2, 1, sharex=True)
    t = log["time"].to_numpy()
    top.plot(t, log["Q_abs"] * NANO, color="k", label="|Q| = sum of |q| over all grains")
    if summary.get("Q_transferred_theory") is not None:
        label = (r"theory: every grain at $q = R\,(\phi_w-\phi)/(e\,k_e)$" if params["charging"] == "condenser"
                 and params.get("wall", "none") != "none" else "theory: one material never charges")
        top.axhline(summary["Q_transferred_theory"] * NANO, color="tab:red", ls="--", label=label)
    if summary.get("Q_transferred_bound") is not None:
        top.axhline(summary["Q_transferred_bound"] * NANO, color="tab:red", ls=":",
                    label=r"bound: $|q_i| \leq e_q N_{H,i}(0)$")
    top.set_ylabel("transferred charge |Q| (nC)")
    top.set_title(f"Charging model: {MODEL_NAMES[params['charging']]}, {params['n_grains']} grains")
    top.legend(fontsize=8, loc="lower right")
    for k in range(1, 3) if params.get("bidisperse") else ():
        bottom.plot(t, log[f"Q_net_type{k}"] * NANO, label=f"net charge, {_type_label(k, params)}")
    bottom.plot(t, log["Q_net"] * NANO, color="k", lw=0.8, label="net charge, all grains")
    if params.get("wall", "none") == "none" or params["charging"] == "trapped":
        bottom.axhline(0.0, color="tab:red", ls="--", lw=1, label="theory: total stays 0 (grain-grain transfers)")
    bottom.set_xlabel("time t (s)")
    bottom.set_ylabel("net charge Q (nC)")
    bottom.legend(fontsize=8)
    fig.tight_layout()
    return fig


def model_charge_histogram(grains: dict, params: dict):
    return charge_histogram(grains["q"] * NANO, grains["types"], params, "grain charge q_i (nC)",
                            f"Grain charges at the end ({MODEL_NAMES[params['charging']]})")
