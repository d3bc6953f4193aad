"""fix tribo/wall: charged container walls (docs/model.md, "Charged walls"; docs/fix_tribo_wall.md).

Sign rule in a small insulating drum, exact charge bookkeeping of insulating walls, grounded
walls hold no charge, image-charge forces on a flat cap and on the cylinder, cut-off, the same
transfers on 1 and 2 ranks, restarts keep the wall state, clear errors for bad input.
"""

from __future__ import annotations

import json
import re

import numpy as np
import pytest

from tribo_common import COL_PATCH0, COL_QUAT, generate, quat_to_matrix
from wall_common import (DRUM_R, GRAN, KE_SI, W_AREA, W_FX, W_NCONTACT, W_NPATCH, W_NTRANSFER, W_QGRAIN,
                         W_QSUM, W_QWALL, check_flat_image_force, drum_deck, image_expectation, on_1_and_2_ranks, patch_below_wall,
                         patch_state, single_grain_deck, wvec)


# ------------------------------------------------------------- sign rule and bookkeeping

@pytest.mark.parametrize("p,pD,sign", [(0.0, 1.0, -1), (1.0, 0.0, 1), (0.2, 0.8, -1), (0.8, 0.2, 1),
                                       (0.0, 0.0, 0), (1.0, 1.0, 0)])
def test_sign_rule_insulating_drum(lmp, p, pD, sign):
    lmp.commands_string(drum_deck(p=p, pD=pD))
    contacts = 0
    for _ in range(6):
        lmp.command("run 500")
        contacts += wvec(lmp, W_NCONTACT)
        # insulating wall: grain + wall charge is exactly 0 (integer counts), at every check
        assert wvec(lmp, W_QSUM) == 0.0
        assert wvec(lmp, W_QWALL) == -wvec(lmp, W_QGRAIN)
        # the grains' charge as fix tribo/patch reports it (its outputs are refreshed)
        assert lmp.extract_fix("tp", 0, 1, 1) == pytest.approx(wvec(lmp, W_QGRAIN), abs=1e-12)
    assert contacts > 0
    q = wvec(lmp, W_QGRAIN)
    if sign == 0:
        assert q == 0.0 and wvec(lmp, W_NTRANSFER) == 0.0
    else:
        assert np.sign(q) == sign and wvec(lmp, W_NTRANSFER) > 50
        assert abs(q) == pytest.approx(0.002 * wvec(lmp, W_NTRANSFER)) if p in (0.0, 1.0) else True


def test_patch_bounds_after_wall_charging(lmp):
    lmp.commands_string(drum_deck(p=0.3, pD=0.7, extra="electrostatics no"))
    lmp.command("run 3000")
    n = lmp.extract_global("nlocal")
    arr = lmp.numpy.extract_fix("tp", 1, 2)[:n]
    ids = lmp.numpy.extract_atom("id")[:n]
    q = arr[:, COL_PATCH0:COL_PATCH0 + 8]
    assert np.abs(q).max() <= 10 * 0.002 + 1e-15       # cap of 10 transfers per patch
    for k, tag in enumerate(ids):
        donor = generate(5, int(tag), 8, p=0.3)[2]
        assert (q[k][donor == 1] >= 0).all() and (q[k][donor == 0] <= 0).all()


def test_grounded_wall_holds_no_charge(lmp):
    lmp.commands_string(drum_deck(p=0.0, pD=1.0, wall="grounded", extra="soften/radius 0.5"))
    for _ in range(4):
        lmp.command("run 500")
        assert wvec(lmp, W_QWALL) == 0.0
    assert wvec(lmp, W_QGRAIN) < 0.0
    assert wvec(lmp, W_QGRAIN) == pytest.approx(-0.002 * wvec(lmp, W_NTRANSFER))
    assert wvec(lmp, W_QSUM) == wvec(lmp, W_QGRAIN)


def test_wall_tessellation_area(lmp):
    lmp.commands_string(drum_deck())
    lmp.command("run 0")
    area_total = 2 * np.pi * DRUM_R * 3.0 + 2 * np.pi * DRUM_R ** 2
    n = wvec(lmp, W_NPATCH)
    assert n * wvec(lmp, W_AREA) == pytest.approx(area_total, rel=1e-9)
    assert wvec(lmp, W_AREA) == pytest.approx(0.4, rel=0.25)


