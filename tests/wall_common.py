"""Shared helpers of the charged-wall tests (test_tribo_wall.py, test_wall_region.py,
test_wall_plane.py): the small lj decks of fix tribo/wall (a poured or tumbling bed of grains on
a jittered lattice, one saturated grain near a wall), the wall fix's global vector and the
image-charge check against the formula (docs/model.md, "Charged walls")."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from tribo_common import COL_PATCH0, COL_QUAT, generate, quat_to_matrix

GRAN = "hooke 2000 0.3 tangential linear_history 571 0.3 0.5 damping mass_velocity"
DRUM_R = 3.0
# global vector of fix tribo/wall (0-based; docs/fix_tribo_wall.md "Output")
W_QWALL, W_QGRAIN, W_QSUM, W_NTRANSFER, W_NCONTACT, W_NPATCH, W_AREA, W_FX = range(8)
KE_SI = 8.9875517923e9


def wvec(lmp, k, fix="tw"):
    """Entry k (0-based) of fix tribo/wall `fix`'s global vector."""
    return lmp.extract_fix(fix, 0, 1, k)


def lattice_atoms(xs, ys, zs, *, jitter, seed, keep=lambda x, y, z: True, digits=6):
    """create_atoms single commands of a jittered lattice (the points of xs x ys x zs that `keep`
    accepts): the same grains on any number of ranks (create_atoms random is not decomposition
    independent)."""
    rng = np.random.default_rng(seed)
    lines = []
    for x in xs:
        for y in ys:
            for z in zs:
                if keep(x, y, z):
                    d = rng.uniform(-jitter, jitter, 3)
                    lines.append(f"create_atoms 1 single {x + d[0]:.{digits}f} {y + d[1]:.{digits}f} {z + d[2]:.{digits}f}")
    return "\n".join(lines)


def on_1_and_2_ranks(mpi_python, tmp_path, code: str) -> list:
    """Run the MPI script `code` (TESTS: this folder; it writes result.json on rank 0) on 1 and
    on 2 ranks: the two results."""
    code = code.replace("TESTS", repr(str(Path(__file__).parent)))
    res = []
    for nprocs in (1, 2):
        mpi_python(code, nprocs=nprocs)
        res.append(json.loads((tmp_path / "result.json").read_text()))
    return res


def bed_deck(box: str, atoms: str, walls: str, *, dimension=3, gravity="0 0 -1",
             integrate="fix nve all nve/sphere") -> str:
    """A bed of 1-diameter grains (lj units) with 8 patches each, granular and patch Coulomb forces,
    under gravity (direction `gravity`); `walls`: the regions and wall fixes, given after the time
    step (and fix tribo/patch tp among them); 2D: a monolayer, periodic in z."""
    return f"""
units lj
{"dimension 2" + chr(10) if dimension == 2 else ""}atom_style sphere
boundary f f {"f" if dimension == 3 else "p"}
comm_modify vel yes
region box block {box}
create_box 1 box
{atoms}
set type 1 diameter 1.0
set type 1 density 1.0
pair_style hybrid/overlay granular coul/patch tp
pair_coeff * * granular {GRAN}
pair_coeff * * coul/patch
timestep 0.002
{walls}
fix g all gravity 1.0 vector {gravity}
{integrate}
thermo_modify norm no
"""


def grain_lattice(spacing=1.07, rmax=2.45, jitter=0.04, seed=7):
    """The drum's grains: two layers across its axis, inside radius rmax."""
    return lattice_atoms((-0.56, 0.56), np.arange(-3, 4) * spacing, np.arange(-3, 4) * spacing,
                         jitter=jitter, seed=seed, keep=lambda x, y, z: np.hypot(y, z) <= rmax)


def drum_deck(*, p=0.0, pD=1.0, wall="insulating", extra="", seed=5):
    """A closed drum (lj units: radius 3, length 3, 1-diameter grains) turning at 2 rad/s
    under gravity; fix wall/gran/region on the same cylinder keeps the mechanics."""
    return bed_deck("-2 2 -3.5 3.5 -3.5 3.5", grain_lattice(), f"""variable theta equal 4.0*time
region drum cylinder x 0 0 {DRUM_R} -1.5 1.5 side in units box rotate v_theta 0 0 0 1 0 0
fix tp all tribo/patch npatch 8 p {p} seed {seed} dq 0.002
fix tw all tribo/wall tp cylinder x 0 0 {DRUM_R} -1.5 1.5 pD {pD} patch_area 0.4 type {wall} rotate v_theta seed 3 {extra}
fix dw all wall/gran/region granular {GRAN} region drum""")


