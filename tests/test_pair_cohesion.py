"""pair_style cohesion/bond (docs/model.md, "Cohesion") against the force law, in LAMMPS runs.

Every expectation is computed here from the law itself (`law` below), from positions and
radii read back from LAMMPS, never from numbers printed by an earlier run.
"""

from __future__ import annotations

import math
import textwrap
from pathlib import Path

import numpy as np
import pytest

REPO = Path(__file__).resolve().parents[1]
DENSITY = 2500.0  # glass, docs/model.md "Contacts"


# ---------------------------------------------------------------- reference physics


def law(delta, F0, R):
    """Force along n (j -> i, negative = attraction) and energy, docs/model.md "Cohesion"."""
    delta = np.asarray(delta, dtype=float)
    inside = (delta >= 0.0) & (delta <= R)
    s2 = np.where(R > 0, delta / np.where(R > 0, R, 1.0), 0.0) ** 2
    force = np.where(delta < 0.0, -F0, np.where(inside, F0 * (s2 - 1.0), 0.0))
    energy = np.where(
        delta < 0.0,
        F0 * (delta - 2.0 * R / 3.0),
        np.where(inside, F0 * (delta * (1.0 - s2 / 3.0) - 2.0 * R / 3.0), 0.0),
    )
    return force, energy


def separations(x, i, period):
    """x_i - x_j for j > i, nearest periodic image when `period` (cube side) is given."""
    d = x[i] - x[i + 1 :]
    return d if period is None else d - period * np.round(d / period)


def reference(x, radius, types, F0, R, period=None):
    """All-pairs forces, energy, virial trace sum_pairs r_ij . F_ij, and pairs within reach.

    F0 and R are (ntypes+1)x(ntypes+1) arrays indexed by LAMMPS type."""
    n = len(x)
    f = np.zeros((n, 3))
    energy = virial = 0.0
    pairs = 0
    for i in range(n):
        d = separations(x, i, period)
        r = np.linalg.norm(d, axis=1)
        ti, tj = types[i], types[i + 1 :]
        delta = r - radius[i] - radius[i + 1 :]
        fr, u = law(delta, F0[ti, tj], R[ti, tj])
        fij = (fr / r)[:, None] * d
        f[i] += fij.sum(axis=0)
        f[i + 1 :] -= fij
        energy += u.sum()
        virial += (fr * r).sum()
        pairs += int((delta < R[ti, tj]).sum())
    return f, energy, virial, pairs


# ---------------------------------------------------------------- LAMMPS set-up helpers


def setup_box(
    lmp, *, ntypes=1, dim=3, half=0.02, newton="on", boundary="f f f", dynamic_radius=False
):
    """Empty box of `ntypes` grain types, cube of side 2 half (2D: z periodic, as LAMMPS wants)."""
    zlo, zhi = (-half, half) if dim == 3 else (-0.5 * half, 0.5 * half)
    if dim == 2:
        boundary = " ".join(boundary.split()[:2] + ["p"])
    lmp.commands_string(
        f"""
        units si
        dimension {dim}
        boundary {boundary}
        atom_style sphere {1 if dynamic_radius else 0}
        atom_modify map array
        newton {newton}
        comm_modify vel yes
        region box block {-half} {half} {-half} {half} {zlo} {zhi}
        create_box {ntypes} box
        """
    )


def num(value):
    """A float as LAMMPS input text that reads back to the same double."""
    return repr(float(value))


def add_grains(lmp, positions, radii, types=None):
    types = np.ones(len(positions), dtype=int) if types is None else types
    first = lmp.get_natoms() + 1
    cmds = []
    for k, (p, r, t) in enumerate(zip(positions, radii, types)):
        cmds.append(f"create_atoms {t} single {num(p[0])} {num(p[1])} {num(p[2])} units box")
        cmds.append(f"set atom {first + k} diameter {num(2 * r)} density {DENSITY}")
    lmp.commands_list(cmds)


def by_id(lmp, name):
    """Per-atom array of the local atoms, ordered by atom ID (serial runs)."""
    nlocal = lmp.extract_setting("nlocal")
    ids = np.array(lmp.numpy.extract_atom("id")[:nlocal])
    values = np.array(lmp.numpy.extract_atom(name)[:nlocal])
    return values[np.argsort(ids)]


def granular_coeff(label=""):
    return f"pair_coeff * * {label} hooke 200.0 0.5 tangential linear_history 57.1 0.0 0.6"