@pytest.mark.parametrize("target", [(0.5, 0.0, -4.0), (-3.99, 1.0, 0.5)])
def test_transfer_lands_on_the_wall_patch_at_the_contact(lmp, target):
    # one donor grain (p = 1) pulled onto an acceptor wall (pD = 0): the side (z = -4) or the lo cap
    target = np.array(target)
    normal = np.array([0, 0, -1.0]) if target[2] < -3.9 else np.array([-1.0, 0, 0])
    pos = target - 0.6 * normal
    deck = single_grain_deck(pos, "rcut 2.0").replace("p 0.5 seed 3 dq 0.01 qmax_count 10 presaturate yes",
                                                      "p 1.0 seed 3 dq 0.01 qmax_count 10")
    deck = deck.replace("pD 0.5 patch_area 0.5 type grounded", "pD 0.0 patch_area 0.5 type insulating")
    lmp.commands_string(deck)
    lmp.commands_string(f"""
region cyl cylinder x 0 0 4 -4 4 side in units box
fix dw all wall/gran/region granular {GRAN} region cyl
fix g all gravity 1.0 vector {normal[0]} {normal[1]} {normal[2]}
fix nve all nve/sphere
timestep 0.002
""")
    lmp.command("run 600")
    nw = int(wvec(lmp, W_NPATCH))
    wall = np.array([[lmp.extract_fix("tw", 0, 2, r, c) for c in range(6)] for r in range(nw)])
    charged = wall[wall[:, 0] != 0]
    assert wvec(lmp, W_NTRANSFER) >= 1 and len(charged) >= 1
    assert (charged[:, 0] < 0).all() and (charged[:, 1] == 0).all()     # acceptor patches, negative
    # every charged patch is the cell around the contact point: its centre within one cell of it
    assert np.linalg.norm(charged[:, 2:5] - target, axis=1).max() < np.sqrt(2 * 0.5)
    assert wvec(lmp, W_QSUM) == 0.0


def test_wall_patches_turn_with_the_wall(lmp):
    lmp.commands_string(drum_deck())
    lmp.command("run 0")
    nw = int(wvec(lmp, W_NPATCH))
    at0 = np.array([[lmp.extract_fix("tw", 0, 2, r, c) for c in (2, 3, 4)] for r in range(nw)])
    lmp.command("run 300")
    at1 = np.array([[lmp.extract_fix("tw", 0, 2, r, c) for c in (2, 3, 4)] for r in range(nw)])
    theta = 4.0 * 300 * 0.002                       # v_theta = 4 time, right-handed about +x
    c, s = np.cos(theta), np.sin(theta)
    turned = at0 @ np.array([[1, 0, 0], [0, c, -s], [0, s, c]]).T
    assert np.allclose(at1, turned, atol=1e-12)
    assert not np.allclose(at1, at0)


# ------------------------------------------------------------- image charges

@pytest.mark.parametrize("gap", [0.3, 0.7])
def test_image_force_flat_cap(lmp, gap):
    # the patch `gap` above the lo cap (x = -4), far from the side
    pos = patch_below_wall(0, -4.0, gap, (0.2, -0.1))
    fexp = check_flat_image_force(lmp, single_grain_deck(pos, "rcut 2.0"), 0, -4.0, gap)
    assert np.allclose([wvec(lmp, W_FX + k) for k in range(3)], fexp, rtol=1e-12)


def test_image_beyond_cutoff_is_zero(lmp):
    radius, seed = 0.5, 3
    g = generate(seed, 1, 1)[1][0]
    pos = np.array([-4.0 + 0.6 - radius * g[0], 0.2, -0.1])
    # image at 2h = 1.2: just inside a cut-off of 1.21, just beyond one of 1.19
    lmp.commands_string(single_grain_deck(pos, "rcut 1.19"))
    lmp.command("run 0")
    assert not lmp.numpy.extract_atom("f")[0].any()
    lmp.command("unfix tw")
    lmp.command("fix tw all tribo/wall tp cylinder x 0 0 4 -4 4 pD 0.5 patch_area 0.5 type grounded rcut 1.21")
    lmp.command("run 0")
    assert np.abs(lmp.numpy.extract_atom("f")[0]).max() > 0


