"""fix tribo/wall on any LAMMPS region (docs/fix_tribo_wall.md, "Region walls").

The contact rule shared by grain-grain and grain-wall contacts (C API, both contact types);
the region wall's patch lattice gives every surface the donor area fraction p_D; a region
cylinder gives exactly the image forces of the built-in cylinder; a block face against the
image formula; insulating and grounded block and cone walls keep exact bookkeeping; a rotating
region drum gives the same transfers on 1 and 2 ranks; misuse gets clear errors.
"""

from __future__ import annotations

import numpy as np
import pytest
from lammps_plugins.patch_physics import contact_attempt, physics
from tribo_common import COL_PATCH0
from wall_common import (GRAN, W_NPATCH, W_NTRANSFER, W_QGRAIN, W_QSUM, W_QWALL, bed_deck, check_flat_image_force,
                         on_1_and_2_ranks, patch_below_wall, poured_deck, single_grain_deck, wvec)

ONSET, EVERY_STEP = 0, 1


# ------------------------------------------------------------- the contact model, both contact types

@pytest.mark.parametrize("kind,now,other", [
    ("grain-grain", (3, 5), (3, 6)),          # touching patch pair (patch on i, patch on j)
    ("grain-wall", (1 << 40, 2), (1 << 40, 3)),  # (wall patch key, grain patch)
])
def test_contact_rule_is_the_same_for_both_contact_types(kind, now, other):
    donor, acceptor = (1, 0), (0, 0)
    # a new contact: an attempt, and a donor facing an acceptor gives to it
    assert contact_attempt(ONSET, None, now, donor, acceptor, 4) == (True, 1)
    assert contact_attempt(ONSET, None, now, acceptor, donor, 4) == (True, -1)
    # the same touching pair as at the last settled attempt: nothing under onset, again under every-step
    assert contact_attempt(ONSET, now, now, donor, acceptor, 4) == (False, 0)
    assert contact_attempt(EVERY_STEP, now, now, donor, acceptor, 4) == (True, 1)
    # another touching pair: a new attempt
    assert contact_attempt(ONSET, other, now, donor, acceptor, 4)[0]
    # same kinds, or a saturated side: settled without transfer
    assert contact_attempt(ONSET, None, now, donor, donor, 4) == (True, 0)
    assert contact_attempt(ONSET, None, now, (1, 4), acceptor, 4) == (True, 0)
    assert contact_attempt(ONSET, None, now, donor, (0, -4), 4) == (True, 0)


# ------------------------------------------------------------- patch lattice of region walls

def plane_grid(normal, size, n):
    """An n x n grid of points on a square of side `size` in the plane with this normal."""
    normal = np.asarray(normal, float) / np.linalg.norm(normal)
    a = np.cross(normal, [1.0, 0.3, 0.2])
    a /= np.linalg.norm(a)
    b = np.cross(normal, a)
    g = (np.arange(n) + 0.5) * size / n
    return (0.37 * normal + g[:, None, None] * a + g[None, :, None] * b).reshape(-1, 3)


def test_region_wall_patches_are_uniform_in_area():
    # on planes of any orientation: the donor fraction of the area is p_D, and a patch's area is
    # between 0.87 A and 1.5 A by orientation, A on average (docs: cell side s = sqrt(1.5 A))
    from lammps_plugins.patch_physics import dptr
    lib = physics()
    rng = np.random.default_rng(4)
    area, pD, size, seed = 1.0, 0.3, 40.0, 7
    side = np.sqrt(1.5 * area)
    mean_areas, donor_fractions = [], []
    for _ in range(30):
        pts = plane_grid(rng.normal(size=3), size, 400)
        cells = np.floor(pts / side).astype(np.int64) + (1 << 20)
        numpy_keys = (cells[:, 0] << 42) | (cells[:, 1] << 21) | cells[:, 2]
        for p, k in zip(pts[::4001], numpy_keys[::4001]):            # the C++ key is this cell
            assert lib.tribodem_lattice_cell_key(dptr(np.ascontiguousarray(p)), side) == k
        keys, counts = np.unique(numpy_keys, return_counts=True)
        donor = np.array([lib.tribodem_wall_patch_donor(seed, int(k), pD) for k in keys])
        mean_areas.append(size * size / len(keys))
        donor_fractions.append(np.sum(counts * donor) / counts.sum())
    mean_areas = np.array(mean_areas)
    assert mean_areas.min() > 0.8 * area and mean_areas.max() < 1.55 * area
    assert mean_areas.mean() == pytest.approx(area, rel=0.1)
    assert np.mean(donor_fractions) == pytest.approx(pD, abs=0.02)
    assert np.std(donor_fractions) < 0.05


