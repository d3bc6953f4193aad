"""fix tribo/patch in real LAMMPS runs (docs/model.md, "Transfer rule", "Saturation charge",
"Bi-disperse net charge" and "Invariants"): charge conservation
on 1 and 2 ranks, caps and signs, p = 0 / 1, 1 vs 2 ranks, restart, replay of the transfer
log by an independent Python implementation of the rule, fix pour, lj / si / 2D, saturation
and bi-disperse charge signs, and the error messages."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from tribo_common import (LJ_DQ, COL_NPATCH, COL_PATCH0, COL_QUAT, VEC_ABSQ, VEC_NCONTACT, VEC_NETQ,
                                VEC_NTRANSFER, VEC_TYPE0, agitate_commands, gas_deck, gather_state,
                                generate)

CAP = 10


def vec(lmp, k):
    return lmp.extract_fix("tp", 0, 1, k)


def donor_flags(ids, seed, npatch, p, dim=3):
    return {int(t): generate(seed, int(t), npatch, dim=dim, p=p)[2] for t in ids}


def check_patch_bounds(ids, arr, seed, npatch, p, dq, cap=CAP, dim=3):
    """every patch within q_max, donors >= 0, acceptors <= 0; returns the number saturated"""
    flags = donor_flags(ids, seed, npatch, p, dim)
    nsat = 0
    for t, row in zip(ids, arr):
        q = row[COL_PATCH0:COL_PATCH0 + npatch] / dq
        assert np.allclose(q, np.round(q), atol=1e-9)          # whole quanta
        assert np.all(np.abs(q) <= cap + 1e-9)
        d = flags[int(t)].astype(bool)
        assert np.all(q[d] >= 0) and np.all(q[~d] <= 0)
        assert np.isclose(row[0] / dq, q.sum())
        nsat += int(np.sum(np.isclose(np.abs(q), cap)))
    return nsat


# ------------------------------------------------------------- conservation, 1 and 2 ranks

CONSERVE = r"""
import json
import numpy as np
from mpi4py import MPI
from driver.lammps_env import new_lammps
from tribo_common import gas_deck, gather_state
comm = MPI.COMM_WORLD
lmp = new_lammps()
lmp.commands_string(gas_deck(n_side=5, spacing=1.6, pair="coul",
                             fix_args="npatch 8 p 0.5 seed 11 dq 0.01 qmax_count 4 LOG"))
out = {"net": [], "absq": [], "ntr": [], "states": []}
for chunk in range(8):
    if chunk > 0:   # re-agitate (velocity create sums over ranks: round-off differs with nprocs)
        lmp.command(f"velocity all create 3.0 {chunk + 1} loop geom")
    lmp.command("run 400")
    out["net"].append(lmp.extract_fix("tp", 0, 1, 1))
    out["absq"].append(lmp.extract_fix("tp", 0, 1, 0))
    out["ntr"].append(lmp.extract_fix("tp", 0, 1, 2))
    ids, arr = gather_state(lmp, comm)
    out["states"].append([ids.tolist(), arr.tolist()])
if comm.rank == 0:
    json.dump(out, open("result.json", "w"))
