"""Beds of a few grains, through the real command line on one rank.

A drum bed too shallow for a free surface (less than one grain layer at the centre, or a surface
that does not span the central half of the drum where the angle is fitted) is refused before the
run (driver/config.py DrumParameters.check_analysable; the cases are in test_bad_input.py); the
fewest grains the message names make a bed that runs and is analysed. A bed that small simulated
anyway (`--no-analysis`, then `analyze`) is analysed without a crash: what it cannot give is null
in summary.json with the reason in `missing`, and every plot is drawn. The tube and the recoater
analyse one or two grains.
"""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest

SHORT = ["--set", "run_time=0.4", "--set", "transient_time=0.1", "--set", "settle_time=0.05",
         "--set", "dump_interval=0.05", "--quiet"]
DRUM_PLOTS = ("snapshot.png", "interface.png", "sigma.png", "velocity_profile.png")


def summary_of(folder: Path) -> dict:
    return json.loads((folder / "summary.json").read_text())


def assert_plots(folder: Path, names) -> None:
    for name in names:
        assert (folder / name).stat().st_size > 5000, name


@pytest.mark.parametrize("args, missing", [
    # 3 disks in the 2D drum: no grain in the velocity profile's slab (the plot crashed on the empty profile)
    (["--preset", "cohesion2d", "--set", "n_grains=3"], ["velocity_cells", "sigma_mean"]),
    # 2 spheres in tribo-mono's drum: one half of the central region is empty (the fit of theta_bottom raised)
    (["--set", "n_grains=2"], ["theta_bottom", "delta_theta", "sigma_mean"]),
], ids=["2d-3-grains", "tribo-mono-2-grains"])
def test_a_bed_too_small_for_a_free_surface_is_analysed_with_plots_and_reasons(driver_cli, tmp_path, args, missing):
    proc = driver_cli("drum", *args, *SHORT, "--out", "run")
    assert proc.returncode == 2 and "too shallow a bed for a free surface" in proc.stderr, proc.stderr  # refused, analysed
    proc = driver_cli("drum", *args, *SHORT, "--no-analysis", "--out", "run")
    assert proc.returncode == 0, proc.stderr
    proc = driver_cli("analyze", "run")
    assert proc.returncode == 0 and "Traceback" not in proc.stderr, proc.stdout + proc.stderr
    folder = tmp_path / "run"
    summary = summary_of(folder)
    assert json.loads((folder / "status.json").read_text())["state"] == "complete"
    assert_plots(folder, DRUM_PLOTS)
    assert summary["theta"] is not None  # what the bed allows is still measured
    for name in missing:
        assert name in summary["missing"] and summary["missing"][name], (name, summary["missing"])
        assert summary[name] in (None, 0), (name, summary[name])


@pytest.mark.parametrize("args", [["--preset", "cohesion2d", "--set", "n_grains=10"], ["--set", "n_grains=1"]],
                         ids=["2d-10-grains", "tribo-mono-1-grain"])
def test_the_fewest_grains_the_refusal_names_run_and_are_analysed(driver_cli, tmp_path, args):
    proc = driver_cli("drum", *args, *SHORT, "--out", "run")
    assert proc.returncode == 2 and proc.stderr.count("\n") == 1, proc.stderr
    fewest = int(re.search(r"n_grains >= (\d+) grains of this radius", proc.stderr).group(1))
    proc = driver_cli("drum", *args[:-1], f"n_grains={fewest}", *SHORT, "--out", "run")
    assert proc.returncode == 0, proc.stderr
    summary = summary_of(tmp_path / "run")
    assert summary["n_grains"] == fewest and summary["theta"] is not None and summary["missing"] == {}, summary
    assert_plots(tmp_path / "run", DRUM_PLOTS)
    proc = driver_cli("drum", *args[:-1], f"n_grains={fewest - 1}", *SHORT, "--out", "fewer")
    assert proc.returncode == 2 and "too shallow a bed for a free surface" in proc.stderr, proc.stderr


@pytest.mark.parametrize("args, plots", [
    (["tube", "--set", "n_grains=1", "--set", "time_limit=0.2"], ("final.png", "charge_time.png")),
    (["tube", "--set", "n_grains=2", "--set", "time_limit=0.2"], ("final.png", "charge_time.png")),
    (["recoater", "--set", "heap_grains=1"], ("bed.png", "sigma.png")),
], ids=["tube-1", "tube-2", "recoater-1"])
def test_the_tube_and_the_recoater_analyse_one_or_two_grains(driver_cli, tmp_path, args, plots):
    proc = driver_cli(*args, "--quiet", "--out", "run")
    assert proc.returncode == 0, proc.stderr
    assert json.loads((tmp_path / "run" / "status.json").read_text())["state"] == "complete"
    assert_plots(tmp_path / "run", plots)