def cohesion_pe(lmp):
    lmp.command("compute pecoh all pair cohesion/bond")
    lmp.command("thermo_style custom step pe c_pecoh")
    lmp.command("run 0")
    return lmp.extract_compute("pecoh", 0, 0)


def random_cluster(rng, n, radii, period, min_gap):
    """Random sequential placement filling a periodic cube of side `period` (centred on 0);
    nearest-image centres at least R_i + R_j + min_gap apart."""
    pos = np.zeros((0, 3))
    for _ in range(1000 * n):
        if len(pos) == n:
            return pos
        p = rng.uniform(-period / 2, period / 2, 3)
        d = p - pos
        d -= period * np.round(d / period)
        if np.all(np.linalg.norm(d, axis=1) >= radii[len(pos)] + radii[: len(pos)] + min_gap):
            pos = np.vstack([pos, p])
    raise RuntimeError(f"only {len(pos)} of {n} grains fit in the cube")


# ---------------------------------------------------------------- the force law itself

F0_TWO, RANGE_TWO = 3.0e-4, 1.0e-3
R1, R2 = 1.0e-3, 1.5e-3  # unequal radii: the surface separation must use R_i + R_j


@pytest.mark.parametrize("s", [-0.3, -0.01, 0.0, 0.25, 0.5, 0.9, 0.999, 1.001, 1.5])
def test_two_grain_force_matches_law(lmp, s):
    """Force on both grains and pair energy at delta = s R, along a skew direction."""
    n = np.array([0.48, -0.6, 0.64])  # unit vector from grain 2 to grain 1
    dist = R1 + R2 + s * RANGE_TWO
    setup_box(lmp)
    add_grains(lmp, [n * dist / 2, -n * dist / 2], [R1, R2])
    lmp.command("pair_style cohesion/bond")
    lmp.command(f"pair_coeff * * {F0_TWO} {RANGE_TWO}")
    pe = cohesion_pe(lmp)

    x, rad = by_id(lmp, "x"), by_id(lmp, "radius")
    d = x[0] - x[1]
    r = np.linalg.norm(d)
    fr, u = law(r - rad.sum(), F0_TWO, RANGE_TWO)
    expected = fr * d / r
    f = by_id(lmp, "f")
    assert np.allclose(f[0], expected, rtol=1e-12, atol=1e-18)
    assert np.allclose(f[1], -expected, rtol=1e-12, atol=1e-18)
    assert pe == pytest.approx(float(u), rel=1e-12, abs=1e-20)
    # independent spot values of the law: |F| = F0 at contact and in overlap, 0 beyond R
    if s <= 0:
        assert np.linalg.norm(f[0]) == pytest.approx(F0_TWO, rel=1e-12)
    elif s > 1:
        assert not f.any() and pe == 0.0
    else:
        assert np.linalg.norm(f[0]) == pytest.approx(F0_TWO * (1 - s * s), rel=1e-9)
    assert np.dot(f[0], n) <= 0.0  # grain 1 is pulled towards grain 2


@pytest.mark.parametrize("units", ["lj", "cgs"])
def test_unit_system_independent(lmp, units):
    """No SI constant inside: in lj or cgs units the numbers of the law come out unchanged."""
    lmp.commands_string(
        f"""
        units {units}
        atom_style sphere
        region box block -10 10 -10 10 -10 10
        create_box 1 box
        create_atoms 1 single 0.0 0.0 0.0
        create_atoms 1 single 2.6 0.0 0.0
        set atom 1 diameter 1.0
        set atom 2 diameter 3.0
        pair_style cohesion/bond
        pair_coeff * * 2.0 0.5
        run 0
        """
    )
    fr, _ = law(2.6 - 0.5 - 1.5, 2.0, 0.5)  # delta = 0.6 > range: nothing
    assert fr == 0.0 and not by_id(lmp, "f").any()
    lmp.commands_list(["set atom 2 x 2.3", "run 0"])
    fr, u = law(0.3, 2.0, 0.5)
    assert by_id(lmp, "f")[1, 0] == pytest.approx(float(fr), rel=1e-12)  # grain 2 pulled to -x
    pe = lmp.get_thermo("pe") * (lmp.get_natoms() if units == "lj" else 1)  # lj: pe per atom
    assert pe == pytest.approx(float(u), rel=1e-12)


