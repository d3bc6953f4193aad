"""fix tribo/condenser and fix tribo/trapped (docs/fix_tribo_condenser.md, docs/fix_tribo_trapped.md):
their laws through the physics C API, and real runs of small SI decks checking the exact
consequences of each model (docs/model.md, "Condenser model", "Trapped-electron model"),
1 vs 2 ranks, restarts and bad parameters."""

from __future__ import annotations

import json

import numpy as np
import pytest

from lammps_plugins import patch_physics as pp

KE = 8.9875517923e9          # Coulomb's constant, SI (LAMMPS' qqr2e in units si)
R = 1.0e-3                   # grain radius of the decks [m]


# ------------------------------------------------------------------ the laws (C API)

def test_condenser_area_and_sign():
    assert pp.condenser_area(R, R, 1e-5) == pytest.approx(np.pi * 0.5 * R * 1e-5)
    assert pp.condenser_area(R, 0.0, 1e-5) == pytest.approx(np.pi * R * 1e-5)     # a wall: R* = R
    assert pp.condenser_area(R, R, -1e-6) == 0.0
    # body i of lower work function (dphi = phi_j - phi_i > 0) becomes positive
    assert pp.condenser_transfer(1e-9, 5e-7, KE, 0.5, 0.0, R, 0.0, R) > 0.0
    assert pp.condenser_transfer(1e-9, 5e-7, KE, -0.5, 0.0, R, 0.0, R) < 0.0
    # one material, uncharged: nothing moves; a shrinking area moves nothing
    assert pp.condenser_transfer(1e-9, 5e-7, KE, 0.0, 0.0, R, 0.0, R) == 0.0
    assert pp.condenser_transfer(-1e-9, 5e-7, KE, 0.5, 0.0, R, 0.0, R) == 0.0


def test_condenser_exact_integration_and_saturation():
    z0, dphi, ds = 5e-7, 0.5, 2e-10
    # small steps follow dq/dS = (eps0/z0) u
    eps0 = 1.0 / (4 * np.pi * KE)
    assert pp.condenser_transfer(1e-16, z0, KE, dphi, 0.0, R) == pytest.approx(eps0 / z0 * 1e-16 * dphi, rel=1e-6)
    # one step of 2 ds moves what two steps of ds move (the law is integrated exactly)
    q1 = pp.condenser_transfer(ds, z0, KE, dphi, 0.0, R)
    q2 = q1 + pp.condenser_transfer(ds, z0, KE, dphi, q1, R)
    assert pp.condenser_transfer(2 * ds, z0, KE, dphi, 0.0, R) == pytest.approx(q2, rel=1e-12)
    # against a wall the charge tends to R dphi / k_e, never beyond
    q = 0.0
    for _ in range(200):
        q += pp.condenser_transfer(1e-8, z0, KE, dphi, q, R)
    qsat = pp.condenser_wall_saturation(R, dphi, KE)
    assert qsat == pytest.approx(R * dphi / KE)
    assert q == pytest.approx(qsat, rel=1e-9) and q <= qsat * (1 + 1e-12)
    # two grains: equal potentials at the end (V_i - V_j = dphi)
    qi = pp.condenser_transfer(1.0, z0, KE, dphi, 0.0, R, 0.0, 2 * R)
    assert KE * qi / R - KE * (-qi) / (2 * R) == pytest.approx(dphi, rel=1e-9)


def test_trapped_reservoir_and_onset():
    assert pp.trapped_reservoir(1e6, R) == round(1e6 * 4 * np.pi * R * R)
    assert pp.trapped_onset(3, 5) == (1, 1)
    assert pp.trapped_onset(0, 5) == (0, 1)
    assert pp.trapped_onset(2, 0) == (1, 0)
    assert pp.trapped_onset(0, 0) == (0, 0)


# ------------------------------------------------------------------ small SI decks

GRAN = "hooke 200 0.3 tangential linear_history 57 0.3 0.5 damping mass_velocity"


