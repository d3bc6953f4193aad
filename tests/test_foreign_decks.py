"""The plugin styles in decks written the way a LAMMPS user writes them (not the driver's).

Each case builds a small charged granular gas (tests/tribo_common.py), applies the standard
commands a user combines with the styles (deletion and renumbering of atoms, insertion by
fix pour / fix deposit / create_atoms, balance shift and rcb, comm_style tiled, restarts on
another rank count, atom_style hybrid sphere charge, group subsets, compute pair/local) and
checks after every stage, from the fix's own per-atom output:
- every patch charge has the sign of its patch (donors >= 0, acceptors <= 0), regenerated
  independently from (seed, patch key) through the physics library, within the cap;
- the patch keys are unique and each grain keeps its key through renumbering;
- charge is conserved exactly (integer counts): the net charge changes only by the charge of
  deleted grains;
- no atoms are lost (LAMMPS' default `thermo_modify lost error`).
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from tribo_common import COL_KEY, COL_NPATCH, COL_PATCH0, COL_Q, generate

SEED, P, DQ, CAP = 11, 0.5, 0.01, 4
FIX_ARGS = f"npatch 8 p {P} seed {SEED} dq {DQ} qmax_count {CAP}"

SCRIPT = r"""
import json, sys
import numpy as np
from mpi4py import MPI
from driver.lammps_env import new_lammps
from tribo_common import gas_deck
comm = MPI.COMM_WORLD
lmp = new_lammps()
setup, stages = json.load(open("stages.json"))
lmp.commands_string(setup)
out = []
def state():
    n = lmp.extract_global("nlocal")
    ids = lmp.numpy.extract_atom("id")[:n].copy()
    types = lmp.numpy.extract_atom("type")[:n].copy()
    x = lmp.numpy.extract_atom("x")[:n].copy()
    arr = lmp.numpy.extract_fix("tp", 1, 2)[:n].copy()
    q = lmp.numpy.extract_atom("q")[:n].copy() if lmp.extract_atom("q") is not None else np.zeros(n)
    parts = comm.allgather((ids, types, x, arr, q))
    ids, types, x, arr, q = (np.concatenate([p[k] for p in parts]) for k in range(5))
    order = np.argsort(ids)
    vec = [lmp.extract_fix("tp", 0, 1, k) for k in range(4)]
    return {"ids": ids[order].tolist(), "types": types[order].tolist(), "x": x[order].tolist(),
            "arr": arr[order].tolist(), "q": q[order].tolist(), "vec": vec,
            "natoms": lmp.get_natoms()}
for stage in stages:
    lmp.commands_string(stage)
    out.append(state())
if comm.rank == 0:
    json.dump(out, open("result.json", "w"))
