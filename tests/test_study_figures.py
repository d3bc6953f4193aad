"""Every shipped study's quick variant runs end to end (real runs, tiny sizes) and draws its plots
(studies/README.md, the figure table); the theory drawn beside them (analysis/study_theory.py)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from analysis import study_theory

REPO = Path(__file__).resolve().parents[1]
STUDIES = REPO / "studies"
# the quick cohesion study has its own test (test_study_run.py, with the Dury fit)
QUICK = {  # study file: plots its quick variant must draw
    "saturation": ["fig52_Q_abs_vs_time_by_p.png", "fig54_grain_charge_by_p.png",
                   "fig55_net_charge_by_size_vs_time_by_p.png", "fig56_net_charge_by_size_vs_p_Q_by_type.1.png"],
    "insulating_drum": ["Q_net_grains_vs_p.png"],
    "tribo_drum3d": ["vs_q_max_sigma_mean.png", "collapse_sigma_vs_bond_q.png"],
    "recoater_bond": ["sigma_mean_vs_bond.png"],
    "tube_angle": ["Q_all_vs_angle.png", "Q_cup_vs_angle.png"],
    "tube_length": ["Q_all_vs_length_factor.png"],
    "tube_qmax": ["Q_all_vs_q_max.png"],
}


def _study(path: Path, action: str, results: Path, *extra: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-P", "-m", "driver", "study", str(path), action, "--quick",
                           "--results", str(results), *extra], cwd=results.parent, capture_output=True, text=True,
                          timeout=600)


@pytest.mark.parametrize("name", sorted(QUICK))
def test_quick_variant_runs_and_plots(tmp_path, name):
    results = tmp_path / "res"
    out = _study(STUDIES / f"{name}.yaml", "run", results, "--quiet")
    assert out.returncode == 0, out.stdout + out.stderr
    out = _study(STUDIES / f"{name}.yaml", "plot", results)
    assert out.returncode == 0, out.stdout + out.stderr
    for plot in QUICK[name]:
        assert (results / "plots" / plot).stat().st_size > 5000, (plot, out.stdout)
    table = pd.read_csv(results / "results.csv")
    assert set(table["state"]) == {"complete"}
    if (table.get("scenario") == "drum").all():  # every drum run says its flow regime
        for run_id in table["run_id"]:
            summary = json.loads((results / run_id / "run" / "summary.json").read_text())
            assert summary["flow_regime"] in ("slipping", "slumping", "rolling", "cascading", "cataracting",
                                              "centrifuging", "aggregate")
            assert isinstance(summary["theta_valid"], bool)


def test_every_study_file_is_in_the_figure_table():
    readme = (STUDIES / "README.md").read_text()
    for path in STUDIES.glob("*.yaml"):
        assert f"`{path.name}`" in readme, path.name
    assert "grain_shape.yaml" in readme  # the star-grain rows, with the grain-shape option


def test_plan_of_the_whole_set_prints_each_study_and_the_total(tmp_path):
    files = sorted(str(p) for p in STUDIES.glob("*.yaml"))
    out = subprocess.run([sys.executable, "-P", "-m", "driver", "study", "plan", *files], cwd=tmp_path,
                         capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    total = [line for line in out.stdout.splitlines() if line.startswith("total")]
    assert len(total) == 1 and 0 < float(total[0].split()[-1]) <= 100  # core-hours, the budget
    assert out.stdout.count("estimated cost:") == len(files)
    bad = subprocess.run([sys.executable, "-P", "-m", "driver", "study", "run", *files[:2]], cwd=tmp_path,
                         capture_output=True, text=True, timeout=120)
    assert bad.returncode == 2 and "one study file at a time" in bad.stderr


# ----------------------------------------------------------------------------- bi-disperse counting theory

def test_small_class_bounds_follow_from_counting():
    q, small, large = 1.0, 400, 1600  # tribo-bi-like: 50 + 50 grains, 8 and 32 patches
    lo, hi = study_theory.small_net_bounds(np.array([0.3, 0.5, 0.7]), q, small, large)
    # p = 0.3: D = 600, D_S = 120, A_S = 280, A_L = 1120 -> Q_S in [120 - 280, 120 - 0]
    assert (lo[0], hi[0]) == pytest.approx((-160, 120))
    assert (lo[1], hi[1]) == pytest.approx((0, 0))  # p = 1/2: every patch saturated, D_S = A_S
    # p = 0.7: A = 600, A_S = 120, D_L = 1120, D_S = 280 -> Q_S in [0 - 120, min(280, 600) - 120]
    assert (lo[2], hi[2]) == pytest.approx((-120, 160))
    assert study_theory.small_net_sd(0.3, q, small, large) == pytest.approx(np.sqrt(0.3 / 0.7 * 320))
    assert study_theory.class_patches({"n_patches": 8, "n_grains": 100, "size_ratio": 2.0}) == (400, 1600)


@pytest.mark.mpi
def test_bidisperse_run_stays_within_the_counting_bounds(finished_run):
    """A real bi-disperse run (tribo-bi, charging only): Q_S + Q_L = 0, |Q|_S + |Q|_L = |Q|, and Q_S
    within the counting bounds of its realised donor and acceptor counts at its |Q| (docs/model.md)."""
    from analysis.charge import PatchState, open_patches, read_charge_log

    run = finished_run("bidisperse", ["drum", "--preset", "tribo-bi", "--set", "coulomb=false",
                                      "--set", "settle_time=0.2", "--set", "run_time=0.8",
                                      "--set", "transient_time=0.2", "--set", "dump_interval=0.1"])
    params = json.loads((run / "params.json").read_text())
    log = read_charge_log(run, params).iloc[-1]
    patches = PatchState(open_patches(run, params), params).run().results.patches
    counts = {t: (int(patches.donor[patches.types == t].sum()),
                  int(np.isfinite(patches.charges[patches.types == t]).sum())) for t in (1, 2)}
    d_s, d_l = counts[1][0], counts[2][0]
    a_s, a_l = counts[1][1] - d_s, counts[2][1] - d_l
    assert log["Q_net_type1"] == pytest.approx(-log["Q_net_type2"], abs=1e-21)
    assert log["Q_abs_type1"] + log["Q_abs_type2"] == pytest.approx(log["Q_abs"], rel=1e-12)
    assert log["Q_abs"] > 0.1 * study_theory.saturation_charge(params["p"], params["q_max"], counts[1][1] + counts[2][1])
    lo, hi = study_theory.small_net_bounds_from_counts(log["Q_abs"] / 2, params["q_max"], d_s, a_s, d_l, a_l)
    tol = 1e-3 * params["dq"]
    assert lo - tol <= log["Q_net_type1"] <= hi + tol
    # small grains' net charge: their patches' sum (the per-type log and the final patches agree)
    assert np.nansum(patches.charges[patches.types == 1]) == pytest.approx(log["Q_net_type1"], abs=1e-20)


def test_points_whose_bed_does_not_flow_are_marked_on_angle_plots():
    from analysis.study_plots import result_figure

    rows = []
    for k, (omega, theta, valid, regime) in enumerate([(10, 30.0, True, "rolling"), (30, 33.0, True, "rolling"),
                                                       (50, 6.9, False, "aggregate")]):
        for rep in range(2):
            rows.append({"point_id": f"p{k}", "omega_rpm": omega, "theta": theta + rep, "Q_net": 1e-9,
                         "theta_valid": valid if rep == 0 else True, "flow_regime": regime if rep == 0 else "rolling"})
    table = pd.DataFrame(rows)
    fig = result_figure(table, "omega_rpm", "theta", [], {}, title="t")
    crosses = [c for c in fig.axes[0].collections if c.get_label().startswith("bed not flowing")]
    assert len(crosses) == 1 and crosses[0].get_offsets().tolist() == [[50.0, 7.4]]
    assert "aggregate" in crosses[0].get_label()
    other = result_figure(table, "omega_rpm", "Q_net", [], {}, title="t")  # not an angle: nothing marked
    assert not [c for c in other.axes[0].collections if c.get_label().startswith("bed not flowing")]


def test_panels_by_draws_one_panel_per_value_with_its_own_x():
    """figures: panels_by (one panel per value, its own x) and by (one figure per value), e.g. the
    three charging models side by side (studies/charging_models.yaml)."""
    from analysis.study_plots import panel_figures
    from driver.study.spec import FigureSpec

    rows = []
    for wall, types in (("none", 2), ("insulating", 1)):
        for model, xs in (("patch", [0.3, 0.7]), ("condenser", [-0.2, 0.2]), ("trapped", [3e5, 3e6])):
            for k, x in enumerate(xs):
                for rep in range(2):
                    rows.append({"point_id": f"{wall}{model}{k}", "wall": wall, "charging": model,
                                 "charging_parameter": x, "Q_net_type1": (k - 0.5 + rep) * 1e-9,
                                 "Q_net_type2": -(k - 0.5) * 1e-9 if types == 2 else np.nan})
    spec = FigureSpec(x="charging_parameter", y=["Q_net_type1", "Q_net_type2"], panels_by="charging", by="wall",
                      name="net", panel_x_labels={"trapped": "rho_H (1/m^2)"})
    out = dict((name, fig) for fig, name in panel_figures(pd.DataFrame(rows), spec, {}, "t"))
    assert sorted(out) == ["net_wall_insulating.png", "net_wall_none.png"]
    axes = out["net_wall_none.png"].axes
    assert [ax.get_title() for ax in axes] == ["charging = condenser", "charging = patch", "charging = trapped"]
    patch = axes[1].get_lines()
    means = [line.get_ydata() for line in patch if line.get_marker() == "o"]
    assert len(means) == 2 and np.allclose(means[0], [0.0, 1.0]) and np.allclose(means[1], [0.5, -0.5])  # nC
    assert np.allclose(axes[2].get_lines()[0].get_xdata(), [3e5, 3e6])    # each panel its own parameter
    assert [ax.get_xlabel() for ax in axes] == ["charging_parameter", "charging_parameter", "rho_H (1/m^2)"]
    # the mono-disperse drum has no type 2: one curve per panel
    assert all(len([ln for ln in ax.get_lines() if ln.get_marker() == "o"]) == 1
               for ax in out["net_wall_insulating.png"].axes)
    with pytest.raises(ValueError, match="needs panels_by"):
        FigureSpec(x="a", y=["b"], by="wall")