def test_cylinder_surface_contacts_in_the_c_api():
    # the LAMMPS-free cylinder surface: a grain touching the side and the lo cap at once
    lib = physics()
    from lammps_plugins.patch_physics import dptr
    import ctypes
    centre = np.zeros(3)
    x = np.array([-3.7, 0.0, 3.75])            # 0.3 from the cap at x = -4, 0.25 from the side (R = 4)
    part = np.zeros(3, dtype=np.intc)
    h = np.zeros(3)
    key = (ctypes.c_longlong * 3)()
    n = lib.tribodem_cylinder_touching(0, dptr(centre), 4.0, -4.0, 4.0, 1, 1, 0.5, 0.0, dptr(x), 0.5,
                                       part.ctypes.data_as(ctypes.POINTER(ctypes.c_int)), dptr(h), key)
    assert n == 2
    assert sorted(zip(part[:n].tolist(), np.round(h[:n], 12).tolist())) == [(0, 0.25), (1, 0.3)]
    assert all(k >= 0 for k in key[:n])


# ------------------------------------------------------------- images on region walls

@pytest.mark.parametrize("pos", [(-3.5, 0.2, -0.1), (0.3, 3.2, 0.4), (3.3, -2.0, 2.2), (0.0, 0.5, 0.0)])
def test_region_cylinder_images_equal_the_builtin_cylinder(lmp, pos):
    deck = single_grain_deck(np.array(pos), "rcut 3.0")
    forces = []
    for wall in ("cylinder x 0 0 4 -4 4", "region can"):
        lmp.command("clear")
        lmp.commands_string(deck.replace("cylinder x 0 0 4 -4 4", wall).replace(
            "fix tw", "region can cylinder x 0 0 4 -4 4 side in units box\nfix tw"))
        lmp.command("run 0")
        forces.append(np.r_[lmp.numpy.extract_atom("f")[0], lmp.numpy.extract_atom("torque")[0]])
    assert np.abs(forces[0][:3]).max() > 0 or pos == (0.0, 0.5, 0.0)
    assert np.allclose(forces[1], forces[0], rtol=1e-12, atol=1e-16)


@pytest.mark.parametrize("gap", [0.3, 0.7])
def test_image_force_on_a_block_face(lmp, gap):
    pos = patch_below_wall(2, -4.0, gap, (0.2, -0.1))      # the patch `gap` above the floor z = -4
    deck = single_grain_deck(pos, "rcut 2.0").replace("cylinder x 0 0 4 -4 4", "region room")
    deck = deck.replace("fix tw", "region room block -4 4 -4 4 -4 4 side in units box\nfix tw")
    check_flat_image_force(lmp, deck, 2, -4.0, gap)


def floor_grain_deck(gap: float) -> str:
    """One grain whose patch is `gap` above the floor z = -4 of a block region wall (grounded),
    the wall's energy in pe and its virial in the pressure (fix_modify energy yes virial yes)."""
    pos = patch_below_wall(2, -4.0, gap, (0.2, -0.1))
    deck = single_grain_deck(pos, "rcut 2.0").replace("cylinder x 0 0 4 -4 4", "region room")
    deck = deck.replace("fix tw", "region room block -4 4 -4 4 -4 4 side in units box\nfix tw")
    return deck + "fix_modify tw energy yes virial yes\ncompute p all pressure NULL fix\nthermo_style custom step pe\n"