@pytest.mark.parametrize("azimuth", [0.3, 2.0, -2.5])
def test_image_force_on_cylinder_along_local_normal(lmp, azimuth):
    radius, seed, R = 0.5, 3, 4.0
    g = generate(seed, 1, 1)[1][0]
    # patch at radial distance R - gap from the axis (x), at the given azimuth about x
    gap = 0.4
    e = np.array([0.0, np.cos(azimuth), np.sin(azimuth)])
    xa_target = np.array([0.5, 0.0, 0.0]) + (R - gap) * e
    pos = xa_target - radius * g
    lmp.commands_string(single_grain_deck(pos, "rcut 2.0"))
    lmp.command("run 0")
    x, q, rot = patch_state(lmp)
    xa = x + radius * rot @ g
    rho = np.hypot(xa[1], xa[2])
    h = R - rho
    n_in = -np.array([0.0, xa[1], xa[2]]) / rho          # local normal, wall -> patch
    fexp = image_expectation(xa, q, 1.0, n_in, h)
    f = lmp.numpy.extract_atom("f")[0]
    assert np.allclose(f, fexp, rtol=1e-12, atol=0)
    assert f[0] == 0.0                                   # along the local normal: no axial part
    assert np.dot(f, e) > 0                              # towards the wall


def test_image_force_si_units(lmp):
    # Coulomb's constant from LAMMPS (force->qqrd2e): k_e in units si
    radius, seed, q = 0.5e-3, 3, 4e-11
    g = generate(seed, 1, 1)[1][0]
    gap = 0.4e-3
    pos = np.array([-4e-3 + gap - radius * g[0], 0.0, 0.0])
    deck = single_grain_deck(pos / 1e-3, "rcut 2.0", q=q, radius=0.5)
    deck = deck.replace("units lj", "units si").replace("set type 1 diameter 1.0", "set type 1 diameter 1e-3")
    deck = deck.replace("region box block -5 5 -5 5 -5 5", "region box block -5e-3 5e-3 -5e-3 5e-3 -5e-3 5e-3")
    deck = deck.replace(f"create_atoms 1 single {pos[0] / 1e-3} {pos[1] / 1e-3} {pos[2] / 1e-3}",
                        f"create_atoms 1 single {pos[0]} {pos[1]} {pos[2]}")
    deck = deck.replace("cylinder x 0 0 4 -4 4", "cylinder x 0 0 4e-3 -4e-3 4e-3").replace("rcut 2.0", "rcut 2e-3")
    deck = deck.replace("patch_area 0.5", "patch_area 5e-7").replace(f"hooke 2000", "hooke 200")
    lmp.commands_string(deck)
    lmp.command("run 0")
    x, qp, rot = patch_state(lmp)
    xa = x + radius * rot @ g
    h = xa[0] + 4e-3
    fexp = image_expectation(xa, qp, KE_SI, np.array([1.0, 0, 0]), h)
    assert abs(qp) == pytest.approx(4e-10)
    assert np.allclose(lmp.numpy.extract_atom("f")[0], fexp, rtol=1e-5)


@pytest.mark.parametrize("cutoff", ["hard", "shifted"])
def test_softened_image_force(lmp, cutoff):
    radius, seed, F, rc = 0.5, 3, 0.4, 2.0
    g = generate(seed, 1, 1)[1][0]
    pos = np.array([-4.0 + 0.3 - radius * g[0], 0.2, -0.1])
    lmp.commands_string(single_grain_deck(pos, f"rcut {rc} cutoff {cutoff} soften/radius {F}"))
    lmp.command("run 0")
    x, q, rot = patch_state(lmp)
    h = (x + radius * rot @ g)[0] + 4.0
    d, eps = 2 * h, F * radius
    # Plummer: k_e q^2 d / (d^2 + eps^2)^(3/2) towards the wall; shifted: minus its value at r_cut
    fexp = -q * q * d / (d * d + eps * eps) ** 1.5
    if cutoff == "shifted":
        fexp -= -q * q * rc / (rc * rc + eps * eps) ** 1.5
    assert np.allclose(lmp.numpy.extract_atom("f")[0], [fexp, 0, 0], rtol=1e-12, atol=1e-300)


def grain_patches(lmp, seed=5, npatch=8, radius=0.5):
    """World positions and charges of every patch of every grain (serial)."""
    n = lmp.extract_global("nlocal")
    ids = lmp.numpy.extract_atom("id")[:n]
    x = lmp.numpy.extract_atom("x")[:n]
    arr = lmp.numpy.extract_fix("tp", 1, 2)[:n]
    pos, q, owner = [], [], []
    for k, tag in enumerate(ids):
        gen = generate(seed, int(tag), npatch, p=0.3)[1]
        rot = quat_to_matrix(arr[k, COL_QUAT])
        pos.append(x[k] + radius * gen @ rot.T)
        q.append(arr[k, COL_PATCH0:COL_PATCH0 + npatch])
        owner.append(np.full(npatch, k))
    return np.concatenate(pos), np.concatenate(q), np.concatenate(owner)