"""


def run_stages(mpi_python, tmp_path: Path, setup: str, stages: list[str], nprocs: int) -> list[dict]:
    (tmp_path / "stages.json").write_text(json.dumps([setup, stages]))
    mpi_python(SCRIPT, nprocs=nprocs)
    return json.loads((tmp_path / "result.json").read_text())


def gas(n_side=5, pair="coul", extra="", fix_args=FIX_ARGS, prefix="", **kw) -> str:
    from tribo_common import gas_deck

    return prefix + gas_deck(n_side=n_side, spacing=1.6, pair=pair, fix_args=fix_args + extra, **kw)


def check_patches(st: dict, seed=SEED, p=P, dq=DQ, cap=CAP) -> np.ndarray:
    """Signs, cap, whole quanta and the net column of every grain; returns the keys."""
    arr = np.array(st["arr"])
    keys = arr[:, COL_KEY].astype(np.int64)
    assert len(np.unique(keys)) == len(keys), "patch keys must be unique"
    assert np.all(keys > 0)
    for row, key in zip(arr, keys):
        n = int(row[COL_NPATCH])
        counts = row[COL_PATCH0:COL_PATCH0 + n] / dq
        assert np.allclose(counts, np.round(counts), atol=1e-9)
        assert np.all(np.abs(counts) <= cap + 1e-9)
        assert np.all(row[COL_PATCH0 + n:] == 0)
        if n:
            donor = generate(seed, int(key), n, p=p)[2].astype(bool)
            assert np.all(counts[donor] >= 0) and np.all(counts[~donor] <= 0), f"wrong sign on key {key}"
        assert row[COL_Q] == pytest.approx(counts.sum() * dq, abs=1e-12)
    return keys


def net(st: dict) -> float:
    return float(np.sum(np.array(st["arr"])[:, COL_Q]))


def key_by_position(st: dict) -> dict[tuple, int]:
    arr = np.array(st["arr"])
    return {tuple(np.round(x, 9)): int(k) for x, k in zip(st["x"], arr[:, COL_KEY])}


AGITATE = "velocity all create 3.0 {seed} loop geom\nrun {n}"


# ------------------------------------------------------------- renumbering

@pytest.mark.parametrize("renumber", [
    "delete_atoms region hole",                     # compress yes (the default)
    "delete_atoms region hole compress no\nreset_atoms id",
])
@pytest.mark.parametrize("nprocs", [1, 2])
def test_patches_stay_with_grains_through_renumbering(mpi_python, tmp_path, renumber, nprocs):
    setup = gas() + "region hole sphere 2.0 2.0 2.0 1.7\n"
    stages = [AGITATE.format(seed=3, n=600), renumber + "\nrun 0", AGITATE.format(seed=4, n=600)]
    before, renumbered, after = run_stages(mpi_python, tmp_path, setup, stages, nprocs)
    assert before["vec"][2] > 50                                  # charged before deletion
    check_patches(before)
    assert renumbered["natoms"] < before["natoms"]
    # ids were renumbered, but the keys stay with the grains (matched by position)
    assert max(renumbered["ids"]) == renumbered["natoms"]
    keys_before = key_by_position(before)
    for pos, key in key_by_position(renumbered).items():
        assert keys_before[pos] == key
    check_patches(renumbered)
    check_patches(after)
    assert after["vec"][2] > renumbered["vec"][2]                 # transfers went on
    # conservation: the net charge changed only by the deleted grains' charge, then not at all
    assert before["vec"][1] == 0.0
    assert after["vec"][1] == renumbered["vec"][1] == pytest.approx(net(renumbered), abs=1e-12)


# ------------------------------------------------------------- insertion

@pytest.mark.parametrize("nprocs", [1, 2])
def test_inserted_grains_get_fresh_keys(mpi_python, tmp_path, nprocs):
    # create_atoms between runs, after a renumbering that lowered the largest ID, then
    # fix deposit during a run: every new grain gets a key above all earlier keys
    setup = gas() + "region hole sphere 2.0 2.0 2.0 1.7\nregion top block 0 8 0 8 6.5 7.8\n"
    stages = [
        AGITATE.format(seed=3, n=400),
        "delete_atoms region hole\ncreate_atoms 1 random 6 777 hole overlap 1.05\n"
        "set type 1 diameter 1.0\nset group all density 1.0\nrun 0",
        "fix dep all deposit 5 1 40 4242 region top near 1.05 vz -1.0 -1.0\nrun 400\nunfix dep",
        AGITATE.format(seed=5, n=400),
    ]
    first, created, deposited, after = run_stages(mpi_python, tmp_path, setup, stages, nprocs)
    k0 = check_patches(first)
    k1 = check_patches(created)
    new = np.setdiff1d(k1, k0)
    assert len(new) == 6 and new.min() > k0.max()
    k2 = check_patches(deposited)
    assert deposited["natoms"] == created["natoms"] + 5
    assert np.setdiff1d(k2, k1).min() > k1.max()
    check_patches(after)
    assert after["vec"][1] == created["vec"][1]                   # insertion adds no charge


@pytest.mark.parametrize("nprocs", [1, 2])
def test_fix_pour_in_si_units(mpi_python, tmp_path, nprocs):
    # grains of 1 mm poured into a box with gravity, atom_style hybrid sphere charge (q mirrors
    # the grain charge), default charge quantum of SI units; q_max 4 dq
    deck = f"""