@pytest.mark.parametrize("s", [-0.2, 0.0, 0.4])
def test_overlaid_on_granular(lmp, s):
    """hybrid/overlay granular cohesion/bond = granular alone + the law (contacts overlap)."""
    n = np.array([0.0, 0.6, 0.8])
    dist = R1 + R2 + s * RANGE_TWO

    def forces(with_cohesion):
        lmp.command("clear")
        setup_box(lmp)
        add_grains(lmp, [n * dist / 2, -n * dist / 2], [R1, R2])
        lmp.command("velocity all set 0.0 0.0 0.0")
        lmp.command("set atom 1 vx 0.01 omega 0.0 5.0 0.0")  # damping and friction also active
        if with_cohesion:
            lmp.command("pair_style hybrid/overlay granular cohesion/bond")
            lmp.command(granular_coeff("granular"))
            lmp.command(f"pair_coeff * * cohesion/bond {F0_TWO} {RANGE_TWO}")
        else:
            lmp.command("pair_style granular")
            lmp.command(granular_coeff())
        lmp.command("run 0")
        return by_id(lmp, "f"), by_id(lmp, "x")

    f_both, x = forces(True)
    f_gran, _ = forces(False)
    d = x[0] - x[1]
    r = np.linalg.norm(d)
    fr, _ = law(r - R1 - R2, F0_TWO, RANGE_TWO)
    coh = fr * d / r
    if s < 0:
        assert np.linalg.norm(f_gran[0]) > 10 * F0_TWO  # the contact force is really there
    assert np.allclose(f_both[0] - f_gran[0], coh, rtol=1e-9, atol=1e-12 * np.abs(f_gran).max())
    assert np.allclose(f_both[1] - f_gran[1], -coh, rtol=1e-9, atol=1e-12 * np.abs(f_gran).max())


# ---------------------------------------------------------------- single() and energy


def pair_local(lmp):
    """eng and force (= fforce * r) of the one pair, from compute pair/local, i.e. single()."""
    lmp.command("run 0")
    rows = np.atleast_2d(lmp.numpy.extract_compute("pl", 2, 2))
    return rows


@pytest.mark.parametrize("s", [-0.4, -0.05, 0.05, 0.3, 0.6, 0.95])
def test_single_energy_force_consistent(lmp, s):
    """single(): F = -dU/dr by central differences; F and U equal the pair's compute."""
    setup_box(lmp)
    dist = R1 + R2 + s * RANGE_TWO
    add_grains(lmp, [[dist, 0.0, 0.0], [0.0, 0.0, 0.0]], [R1, R2])
    lmp.command("pair_style cohesion/bond")
    lmp.command(f"pair_coeff * * {F0_TWO} {RANGE_TWO}")
    lmp.command("compute pl all pair/local dist eng force")
    lmp.command("compute pecoh all pair cohesion/bond")
    lmp.command("thermo_style custom step pe c_pecoh")

    h = 1e-6 * RANGE_TWO
    energies = []
    for xi in (dist - h, dist + h, dist):
        lmp.command(f"set atom 1 x {num(xi)}")
        rows = pair_local(lmp)
        assert rows.shape[0] == 1 and rows[0, 0] == pytest.approx(xi, rel=1e-14)
        energies.append(rows[0, 1])
    u_minus, u_plus, u0 = energies
    f_single = rows[0, 2]  # force along n, negative = attraction
    assert f_single == pytest.approx(-(u_plus - u_minus) / (2 * h), rel=1e-6)
    # the compute (run 0) at the same configuration
    f = by_id(lmp, "f")
    assert f[0, 0] == pytest.approx(f_single, rel=1e-13)
    assert f[1, 0] == pytest.approx(-f_single, rel=1e-13)
    assert lmp.extract_compute("pecoh", 0, 0) == pytest.approx(u0, rel=1e-13)
    fr, u = law(dist - R1 - R2, F0_TWO, RANGE_TWO)
    assert u0 == pytest.approx(float(u), rel=1e-9)
    assert f_single == pytest.approx(float(fr), rel=1e-9)