def gas_deck(fix: str, *, n_side=4, spacing=3.2e-3, big_every=0, seed=3, speed=0.4, coul="coul/cut 0.004",
             types=2, type_every=2):
    """A periodic gas of 1 mm (type 1) and, with big_every, 2 mm (type 2) SI grains, written out
    explicitly so that it is the same on any number of ranks; fix ID `tc`."""
    rng = np.random.default_rng(seed)
    L = n_side * spacing
    lines = []
    for k, c in enumerate(np.ndindex(n_side, n_side, n_side)):
        pos = (np.array(c) + 0.5) * spacing + rng.uniform(-1e-4, 1e-4, 3)
        if big_every:
            itype = 2 if k % big_every == 0 else 1
        else:
            itype = 2 if (types == 2 and k % type_every == 0) else 1
        lines.append(f"create_atoms {itype} single {pos[0]} {pos[1]} {pos[2]}")
    lines.append(f"set type 1 diameter {2 * R}")
    lines.append(f"set type 2 diameter {4 * R if big_every else 2 * R}")
    lines.append("set group all density 2500")
    for k in range(n_side ** 3):
        v = rng.uniform(-speed, speed, 3)
        lines.append(f"set atom {k + 1} vx {v[0]} vy {v[1]} vz {v[2]}")
    return "\n".join([
        "units si", "atom_style hybrid sphere charge", "boundary p p p", "comm_modify vel yes",
        "neighbor 0.5e-3 bin",
        f"region box block 0 {L} 0 {L} 0 {L}", "create_box 2 box", *lines,
        f"pair_style hybrid/overlay granular {coul}", f"pair_coeff * * granular {GRAN}",
        f"pair_coeff * * {coul.split()[0]}", "timestep 2e-5", fix, "fix nve all nve/sphere",
        "thermo_modify lost error",
    ])


def state(lmp):
    """(ids, q) of every grain, ordered by ID (collective)."""
    n = lmp.get_natoms()
    q = np.ctypeslib.as_array(lmp.gather_atoms("q", 1, 1), shape=(n,))
    return np.arange(1, n + 1), q.copy()


def vec(lmp, k):
    return lmp.extract_fix("tc", 0, 1, k)


CONDENSER = "fix tc all tribo/condenser work_function {p1} {p2} z0 5e-8"
TRAPPED = "fix tc all tribo/trapped rho_H {r1} {r2} e_q 1e-13"


def test_condenser_one_material_never_charges(lmp):
    lmp.commands_string(gas_deck(CONDENSER.format(p1=4.5, p2=4.5)))
    lmp.command("run 3000")
    _, q = state(lmp)
    assert vec(lmp, 3) >= 0 and np.all(q == 0.0)
    assert vec(lmp, 0) == 0.0 and vec(lmp, 2) == 0


def test_condenser_two_materials_conserve_and_sign(lmp):
    lmp.commands_string(gas_deck(CONDENSER.format(p1=4.5, p2=5.0)))
    lmp.command("run 3000")
    _, q = state(lmp)
    assert vec(lmp, 2) > 20                                   # transfers happened
    assert abs(q.sum()) <= 1e-12 * np.abs(q).sum()            # conserved grain-grain
    net1, net2 = vec(lmp, 4), vec(lmp, 5)
    assert net1 > 0 > net2                                    # lower work function positive
    assert net1 + net2 == pytest.approx(vec(lmp, 1), abs=1e-12 * vec(lmp, 0))
    assert np.abs(q).sum() == pytest.approx(vec(lmp, 0))


# a 2 cm box, periodic in x and y, with a floor at z = 0 (the wall decks below)
FLOOR_BOX = """
units si
atom_style hybrid sphere charge
boundary p p f
comm_modify vel yes
region box block 0 0.02 0 0.02 0 0.02
create_box 1 box
"""