def test_insulating_wall_coulomb_matches_brute_force(lmp):
    lmp.commands_string(drum_deck(p=0.3, pD=0.7))
    lmp.command("run 2500")
    lmp.command("run 0")
    nw = int(wvec(lmp, W_NPATCH))
    wall = np.array([[lmp.extract_fix("tw", 0, 2, r, c) for c in range(6)] for r in range(nw)])
    charged = wall[wall[:, 0] != 0]
    assert len(charged) > 5 and wall[:, 5].sum() == pytest.approx(2 * np.pi * 3 * 3 + 2 * np.pi * 9)
    assert charged[:, 0].sum() == pytest.approx(wvec(lmp, W_QWALL), abs=1e-12)
    # wall patch centres lie on the wall
    rho = np.hypot(wall[:, 3], wall[:, 4])
    on_side = np.isclose(rho, DRUM_R)
    assert np.all(on_side | np.isclose(np.abs(wall[:, 2]), 1.5))
    pos, q, _ = grain_patches(lmp)
    ftot, energy = np.zeros(3), 0.0
    for qw, xw in zip(charged[:, 0], charged[:, 2:5]):
        r = pos - xw
        d = np.linalg.norm(r, axis=1)
        near = (d < 1.0) & (q != 0)               # rcut/diameter 1: one diameter
        ftot += (q[near, None] * qw * r[near] / d[near, None] ** 3).sum(axis=0)
        energy += (q[near] * qw / d[near]).sum()
    assert np.abs(ftot).max() > 0
    assert np.allclose([wvec(lmp, W_FX + k) for k in range(3)], ftot, rtol=1e-9, atol=1e-12)
    assert wvec(lmp, W_FX + 3) == pytest.approx(energy, rel=1e-9)


# ------------------------------------------------------------- parallel and restart

PARALLEL = """
import json
import re
from mpi4py import MPI
import numpy as np
from driver.lammps_env import new_lammps
import sys
sys.path.insert(0, TESTS)
from wall_common import drum_deck
from tribo_common import COL_PATCH0, gather_state
comm = MPI.COMM_WORLD
lmp = new_lammps(["-log", "none", "-screen", "none"], comm=comm)
lmp.commands_string(drum_deck(p=0.3, pD=0.7, wall="WALL"))
lmp.command("run 1500")
ids, arr = gather_state(lmp, comm)
out = {"ntr": lmp.extract_fix("tw", 0, 1, 3), "qwall": lmp.extract_fix("tw", 0, 1, 0),
       "qgrain": lmp.extract_fix("tw", 0, 1, 1), "charges": arr[:, COL_PATCH0:COL_PATCH0 + 8].tolist()}
if comm.rank == 0:
    json.dump(out, open("result.json", "w"))
"""


@pytest.mark.parametrize("wall", ["insulating", "grounded"])
def test_same_wall_transfers_on_1_and_2_ranks(mpi_python, tmp_path, wall):
    from pathlib import Path
    code = PARALLEL.replace("TESTS", repr(str(Path(__file__).parent))).replace("WALL", wall)
    if wall == "grounded":
        code = code.replace('wall="grounded")', 'wall="grounded", extra="soften/radius 0.5")')
    res = []
    for nprocs in (1, 2):
        mpi_python(code, nprocs=nprocs)
        res.append(json.loads((tmp_path / "result.json").read_text()))
    assert res[0]["ntr"] > 20
    assert res[0]["ntr"] == res[1]["ntr"]
    assert res[0]["qwall"] == res[1]["qwall"] and res[0]["qgrain"] == res[1]["qgrain"]
    assert np.array_equal(res[0]["charges"], res[1]["charges"])