"""


def run_conserve(mpi_python, tmp_path, nprocs, log=""):
    mpi_python(CONSERVE.replace("LOG", log), nprocs=nprocs)
    return json.loads((tmp_path / "result.json").read_text())


@pytest.mark.parametrize("nprocs", [1, 2])
def test_conservation_caps_and_signs(mpi_python, tmp_path, nprocs):
    res = run_conserve(mpi_python, tmp_path, nprocs)
    assert res["ntr"][-1] > 300                      # plenty of transfers happened
    assert all(n == 0.0 for n in res["net"])         # integer counts: exactly zero
    nsat = 0
    for (ids, arr), absq in zip(res["states"], res["absq"]):
        arr = np.array(arr)
        assert len(ids) == 125
        assert np.sum(arr[:, 0]) == pytest.approx(0.0, abs=1e-12)
        assert np.isclose(np.abs(arr[:, COL_PATCH0:]).sum(), absq)
        nsat = check_patch_bounds(ids, arr, 11, 8, 0.5, 0.01, cap=4)
        assert np.allclose(np.linalg.norm(arr[:, COL_QUAT], axis=1), 1.0, atol=1e-13)
    assert nsat > 20                                  # the cap was really reached


def test_same_transfers_on_1_and_2_ranks(mpi_python, tmp_path):
    # a deterministic configuration: the transfers (and their order of resolution) do not
    # depend on the decomposition; compared over the first chunk, before round-off in the
    # forces (summed in another order on 2 ranks) can change a trajectory
    r1 = run_conserve(mpi_python, tmp_path, 1)
    r2 = run_conserve(mpi_python, tmp_path, 2)
    assert r1["ntr"][0] > 30
    assert r1["ntr"][0] == r2["ntr"][0]
    s1, s2 = np.array(r1["states"][0][1]), np.array(r2["states"][0][1])
    assert np.array_equal(s1[:, COL_PATCH0:], s2[:, COL_PATCH0:])
    assert np.allclose(s1[:, COL_QUAT], s2[:, COL_QUAT], rtol=0, atol=1e-12)


@pytest.mark.parametrize("p", [0.0, 1.0])
def test_p_zero_or_one_gives_no_charge(lmp, p):
    lmp.commands_string(gas_deck(fix_args=f"npatch 8 p {p} seed 3"))
    contacts = 0
    for _ in range(5):
        lmp.command("run 400")
        contacts += vec(lmp, VEC_NCONTACT)
    assert contacts > 0
    assert vec(lmp, VEC_ABSQ) == 0.0 and vec(lmp, VEC_NTRANSFER) == 0.0 and vec(lmp, VEC_NETQ) == 0.0


def touching_pairs(lmp, box):
    """grain pairs with |x_i - x_j| < R_i + R_j in a periodic cube (minimum image), brute force"""
    n = lmp.extract_global("nlocal")
    x = lmp.numpy.extract_atom("x")[:n]
    radius = lmp.numpy.extract_atom("radius")[:n]
    d = x[:, None, :] - x[None, :, :]
    d -= box * np.round(d / box)
    near = np.linalg.norm(d, axis=2) < radius[:, None] + radius[None, :]
    return int(np.triu(near, k=1).sum())


@pytest.mark.parametrize("saturated", [False, True])
def test_contact_count_matches_brute_force(lmp, saturated):
    """Output 4 counts every touching pair, also where the transfer step lists no candidates at
    all (a saturated bed: no grain can transfer) and while the bed is charging."""
    n_side, spacing = 5, 1.08
    extra = " presaturate yes" if saturated else ""
    lmp.commands_string(gas_deck(n_side=n_side, spacing=spacing, fix_args=f"npatch 8 p 0.5 seed 5{extra}"))
    counts = []
    for _ in range(4):
        lmp.command("run 150")
        counts.append(vec(lmp, VEC_NCONTACT))
        assert counts[-1] == touching_pairs(lmp, n_side * spacing)
    assert sum(counts) > 20    # dense enough to touch
    assert (vec(lmp, VEC_NTRANSFER) == 0) == saturated


# ------------------------------------------------------------- restart

def test_restart_continues_with_same_charges(tmp_path):
    from driver.lammps_env import new_lammps

    deck = gas_deck(fix_args="npatch 8 p 0.5 seed 11 dq 1")
    restart = tmp_path / "tribo.restart"
    a = new_lammps()
    a.commands_string(deck)
    a.command("run 1500")
    a.command(f"write_restart {restart}")
    ids0, arr0 = gather_state(a)
    ntr0 = vec(a, VEC_NTRANSFER)
    a.command("run 1500")
    ids_a, arr_a = gather_state(a)
    ntr_a = vec(a, VEC_NTRANSFER)
    a.close()
    assert ntr0 > 50 and ntr_a > ntr0

    b = new_lammps()
    gran = [line for line in deck.splitlines() if line.startswith(("pair_", "timestep", "fix ", "comm_"))]
    b.command(f"read_restart {restart}")
    b.commands_string("\n".join(gran))
    b.command("run 0")
    ids1, arr1 = gather_state(b)
    assert np.array_equal(ids0, ids1)
    assert np.array_equal(arr0, arr1)                 # patch charges and quaternions restored
    assert vec(b, VEC_NTRANSFER) == ntr0
    b.command("run 1500")
    ids_b, arr_b = gather_state(b)
    # the continued run is the uninterrupted one (contact memory and history restored)
    assert vec(b, VEC_NTRANSFER) == ntr_a
    assert np.array_equal(arr_a[:, COL_PATCH0:], arr_b[:, COL_PATCH0:])
    b.close()


RESTART_2RANKS = r"""
import json
import numpy as np
from mpi4py import MPI
from driver.lammps_env import new_lammps
from tribo_common import gas_deck, gather_state
comm = MPI.COMM_WORLD
lmp = new_lammps()
lmp.commands_string(gas_deck(fix_args="npatch 8 p 0.5 seed 11 dq 1"))
lmp.command("run 1500")
lmp.command("write_restart two.restart")
ids, arr = gather_state(lmp, comm)
ntr = lmp.extract_fix("tp", 0, 1, 2)
if comm.rank == 0:
    json.dump({"ids": ids.tolist(), "arr": arr.tolist(), "ntr": ntr}, open("result.json", "w"))