units si
atom_style hybrid sphere charge
boundary p p fm
comm_modify vel yes
region box block 0 0.01 0 0.01 0 0.03
create_box 1 box
region pour block 0.001 0.009 0.001 0.009 0.012 0.028
pair_style hybrid/overlay granular coul/patch tp rcut/diameter 1.0 soften/radius 0.5
pair_coeff * * granular hooke 200 0.5 tangential linear_history 57 0.5 0.5 damping mass_velocity
pair_coeff * * coul/patch
fix floor all wall/gran granular hooke 200 0.5 tangential linear_history 57 0.5 0.5 damping mass_velocity zplane 0 NULL
timestep 2e-5
fix tp all tribo/patch npatch 8 p {P} seed {SEED} qmax_count {CAP}
fix grav all gravity 9.81 vector 0 0 -1
fix nve all nve/sphere
fix pour all pour 60 1 4321 region pour diam one 0.001 dens 2500 2500 vel 0 0 0 0 -0.5
"""
    stages = ["run 6000", "unfix pour\nrun 3000"]
    poured, settled = run_stages(mpi_python, tmp_path, deck, stages, nprocs)
    dq = 4e-11
    assert poured["natoms"] == 60
    for st in (poured, settled):
        check_patches(st, dq=dq)
        assert st["vec"][1] == 0.0
        assert np.allclose(st["q"], np.array(st["arr"])[:, COL_Q], rtol=0, atol=1e-22)
    assert settled["vec"][2] > 0                                   # the bed charged


# ------------------------------------------------------------- decomposition

BALANCE_DUMP = "balance 1.0 shift xyz 10 1.02\nwrite_dump all custom between.dump id f_tp[*] modify sort id format float %.17g\nrun 0"


@pytest.mark.parametrize("nprocs", [2])
def test_per_atom_output_right_after_balance(mpi_python, tmp_path, nprocs):
    setup = gas()
    stages = [AGITATE.format(seed=3, n=600), BALANCE_DUMP]
    before, after = run_stages(mpi_python, tmp_path, setup, stages, nprocs)
    rows = np.loadtxt(tmp_path / "between.dump", skiprows=9)
    assert np.array_equal(rows[:, 0].astype(int), before["ids"])
    # the rows LAMMPS read between the runs (after atoms moved) equal the state before them
    assert np.array_equal(rows[:, 1:], np.array(before["arr"]))


TILED = "comm_style tiled\nnewton off\n"


def test_comm_style_tiled_same_transfers_on_1_and_2_ranks(mpi_python, tmp_path):
    stages = ["balance 1.0 rcb\nrun 400", "balance 1.0 rcb\nrun 400"]
    r1 = run_stages(mpi_python, tmp_path, gas(prefix=TILED), stages, 1)
    r2 = run_stages(mpi_python, tmp_path, gas(prefix=TILED), stages, 2)
    assert r1[0]["vec"][2] > 30
    for a, b in zip(r1, r2):
        check_patches(b)
        assert a["vec"][2] == b["vec"][2] and a["vec"][1] == b["vec"][1] == 0.0
    s1, s2 = np.array(r1[0]["arr"]), np.array(r2[0]["arr"])
    assert np.array_equal(s1[:, COL_PATCH0:], s2[:, COL_PATCH0:])


def test_comm_style_tiled_with_newton_on_is_refused(lmp):
    from tribo_common import gas_deck

    with pytest.raises(Exception, match="comm_style tiled.*newton off"):
        lmp.commands_string("comm_style tiled\n" + gas_deck(n_side=2, pair="coul", fix_args=FIX_ARGS) + "run 0")


def test_restart_after_renumbering_on_another_rank_count(mpi_python, tmp_path):
    setup = gas() + "region hole sphere 2.0 2.0 2.0 1.7\n"
    stages = [AGITATE.format(seed=3, n=500), "delete_atoms region hole\nrun 100\nwrite_restart tp.restart"]
    _, written = run_stages(mpi_python, tmp_path, setup, stages, 2)
    reread = (
        "read_restart tp.restart\ncomm_modify vel yes\n"
        "pair_style hybrid/overlay granular coul/patch tp\n"
        "pair_coeff * * granular hooke 2000.0 0.2 tangential linear_history 571.4 0.2 0.5 damping mass_velocity\n"
        f"pair_coeff * * coul/patch\nfix tp all tribo/patch {FIX_ARGS}\nfix nve all nve/sphere\n"
    )
    stages = ["run 0", AGITATE.format(seed=7, n=500)]
    restarted, later = run_stages(mpi_python, tmp_path, reread, stages, 1)
    a, b = np.array(written["arr"]), np.array(restarted["arr"])
    assert restarted["ids"] == written["ids"]
    assert np.array_equal(a[:, COL_KEY], b[:, COL_KEY]) and np.array_equal(a[:, COL_PATCH0:], b[:, COL_PATCH0:])
    assert restarted["vec"][2] == written["vec"][2]               # the transfer total carries on
    check_patches(later)
    assert later["vec"][2] > restarted["vec"][2]
    assert later["vec"][1] == pytest.approx(written["vec"][1], abs=1e-12)


# ------------------------------------------------------------- group subsets, outputs

@pytest.mark.parametrize("nprocs", [1, 2])
def test_fix_on_a_group_subset(mpi_python, tmp_path, nprocs):
    from tribo_common import gas_deck

    deck = gas_deck(n_side=5, spacing=1.6, pair="coul", fix_args=FIX_ARGS)
    deck = deck.replace("fix tp all tribo/patch", "group half id <= 60\nfix tp half tribo/patch")
    stages = [AGITATE.format(seed=3, n=800)]
    (st,) = run_stages(mpi_python, tmp_path, deck, stages, nprocs)
    arr = np.array(st["arr"])
    outside = np.array(st["ids"]) > 60
    assert np.all(arr[outside, COL_NPATCH] == 0) and np.all(arr[outside, COL_PATCH0:] == 0)
    assert st["vec"][2] > 10 and st["vec"][1] == 0.0
    check_patches(st)


def test_compute_pair_local_under_hybrid_overlay(lmp):
    # two charged grains out of contact: the only force is coul/patch's, so its extra values
    # (force on i, p13..p15 after granular's 12 under hybrid/overlay) equal LAMMPS' force on i
    lmp.commands_string(f"""