WALL_DECK = FLOOR_BOX + """create_atoms 1 single 0.004 0.004 0.005
create_atoms 1 single 0.012 0.004 0.008
create_atoms 1 single 0.004 0.012 0.011
create_atoms 1 single 0.012 0.012 0.006
set type 1 diameter {d}
set group all density 2500
region floor plane 0 0 0 0 0 1 side in
pair_style hybrid/overlay granular coul/cut 0.01
pair_coeff * * granular {gran}
pair_coeff * * coul/cut
fix floor_wall all wall/gran/region granular {gran} region floor
fix tc all tribo/condenser work_function {phi} wall floor {kind} wall_work_function {phiw}
fix g all gravity 9.81 vector 0 0 -1
fix nve all nve/sphere
timestep 2e-5
"""


@pytest.mark.parametrize("kind", ["grounded", "insulating"])
def test_condenser_saturates_against_wall(lmp, kind):
    phi, phiw = 4.5, 5.0
    lmp.commands_string(WALL_DECK.format(d=2 * R, gran=GRAN, phi=phi, kind=kind, phiw=phiw))
    lmp.command("run 5000")
    _, q = state(lmp)
    expected = R * (phiw - phi) / KE                          # q = R dphi / (e k_e)
    assert np.allclose(q, expected, rtol=0.05)
    assert vec(lmp, 1) == pytest.approx(q.sum())
    # transfers apart (one type: [6] grain-grain, [7] grain-wall); they add up to [2], and the
    # charge the wall took, [8], is what the grains gained (grounded: it went to ground)
    assert vec(lmp, 7) > 0 and vec(lmp, 2) == vec(lmp, 6) + vec(lmp, 7)
    assert vec(lmp, 8) == pytest.approx(-q.sum(), rel=1e-12)
    # a wall of higher work function than the grain's: the grains end positive, the other way negative
    lmp.command(f"fix tc all tribo/condenser work_function {phiw} wall floor {kind} wall_work_function {phi}")
    lmp.command("set group all charge 0.0")
    lmp.command("velocity all set 0 0 0.3")
    lmp.command("run 5000")
    _, q = state(lmp)
    assert np.allclose(q, -expected, rtol=0.05)


def check_trapped(lmp):
    _, q = state(lmp)
    n = lmp.get_natoms()
    arr = np.array(lmp.gather("f_tc", 1, 3)).reshape(n, 3)    # left, given - received, start
    left, packets, start = arr[:, 0], arr[:, 1], arr[:, 2]
    given = start - left
    received = given - packets
    assert np.all(left >= 0) and np.all(received >= 0)
    # a grain gives at most its reservoir: q_i <= e_q N_H,i(0). A negative charge is bounded by what
    # its partners gave, not by its own reservoir (docs/model.md, "Trapped-electron model")
    assert np.all(q <= 1e-13 * start * (1 + 1e-12))
    assert np.all(given <= start)
    assert np.allclose(q, 1e-13 * packets, rtol=1e-12, atol=0)
    assert packets.sum() == 0.0 and vec(lmp, 1) == 0.0                  # total exactly 0
    return q, left, start


def test_trapped_bidisperse_signs(lmp):
    # small grains hold 3 high-energy electrons, large ones 12: once the small ones are empty,
    # every further contact moves packets from large to small
    rho = 3 / (4 * np.pi * R * R)
    lmp.commands_string(gas_deck(TRAPPED.format(r1=rho, r2=rho), big_every=3, speed=0.6, spacing=4.0e-3))
    lmp.command("run 6000")
    q, left, start = check_trapped(lmp)
    assert np.all(left[start == 3] == 0)                      # the small reservoirs are empty
    types = np.ctypeslib.as_array(lmp.gather_atoms("type", 0, 1), shape=(lmp.get_natoms(),))
    assert vec(lmp, 2) > 30
    assert vec(lmp, 4) < 0 < vec(lmp, 5)                        # small negative, large positive
    assert np.all(start[types == 1] == 3) and np.all(start[types == 2] == 12)


