"""A flat charged wall against a brute-force reference (docs/model.md, "Charged walls";
docs/fix_tribo_wall.md, "Region walls").

Donor grains (p = 1, one patch each) rest on the floor and one side of a block region whose
insulating wall is all acceptor (p_D = 0), so each charges the wall patch under it with exactly
qmax_count quanta (rule every-step, nothing moves). The grains are then set at new positions
clear of the wall, and a run of 0 steps with fix tribo/wall as the only force gives each grain's
force and torque (write_dump of fx fy fz tqx tqy tqz). Independently, in Python: the charged wall
patches (the contact points, in distinct lattice cells by the C API's tribodem_lattice_cell_key),
each grain's patch position (its generator from the C API's generate() and its quaternion), and
Coulomb's law summed over every (wall patch, grain patch) pair. A grounded block instead holds no
charge and each grain feels its patch's image across the nearest face. On 1 and 2 ranks.
"""

from __future__ import annotations

import ctypes
import json
from pathlib import Path

import numpy as np
import pytest

from lammps_plugins.patch_physics import dptr, physics
from tribo_common import COL_PATCH0, COL_QUAT, generate, quat_to_matrix
from wall_common import granular_box_deck

RADIUS, DQ, CAP, SEED, AREA = 0.5, 0.01, 10, 3, 0.5
# where the donors charge the wall: resting on the floor z = -4 (x, y) and on the side x = -4 (y, z)
FLOOR = [(-2.3, -1.1), (-0.4, 1.7), (1.2, -0.2), (2.6, 2.4), (0.3, -2.8)]
SIDE = [(-1.0, -1.5), (1.4, 0.9)]
OVERLAP = 0.05
# where the grains are when the forces are measured (none touching the wall; the floor their
# nearest face, for the grounded wall's images)
PROBES = [(-1.9, -0.8, -2.9), (-0.2, 1.3, -3.1), (1.5, 0.1, -2.2), (2.0, 1.8, -3.0), (0.6, -1.6, -2.6),
          (-0.9, 0.2, -1.4), (0.9, -0.6, -3.2)]


def contact_points() -> np.ndarray:
    """The wall point under each donor grain (tag order): where it charges the wall."""
    floor = [(x, y, -4.0) for x, y in FLOOR]
    side = [(-4.0, y, z) for y, z in SIDE]
    return np.array(floor + side)


def deck(wall: str) -> str:
    centres = [(x, y, z + RADIUS - OVERLAP) for x, y, z in contact_points()[:len(FLOOR)]]
    centres += [(x + RADIUS - OVERLAP, y, z) for x, y, z in contact_points()[len(FLOOR):]]
    atoms = "\n".join(f"create_atoms 1 single {x} {y} {z}" for x, y, z in centres)
    moves = "\n".join(f"set atom {k} x {x} y {y} z {z}" for k, (x, y, z) in enumerate(PROBES, start=1))
    return granular_box_deck(atoms, RADIUS) + f"""region room block -4 4 -4 4 -4 4 side in units box
fix tp all tribo/patch npatch 1 p 1.0 seed {SEED} dq {DQ} qmax_count {CAP} rule every-step electrostatics no
fix tw all tribo/wall tp region room pD 0.0 patch_area {AREA} type {wall} seed 3 cutoff hard rcut 30
run {2 * CAP}
{moves}
run 0
write_dump all custom forces.dump id x y z fx fy fz tqx tqy tqz f_tp[*] modify sort id format float %.17g
"""


RUN = """
import json, sys
from mpi4py import MPI
sys.path.insert(0, TESTS)
from driver.lammps_env import new_lammps
from test_wall_plane import deck
lmp = new_lammps(["-log", "none", "-screen", "none"], comm=MPI.COMM_WORLD)
lmp.commands_string(deck(WALL))
vector = [lmp.extract_fix("tw", 0, 1, k) for k in range(11)]
if MPI.COMM_WORLD.rank == 0:
    json.dump(vector, open("vector.json", "w"))
"""