def test_energy_zero_at_range_and_continuous_at_contact():
    """U(R) = 0 and U, F continuous at delta = 0 and delta = R (checks the reference too)."""
    F0, R = 2.0, 0.5
    eps = 1e-12
    f, u = law([-eps, eps, R - eps, R + eps], F0, R)
    assert u[0] == pytest.approx(u[1], abs=1e-10) and f[0] == pytest.approx(f[1], abs=1e-10)
    assert abs(u[2]) < 1e-10 and abs(f[2]) < 1e-10 and u[3] == 0.0 and f[3] == 0.0
    assert u[1] == pytest.approx(-2 * F0 * R / 3, rel=1e-9)


# ---------------------------------------------------------------- many grains

F0_TYPES = {1: 1.0e-4, 2: 2.5e-4}
RANGE_TYPES = {1: 1.0e-3, 2: 1.6e-3}
RAD_TYPES = {1: 1.0e-3, 2: 1.6e-3}


def coefficient_tables(arithmetic=False):
    F0 = np.zeros((3, 3))
    R = np.zeros((3, 3))
    for i in (1, 2):
        for j in (1, 2):
            F0[i, j] = math.sqrt(F0_TYPES[i] * F0_TYPES[j])
            R[i, j] = (
                0.5 * (RANGE_TYPES[i] + RANGE_TYPES[j])
                if arithmetic
                else math.sqrt(RANGE_TYPES[i] * RANGE_TYPES[j])
            )
    return F0, R


PERIOD = 0.015  # periodic cube: pairs across the faces go through ghost atoms, even serially


def cluster(seed=7, n=50):
    """Two types (1: R = 1 mm +-5 %, 2: R = 1.6 mm +-5 %); slight overlaps allowed."""
    rng = np.random.default_rng(seed)
    types = rng.integers(1, 3, n)
    radii = np.array([RAD_TYPES[t] for t in types]) * rng.uniform(0.95, 1.05, n)
    return random_cluster(rng, n, radii, PERIOD, min_gap=-2e-4), radii, types


def run_cluster(lmp, newton, mix="geometric"):
    pos, radii, types = cluster()
    setup_box(lmp, ntypes=2, newton=newton, half=PERIOD / 2, boundary="p p p")
    add_grains(lmp, pos, radii, types)
    lmp.command("pair_style cohesion/bond")
    lmp.command(f"pair_modify mix {mix}")
    for t in (1, 2):  # 1 2 left unset: mixed
        lmp.command(f"pair_coeff {t} {t} {F0_TYPES[t]} {RANGE_TYPES[t]}")
    lmp.command("compute vir all pressure NULL pair")
    lmp.command("thermo_style custom step pe c_vir")
    lmp.command("run 0")
    return by_id(lmp, "f")


@pytest.mark.parametrize("newton", ["on", "off"])
def test_cluster_against_all_pairs_reference(lmp, newton):
    """50 polydisperse grains of 2 types, mixed 1-2 coefficients: forces, energy, virial."""
    f = run_cluster(lmp, newton)
    x, rad, types = by_id(lmp, "x"), by_id(lmp, "radius"), by_id(lmp, "type")
    F0, R = coefficient_tables()
    f_ref, e_ref, w_ref, n_pairs = reference(x, rad, types, F0, R, period=PERIOD)
    assert n_pairs > 60  # the cluster really is connected by cohesion
    # and some of those pairs reach across the periodic faces (ghost partners)
    _, _, _, n_direct = reference(x, rad, types, F0, R)
    assert n_pairs - n_direct >= 5
    scale = np.abs(f_ref).max()
    assert np.allclose(f, f_ref, rtol=1e-10, atol=1e-12 * scale)
    assert lmp.get_thermo("pe") == pytest.approx(e_ref, rel=1e-10)
    volume = PERIOD**3
    assert lmp.extract_compute("vir", 0, 0) == pytest.approx(w_ref / (3 * volume), rel=1e-10)


def test_newton_third_law_and_newton_off(lmp):
    """Sum of forces is zero to round-off; newton on and off give the same forces."""
    from driver.lammps_env import new_lammps

    f_on = run_cluster(lmp, "on")
    scale = np.abs(f_on).max()
    assert np.abs(f_on.sum(axis=0)).max() < 1e-13 * scale * len(f_on)
    other = new_lammps()
    try:
        f_off = run_cluster(other, "off")
    finally:
        other.close()
    assert np.allclose(f_on, f_off, rtol=1e-12, atol=1e-14 * scale)