# one grain of charge Q above a grounded floor (z = 0), not touching it: the image force alone
IMAGE_DECK = FLOOR_BOX + """create_atoms 1 single 0.006 0.007 {z}
set type 1 diameter {d}
set group all density 2500
set atom 1 charge {q}
region floor plane 0 0 0 0 0 1 side in
pair_style hybrid/overlay granular coul/cut 0.005
pair_coeff * * granular {gran}
pair_coeff * * coul/cut
fix tc all tribo/condenser work_function 4.5 wall floor grounded wall_work_function 5.0
fix_modify tc energy yes virial yes
compute p_fix all pressure NULL fix
fix nve all nve/sphere
timestep 2e-5
thermo_style custom step pe press c_p_fix f_tc
"""
IMAGE_Q = 2e-10


def image_energy_force(lmp, h: float, dh: float) -> dict:
    """At height h of the grain: the fix's energy, pe, force, pressures, and pe at h -+ dh."""
    lmp.commands_string(IMAGE_DECK.format(z=h, d=2 * R, q=IMAGE_Q, gran=GRAN))
    out = {}
    for name, dz in (("minus", -dh), ("plus", 2 * dh), ("at", -dh)):
        lmp.command(f"displace_atoms all move 0 0 {dz} units box")
        lmp.command("run 0 post no")
        out[f"pe_{name}"] = lmp.get_thermo("pe")
    out["energy"] = lmp.extract_fix("tc", 0, 0)
    out["press"], out["p_fix"] = lmp.get_thermo("press"), lmp.extract_compute("p_fix", 0, 0)
    out["ke"] = lmp.extract_global("qqrd2e")    # the deck's Coulomb constant (units si: 8.9876e9)
    f = np.ctypeslib.as_array(lmp.gather_atoms("f", 1, 3), shape=(3,))
    out["f"] = f.tolist()
    return out


@pytest.mark.parametrize("h", [1.5 * R, 2.5 * R, 3.5 * R])
def test_image_energy_and_virial_of_a_grounded_wall(lmp, h):
    dh = 1e-3 * R
    res = image_energy_force(lmp, h, dh)
    kq2 = res["ke"] * IMAGE_Q**2 / 4
    # U = -k_e q^2 / 4 (1/h - 1/(4R)), in pe through fix_modify energy yes
    assert res["energy"] == pytest.approx(-kq2 * (1 / h - 1 / (4 * R)), rel=1e-12, abs=0)
    assert res["pe_at"] == pytest.approx(res["energy"], rel=1e-12, abs=0)
    # F_z = -dU/dh (central difference, error ~ (dh/h)^2), the attraction k_e q^2 / (2h)^2 towards the floor
    fz = -(res["pe_plus"] - res["pe_minus"]) / (2 * dh)
    assert res["f"][2] == pytest.approx(fz, rel=2e-6, abs=0)
    assert res["f"][2] == pytest.approx(-kq2 / h**2, rel=1e-12, abs=0) and res["f"][:2] == [0.0, 0.0]
    # the virial F . (x - wall point) = -k_e q^2 / (4h) in the pressure (volume 0.02^3, at rest)
    volume = 0.02**3
    assert res["p_fix"] == pytest.approx(-kq2 / h / (3 * volume), rel=1e-12, abs=0)
    assert res["press"] == pytest.approx(res["p_fix"], rel=1e-12, abs=0)


def test_minimize_feels_the_image_force(lmp):
    """Under minimize the grounded wall's image force acts too (the gradient of the image energy
    that fix_modify energy yes adds to the objective): the grain moves towards the floor, and pe is
    the image energy at its new height."""
    h = 2.5 * R
    lmp.commands_string(IMAGE_DECK.format(z=h, d=2 * R, q=IMAGE_Q, gran=GRAN))
    lmp.command("run 0 post no")
    pe0 = lmp.get_thermo("pe")
    lmp.command(f"min_modify dmax {0.05 * R}")
    lmp.command("minimize 0 0 3 30")
    z = np.ctypeslib.as_array(lmp.gather_atoms("x", 1, 3), shape=(3,))[2]
    kq2 = lmp.extract_global("qqrd2e") * IMAGE_Q**2 / 4
    assert z < h - 0.01 * R and lmp.get_thermo("pe") < pe0
    assert lmp.get_thermo("pe") == pytest.approx(-kq2 * (1 / z - 1 / (4 * R)), rel=1e-12, abs=0)