units lj
atom_style sphere
boundary p p p
comm_modify vel yes
region box block -5 5 -5 5 -5 5
create_box 1 box
create_atoms 1 single 0 0 0
create_atoms 1 single 1.3 0.2 0.1
set type 1 diameter 1.0
set group all density 1.0
pair_style hybrid/overlay granular coul/patch tp rcut/diameter 1.5
pair_coeff * * granular hooke 2000 0.3 tangential linear_history 500 0.3 0.5 damping mass_velocity
pair_coeff * * coul/patch
fix tp all tribo/patch npatch 8 p 0.5 seed 11 dq 0.1 qmax_count 3 presaturate yes
fix nve all nve/sphere
compute pl all pair/local dist eng p13 p14 p15 p16 p17 p18
compute cp all pair coul/patch
thermo_style custom step pe c_cp
run 0
""")
    local = lmp.numpy.extract_compute("pl", 2, 2)
    f = lmp.numpy.extract_atom("f")
    t = lmp.numpy.extract_atom("torque")
    ids = lmp.numpy.extract_atom("id")
    i = int(np.argmin(ids))
    row = np.atleast_2d(local)[0]
    assert abs(row[1]) > 0 and row[1] == pytest.approx(lmp.extract_compute("cp", 0, 0), rel=1e-12)
    sign = 1.0 if np.allclose(row[2:5], f[i]) else -1.0          # the pair's i is either grain
    assert np.allclose(sign * row[2:5], f[i], rtol=1e-10, atol=0)
    assert np.linalg.norm(f[i]) > 0
    if sign > 0:
        assert np.allclose(row[5:8], t[i], rtol=1e-10, atol=1e-15)


def _lmp_exe() -> Path:
    return Path(sys.executable).parent / "lmp"


def test_pair_write_is_refused(tmp_path):
    deck = tmp_path / "in.write"
    deck.write_text("""