def test_restart_keeps_wall_state(tmp_path):
    from driver.lammps_env import new_lammps
    a = new_lammps(["-log", "none", "-screen", "none"])
    a.commands_string(drum_deck(p=0.3, pD=0.7))
    a.command("run 1000")
    a.command(f"write_restart {tmp_path / 'wall.restart'}")
    before = [a.extract_fix("tw", 0, 1, k) for k in (W_QWALL, W_QGRAIN, W_NTRANSFER)]
    a.command("run 600")
    after = [a.extract_fix("tw", 0, 1, k) for k in (W_QWALL, W_QGRAIN, W_NTRANSFER)]
    a.close()
    assert before[2] > 20

    b = new_lammps(["-log", "none", "-screen", "none"])
    deck = drum_deck(p=0.3, pD=0.7).splitlines()
    keep = [ln for ln in deck if ln.split()[:1] and ln.split()[0] in
            ("pair_style", "pair_coeff", "timestep", "variable", "region", "fix", "thermo_modify")
            and "fillr" not in ln]
    b.command(f"read_restart {tmp_path / 'wall.restart'}")
    b.commands_string("\n".join(keep))
    b.command("run 0")
    assert [b.extract_fix("tw", 0, 1, k) for k in (W_QWALL, W_QGRAIN, W_NTRANSFER)] == before
    b.command("run 600")
    again = [b.extract_fix("tw", 0, 1, k) for k in (W_QWALL, W_QGRAIN, W_NTRANSFER)]
    b.close()
    assert again == after


# ------------------------------------------------------------- bad input

@pytest.mark.parametrize("old,new,message", [
    ("pD 0.7", "pD 1.5", "pD must be a finite number in [0, 1], got '1.5'"),
    ("pD 0.7", "pD -0.1", "pD must be a finite number in [0, 1], got '-0.1'"),
    ("pD 0.7", "pD nan", "pD must be a finite number in [0, 1], got 'nan'"),  # LAMMPS' parser named only 'nan'
    ("seed 3", "seed 1e12", "seed must be an integer in [1, 9223372036854775807], got '1e12'"),
    ("tp cylinder x 0 0 3.0 -1.5 1.5", "tp cylinder x 0 0 3.0 -1.5 pD", "cylinder HI must be a finite number, INF or EDGE, got 'pD'"),
    ("type insulating rotate v_theta", "type insulating rotate v_", "rotate needs an equal-style variable"),
    ("type insulating", "type metal", "type must be grounded or insulating, got metal"),
    ("patch_area 0.4", "patch_area -1", "patch_area must be a finite number in .0, inf., got '-1'"),
    ("patch_area 0.4", "", "keyword patch_area"),
    ("patch_area 0.4", "patch_area 1e-30", "patch_area 1e-30 gives 1.13e.32 patches on this cylinder, more than 1e.08"),
    ("seed 3", "seed 3 colour red", "unknown keyword colour"),
    ("type insulating rotate v_theta", "type insulating rotate theta", "rotate needs an equal-style variable"),
    ("tp cylinder x 0 0 3.0 -1.5 1.5", "tp cylinder w 0 0 3.0 -1.5 1.5", "axis must be x, y or z, got w"),
    ("tp cylinder x 0 0 3.0 -1.5 1.5", "tp cylinder x 0 0 3.0 1.5 -1.5", "LO 1.5 must be below HI -1.5"),
    ("tribo/wall tp", "tribo/wall nve", "nve is not a fix tribo/patch"),
])
def test_error_messages(lmp, old, new, message):
    deck = drum_deck(p=0.3, pD=0.7)
    assert old in deck
    with pytest.raises(Exception, match=message.replace("[", r"\[").replace("]", r"\]")):
        lmp.commands_string(deck.replace(old, new))


# ------------------------------------------------------------- the drum preset tribo-wall

def drum_preset(**overrides):
    from driver.config import DrumParameters, build
    from driver.scenarios import SCENARIOS

    return build(DrumParameters, SCENARIOS["drum"].preset("tribo-wall"), overrides).resolved()


def test_tribo_wall_preset_deck():
    from driver import drum
    from driver.render import render
    from driver.run import deck_commands

    p = drum_preset()
    assert (p.wall, p.p, p.p_D, p.dimension, p.n_grains) == ("insulating", 0.3, 0.7, 3, 100)
    commands = deck_commands(render(drum.TEMPLATE, drum.context(p)))
    names = [c.split()[1] for c in commands if c.startswith("fix")]
    assert names.index("tribo") < names.index("wall")              # tribo/wall after tribo/patch
    wall = next(c for c in commands if "tribo/wall" in c)
    assert "cylinder x 0 0 ${drum_radius} INF INF" in wall and "rotate v_theta" in wall
    assert "type insulating" in wall and "pD ${p_D}" in wall
    grounded = render(drum.TEMPLATE, drum.context(drum_preset(wall="grounded")))
    assert "type grounded" in grounded
    plain = render(drum.TEMPLATE, drum.context(drum_preset(wall="none")))
    assert "tribo/wall" not in plain and "wall_final.json" not in plain