IMAGE_RANKS = r"""
import json
from mpi4py import MPI
from driver.lammps_env import new_lammps
from test_tribo_models import image_energy_force, R
res = image_energy_force(new_lammps(), 2.5 * R, 1e-3 * R)
if MPI.COMM_WORLD.rank == 0:
    json.dump(res, open("image.json", "w"))
"""


def test_image_energy_and_force_on_2_ranks(lmp, mpi_python, tmp_path):
    mpi_python(IMAGE_RANKS, nprocs=2)
    two = json.loads((tmp_path / "image.json").read_text())
    one = image_energy_force(lmp, 2.5 * R, 1e-3 * R)
    for key in ("energy", "pe_at", "pe_minus", "pe_plus", "p_fix", "press"):
        assert two[key] == pytest.approx(one[key], rel=1e-12, abs=0), key
    assert two["f"] == pytest.approx(one["f"], rel=1e-12, abs=0)


def test_no_image_energy_or_virial_without_fix_modify(lmp):
    deck = IMAGE_DECK.format(z=2 * R, d=2 * R, q=IMAGE_Q, gran=GRAN).replace("fix_modify tc energy yes virial yes\n", "")
    lmp.commands_string(deck)
    lmp.command("run 0 post no")
    assert lmp.extract_fix("tc", 0, 0) < 0                     # the energy is there (f_tc),
    assert lmp.get_thermo("pe") == 0.0 and lmp.extract_compute("p_fix", 0, 0) == 0.0   # not in pe or the virial


RANKS = r"""
import json
import numpy as np
from mpi4py import MPI
from driver.lammps_env import new_lammps
from test_tribo_models import gas_deck, state, vec, CONDENSER, TRAPPED, R
lmp = new_lammps()
rho = 3 / (4 * np.pi * R * R)
fix = CONDENSER.format(p1=4.5, p2=5.0) if "MODEL" == "condenser" else TRAPPED.format(r1=rho, r2=2 * rho)
lmp.commands_string(gas_deck(fix, speed=0.6, spacing=3.0e-3))
lmp.command("run 600")
ids, q = state(lmp)
ntr = vec(lmp, 2)
lmp.command("write_restart tc.restart")
lmp.command("run 400")
ids, q2 = state(lmp)
if MPI.COMM_WORLD.rank == 0:
    json.dump({"ntr": ntr, "q": q.tolist(), "ntr2": vec(lmp, 2), "q2": q2.tolist()}, open("ranks_NP.json", "w"))
"""


@pytest.mark.parametrize("model", ["condenser", "trapped"])
def test_same_transfers_on_1_and_2_ranks(mpi_python, tmp_path, model):
    res = {}
    for np_ in (1, 2):
        mpi_python(RANKS.replace("MODEL", model).replace("NP", str(np_)), nprocs=np_)
        res[np_] = json.loads((tmp_path / f"ranks_{np_}.json").read_text())
    assert res[1]["ntr"] > 10
    assert res[1]["ntr"] == res[2]["ntr"]                       # the same transfers
    if model == "trapped":
        assert res[1]["q"] == res[2]["q"]                       # packet counts: bit for bit
    else:
        # the condenser's amounts follow the overlaps, whose last bits follow the order in which
        # the granular forces were summed (different on 2 ranks)
        assert np.allclose(res[1]["q"], res[2]["q"], rtol=1e-9, atol=0)