def test_arithmetic_mixing_of_range(lmp):
    """pair_modify mix arithmetic: range_12 = (range_1 + range_2)/2, F0_12 still geometric."""
    f = run_cluster(lmp, "on", mix="arithmetic")
    x, rad, types = by_id(lmp, "x"), by_id(lmp, "radius"), by_id(lmp, "type")
    F0, R = coefficient_tables(arithmetic=True)
    f_ref, e_ref, _, _ = reference(x, rad, types, F0, R, period=PERIOD)
    assert np.allclose(f, f_ref, rtol=1e-10, atol=1e-12 * np.abs(f_ref).max())
    assert lmp.get_thermo("pe") == pytest.approx(e_ref, rel=1e-10)


# ---------------------------------------------------------------- restart and data file


def test_restart_and_data_file_roundtrip(lmp, tmp_path):
    from driver.lammps_env import new_lammps

    f0 = run_cluster(lmp, "on")
    lmp.command("pair_coeff 1 2 3.0e-4 1.2e-3")  # an explicit cross term must survive too
    lmp.command("run 0")
    f_ref = by_id(lmp, "f")
    assert not np.allclose(f_ref, f0)
    lmp.command(f"write_restart {tmp_path / 'c.restart'}")
    lmp.command(f"write_data {tmp_path / 'c.data'} pair ij")
    text = (tmp_path / "c.data").read_text()
    assert "1 2 0.0003 0.0012" in text

    for reader in (
        [f"read_restart {tmp_path / 'c.restart'}"],
        ["units si", "atom_style sphere", "atom_modify map array", "pair_style cohesion/bond",
         f"read_data {tmp_path / 'c.data'}"],
    ):
        again = new_lammps()
        try:
            again.commands_list(reader + ["run 0"])
            # round-off only: restart/data files store positions exactly, sums run in another order
            scale = np.abs(f_ref).max()
            assert np.allclose(by_id(again, "f"), f_ref, rtol=1e-12, atol=1e-14 * scale)
        finally:
            again.close()


# ---------------------------------------------------------------- parallel


MPI_SCRIPT = """
import sys
sys.path.insert(0, {repo!r})
import numpy as np
from mpi4py import MPI
from driver.lammps_env import new_lammps

N = {n}
rng = np.random.default_rng(11)
radii = 1.0e-3 * rng.uniform(0.95, 1.05, N)
half = 0.0125
pos = rng.uniform(-half, half, (N, 3))
lmp = new_lammps()
lmp.commands_string('''
units si
atom_style sphere
atom_modify map array
boundary p p p
comm_modify vel yes
region box block -0.0125 0.0125 -0.0125 0.0125 -0.0125 0.0125
create_box 1 box
''')
cmds = []
for k, (p, r) in enumerate(zip(pos, radii)):
    xyz = " ".join(repr(float(c)) for c in p)
    cmds.append(f"create_atoms 1 single {{xyz}} units box")
    cmds.append(f"set atom {{k + 1}} diameter {{float(2 * r)!r}} density 2500")
lmp.commands_list(cmds)
lmp.commands_string('''
velocity all create 1.0e-3 4 loop geom
pair_style hybrid/overlay granular cohesion/bond
pair_coeff * * granular hooke 200.0 0.5 tangential linear_history 57.1 0.0 0.6
pair_coeff * * cohesion/bond 1.0e-4 1.0e-3
compute pecoh all pair cohesion/bond
compute vir all pressure NULL pair
thermo_style custom step pe c_pecoh c_vir
run 0
''')
f = np.array(lmp.gather_atoms("f", 1, 3)).reshape(-1, 3)
pe = lmp.extract_compute("pecoh", 0, 0)
vir = lmp.extract_compute("vir", 0, 0)
nlocal = lmp.extract_setting("nlocal")
counts = MPI.COMM_WORLD.allgather(nlocal)
# a short dynamic stretch: migration and re-neighbouring with the cohesive cut-off
lmp.commands_string('''
fix nve all nve/sphere
timestep 1.0e-5
neigh_modify every 1 delay 0 check yes
run 200
''')
pe_later = lmp.extract_compute("pecoh", 0, 0)
if MPI.COMM_WORLD.rank == 0:
    np.savez("forces_%d.npz" % MPI.COMM_WORLD.size, f=f, pe=pe, vir=vir, counts=counts,
             pe_later=pe_later)
lmp.close()
"""