def read_dump(path: Path) -> np.ndarray:
    lines = path.read_text().splitlines()
    start = next(k for k, line in enumerate(lines) if line.startswith("ITEM: ATOMS")) + 1
    return np.array([[float(v) for v in line.split()] for line in lines[start:]])


def grain_patches(rows: np.ndarray):
    """Centres, patch positions and patch charges of the grains (dump rows, id order)."""
    x = rows[:, 1:4]
    tp = rows[:, 10:]
    xa = np.array([x[k] + RADIUS * quat_to_matrix(tp[k, COL_QUAT]) @ generate(SEED, int(tag), 1, p=1.0)[1][0]
                   for k, tag in enumerate(rows[:, 0])])
    return x, xa, tp[:, COL_PATCH0]


@pytest.fixture(scope="module", params=["insulating", "grounded"])
def measured(request, tmp_path_factory):
    from conftest import run_python_mpi

    out = {}
    for nprocs in (1, 2):
        folder = tmp_path_factory.mktemp(f"{request.param}{nprocs}")
        code = RUN.replace("TESTS", repr(str(Path(__file__).parent))).replace("WALL", repr(request.param))
        run_python_mpi(code, nprocs, folder)
        out[nprocs] = (read_dump(folder / "forces.dump"), json.loads((folder / "vector.json").read_text()))
    return request.param, out


def test_wall_patches_in_distinct_lattice_cells():
    # the reference's premise: every donor charges its own wall patch (lattice cell, side sqrt(1.5 A))
    lib = physics()
    side = np.sqrt(1.5 * AREA)
    keys = {lib.tribodem_lattice_cell_key(dptr(np.ascontiguousarray(p)), ctypes.c_double(side))
            for p in contact_points()}
    assert len(keys) == len(contact_points()) and min(keys) >= 0


def test_flat_wall_forces_equal_the_brute_force_sum(measured):
    wall, runs = measured
    rows, vector = runs[1]
    assert np.array_equal(rows, runs[2][0]) or np.allclose(rows, runs[2][0], rtol=1e-14, atol=1e-300)
    assert vector == pytest.approx(runs[2][1], rel=1e-13, abs=1e-300)
    x, xa, q = grain_patches(rows)
    assert np.all(q == CAP * DQ)                                 # every donor gave qmax_count quanta
    n = len(contact_points())
    assert vector[3] == n * CAP                                  # grain-wall transfers
    if wall == "insulating":
        assert vector[0] == -n * CAP * DQ and vector[2] == 0.0     # the wall holds them, exactly
        assert vector[5] == n                                    # charged wall patches
        # Coulomb's law (k_e = 1 in lj units) over every (wall patch, grain patch) pair
        r = xa[:, None, :] - contact_points()[None, :, :]
        d = np.linalg.norm(r, axis=2)
        f = (q[:, None, None] * (-CAP * DQ) * r / d[:, :, None] ** 3).sum(axis=1)
        energy = (q[:, None] * (-CAP * DQ) / d).sum()
    else:
        assert vector[0] == 0.0                                  # grounded: the charge went to ground
        h = xa[:, 2] + 4.0                                       # the floor, every patch's nearest face
        assert np.all(h < 4.0 - np.abs(xa[:, :2]).max(axis=1))
        f = np.zeros_like(xa)
        f[:, 2] = -q * q / (2 * h) ** 2                          # image -q at 2h: towards the floor
        energy = 0.5 * (-q * q / (2 * h)).sum()
    assert np.abs(f).min() > 0 if wall == "insulating" else np.abs(f[:, 2]).min() > 0
    torque = np.cross(xa - x, f)
    assert np.allclose(rows[:, 4:7], f, rtol=1e-10, atol=0)
    assert np.allclose(rows[:, 7:10], torque, rtol=1e-9, atol=1e-15)
    assert np.allclose(vector[7:10], f.sum(axis=0), rtol=1e-10, atol=1e-15)
    assert vector[10] == pytest.approx(energy, rel=1e-10)
