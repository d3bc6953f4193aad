"""Tribocharging in the drum: decks, presets, and a real short run with its charge analysis."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from driver import drum
from driver.config import DrumParameters, build
from driver.render import render
from driver.scenarios import SCENARIOS


def preset(name: str, **overrides) -> DrumParameters:
    return build(DrumParameters, SCENARIOS["drum"].preset(name), overrides).resolved()


def deck(name: str, **overrides) -> str:
    return render(drum.TEMPLATE, drum.context(preset(name, **overrides)))


def test_tribocharging_is_the_default_drum():
    assert SCENARIOS["drum"].default_preset == "tribo-mono"


def test_tribo_mono_is_the_specified_drum():
    p = preset("tribo-mono")
    d = 2 * p.radius
    assert (p.dimension, p.n_grains, p.n_patches, p.p, p.polydispersity) == (3, 100, 8, 0.5, 0.0)
    assert p.drum_radius == pytest.approx(5 * d) and p.width == pytest.approx(10 / 3 * d)
    assert p.omega == pytest.approx(2 * math.pi) and (p.dq, p.q_max) == (4e-11, 4e-10)


def test_tribo_bi_and_flow_presets():
    """The presets' parameters; that their decks run is tests/test_presets_run.py, that the decks'
    patch counts (8 and 32, constant patch area) are these tests/test_deck_values.py."""
    from driver.tribo import patch_counts

    bi = preset("tribo-bi")
    assert bi.bidisperse and bi.size_ratio == 2 and bi.p == 0.3
    assert patch_counts(bi) == {1: 8, 2: 32}
    assert "npatch/type 1 ${n_patches} npatch/type 2 ${n_patches_2}" in deck("tribo-bi")  # one keyword per type
    flow = preset("tribo-flow")
    assert (flow.n_grains, flow.n_patches, flow.omega_rpm, flow.q_max, flow.p) == (800, 8, 30.0, 1.8e-10, 0.5)
    assert flow.fill == 0.5


def test_tribo_deck_has_charge_style_fix_pair_and_outputs():
    text = deck("tribo-mono")
    assert "atom_style      hybrid sphere charge" in text
    assert "fix             tribo all tribo/patch npatch ${n_patches} p ${p} dq ${dq} qmax_count ${qmax_count}" in text
    assert "variable        n_patches      equal 8 " in text
    assert "electrostatics yes" in text and "rule onset" in text and "seed ${patch_seed}" in text
    assert "pair_style      hybrid/overlay granular coul/patch tribo cutoff hard rcut/diameter 1" in text
    assert "pair_coeff      * * coul/patch" in text
    assert "f_tribo[*] file charge.dat" in text and "write_dump      all custom patches.lammpstrj" in text
    assert "radius x y z vx vy vz q" in text


def test_options_reach_the_deck():
    text = deck("tribo-mono", coulomb=False, transfer_rule="every-step", bond=1.0)
    assert "coul/patch" not in text and "electrostatics no" in text and "rule every-step" in text
    assert "pair_style      hybrid/overlay granular cohesion/bond\n" in text
    assert "cutoff screened 0.004" in deck("tribo-mono", screening="yukawa", debye_length=1.0)
    assert "cutoff shifted rcut/diameter 1.5" in deck("tribo-mono", screening="shifted", coulomb_cutoff=1.5)


def test_precision_option_reaches_the_deck():
    assert "soften/radius 0.5 every ${coulomb_every}\n" in deck("tribo-mono")    # double: the default
    assert "soften/radius 0.5 every ${coulomb_every} precision mixed\n" in deck("tribo-mono", coulomb_precision="mixed")


def test_multirate_option_reaches_the_deck_with_its_error_output():
    exact = deck("tribo-mono")
    assert "soften/radius 0.5 every ${coulomb_every}\n" in exact and "coul_multirate" not in exact
    assert "variable        coulomb_every  equal 1 " in exact
    text = deck("tribo-mono", coulomb_every=10)
    assert "coul/patch tribo cutoff hard rcut/diameter 1 soften/radius 0.5 every ${coulomb_every}\n" in text
    assert "variable        coulomb_every  equal 10 " in text
    assert "compute         coul_multirate all pair coul/patch" in text
    assert "c_coul_multirate[1*5] file coulomb_multirate.dat" in text    # (not [6], the list builds)
    # the compute exists before thermo_style names it (LAMMPS checks at thermo_style)
    assert text.index("compute         coul_multirate") < text.index("thermo_style")


def test_multirate_period_must_be_positive(driver_cli, rejected, tmp_path):
    rejected(driver_cli("drum", "--set", "coulomb_every=0", "--out", "x"), "coulomb_every", tmp_path / "x")


def test_q_max_must_be_a_multiple_of_dq():
    from driver.config import ConfigError

    with pytest.raises(ConfigError, match="q_max = 1e-10: must be a whole multiple"):
        preset("tribo-mono", q_max=1e-10, dq=3e-11)


def test_saturation_theory_and_time():
    from analysis.charge import is_saturated, saturation_time, theory_saturation
    from driver.tribo import saturation_charge

    params = {"n_patches": 8, "q_max": 4e-10, "p": 0.2, "bidisperse": False}
    assert theory_saturation(params, np.ones(100)) == pytest.approx(4e-10 * 100 * 8 * 0.4)
    assert saturation_charge(4e-10, 0.8, 800) == pytest.approx(4e-10 * 800 * 0.4)
    bi = {"n_patches": 8, "q_max": 1.0, "p": 0.7, "bidisperse": True, "size_ratio": 2.0}
    assert theory_saturation(bi, np.array([1, 2, 2])) == pytest.approx((8 + 32 + 32) * 0.6)
    t = np.linspace(0, 10, 1001)
    q = 1 - np.exp(-t / 2.0)  # saturates at 95 % of the final value at 2 ln(20 (1 - e^-5)) / ...
    expected = -2.0 * np.log(1 - 0.95 * q[-1])
    assert saturation_time(t, q) == pytest.approx(expected, abs=0.011)
    assert is_saturated(t, q) and not is_saturated(t, t)


def test_quaternion_rotation_matches_an_independent_matrix():
    from analysis.charge import rotate

    rng = np.random.default_rng(3)
    q = rng.normal(size=(5, 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    v = rng.normal(size=(5, 7, 3))
    for i in range(5):
        w, x, y, z = q[i]
        m = np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                      [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                      [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])
        assert np.allclose(rotate(q[i:i + 1], v[i:i + 1])[0], v[i] @ m.T)


SHORT_TRIBO = ["--preset", "tribo-mono", "--set", "settle_time=0.2", "--set", "run_time=1.2",
               "--set", "transient_time=0.3", "--set", "dump_interval=0.05"]


@pytest.fixture(scope="module")
def tribo_run(finished_run):
    return finished_run("tribo", ["drum", *SHORT_TRIBO])


@pytest.mark.mpi
def test_tribo_run_summary_has_the_charge_results(tribo_run):
    summary = json.loads((tribo_run / "summary.json").read_text())
    params = json.loads((tribo_run / "params.json").read_text())
    theory = params["q_max"] * params["n_grains"] * params["n_patches"] * 2 * min(params["p"], 1 - params["p"])
    assert summary["Q_transferred_theory"] == pytest.approx(theory)
    assert 0 < summary["Q_transferred"] <= theory * (1 + 1e-12)
    assert summary["Q_net"] == 0.0 and summary["Q_by_type"] == {"1": 0.0}  # grain-grain charging conserves
    assert summary["patch_sign_violations"] == 0
    assert summary["patch_charge_max_abs"] <= params["q_max"] * (1 + 1e-12)
    assert 0 < summary["saturation_time"] <= params["settle_time"] + params["run_time"]
    # each transfer adds dq to a donor and -dq to an acceptor, and no patch ever changes sign
    assert summary["Q_transferred"] == pytest.approx(2 * params["dq"] * summary["n_transfers"], rel=1e-9)
    for name in ("charge_time.png", "charge_histogram.png", "patches.png", "snapshot.png"):
        assert (tribo_run / name).is_file()


@pytest.mark.mpi
def test_tribo_run_final_patch_charges_add_up_to_the_grain_charges(tribo_run):
    from analysis.charge import PatchState, open_patches

    params = json.loads((tribo_run / "params.json").read_text())
    state = PatchState(open_patches(tribo_run, params), params).run()
    patches = state.results.patches
    assert np.allclose(np.nansum(patches.charges, axis=1), patches.net, atol=1e-22)
    # every patch point lies on its grain's surface
    r = np.linalg.norm(patches.positions - patches.centres[:, None, :], axis=2)
    assert np.allclose(r, patches.radii[:, None])
    assert np.nansum(patches.charges) == pytest.approx(0.0, abs=1e-20)
