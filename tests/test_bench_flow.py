"""benchmarks/run.py flow cases: the effect of an approximate mode is the mean over seeds of its
value minus the exact run's for the same seed, with the standard error of that mean."""

import importlib.util
import math
from pathlib import Path

import numpy as np

spec = importlib.util.spec_from_file_location("bench_run", Path(__file__).parents[1] / "benchmarks" / "run.py")
bench = importlib.util.module_from_spec(spec)
spec.loader.exec_module(bench)


def flow(seeds, theta, sigma):
    return {"seeds": seeds, "theta": theta, "sigma_mean": sigma}


def test_effects_pair_the_runs_by_seed():
    exact = flow([1, 2, 3], [40.0, 41.0, 42.0], [1.0, 1.2, 1.4])
    # the same seeds listed in another order: pairing goes by seed, not by position
    mixed = flow([3, 1, 2], [42.5, 40.1, 41.6], [1.5, 1.0, 1.1])
    ratios = bench.flow_ratios({"flow_exact": exact, "flow_mixed": mixed, "tribo800_on": {"1": {}}})
    diffs = np.array([0.1, 0.6, 0.5])
    assert math.isclose(ratios["flow_effect_theta_mixed"], diffs.mean())
    assert math.isclose(ratios["flow_effect_theta_sem_mixed"], diffs.std(ddof=1) / math.sqrt(3))
    assert math.isclose(ratios["flow_theta_exact"], 41.0)
    assert math.isclose(ratios["flow_theta_sem_exact"], 1.0 / math.sqrt(3))
    assert math.isclose(ratios["flow_effect_sigma_mean_mixed"], np.mean([0.0, -0.1, 0.1]), abs_tol=1e-15)
    assert "flow_effect_theta_exact" not in ratios and not any("tribo800" in key for key in ratios)


def test_a_run_without_a_value_is_left_out_of_its_pair():
    exact = flow([1, 2, 3], [40.0, None, 42.0], [1.0, float("nan"), 1.4])    # nan: no interface fit
    every = flow([1, 2, 3], [41.0, 45.0, 44.0], [1.0, 1.2, None])
    ratios = bench.flow_ratios({"flow_exact": exact, "flow_every10": every})
    assert math.isclose(ratios["flow_effect_theta_every10"], 1.5)    # seeds 1 and 3 only
    assert math.isclose(ratios["flow_theta_exact"], 41.0) and math.isclose(ratios["flow_sigma_mean_exact"], 1.2)
    assert math.isclose(ratios["flow_effect_sigma_mean_every10"], 0.0, abs_tol=1e-15)    # seed 1 only
    assert math.isclose(ratios["flow_theta_sd_exact"], math.sqrt(2))
    one = bench.flow_ratios({"flow_exact": flow([1], [40.0], [1.0])})
    assert one["flow_theta_exact"] == 40.0 and math.isnan(one["flow_theta_sem_exact"])


def test_the_flow_figure_is_drawn_with_a_missing_value(tmp_path):
    runs = {"flow_exact": flow([1, 2], [40.0, 41.0], [1.0, 1.2]),
            "flow_mixed": flow([1, 2], [40.5, None], [1.1, float("nan")])}
    path = tmp_path / "latest_flow.png"
    bench.flow_figure(runs, path)
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