@pytest.mark.mpi
def test_one_vs_two_ranks(mpi_python, tmp_path):
    """A few hundred grains, periodic, across the rank boundary: same forces and energy."""
    code = textwrap.dedent(MPI_SCRIPT).format(repo=str(REPO), n=300)
    mpi_python(code, nprocs=1)
    mpi_python(code, nprocs=2)
    one = np.load(tmp_path / "forces_1.npz")
    two = np.load(tmp_path / "forces_2.npz")
    assert len(two["counts"]) == 2 and min(two["counts"]) > 50  # really split
    assert one["pe"] < 0.0  # many cohesive pairs
    scale = np.abs(one["f"]).max()
    assert np.allclose(one["f"], two["f"], rtol=1e-12, atol=1e-13 * scale)
    assert float(two["pe"]) == pytest.approx(float(one["pe"]), rel=1e-12)
    assert float(two["vir"]) == pytest.approx(float(one["vir"]), rel=1e-12)
    # after 200 steps the trajectories agree up to the growth of round-off differences
    assert float(one["pe_later"]) != pytest.approx(float(one["pe"]), rel=1e-6)  # grains moved
    assert float(two["pe_later"]) == pytest.approx(float(one["pe_later"]), rel=1e-8)


# ---------------------------------------------------------------- errors


def base_deck(lmp, style="sphere"):
    if style == "sphere":
        setup_box(lmp)
    else:
        lmp.commands_string(
            """
            units si
            atom_style atomic
            region box block -0.02 0.02 -0.02 0.02 -0.02 0.02
            create_box 1 box
            mass 1 1.0e-5
            """
        )
    lmp.command("create_atoms 1 single 0 0 0")


@pytest.mark.parametrize(
    "commands, message",
    [
        (
            ["pair_style cohesion/bond", "pair_coeff * * -1.0e-4 1.0e-3"],
            "F0 (force at contact) must be >= 0 (got -0.0001)",
        ),
        (
            ["pair_style cohesion/bond", "pair_coeff * * 1.0e-4 -1.0e-3"],
            "range (cohesion range) must be >= 0 (got -0.001)",
        ),
        (["pair_style cohesion/bond", "pair_coeff * * 1.0e-4"], "takes 4 arguments: I J F0 range"),
        (["pair_style cohesion/bond rmax -1"], "rmax must be >= 0"),
        (["pair_style cohesion/bond cutoff 3"], "unknown keyword cutoff"),
    ],
)
def test_bad_arguments_are_named(lmp, commands, message):
    base_deck(lmp)
    with pytest.raises(Exception, match=message.replace("(", r"\(").replace(")", r"\)")):
        lmp.commands_list(commands)


def test_atom_style_atomic_rejected(lmp):
    base_deck(lmp, style="atomic")
    lmp.commands_list(["pair_style cohesion/bond", "pair_coeff * * 1.0e-4 1.0e-3"])
    message = r"Pair style cohesion/bond requires atom attribute radius \(use atom_style sphere\)"
    with pytest.raises(Exception, match=message):
        lmp.command("run 0")


def test_grain_growing_past_cutoff_radius_is_caught(lmp):
    """fix adapt enlarging grains mid-run would miss pairs: error, unless rmax covers it."""
    deck = [
        "variable d equal 2.0e-3*(1.0+step/10.0)",
        "fix grow all adapt 1 atom diameter v_d",
        "fix nve all nve/sphere",
        "run 5",
    ]
    for style, fails in (("cohesion/bond", True), ("cohesion/bond rmax 2.0e-3", False)):
        lmp.command("clear")
        setup_box(lmp, dynamic_radius=True)
        add_grains(lmp, [[0.0, 0.0, 0.0], [4.5e-3, 0.0, 0.0]], [1.0e-3, 1.0e-3])
        lmp.commands_list([f"pair_style {style}", "pair_coeff * * 1.0e-4 1.0e-3"])
        if fails:
            with pytest.raises(Exception, match="largest radius of its type.*rmax"):
                lmp.commands_list(deck)
        else:
            lmp.commands_list(deck)
            assert by_id(lmp, "radius")[0] == pytest.approx(1.5e-3)


# ---------------------------------------------------------------- dynamics (2D)

G = 9.81  # only to scale F0 as a Bond number Bo = F0 / (m g) = 1


def two_disks(lmp, R, gap):
    setup_box(lmp, dim=2)
    dist = 2 * R + gap
    add_grains(lmp, [[-dist / 2, 0.0, 0.0], [dist / 2, 0.0, 0.0]], [R, R])
    return by_id(lmp, "rmass")[0], dist


