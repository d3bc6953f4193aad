"""Tribocharging of star clumps (docs/grain_shape.md, "Tribocharging"; docs/fix_tribo_patch.md,
"Clumps"): patches on the clumps' spheres, moved by fix rigid/small. The spheres of one star never
charge each other nor feel each other's patch forces, a patch stays fixed in its body's frame, and
a real star bed with tribo = true conserves charge and reports the charge per star on 1 and 2 ranks."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from driver import star
from tribo_common import COL_KEY, COL_PATCH0, COL_QUAT, VEC_ABSQ, VEC_NETQ, VEC_NTRANSFER, generate

R_EQ = 1e-3    # m, the stars' equivalent radius
NPATCH, SEED, DQ, CAP = 8, 3, 4e-11, 10


def _clumps(tmp_path, positions, angles, omegas, velocities, *, exclude=True, presaturate=False, coulomb=True,
            steps=2000):
    """Stars (R/R_0 = 1.5, 8 spikes) as fix rigid/small clumps with fix tribo/patch (rule every-step:
    a pair in contact would transfer at every step) and pair coul/patch, no gravity; each star turns
    at omegas[g] (rad/s) and moves at velocities[g]. Returns the open LAMMPS instance after `steps`
    steps of 1e-6 s (coulomb = False: charging only, pair granular alone)."""
    from driver.datafile import write_clump_data
    from driver.lammps_env import new_lammps

    clump = star.star_clump(1.5, 8)
    n = len(positions)
    box = ((-0.01, 0.01), (-0.01, 0.01), (-0.002, 0.002))
    write_clump_data(tmp_path / "stars.data", box=box, positions=np.asarray(positions, float),
                     angles=np.asarray(angles, float), radii=np.full(n, R_EQ), offsets=clump.offsets,
                     sphere_radii=clump.radii, density=2500.0, title="stars", charge=True)
    # every sphere's velocity that of its body: v = v_g + omega_g x (x - x_g)
    k = clump.n_spheres
    lines = ["units si", "dimension 2", "atom_style hybrid sphere charge", "boundary f f p", "atom_modify map array",
             "fix ids all property/atom mol ghost yes", f"read_data {tmp_path / 'stars.data'} fix ids NULL Molecules",
             "comm_modify vel yes cutoff 0.005",
             *(["pair_style hybrid/overlay granular coul/patch tp",
                "pair_coeff * * granular hooke 200 0.7 tangential linear_history 57 0.28 0.6 damping coeff_restitution",
                "pair_coeff * * coul/patch"] if coulomb else
               ["pair_style granular",
                "pair_coeff * * hooke 200 0.7 tangential linear_history 57 0.28 0.6 damping coeff_restitution"]),
             *(["neigh_modify exclude molecule/intra all"] if exclude else []),
             f"fix tp all tribo/patch npatch {NPATCH} p 0.5 dq {DQ} qmax_count {CAP} seed {SEED} rule every-step "
             f"presaturate {'yes' if presaturate else 'no'} electrostatics {'yes' if coulomb else 'no'}"]
    for g in range(n):
        first, last = g * k + 1, (g + 1) * k
        x0, y0 = positions[g][0], positions[g][1]
        lines += [f"group s{g} id {first}:{last}",
                  f"variable vx{g} atom {velocities[g][0]}-({omegas[g]})*(y-({y0}))",
                  f"variable vy{g} atom {velocities[g][1]}+({omegas[g]})*(x-({x0}))",
                  f"velocity s{g} set v_vx{g} v_vy{g} 0.0",
                  f"set group s{g} omega 0.0 0.0 {omegas[g]}"]    # the spheres' own spin too: the body's
    lines += ["fix rigid all rigid/small molecule", "fix plane all enforce2d", "timestep 1e-6",
              *(["compute coul all pair coul/patch"] if coulomb else []), "thermo_style custom step f_tp[1] f_tp[2] f_tp[3]",
              f"run {steps}"]
    lmp = new_lammps()
    for line in lines:
        lmp.command(line)
    return lmp


def _per_atom(lmp):
    """(ids, mol, x (n, 3), fix tribo/patch's per-atom array) of this rank's atoms, in ID order."""
    n = lmp.extract_global("nlocal")
    ids = np.array(lmp.numpy.extract_atom("id")[:n])
    order = np.argsort(ids)
    mol = np.array(lmp.numpy.extract_atom("molecule")[:n])[order]
    x = np.array(lmp.numpy.extract_atom("x")[:n], dtype=float)[order]
    out = np.array(lmp.numpy.extract_fix("tp", 1, 2)[:n], dtype=float)[order]
    return ids[order], mol, x, out


def _patch_angle(out):
    """The 2D patch frame's angle of each sphere: its quaternion is a turn about z."""
    q = out[:, COL_QUAT.start:COL_QUAT.stop]
    assert np.allclose(q[:, 1:3], 0.0)
    return 2.0 * np.arctan2(q[:, 3], q[:, 0])


def _body_angle(x, mol):
    """Each sphere's body angle: the direction from its star's centre (the mean of its spheres: the
    star is symmetric) to the star's first off-centre sphere, an angle of the clump's own frame."""
    angles = np.empty(len(mol))
    for m in np.unique(mol):
        rows = np.flatnonzero(mol == m)
        centre = x[rows].mean(axis=0)
        d = x[rows[1]] - centre
        angles[rows] = math.atan2(d[1], d[0])
    return angles


def _wrapped(a):
    return (a + math.pi) % (2 * math.pi) - math.pi


def test_a_spinning_isolated_star_never_charges_itself_and_its_patches_turn_with_it(tmp_path):
    """Its overlapping spheres touch at every step; with molecule IDs they never transfer. After
    2000 steps at 800 rad/s (1.6 rad, a quarter spike more than a quarter turn) every sphere's
    patch frame has turned exactly as the body."""
    lmp = _clumps(tmp_path, [(0.0, 0.0, 0.0)], [0.3], [800.0], [(0.0, 0.0)], steps=0)
    ids, mol, x0, out0 = _per_atom(lmp)
    start = _wrapped(_patch_angle(out0) - _body_angle(x0, mol))
    lmp.command("run 2000")
    _, _, x1, out1 = _per_atom(lmp)
    assert lmp.extract_fix("tp", 0, 1, VEC_NTRANSFER) == 0.0
    assert lmp.extract_fix("tp", 0, 1, VEC_ABSQ) == 0.0
    turned = _wrapped(_body_angle(x1, mol) - _body_angle(x0, mol))
    assert turned == pytest.approx(_wrapped(1.6), abs=1e-6)
    assert np.allclose(_wrapped(_patch_angle(out1) - _body_angle(x1, mol) - start), 0.0, atol=1e-6)    # measured: 4e-8 rad after 1.6 rad
    lmp.close()


@pytest.mark.parametrize("exclude", [True, False])
def test_no_patch_forces_between_the_spheres_of_one_star(tmp_path, exclude):
    """A star with saturated patches: pair coul/patch's energy is 0 with the deck's molecule
    exclusion (its half list is LAMMPS' own, built with the exclusion), and not without it (the
    test can fail)."""
    lmp = _clumps(tmp_path, [(0.0, 0.0, 0.0)], [0.3], [0.0], [(0.0, 0.0)], exclude=exclude, presaturate=True,
                  steps=0)
    energy = lmp.numpy.extract_compute("coul", 0, 0)
    assert lmp.extract_fix("tp", 0, 1, VEC_ABSQ) > 0.0
    if exclude:
        assert energy == 0.0
    else:
        assert abs(energy) > 0.0
    lmp.close()


def test_two_colliding_stars_charge_each_other_only_and_keep_their_patch_frames(tmp_path):
    """Two stars thrown at each other off-centre (they spin up in the collision): transfers happen,
    the two bodies' net charges are opposite (conservation), every patch charge has its kind's sign
    within the cap, and each sphere's patch frame stays fixed in its body's frame."""
    positions = [(-1.4 * R_EQ, 0.0, 0.0), (1.4 * R_EQ, 0.4 * R_EQ, 0.0)]    # tips 1.22 R_EQ out: apart
    lmp = _clumps(tmp_path, positions, [0.0, 0.2], [0.0, 0.0], [(0.5, 0.0), (-0.5, 0.0)], coulomb=False, steps=0)
    _, mol, x0, out0 = _per_atom(lmp)
    start = _wrapped(_patch_angle(out0) - _body_angle(x0, mol))
    lmp.command("run 6000")
    ids, mol, x1, out1 = _per_atom(lmp)
    transfers = lmp.extract_fix("tp", 0, 1, VEC_NTRANSFER)
    assert transfers > 0
    assert lmp.extract_fix("tp", 0, 1, VEC_NETQ) == pytest.approx(0.0, abs=1e-3 * DQ)
    q_body = np.array([out1[mol == m, 0].sum() for m in (1, 2)])
    assert q_body[0] == pytest.approx(-q_body[1], abs=1e-3 * DQ) and abs(q_body[0]) >= DQ * 0.999
    patches = out1[:, COL_PATCH0:COL_PATCH0 + NPATCH]
    for row in range(len(ids)):
        donor = generate(SEED, int(out1[row, COL_KEY]), NPATCH, dim=2, p=0.5)[2].astype(bool)
        assert np.all(np.where(donor, patches[row] >= 0, patches[row] <= 0))
        assert np.all(np.abs(patches[row]) <= CAP * DQ * (1 + 1e-9))
    spun = _wrapped(_body_angle(x1, mol) - _body_angle(x0, mol))
    assert np.abs(spun).max() > 1e-3    # the collision turned the stars
    assert np.allclose(_wrapped(_patch_angle(out1) - _body_angle(x1, mol) - start), 0.0, atol=1e-6)
    lmp.close()


@pytest.mark.mpi
@pytest.mark.parametrize("ranks", [1, 2])
def test_a_charged_star_bed_conserves_charge_and_reports_the_charge_per_star(star_beds, ranks):
    """conftest.star_beds: 24 stars of R/R_0 = 1.5 with tribo = true, coulomb = false."""
    run = star_beds[ranks]
    summary = json.loads((run / "summary.json").read_text())
    params = json.loads((run / "params.json").read_text())
    dq = float(params["dq"])
    assert summary["n_transfers"] > 0 and summary["Q_transferred"] > 0
    assert summary["patch_sign_violations"] == 0
    assert summary["Q_net"] == pytest.approx(0.0, abs=1e-3 * dq)
    assert summary["n_bodies"] == 24
    assert summary["body_charge_sum"] == pytest.approx(0.0, abs=1e-3 * dq)
    assert summary["body_charge_max_abs"] > 0
    assert math.isfinite(summary["theta"]) and math.isfinite(summary["dilatancy"])
    for plot in ("charge_time.png", "charge_histogram.png", "patches.png", "snapshot.png"):
        assert (run / plot).stat().st_size > 5_000, plot


@pytest.mark.mpi
def test_the_charged_star_bed_transfers_alike_on_1_and_2_ranks(star_beds):
    """The same bed on 1 and 2 ranks: the charge log agrees exactly until the trajectories part
    (the ranks sum contact forces in another order), and the final totals agree within 20 %."""
    import pandas as pd

    logs = [pd.read_csv(star_beds[r] / "charge.dat", sep=r"\s+", comment="#", header=None) for r in (1, 2)]
    first_transfer = int(np.argmax(logs[0][3].to_numpy() > 0))
    assert logs[0][3].iloc[-1] > 0 and first_transfer > 0
    # the first row with transfers (contacts of the settling bed) agrees exactly
    assert logs[0].iloc[first_transfer].tolist() == logs[1].iloc[first_transfer].tolist()
    s1, s2 = (json.loads((star_beds[r] / "summary.json").read_text()) for r in (1, 2))
    assert s1["Q_transferred"] == pytest.approx(s2["Q_transferred"], rel=0.2)
