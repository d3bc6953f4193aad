"""Deck rendering: readable decks for every drum variant, no injection, strict templates."""

from __future__ import annotations

import jinja2
import pytest

from driver import drum
from driver.config import DrumParameters, build
from driver.render import lammps_number, render
from driver.run import deck_commands
from driver.scenarios import SCENARIOS


def deck_for(**overrides) -> str:
    params = build(DrumParameters, SCENARIOS["drum"].preset("cohesion2d"), overrides).resolved()
    return render(drum.TEMPLATE, drum.context(params))


def test_2d_deck_has_plane_drum_and_cohesion():
    deck = deck_for()
    assert "dimension       2" in deck and "fix             plane all enforce2d" in deck
    assert "pair_style      hybrid/overlay granular cohesion/bond" in deck
    assert "region          drum cylinder z 0 0 ${drum_radius}" in deck
    assert "vector 0 -1 0" in deck


def test_no_cohesion_uses_plain_granular():
    deck = deck_for(bond=0.0)
    assert "pair_style      granular" in deck and "cohesion/bond" not in deck


@pytest.mark.parametrize("ends", ["periodic", "frictional", "frictionless"])
def test_3d_deck_axis_along_x_with_chosen_ends(ends):
    deck = deck_for(dimension=3, n_grains=400, radius=None, fill=0.4, drum_radius=0.02, width=0.008, ends=ends)
    assert "region          drum cylinder x 0 0 ${drum_radius}" in deck and "vector 0 0 -1" in deck
    assert ("boundary        p f f" in deck) == (ends == "periodic")
    assert ("xplane" in deck) == (ends != "periodic")
    if ends == "frictionless":
        assert "linear_nohistory 0 0" in deck


@pytest.mark.parametrize("load_balance, weighted", [("atoms", False), ("time", True)])
def test_rebalancing_by_atom_counts_unless_time_asked_for(load_balance, weighted):
    rebalance = [line for line in deck_for(load_balance=load_balance).splitlines() if "rebalance" in line
                 and line.startswith("fix")]
    assert len(rebalance) == 1 and rebalance[0].endswith("weight time 1.0") == weighted


def test_deck_leaves_lammps_variables_and_parses_into_whole_commands():
    commands = deck_commands(deck_for())
    pair = [c for c in commands if c.startswith("pair_coeff") and "granular hooke" in c]
    assert len(pair) == 1 and "${kn}" in pair[0] and "damping coeff_restitution" in pair[0]
    assert [c.split()[1] for c in commands if c.startswith("run ")] == ["${settle_steps}", "${run_steps}"]


def test_numbers_only_reach_the_deck():
    assert lammps_number(3) == "3" and lammps_number(2.5e-5) == "2.5e-05"
    for bad in ("1\nrun 0", True, float("nan"), None):
        with pytest.raises((TypeError, ValueError)):
            lammps_number(bad)


def test_templates_are_strict():
    ctx = drum.context(build(DrumParameters, {}).resolved())
    del ctx["omega_rpm"]
    with pytest.raises(jinja2.UndefinedError):
        render(drum.TEMPLATE, ctx)


def test_initial_grains_do_not_overlap_and_stay_inside(tmp_path):
    import numpy as np

    for overrides in ({}, dict(dimension=3, n_grains=600, radius=None, fill=0.5, drum_radius=0.02, width=0.01)):
        params = build(DrumParameters, SCENARIOS["drum"].preset("cohesion2d"), overrides).resolved()
        path = drum.write_initial_grains(params, tmp_path)
        rows = np.loadtxt(path, skiprows=path.read_text().splitlines().index("Atoms # sphere") + 2)
        assert len(rows) == params.n_grains
        radii, xyz = rows[:, 2] / 2, rows[:, 4:7]
        section = xyz[:, :2] if params.dimension == 2 else xyz[:, 1:]
        assert np.all(np.hypot(*section.T) + radii < params.drum_radius)
        if params.dimension == 3:  # periodic images along the axis count as neighbours
            xyz = np.vstack([xyz, xyz + [params.width, 0, 0], xyz - [params.width, 0, 0]])
            radii = np.tile(radii, 3)
        from scipy.spatial import cKDTree

        pairs = cKDTree(xyz).query_pairs(2 * radii.max(), output_type="ndarray")
        gap = np.linalg.norm(xyz[pairs[:, 0]] - xyz[pairs[:, 1]], axis=1) - radii[pairs[:, 0]] - radii[pairs[:, 1]]
        assert gap.size == 0 or gap.min() > 0