@pytest.mark.parametrize("overrides, message", [
    (dict(p_D=1.5), "p_D = 1.5: must be less than or equal to 1"),
    (dict(wall="copper"), "wall = 'copper'"),
    (dict(dimension=2, drum_radius=0.05, radius=0.001, n_grains=300), "needs tribo = true and dimension = 3"),
    (dict(tribo=False), "needs tribo = true and dimension = 3"),
])
def test_tribo_wall_preset_bad_input(overrides, message):
    from driver.config import ConfigError

    with pytest.raises(ConfigError, match=re.escape(message)):
        drum_preset(**overrides)


def test_tribo_wall_drum_run_on_two_ranks(driver_cli, tmp_path):
    out = tmp_path / "drum"
    proc = driver_cli("drum", "--preset", "tribo-wall", "--set", "settle_time=0.1", "--set", "run_time=0.4",
                      "--set", "transient_time=0.1", "--set", "dump_interval=0.1", "--out", str(out), "--quiet",
                      nprocs=2, timeout=600)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    s = json.loads((out / "summary.json").read_text())
    # p = 0.3 < p_D = 0.7: the grains end negative, the insulating wall holds the opposite charge
    assert s["transfers_grain_wall"] > 50
    assert s["Q_net_grains"] < 0 and s["Q_net_wall"] == -s["Q_net_grains"]
    assert s["Q_net"] == pytest.approx(s["Q_net_grains"], rel=1e-12)


# ------------------------------------------------------------- the drum's charged end walls

def test_charged_drum_end_walls_deck():
    from driver import drum
    from driver.render import render
    from driver.run import deck_commands

    commands = deck_commands(render(drum.TEMPLATE, drum.context(drum_preset(ends="frictionless"))))
    ends = [c for c in commands if "tribo/wall" in c and "region" in c.split()]
    # one charged region wall per end wall, the wall's material and its own patch seed
    assert [c.split()[1] for c in ends] == ["wall_end_lo", "wall_end_hi"]
    for c, region, k in zip(ends, ("drum_end_lo", "drum_end_hi"), (1, 2)):
        assert f"region {region} " in c and "pD ${p_D}" in c and "type insulating" in c
        assert f"seed $(v_patch_seed+{k})" in c
    planes = [c for c in commands if c.startswith("region") and "plane" in c]
    assert len(planes) == 2 and all("rotate v_theta" in c for c in planes)
    assert any(c.startswith("fix end_walls") or c.split()[:2] == ["fix", "end_walls"] for c in commands)
    # periodic ends (no end walls), or an uncharged drum: no end-wall fix
    for overrides in (dict(ends="periodic"), dict(ends="frictional", wall="none")):
        deck = render(drum.TEMPLATE, drum.context(drum_preset(**overrides)))
        assert "wall_end_lo" not in deck and "wall_ends_charge.dat" not in deck


@pytest.fixture(scope="module")
def end_wall_runs(tmp_path_factory):
    """The tribo-wall drum with frictional end walls, a short run on 1 and on 2 ranks."""
    from conftest import run_driver

    out = {}
    for nprocs in (1, 2):
        folder = tmp_path_factory.mktemp(f"ends{nprocs}")
        proc = run_driver(["drum", "--preset", "tribo-wall", "--set", "ends=frictional", "--set", "settle_time=0.05",
                           "--set", "run_time=0.2", "--set", "transient_time=0.05", "--set", "dump_interval=0.05",
                           "--out", str(folder / "run"), "--quiet"], folder, nprocs=nprocs)
        assert proc.returncode == 0, proc.stdout + proc.stderr
        out[nprocs] = folder / "run"
    return out