units lj
atom_style sphere
region box block -5 5 -5 5 -5 5
create_box 1 box
create_atoms 1 single 0 0 0
create_atoms 1 single 1.3 0.2 0.1
set type 1 diameter 1.0
pair_style coul/patch tp
pair_coeff * *
fix tp all tribo/patch npatch 8 dq 0.1 presaturate yes
run 0
pair_write 1 1 10 r 0.5 1.5 table.txt TEST
""")
    proc = subprocess.run([str(_lmp_exe()), "-in", str(deck)], cwd=tmp_path, capture_output=True, text=True,
                          timeout=120)
    assert proc.returncode != 0
    assert "pair_write is not supported" in proc.stdout + proc.stderr


# ------------------------------------------------------------- misuse gets clear errors

def test_lj_units_need_dq(lmp):
    from tribo_common import gas_deck

    deck = gas_deck(n_side=2, pair="granular", fix_args="npatch 8 dq 0.01").replace(" dq 0.01", "")
    with pytest.raises(Exception, match="units lj .* keyword dq"):
        lmp.commands_string(deck)


def test_electrostatics_no_with_coul_patch_is_refused(lmp):
    from tribo_common import gas_deck

    deck = gas_deck(n_side=2, pair="coul", fix_args=FIX_ARGS + " electrostatics no")
    with pytest.raises(Exception, match="electrostatics no, but pair coul/patch names it"):
        lmp.commands_string(deck + "run 0")


def test_redefining_the_fix_warns(tmp_path):
    from tribo_common import gas_deck

    deck = tmp_path / "in.redefine"
    deck.write_text(gas_deck(n_side=2, pair="coul", fix_args=FIX_ARGS) + "run 10\n"
                    f"fix tp all tribo/patch {FIX_ARGS}\nrun 10\n")
    proc = subprocess.run([str(_lmp_exe()), "-in", str(deck)], cwd=tmp_path, capture_output=True, text=True,
                          timeout=120)
    assert proc.returncode == 0, proc.stdout[-2000:]
    assert "a fix with this ID was replaced" in proc.stdout


def test_write_data_then_read_data_warns_that_patch_charges_are_gone(tmp_path):
    deck = tmp_path / "in.data"
    charged = gas(n_side=3).replace("atom_style sphere", "atom_style hybrid sphere charge")
    deck.write_text(charged + "velocity all create 3.0 3 loop geom\nrun 600\nmass * 1.0\nwrite_data charged.data\n"
                    "clear\natom_style hybrid sphere charge\nread_data charged.data\n" +
                    "\n".join(line for line in charged.splitlines()
                              if line.split()[:1] and line.split()[0] in ("pair_style", "pair_coeff", "fix",
                                                                          "comm_modify", "timestep")) +
                    "\nrun 0\n")
    proc = subprocess.run([str(_lmp_exe()), "-in", str(deck)], cwd=tmp_path, capture_output=True, text=True,
                          timeout=120)
    assert proc.returncode == 0, proc.stdout[-2000:]
    assert "write_data keeps no patch charges" in proc.stdout
