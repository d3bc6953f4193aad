"""Shared helpers of the tribocharging tests (test_tribo_*.py).

`physics()` loads tribodem_physics.so (the patch-model physics without LAMMPS) through
ctypes; the deck helpers build small granular systems with fix tribo/patch and pair
coul/patch (docs/fix_tribo_patch.md, docs/pair_coul_patch.md).
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np

from lammps_plugins.patch_physics import DBL_P, INT_P, PHYSICS_FILE, dptr, generate, output_columns, physics  # noqa: F401

def quat_to_matrix(q) -> np.ndarray:
    """Rotation matrix (body -> world) of the unit quaternion (w, x, y, z), independent of the C++."""
    w, x, y, z = q
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
        [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
        [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
    ])


# per-atom output columns of fix tribo/patch (0-based here; docs number them from 1), from the C++
_COLUMNS = output_columns()
COL_Q, COL_QUAT, COL_NPATCH, COL_KEY, COL_PATCH0 = (_COLUMNS.net_charge, _COLUMNS.quat, _COLUMNS.npatch,
                                                    _COLUMNS.patch_key, _COLUMNS.patch0)
# global vector (0-based)
VEC_ABSQ, VEC_NETQ, VEC_NTRANSFER, VEC_NCONTACT, VEC_TYPE0 = 0, 1, 2, 3, 4


LJ_DQ = 0.01    # charge quantum of the lj test decks (reduced units have no default)


def shaken_box_deck(*, n_grains=40, box=6.0, units="lj", npatch="npatch 8", p=0.5, seed=11,
                    extra_fix="", electrostatics=False, pair_extra="", dimension=3,
                    atom_style="sphere", radius_spec="set type 1 diameter 1.0", ntypes=1,
                    create="create_atoms 1 random {n} 4321 box overlap 1.05"):
    """Frictional grains in a periodic box, kept agitated by `agitate` (see agitate_commands).

    lj units: diameter 1, density 1, k_n 2000; contacts last ~25 steps at dt 0.002.
    si units: the same system scaled to 1 mm grains of glass.
    """
    if units == "lj":
        scale, dens, kn, dt = 1.0, 1.0, 2000.0, 0.002
    else:
        scale, dens, kn, dt = 1e-3, 2500.0, 200.0, 2e-5
    L = box * scale
    lj_dq = f" dq {LJ_DQ}" if units == "lj" and " dq " not in f" {extra_fix} " else ""    # no lj default
    zhi = L if dimension == 3 else 0.5 * scale
    zlo = 0.0 if dimension == 3 else -0.5 * scale
    if electrostatics:
        pair = (f"pair_style hybrid/overlay granular coul/patch tp {pair_extra}\n"
                f"pair_coeff * * granular hooke {kn} 0.3 tangential linear_history {kn * 2 / 7} 0.3 0.5 "
                f"damping mass_velocity\npair_coeff * * coul/patch")
        efix = ""
    else:
        pair = (f"pair_style granular\npair_coeff * * hooke {kn} 0.3 tangential linear_history "
                f"{kn * 2 / 7} 0.3 0.5 damping mass_velocity")
        efix = "electrostatics no"
    return f"""
units {units}
dimension {dimension}
atom_style {atom_style}
boundary p p p
comm_modify vel yes
region box block 0 {L} 0 {L} {zlo} {zhi}
create_box {ntypes} box
{create.format(n=n_grains)}
{radius_spec.replace('1.0', str(1.0 * scale)) if units != 'lj' else radius_spec}
set group all density {dens}
{pair}
timestep {dt}
fix tp all tribo/patch {npatch} p {p} seed {seed} {efix} {extra_fix}{lj_dq}
fix nve all nve/sphere {'disc' if dimension == 2 else ''}
{'fix e2d all enforce2d' if dimension == 2 else ''}
"""


def agitate_commands(step_seed: int, speed: float = 2.0, spin: float = 4.0) -> str:
    """Random velocities and angular velocities for all grains (keeps a gas colliding)."""
    return f"""