def test_the_wall_energy_and_virial_of_a_block_face(lmp):
    """docs/fix_tribo_wall.md, "Output info": the scalar is the wall's electrostatic energy (vector
    value 11), in pe with fix_modify energy yes, and -dE/dz is the force; fix_modify virial yes adds
    f (x) (x_i - wall point) of each patch force: for a flat floor z = -4 only W_zz = F_z (z_i + 4)."""
    lmp.commands_string(floor_grain_deck(0.3))
    energies = {}
    dz = 1e-6
    for name, move in (("minus", -dz), ("plus", 2 * dz), ("at", -dz)):
        lmp.command(f"displace_atoms all move 0 0 {move} units box")
        lmp.command("run 0 post no")
        energies[name] = lmp.get_thermo("pe")
    energy = lmp.extract_fix("tw", 0, 0)
    assert energy < 0 and energy == pytest.approx(wvec(lmp, 10), rel=1e-14, abs=0)
    assert energies["at"] == pytest.approx(energy, rel=1e-14, abs=0)
    f = lmp.numpy.extract_atom("f")[0]
    z = lmp.numpy.extract_atom("x")[0][2]
    assert f[2] == pytest.approx(-(energies["plus"] - energies["minus"]) / (2 * dz), rel=1e-6)
    virial = np.array([lmp.extract_compute("p", 0, 1)[k] for k in range(6)]) * 10.0**3    # box -5..5
    np.testing.assert_allclose(virial, [0, 0, f[2] * (z + 4.0), 0, 0, 0], rtol=0, atol=1e-12 * abs(f[2]))


def test_minimize_feels_the_wall_forces(lmp):
    """Under minimize the wall's Coulomb forces act too (they are the gradient of the energy that
    fix_modify energy yes adds to the objective): the grain moves towards the floor it is drawn to,
    and pe falls."""
    lmp.commands_string(floor_grain_deck(0.5))
    lmp.command("run 0 post no")
    z0, pe0 = lmp.numpy.extract_atom("x")[0][2], lmp.get_thermo("pe")
    lmp.command("min_modify dmax 0.01")
    lmp.command("minimize 0 0 3 30")
    assert lmp.numpy.extract_atom("x")[0][2] < z0 - 1e-3 and lmp.get_thermo("pe") < pe0


# ------------------------------------------------------------- bookkeeping on block and cone walls

REGIONS = {
    # a box tumbling about x (a moving region: its patches turn with it)
    "block": "variable theta equal 2.0*time\nregion wall block -3 3 -3 3 -3 3 side in units box "
             "rotate v_theta 0 0 0 1 0 0",
    "cone": "region wall cone z 0 0 1.2 3.2 -3 3 side in units box",
}


@pytest.mark.parametrize("shape", sorted(REGIONS))
@pytest.mark.parametrize("wall", ["insulating", "grounded"])
def test_region_wall_bookkeeping(lmp, shape, wall):
    lmp.commands_string(poured_deck(REGIONS[shape], wall))
    lmp.command("run 3000")
    assert lmp.get_natoms() == 18                            # none lost
    assert wvec(lmp, W_NTRANSFER) > 20                      # the wall charged the grains
    assert wvec(lmp, W_QGRAIN) < 0                           # p = 0 grains on a p_D = 1 wall
    if wall == "insulating":
        assert wvec(lmp, W_QSUM) == 0.0                      # integer counts: exact
        assert wvec(lmp, W_QWALL) == -wvec(lmp, W_QGRAIN)
        assert wvec(lmp, W_NPATCH) > 0                       # charged region patches
    else:
        assert wvec(lmp, W_QWALL) == 0.0
    arr = lmp.numpy.extract_fix("tp", 1, 2)
    assert np.all(arr[:, COL_PATCH0:] <= 0)                  # all grain patches are acceptors


PARALLEL = """
import json, sys
from mpi4py import MPI
sys.path.insert(0, TESTS)
from driver.lammps_env import new_lammps
from wall_common import drum_deck
from tribo_common import COL_PATCH0, gather_state
comm = MPI.COMM_WORLD
lmp = new_lammps(["-log", "none", "-screen", "none"], comm=comm)
deck = drum_deck(p=0.3, pD=0.7, wall="insulating")
deck = deck.replace("tribo/wall tp cylinder x 0 0 3.0 -1.5 1.5", "tribo/wall tp region drum").replace(" rotate v_theta seed 3", " seed 3")
lmp.commands_string(deck)
lmp.command("run 1500")
ids, arr = gather_state(lmp, comm)
out = {"ntr": lmp.extract_fix("tw", 0, 1, 3), "qwall": lmp.extract_fix("tw", 0, 1, 0),
       "qsum": lmp.extract_fix("tw", 0, 1, 2), "charges": arr[:, COL_PATCH0:COL_PATCH0 + 8].tolist()}
if comm.rank == 0:
    json.dump(out, open("result.json", "w"))
"""