"""


def test_restart_written_on_2_ranks_read_on_1(mpi_python, tmp_path, lmp):
    mpi_python(RESTART_2RANKS, nprocs=2)
    ref = json.loads((tmp_path / "result.json").read_text())
    deck = gas_deck(fix_args="npatch 8 p 0.5 seed 11 dq 1")
    lmp.command(f"read_restart {tmp_path / 'two.restart'}")
    lmp.commands_string("\n".join(line for line in deck.splitlines()
                                   if line.startswith(("pair_", "timestep", "fix ", "comm_"))))
    lmp.command("run 0")
    ids, arr = gather_state(lmp)
    assert ref["ntr"] > 50 and vec(lmp, VEC_NTRANSFER) == ref["ntr"]
    assert np.array_equal(ids, np.array(ref["ids"]))
    assert np.array_equal(arr, np.array(ref["arr"]))


# ------------------------------------------------------------- transfer log replay

def replay(log_lines, nsteps, donors, cap, rule, maxpatch):
    """Independent implementation of the transfer rule (docs/model.md, "Transfer rule") and of the
    documented conflict resolution, driven by the logged contacts (C lines)."""
    contacts = {}
    for line in log_lines:
        f = line.split()
        if f[0] == "C":
            contacts.setdefault(int(f[1]), []).append((int(f[2]), int(f[3]), int(f[4]), int(f[5])))
    counts = {t: np.zeros(len(d), dtype=int) for t, d in donors.items()}
    memory = {}
    transfers = []
    for step in range(1, nsteps + 1):
        new_memory, proposals = {}, []
        for lo, hi, a, b in contacts.get(step, []):
            remembered = memory.get((lo, hi))
            new_memory[(lo, hi)] = remembered
            if rule == "onset" and remembered == (a, b):
                continue
            da, db = donors[lo][a], donors[hi][b]
            ca, cb = counts[lo][a], counts[hi][b]
            if da and not db and ca < cap and -cb < cap:
                proposals.append((lo, a, hi, b, +1))
            elif db and not da and cb < cap and -ca < cap:
                proposals.append((lo, a, hi, b, -1))
            else:
                new_memory[(lo, hi)] = (a, b)
        best = {}
        for lo, a, hi, b, _ in proposals:
            for patch in ((lo, a), (hi, b)):
                best[patch] = min(best.get(patch, (math.inf, math.inf)), (lo, hi))
        for lo, a, hi, b, direction in sorted(proposals):
            if best[(lo, a)] == (lo, hi) and best[(hi, b)] == (lo, hi):
                counts[lo][a] += direction
                counts[hi][b] -= direction
                new_memory[(lo, hi)] = (a, b)
                transfers.append((step, lo, hi, a, b, counts[lo][a], counts[hi][b]))
        memory = new_memory
    return counts, transfers


@pytest.mark.parametrize("rule", ["onset", "every-step"])
def test_log_replay_in_python(lmp, tmp_path, rule):
    log = tmp_path / "transfers.log"
    p, seed, dq, nsteps = 0.4, 13, 0.5, 3000
    lmp.commands_string(gas_deck(fix_args=f"npatch 8 p {p} seed {seed} dq {dq} rule {rule} "
                                          f"log {log} log/contacts yes"))
    lmp.command(f"run {nsteps}")
    ids, arr = gather_state(lmp)
    lmp.command("unfix tp")    # closes the log
    lines = [line for line in log.read_text().splitlines() if not line.startswith("#")]
    donors = donor_flags(ids, seed, 8, p)
    counts, transfers = replay(lines, nsteps, donors, CAP, rule, 8)
    logged = [(int(f[1]), int(f[2]), int(f[3]), int(f[4]), int(f[5]), round(float(f[6]) / dq),
               round(float(f[7]) / dq)) for f in (line.split() for line in lines) if f[0] == "T"]
    assert len(transfers) > 100
    assert sorted(transfers) == sorted(logged)
    for t, row in zip(ids, arr):
        assert np.array_equal(np.round(row[COL_PATCH0:COL_PATCH0 + 8] / dq).astype(int), counts[int(t)])


# ------------------------------------------------------------- inserted grains, units, 2D

def test_poured_grains_get_patches_and_charge(lmp):
    # no grain exists when the styles are defined: coul/patch takes the grain size from fix pour;
    # atom->q mirrors the grains' net charge (atom_style hybrid sphere charge). Softened patch
    # charges keep the pair forces bounded: with point charges one realisation of this chaotic pour
    # (rounding-level differences grow from step ~2300) lost a grain through the top at step ~5400.
    lmp.commands_string("""