def poured_deck(region: str, wall: str, *, p=0.0, pD=1.0) -> str:
    """Grains on a jittered lattice falling under gravity into a region container whose wall
    carries patches (fix wall/gran/region on the same region)."""
    atoms = lattice_atoms(np.arange(-1.6, 1.7, 1.1), np.arange(-1.6, 1.7, 1.1), (0.4, 1.5), jitter=0.04, seed=3,
                          digits=5)
    return bed_deck("-4.5 4.5 -4.5 4.5 -4.5 4.5", atoms, f"""{region}
fix tp all tribo/patch npatch 8 p {p} seed 5 dq 0.002
fix tw all tribo/wall tp region wall pD {pD} patch_area 0.4 type {wall} seed 3 soften/radius 0.5
fix dw all wall/gran/region granular {GRAN} region wall""")


# ------------------------------------------------------------- one saturated grain near a wall

def granular_box_deck(atoms: str, radius: float) -> str:
    """Grains (`atoms`: create_atoms commands) of one radius in the closed box -5..5 (lj units),
    granular contacts only: the start of the decks of one grain near a wall and of the flat wall."""
    return f"""
units lj
atom_style sphere
boundary f f f
comm_modify vel yes
region box block -5 5 -5 5 -5 5
create_box 1 box
{atoms}
set type 1 diameter {2 * radius}
set type 1 density 1.0
pair_style granular
pair_coeff * * {GRAN}
"""


def single_grain_deck(pos, wall_args, *, seed=3, q=0.01, radius=0.5):
    """One grain with one saturated patch (charge +-10 q) in a closed cylinder x 0 0 4 -4 4."""
    grain = granular_box_deck(f"create_atoms 1 single {pos[0]} {pos[1]} {pos[2]}", radius)
    return grain + f"""fix tp all tribo/patch npatch 1 p 0.5 seed {seed} dq {q} qmax_count 10 presaturate yes electrostatics no
fix tw all tribo/wall tp cylinder x 0 0 4 -4 4 pD 0.5 patch_area 0.5 type grounded {wall_args}
"""


def patch_state(lmp):
    """The grain's centre, its patch charge and its rotation matrix (serial, one grain)."""
    arr = lmp.numpy.extract_fix("tp", 1, 2)[:1]
    x = lmp.numpy.extract_atom("x")[:1][0].copy()
    qpatch = arr[0, COL_PATCH0]
    rot = quat_to_matrix(arr[0, COL_QUAT])
    return x, qpatch, rot


def image_expectation(xa, q, ke, normal, h):
    """k_e q (-q) (r - r_img)/|r - r_img|^3 with r_img = r - 2 h n: k_e q^2/(2h)^2 towards the wall."""
    return -ke * q * q / (2 * h) ** 2 * normal


def check_flat_image_force(lmp, deck, axis: int, wall_at: float, gap: float, *, radius=0.5):
    """Run `deck` (single_grain_deck, its patch placed `gap` inside a flat wall at coordinate
    `axis` = wall_at, normal +axis into the container) for 0 steps: the grain's force and torque
    are those of its image; returns the expected force."""
    lmp.commands_string(deck)
    lmp.command("run 0")
    x, q, rot = patch_state(lmp)
    g = generate(3, 1, 1)[1][0]
    xa = x + radius * rot @ g
    h = xa[axis] - wall_at
    assert h == pytest.approx(gap)
    assert abs(q) == pytest.approx(0.1)
    normal = np.eye(3)[axis]
    fexp = image_expectation(xa, q, 1.0, normal, h)
    assert fexp[axis] < 0                                 # attraction towards the wall
    assert np.allclose(lmp.numpy.extract_atom("f")[0], fexp, rtol=1e-12, atol=0)
    assert np.allclose(lmp.numpy.extract_atom("torque")[0], np.cross(xa - x, fexp), rtol=1e-11, atol=1e-18)
    return fexp


def patch_below_wall(axis: int, wall_at: float, gap: float, others, *, radius=0.5, seed=3):
    """Grain centre whose (single) patch sits `gap` inside the wall at coordinate axis = wall_at;
    the other coordinates from `others` (2 values, in x, y, z order)."""
    g = generate(seed, 1, 1)[1][0]
    pos = list(others)
    pos.insert(axis, wall_at + gap - radius * g[axis])
    return np.array(pos)