RESTART = r"""
import json
import numpy as np
from driver.lammps_env import new_lammps
from test_tribo_models import gas_deck, state, vec, CONDENSER, TRAPPED, R
lmp = new_lammps()
rho = 3 / (4 * np.pi * R * R)
fix = CONDENSER.format(p1=4.5, p2=5.0) if "MODEL" == "condenser" else TRAPPED.format(r1=rho, r2=2 * rho)
lmp.command("read_restart tc.restart")
lmp.commands_string("pair_style hybrid/overlay granular coul/cut 0.004\npair_coeff * * granular GRAN\n"
                    "pair_coeff * * coul/cut\ncomm_modify vel yes\n" + fix + "\nfix nve all nve/sphere")
ids, q0 = state(lmp)
ntr0 = vec(lmp, 2)
lmp.command("run 400")
ids, q = state(lmp)
json.dump({"ntr0": ntr0, "q0": q0.tolist(), "ntr": vec(lmp, 2), "q": q.tolist()}, open("restart.json", "w"))
"""


@pytest.mark.parametrize("model", ["condenser", "trapped"])
def test_restart_continues(mpi_python, tmp_path, model):
    mpi_python(RANKS.replace("MODEL", model).replace("NP", "2"), nprocs=2)      # written on 2 ranks
    first = json.loads((tmp_path / "ranks_2.json").read_text())
    mpi_python(RESTART.replace("MODEL", model).replace("GRAN", GRAN), nprocs=1)  # read on 1
    res = json.loads((tmp_path / "restart.json").read_text())
    assert res["ntr0"] == first["ntr"] and res["q0"] == first["q"]            # state restored
    assert res["ntr"] > res["ntr0"]                                             # and it goes on
    if model == "trapped":
        assert sum(res["q"]) == pytest.approx(0.0, abs=1e-25)


@pytest.mark.parametrize("fix, message", [
    ("fix tc all tribo/condenser z0 1e-7", "work_function"),
    ("fix tc all tribo/condenser work_function 4.5 4.5 z0 -1", r"z0 \(distance units\) must be a finite number in \(0, inf\)"),
    ("fix tc all tribo/condenser work_function 4.5 1e308", r"work_function \(eV\) must be a finite number in \[0, 100\]"),
    ("fix tc all tribo/condenser work_function 4.5 4.5 wall nowhere grounded wall_work_function 5", "nowhere"),
    ("fix tc all tribo/condenser work_function 4.5 4.5 wall floor grounded wall floor grounded wall_work_function 5",
     "wall floor is given twice"),
    ("fix tc all tribo/condenser work_function 4.5 4.5 wall_work_function 5", "wall_work_function without a wall"),
    ("fix tc all tribo/trapped e_q 1e-13", "rho_H"),
    ("fix tc all tribo/trapped rho_H 1 -1", r"rho_H \(per area\) must be a finite number in \[0, inf\), got '-1'"),
    ("fix tc all tribo/trapped rho_H 1 nan", r"rho_H \(per area\) must be a finite number"),
    ("fix tc all tribo/trapped rho_H 1 1 e_q 0", r"e_q \(charge units\) must be a finite number in \(0, inf\)"),
    ("fix tc all tribo/trapped rho_H 1 1 colour red", "unknown keyword colour"),
    ("fix tc all tribo/condenser work_function 4.5 4.5 maxcontact 100000000",
     r"maxcontact must be an integer in \[1, 1024\], got '100000000'"),
    # a reservoir beyond what a double counts exactly (it overflowed the integer count)
    ("fix tc all tribo/trapped rho_H 1 1e308", r"rho_H 1e\+308 of type 2 gives grain"),
])
def test_bad_parameters(lmp, fix, message):
    deck = gas_deck("", n_side=2)
    lmp.commands_string(deck)
    with pytest.raises(Exception, match=message):
        lmp.command(fix)
        lmp.command("run 0")    # a wall region is looked up at init


# ------------------------------------------------------------------ the driver