units lj
atom_style hybrid sphere charge
boundary p p fm
comm_modify vel yes
region box block 0 8 0 8 0 30
create_box 1 box
pair_style hybrid/overlay granular coul/patch tp soften/radius 0.5
pair_coeff * * granular hooke 2000 0.2 tangential linear_history 571 0.2 0.5 damping mass_velocity
pair_coeff * * coul/patch
fix floor all wall/gran granular hooke 2000 0.2 tangential linear_history 571 0.2 0.5 damping mass_velocity zplane 0 NULL
fix tp all tribo/patch npatch 8 p 0.5 seed 4 dq 0.01
region slab block 0.5 7.5 0.5 7.5 10 29
fix ins all pour 120 1 4767 region slab diam one 1.0 dens 1 1 vel 0 0 0 0 -2
fix g all gravity 5.0 vector 0 0 -1
fix nve all nve/sphere
timestep 0.002
""")
    lmp.command("run 6000")
    ids, arr = gather_state(lmp)
    assert len(ids) == 120
    assert np.all(arr[:, COL_NPATCH] == 8)
    assert vec(lmp, VEC_NETQ) == 0.0
    charged = np.abs(arr[:, COL_PATCH0:]).sum(axis=1) > 0
    assert charged.sum() > 60
    check_patch_bounds(ids, arr, 4, 8, 0.5, 0.01)
    n = lmp.extract_global("nlocal")
    order = np.argsort(lmp.numpy.extract_atom("id")[:n])
    assert np.array_equal(lmp.numpy.extract_atom("q")[:n][order], arr[:, 0])
    lmp.command("variable e equal ecoul")
    assert lmp.extract_variable("e") != 0.0      # the poured, charged grains interact


def test_si_units_default_quantum(lmp):
    # the same gas scaled to 1 mm glass grains; default dq = 4e-11 C
    deck = gas_deck(fix_args="npatch 8 p 0.5 seed 11").replace(f" dq {LJ_DQ}", "")
    deck = deck.replace("units lj", "units si")
    scale = 1e-3
    out = []
    for line in deck.splitlines():
        f = line.split()
        if f[:2] == ["create_atoms", "1"] or f[:2] == ["create_atoms", "2"]:
            line = " ".join(f[:3] + [str(float(v) * scale) for v in f[3:]])
        elif f[:2] == ["region", "box"]:
            line = " ".join(f[:3] + [str(float(v) * scale) for v in f[3:]])
        elif f[:1] == ["set"] and "vx" in f:
            line = " ".join(w if not w.replace(".", "").replace("-", "").replace("e", "").isdigit()
                            or i < 3 else str(float(w) * 0.1) for i, w in enumerate(f))
        elif f[:3] == ["set", "type", "1"]:
            line = "set type 1 diameter 0.001"
        elif f[:3] == ["set", "group", "all"]:
            line = "set group all density 2500"
        elif f[:1] == ["pair_coeff"]:
            line = ("pair_coeff * * hooke 200 0.2 tangential linear_history 57 0.2 0.5 "
                    "damping mass_velocity")
        elif f[:1] == ["timestep"]:
            line = "timestep 1e-5"
        out.append(line)
    lmp.commands_string("\n".join(out))
    lmp.command("run 3000")
    ids, arr = gather_state(lmp)
    assert vec(lmp, VEC_NTRANSFER) > 20
    assert vec(lmp, VEC_NETQ) == 0.0
    assert np.isclose(vec(lmp, VEC_ABSQ), 2 * 4e-11 * vec(lmp, VEC_NTRANSFER), rtol=1e-12)
    check_patch_bounds(ids, arr, 11, 8, 0.5, 4e-11)


def test_2d_disks(lmp):
    lmp.commands_string(gas_deck(n_side=8, dimension=2, fix_args="npatch 6 p 0.5 seed 8 dq 1"))
    lmp.command("run 4000")
    ids, arr = gather_state(lmp)
    assert vec(lmp, VEC_NTRANSFER) > 50 and vec(lmp, VEC_NETQ) == 0.0
    quat = arr[:, COL_QUAT]
    assert np.allclose(quat[:, 1:3], 0.0, atol=1e-15)     # rotation about z only
    assert np.allclose(np.linalg.norm(quat, axis=1), 1.0)
    check_patch_bounds(ids, arr, 8, 6, 0.5, 1.0, dim=2)


# ------------------------------------------------------------- saturation (docs/model.md, "Saturation charge")

def agitated_run(lmp, chunks, steps=2000):
    for k in range(chunks):
        lmp.commands_string(agitate_commands(100 + 7 * k, speed=3.0, spin=8.0))
        lmp.command(f"run {steps}")


@pytest.mark.parametrize("p", [0.2, 0.5, 0.8])
def test_monodisperse_saturation(lmp, p):
    n_grains, npatch, seed = 125, 8, 5
    lmp.commands_string(gas_deck(n_side=5, spacing=1.6,
                                 fix_args=f"npatch {npatch} p {p} seed {seed} dq 1 qmax_count {CAP}"))
    agitated_run(lmp, 45)
    absq = vec(lmp, VEC_ABSQ)
    theory = CAP * n_grains * npatch * 2 * min(p, 1 - p)
    assert abs(absq - theory) <= 0.10 * theory
    # and close to the limit of this very realisation: every minority patch saturated
    ndonor = sum(generate(seed, t, npatch, p=p)[2].sum() for t in range(1, n_grains + 1))
    limit = 2 * CAP * min(ndonor, n_grains * npatch - ndonor)
    assert absq <= limit and absq >= 0.93 * limit


@pytest.mark.parametrize("p,large_sign", [(0.3, 1), (0.7, -1)])
def test_bidisperse_signs(lmp, p, large_sign):
    # small d = 1 (type 1, 8 patches), large d = 2 (type 2, 32 patches): constant patch area
    lmp.commands_string(gas_deck(n_side=4, spacing=2.6, big_every=2,
                                 fix_args=f"npatch/area {math.pi / 8} 32 p {p} seed 5 dq 1"))
    agitated_run(lmp, 25)
    q_small, q_large = vec(lmp, VEC_TYPE0), vec(lmp, VEC_TYPE0 + 1)
    ids, arr = gather_state(lmp)
    assert set(arr[:, COL_NPATCH]) == {8, 32}
    assert q_small + q_large == 0.0
    assert np.sign(q_large) == large_sign and abs(q_large) > 100


def test_a_patch_count_from_the_area_beyond_an_int_is_an_error(lmp):
    """npatch/area: a grain's count is compared with nmax as a double; as an int, 3e18 patches
    wrapped to some count and the grain was silently given it."""
    with pytest.raises(Exception, match=r"needs 3\.14159e\+18 patches, more than the npatch/area nmax 32"):
        lmp.commands_string(gas_deck(n_side=2, fix_args="npatch/area 1e-18 32 p 0.5 seed 5 dq 1"))


# ------------------------------------------------------------- errors

@pytest.mark.parametrize("change,message", [
    ("atom_style atomic", "requires atom style sphere"),
    ("p 1.5", "p must be in [0,1]"),
    ("npatch 0", "npatch must be an integer in [1, 4096], got '0'"),
    # counts that would overflow an int, or make the per-atom arrays and placement unbounded
    ("npatch 2147483648", "npatch must be an integer in [1, 4096], got '2147483648'"),
    ("npatch/type 1 100000", "npatch/type count must be an integer in [1, 4096], got '100000'"),
    ("maxcontact 100000000", "maxcontact must be an integer in [1, 1024], got '100000000'"),
    ("qmax_count 2147483648", "qmax_count must be an integer in [1, 1000000000]"),
    ("qmax 1e12", "qmax 1e.12 is 1e.14 quanta of dq = 0.01, more than 1000000000"),
    # keywords that set the same thing: the later would silently win
    ("npatch/area 0.4 32", "npatch/area and npatch both set the patch counts"),
    ("qmax 10 qmax_count 10", "qmax and qmax_count both set the saturation"),
    ("dq 0", "dq must be > 0"),
    ("dq -1", "dq must be > 0"),
    ("d0 3.0", "is infeasible"),
    ("rule sometimes", "rule must be onset or every-step"),
    ("nonsense 1", "unknown keyword"),
])
def test_error_messages(lmp, change, message):
    deck = gas_deck(n_side=2, fix_args="npatch 8 p 0.5 seed 1")
    if change.startswith("atom_style"):
        deck = deck.replace("atom_style sphere", change).replace("set group all density 1.0", "")
        deck = "\n".join(l for l in deck.splitlines() if not l.startswith(("set", "pair", "fix nve")))
    else:
        deck = deck.replace("p 0.5 seed 1", f"p 0.5 seed 1 {change}")
    with pytest.raises(Exception, match=message.replace("[", r"\[").replace("]", r"\]")):
        lmp.commands_string(deck)


def test_missing_companion_pair_style(lmp):
    deck = gas_deck(n_side=2).replace(" electrostatics no", "")
    lmp.commands_string(deck)
    with pytest.raises(Exception, match="needs its companion pair style"):
        lmp.command("run 1")


def test_pair_needs_its_fix(lmp):
    lmp.commands_string(gas_deck(n_side=2, pair="coul").replace("fix tp all", "fix other all"))
    with pytest.raises(Exception, match="not the ID of a fix tribo/patch"):
        lmp.command("run 1")