def test_drum_end_walls_charge_with_exact_bookkeeping(end_wall_runs):
    for nprocs, run in end_wall_runs.items():
        book = json.loads((run / "wall_final.json").read_text())
        s = json.loads((run / "summary.json").read_text())
        walls = book["walls"]
        assert sorted(walls) == ["end_hi", "end_lo", "side"]
        # grains touching each end wall exchanged charge with it (p = 0.3 < p_D = 0.7: the walls
        # end positive, the grains negative)
        assert walls["end_lo"]["transfers"] > 20 and walls["end_hi"]["transfers"] > 20
        assert walls["end_lo"]["Q"] > 0 and walls["end_hi"]["Q"] > 0
        # insulating walls: what the grains lost, the three walls hold, exactly: in whole quanta (the
        # charges themselves are sums of doubles, whose last bit depends on the order of summation)
        dq = json.loads((run / "deck_values.json").read_text())["dq"]
        quanta = {key: book[key] / dq for key in ("Q_wall", "Q_grains")}
        assert all(abs(q - round(q)) < 1e-6 for q in quanta.values()), quanta
        assert round(quanta["Q_wall"]) == -round(quanta["Q_grains"]) != 0
        assert sum(w["Q"] for w in walls.values()) == pytest.approx(book["Q_wall"], rel=1e-12)
        assert book["transfers_grain_wall"] == sum(w["transfers"] for w in walls.values())
        assert round(s["Q_net_wall"] / dq) == -round(s["Q_net_grains"] / dq) and s["Q_net_grains"] < 0
        assert s["transfers_grain_wall_end_lo"] == walls["end_lo"]["transfers"]
        assert s["Q_net_wall_end_hi"] == pytest.approx(walls["end_hi"]["Q"], rel=1e-15)
        # the end walls' log: step, then (Q, transfers) per end wall, ending where the bookkeeping does
        last = [float(v) for v in (run / "wall_ends_charge.dat").read_text().splitlines()[-1].split()]
        assert len(last) == 5 and last[2] <= walls["end_lo"]["transfers"]


def end_walls_deck() -> str:
    """drum_deck with the cylinder's caps given as two charged region walls (plane regions turning
    with the drum, one fix tribo/wall each) instead of the cylinder's own cap patches."""
    deck = drum_deck(p=0.3, pD=0.7).replace("tribo/wall tp cylinder x 0 0 3.0 -1.5 1.5", "tribo/wall tp cylinder x 0 0 3.0 INF INF")
    return deck.replace("fix dw all", """region end_lo plane -1.5 0 0 1 0 0 side in units box rotate v_theta 0 0 0 1 0 0
region end_hi plane 1.5 0 0 -1 0 0 side in units box rotate v_theta 0 0 0 1 0 0
fix te_lo all tribo/wall tp region end_lo pD 0.7 patch_area 0.4 type insulating seed 4
fix te_hi all tribo/wall tp region end_hi pD 0.7 patch_area 0.4 type insulating seed 5
fix dw all""")


END_WALLS_PARALLEL = """
import json, sys
from mpi4py import MPI
sys.path.insert(0, TESTS)
from driver.lammps_env import new_lammps
from test_tribo_wall import end_walls_deck
from tribo_common import COL_PATCH0, gather_state
comm = MPI.COMM_WORLD
lmp = new_lammps(["-log", "none", "-screen", "none"], comm=comm)
lmp.commands_string(end_walls_deck())
lmp.command("run 2000")
ids, arr = gather_state(lmp, comm)
out = {f: [lmp.extract_fix(f, 0, 1, k) for k in range(4)] for f in ("tw", "te_lo", "te_hi")}
out["charges"] = arr[:, COL_PATCH0:COL_PATCH0 + 8].tolist()
if comm.rank == 0:
    json.dump(out, open("result.json", "w"))
"""


def test_end_walls_as_region_walls_same_transfers_on_1_and_2_ranks(mpi_python, tmp_path):
    res = on_1_and_2_ranks(mpi_python, tmp_path, END_WALLS_PARALLEL)
    side, lo, hi = (res[0][f] for f in ("tw", "te_lo", "te_hi"))
    assert lo[W_NTRANSFER] > 5 and hi[W_NTRANSFER] > 5            # grains charged at both end walls
    # grain + all three walls: exactly 0 (every fix reports the same grain charge)
    assert side[W_QGRAIN] == lo[W_QGRAIN] == hi[W_QGRAIN] < 0
    assert side[W_QWALL] + lo[W_QWALL] + hi[W_QWALL] == pytest.approx(-side[W_QGRAIN], abs=1e-15)
    assert np.sum(res[0]["charges"]) * 1.0 == pytest.approx(side[W_QGRAIN], abs=1e-12)
    assert res[0] == res[1]