@pytest.mark.parametrize("setting, message", [
    ("charging=foo", "charging = 'foo'"),
    ("z0=-1", "z0 = -1"),
    ("rho_H=-5", "rho_H = -5"),
    ("e_q=0", "e_q = 0"),
    ("work_function=30", "work_function = 30"),
    ("coulomb_every=4", "coulomb_every = 4"),
])
def test_driver_rejects_bad_charge_parameters(tmp_path, setting, message):
    from conftest import run_driver

    out = run_driver(["drum", "--preset", "condenser-wall", "--set", setting, "--out", str(tmp_path / "run")], tmp_path)
    assert out.returncode == 2
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and message in lines[0], out.stderr
    assert not (tmp_path / "run").exists()      # rejected before anything was written


@pytest.mark.parametrize("preset, fix, pair", [
    ("condenser-wall", "tribo/condenser work_function 4.5 z0 5e-07 wall drum insulating wall_work_function 5", "coul/cut"),
    ("trapped-bi", "tribo/trapped rho_H 1000000 1000000 e_q 4e-11", "coul/cut"),
])
def test_presets_render_the_charge_model_decks(tmp_path, preset, fix, pair):
    from conftest import run_driver

    out = run_driver(["drum", "--preset", preset, "--render-only", "--out", str(tmp_path / "run")], tmp_path)
    assert out.returncode == 0, out.stderr
    deck = (tmp_path / "run" / "in.drum.lmp").read_text()
    assert f"fix             tribo all {fix}" in deck
    assert f"granular {pair}" in deck and "coul/patch" not in deck and "tribo/wall" not in deck
    assert "write_dump" not in deck.split("run ")[-1] or "f_tribo[*]" not in deck.split("write_dump")[-1]


def test_condenser_wall_drum_runs_to_its_saturation(tmp_path):
    from conftest import run_driver

    run = tmp_path / "run"
    out = run_driver(["drum", "--preset", "condenser-wall", "--quiet", "--out", str(run), "--set", "n_grains=30",
                      "--set", "settle_time=0.1", "--set", "run_time=0.3", "--set", "transient_time=0.05",
                      "--set", "dump_interval=0.05"], tmp_path, nprocs=2)
    assert out.returncode == 0, out.stderr
    summary = json.loads((run / "summary.json").read_text())
    assert summary["charging"] == "condenser" and summary["charging_parameter"] == pytest.approx(0.5)
    # every grain settles on the wall during the settling: |Q| = sum R (phi_w - phi) / (e k_e)
    assert summary["Q_transferred_over_theory"] == pytest.approx(1.0, abs=0.05)
    assert summary["Q_net"] > 0 and (run / "charge_time.png").stat().st_size > 5000


def test_quick_charging_models_study_runs_and_plots(tmp_path):
    import subprocess
    import sys
    from pathlib import Path

    import pandas as pd

    study = Path(__file__).resolve().parents[1] / "studies" / "charging_models.yaml"
    results = tmp_path / "res"
    for verb in ("run", "plot"):
        args = [sys.executable, "-P", "-m", "driver", "study", str(study), verb, "--quick", "--results", str(results)]
        out = subprocess.run(args + (["--quiet"] if verb == "run" else []), cwd=tmp_path, capture_output=True,
                             text=True, timeout=900)
        assert out.returncode == 0, out.stdout + out.stderr
    table = pd.read_csv(results / "results.csv")
    assert len(table) == 6 and set(table["state"]) == {"complete"}
    assert set(table["charging"]) == {"patch", "condenser", "trapped"}
    trapped = table[table["charging"] == "trapped"]
    assert (trapped["Q_net"] == 0).all()                                  # whole packets: exactly 0
    wall = table[(table["charging"] == "condenser") & (table["wall"] == "insulating")]
    assert (wall["Q_net_type1"] > 0).all()                                # phi_wall > phi: grains positive
    # one figure per drum, the three models side by side
    for name in ("net_charge_by_model_wall_none.png", "net_charge_by_model_wall_insulating.png"):
        assert (results / "plots" / name).stat().st_size > 5000
    from matplotlib.image import imread

    height, width = imread(results / "plots" / "net_charge_by_model_wall_none.png").shape[:2]
    assert width > 1.8 * height                          # three panels in a row (one panel: 6.4 x 4.6 in)