def test_2d_grains_clump_and_conserve_energy(lmp):
    """Two disks at delta = R/2, no gravity: they accelerate as F/m and meet; E conserved."""
    R = 1.0e-3
    m, dist = two_disks(lmp, R, 0.5 * R)
    F0 = m * G
    dt = 1.0e-5
    lmp.commands_list(
        [
            "pair_style cohesion/bond",
            f"pair_coeff * * {num(F0)} {R}",
            "fix nve all nve/sphere",
            "fix 2d all enforce2d",
            f"timestep {dt}",
            "thermo_style custom step pe ke etotal",
            "run 0",
        ]
    )
    e0 = lmp.get_thermo("etotal")
    _, u_start = law(0.5 * R, F0, R)
    assert e0 == pytest.approx(float(u_start), rel=1e-12)

    # early motion, force still ~ F(R/2): velocity Verlet gives x = x0 + F (n dt)^2 / (2 m)
    steps = 50
    lmp.command(f"run {steps}")
    t = steps * dt
    fr, _ = law(0.5 * R, F0, R)
    x = by_id(lmp, "x")
    assert x[0, 0] - (-dist / 2) == pytest.approx(-fr * t * t / (2 * m), rel=2e-3)
    assert x[1, 0] - dist / 2 == pytest.approx(fr * t * t / (2 * m), rel=2e-3)
    assert np.abs(x[:, 1:]).max() == 0.0

    # approach until contact: kinetic energy = U(R/2) - U(gap), the law's energy
    for _ in range(100):
        lmp.command("run 20")
        x = by_id(lmp, "x")
        if np.linalg.norm(x[0] - x[1]) - 2 * R <= 0.0:
            break
    gap = np.linalg.norm(x[0] - x[1]) - 2 * R
    assert gap <= 0.0, "cohesive disks never met"
    _, u_now = law(gap, F0, R)
    assert lmp.get_thermo("ke") == pytest.approx(float(u_start - u_now), rel=1e-4)
    assert lmp.get_thermo("etotal") == pytest.approx(e0, rel=1e-4)


def test_2d_grains_stick_with_granular(lmp):
    """With a damped granular contact overlaid, the pair ends at rest in contact (a clump)."""
    R = 1.0e-3
    k_n = 200.0
    m, _ = two_disks(lmp, R, 0.5 * R)
    F0 = m * G
    lmp.commands_list(
        [
            "pair_style hybrid/overlay granular cohesion/bond",
            f"pair_coeff * * granular hooke {k_n} 0.3 tangential linear_history 57.1 0.0 0.6 "
            "damping coeff_restitution",
            f"pair_coeff * * cohesion/bond {num(F0)} {R}",
            "fix nve all nve/sphere",
            "fix 2d all enforce2d",
            "timestep 1.0e-5",
            "run 20000",
        ]
    )
    x, v = by_id(lmp, "x"), by_id(lmp, "v")
    gap = np.linalg.norm(x[0] - x[1]) - 2 * R
    # at rest the spring balances the constant overlap attraction: k_n |gap| = F0
    assert gap == pytest.approx(-F0 / k_n, rel=0.02)
    assert np.abs(v).max() < 1e-3 * math.sqrt(F0 * R / m)


def test_grains_poured_later_are_covered(lmp):
    """fix pour announces its largest radius, so grains it inserts after init are in reach."""
    setup_box(lmp, boundary="p p f")
    lmp.commands_list(
        [
            "region slab block -0.015 0.015 -0.015 0.015 0.005 0.018",
            "pair_style hybrid/overlay granular cohesion/bond",
            granular_coeff("granular"),
            "pair_coeff * * cohesion/bond 1.0e-4 1.0e-3",
            "fix grav all gravity 9.81 vector 0 0 -1",
            "fix nve all nve/sphere",
            "fix floor all wall/gran granular hooke 200.0 0.5"
            " tangential linear_history 57.1 0.0 0.6 zplane -0.02 NULL",
            "fix pour all pour 40 1 4767 region slab diam range 1.8e-3 2.4e-3 dens 2500 2500",
            "timestep 2.0e-5",
            "run 1000",
        ]
    )
    assert lmp.get_natoms() == 40
    assert by_id(lmp, "radius").max() > 1.0e-3  # larger than any grain present at init (none)