def test_rotating_region_drum_same_transfers_on_1_and_2_ranks(mpi_python, tmp_path):
    res = on_1_and_2_ranks(mpi_python, tmp_path, PARALLEL)
    assert res[0]["ntr"] > 20 and res[0]["qsum"] == 0.0
    assert res[0]["ntr"] == res[1]["ntr"] and res[0]["qwall"] == res[1]["qwall"]
    assert np.array_equal(res[0]["charges"], res[1]["charges"])


def test_region_wall_patches_too_small_for_their_lattice_are_an_error(lmp):
    """Region-wall patches are cells of a lattice 2^20 cells from the origin on each axis; a contact
    beyond (patches far too small for the container) was silently left uncharged."""
    lmp.commands_string(poured_deck(REGIONS["cone"], "insulating").replace("patch_area 0.4", "patch_area 1e-14"))
    with pytest.raises(Exception, match=r"more than 2\^20 patch sides .* use a larger patch_area"):
        lmp.command("run 3000")


@pytest.mark.parametrize("wall_args,message", [
    ("region nowhere pD 0.5 patch_area 0.5", "region nowhere does not exist"),
    ("region can pD 0.5 patch_area 0.5 rotate v_theta", "rotate is for cylinder walls"),
    ("sphere 0 0 0 pD 0.5", "expected fix ID group tribo/wall"),
])
def test_region_wall_errors(lmp, wall_args, message):
    deck = single_grain_deck(np.array([0.0, 0.0, 0.0]), "")
    deck = deck.replace("fix tw all tribo/wall tp cylinder x 0 0 4 -4 4 pD 0.5 patch_area 0.5 type grounded ",
                        "region can cylinder x 0 0 4 -4 4 side in\nvariable theta equal 0.0\n"
                        f"fix tw all tribo/wall tp {wall_args} ")
    with pytest.raises(Exception, match=message):
        lmp.commands_string(deck)


def test_2d_exterior_moving_region_walls(lmp):
    # the recoater's kind of wall: a 2D monolayer, a floor and a moving blade given as `side out`
    # blocks (grains outside them), each charging the grains through its own fix tribo/wall
    rng = np.random.default_rng(5)
    atoms = "\n".join(f"create_atoms 1 single {x + rng.uniform(-0.03, 0.03):.4f} {y:.4f} 0.0"
                      for x in np.arange(-2.5, 2.6, 1.1) for y in (0.7, 1.8))
    lmp.commands_string(bed_deck("-4 14 -1 12 -0.5 0.5", atoms, """variable bx equal 0.5*time
region floor block -4 14 -1 0 INF INF side out units box
region blade block -3.8 -3.4 0 3.5 INF INF side out move v_bx NULL NULL units box
fix tp all tribo/patch npatch 8 p 0.0 seed 5 dq 0.002
fix wf all tribo/wall tp region floor pD 1.0 patch_area 0.3 type insulating seed 3 soften/radius 0.5
fix wb all tribo/wall tp region blade pD 1.0 patch_area 0.3 type grounded seed 4 soften/radius 0.5
fix df all wall/gran/region granular GRAN region floor
fix db all wall/gran/region granular GRAN region blade""".replace("GRAN", GRAN), dimension=2, gravity="0 -1 0",
                                 integrate="fix nve all nve/sphere disc\nfix e2d all enforce2d"))
    lmp.command("run 3000")
    floor = [lmp.extract_fix("wf", 0, 1, k) for k in range(5)]
    blade = [lmp.extract_fix("wb", 0, 1, k) for k in range(5)]
    assert lmp.get_natoms() == 10
    assert floor[W_NTRANSFER] > 5 and blade[W_NTRANSFER] > 0      # the moving blade swept grains
    assert blade[W_QWALL] == 0.0                                   # grounded: holds nothing
    q_grains = lmp.extract_fix("tp", 0, 1, 1)
    assert q_grains < 0 and floor[W_QWALL] > 0
    # the floor holds what the grains gave it; what they gave the grounded blade went to ground
    dq = 0.002
    assert floor[W_QWALL] == pytest.approx(floor[W_NTRANSFER] * dq, abs=1e-12)
    assert -q_grains == pytest.approx((floor[W_NTRANSFER] + blade[W_NTRANSFER]) * dq, abs=1e-12)