variable vx atom random(-{speed},{speed},{step_seed})
variable vy atom random(-{speed},{speed},{step_seed + 1})
variable vz atom random(-{speed},{speed},{step_seed + 2})
variable wx atom random(-{spin},{spin},{step_seed + 3})
variable wy atom random(-{spin},{spin},{step_seed + 4})
variable wz atom random(-{spin},{spin},{step_seed + 5})
set group all vx v_vx vy v_vy vz v_vz omega v_wx v_wy v_wz
"""


def gas_deck(*, n_side=4, spacing=1.5, units="lj", fix_args="npatch 8 p 0.5 seed 11", seed=2,
             speed=2.0, spin=6.0, pair="granular", big_every=0, big_diameter=2.0,
             kn=2000.0, dt=0.002, dimension=3):
    """A periodic gas of frictional grains on a jittered lattice with random velocities and
    spins, written out explicitly (`create_atoms single`, `set atom`) so that it is the same
    on any number of ranks. lj units: diameter 1 (or big_diameter for every `big_every`-th
    grain, type 2), density 1, k_n `kn`, contacts ~30 steps at dt 0.002. `pair`: "granular"
    alone, or "coul" for hybrid/overlay granular + coul/patch (fix ID tp)."""
    if units != "lj":
        raise ValueError("gas_deck builds lj decks; scale them yourself for other units")
    if " dq " not in f" {fix_args} ":
        fix_args += f" dq {LJ_DQ}"    # units lj have no default charge quantum
    rng = np.random.default_rng(seed)
    L = n_side * spacing
    cells = list(np.ndindex(*(n_side,) * dimension))
    lines = []
    for k, c in enumerate(cells):
        c = np.array(list(c) + [0] * (3 - dimension))
        pos = (c + 0.5) * spacing + np.r_[rng.uniform(-0.1, 0.1, dimension), np.zeros(3 - dimension)]
        if dimension == 2:
            pos[2] = 0.0
        itype = 2 if big_every and k % big_every == 0 else 1
        lines.append(f"create_atoms {itype} single {pos[0]} {pos[1]} {pos[2]}")
    lines.append("set type 1 diameter 1.0")
    if big_every:
        lines.append(f"set type 2 diameter {big_diameter}")
    lines.append("set group all density 1.0")
    for k in range(len(cells)):
        v = rng.uniform(-speed, speed, 3)
        w = rng.uniform(-spin, spin, 3)
        if dimension == 2:
            v[2] = 0.0
            w[:2] = 0.0
        lines.append(f"set atom {k + 1} vx {v[0]} vy {v[1]} vz {v[2]} omega {w[0]} {w[1]} {w[2]}")
    zlo, zhi = (0.0, L) if dimension == 3 else (-0.5, 0.5)
    gran = f"hooke {kn} 0.2 tangential linear_history {kn * 2 / 7} 0.2 0.5 damping mass_velocity"
    if pair == "coul":
        pairs = (f"pair_style hybrid/overlay granular coul/patch tp\npair_coeff * * granular {gran}\n"
                 "pair_coeff * * coul/patch")
    else:
        pairs = f"pair_style granular\npair_coeff * * {gran}"
        fix_args += " electrostatics no"
    return "\n".join([
        f"units {units}", f"dimension {dimension}", "atom_style sphere", "boundary p p p",
        "comm_modify vel yes", f"region box block 0 {L} 0 {L} {zlo} {zhi}",
        f"create_box {2 if big_every else 1} box", *lines, pairs, f"timestep {dt}",
        f"fix tp all tribo/patch {fix_args}", "fix nve all nve/sphere" + (" disc" if dimension == 2 else ""),
        "fix e2d all enforce2d" if dimension == 2 else "",
        "thermo_modify norm no",
    ]) + "\n"


def gather_state(lmp, comm=None):
    """{id: row of the fix's per-atom array} over all ranks (run inside mpi scripts too)."""
    n = lmp.extract_global("nlocal")
    ids = lmp.numpy.extract_atom("id")[:n].copy()
    arr = lmp.numpy.extract_fix("tp", 1, 2)[:n].copy()
    if comm is not None and comm.size > 1:
        ids = np.concatenate(comm.allgather(ids))
        arr = np.concatenate(comm.allgather(arr))
    order = np.argsort(ids)
    return ids[order], arr[order]


LMP = Path(sys.executable).parent / "lmp"
MPIRUN = Path(sys.executable).parent / "mpirun"


def thermo_rows(log: str) -> list[list[float]]:
    """Every thermo row of a LAMMPS log (all runs), as numbers."""
    rows, inside = [], False
    for line in log.splitlines():
        words = line.split()
        if words[:1] == ["Step"]:
            inside = True
            continue
        if line.startswith("Loop time"):
            inside = False
        elif inside and words:
            try:
                rows.append([float(w) for w in words])
            except ValueError:  # a warning printed between thermo lines
                continue
    return rows


def run_lmp_deck(deck: str, nprocs: int, folder: Path, name: str = "deck.lmp") -> tuple[subprocess.CompletedProcess, str]:
    """`mpirun -np N lmp -in deck` in `folder`; returns (process, log text)."""
    folder = Path(folder)
    (folder / name).write_text(deck)
    log = folder / f"{name}.np{nprocs}.log"
    proc = subprocess.run([str(MPIRUN), "-np", str(nprocs), str(LMP), "-in", name, "-log", str(log)],
                          cwd=folder, capture_output=True, text=True, timeout=300)
    return proc, log.read_text() if log.exists() else ""


def two_bonded_grains_head(atom_style: str, second: tuple[int, float], diameter: float, density: float) -> str:
    """The head of a deck of two grains in a closed box 0..10 (lattice units) in an atom style with
    bonds, ready for `create_bonds single/bond 1 1 2`: grain 1 at x = 4, grain 2 of type second[0]
    at x = second[1] (y = z = 5); bond style zero (a topology without forces)."""
    ntypes, x2 = second
    return f"""atom_style hybrid {atom_style} bond
atom_modify map array
boundary f f f
comm_modify vel yes
region box block 0 10 0 10 0 10
create_box {ntypes} box bond/types 1 extra/bond/per/atom 1 extra/special/per/atom 2
create_atoms 1 single 4.0 5.0 5.0
create_atoms {ntypes} single {x2} 5.0 5.0
set group all diameter {diameter}
set group all density {density}
bond_style zero
bond_coeff 1
"""
