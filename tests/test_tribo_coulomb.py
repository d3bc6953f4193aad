"""pair coul/patch in real LAMMPS runs: Coulomb's law at the patch positions, torques,
cut-offs, Newton's third law, energy consistent with force, single(), 1 vs 2 ranks,
lj and si units (docs/model.md, "Electrostatics")."""

from __future__ import annotations

import json

import numpy as np
import pytest

from tribo_common import COL_NPATCH, COL_PATCH0, COL_QUAT, generate, quat_to_matrix

KE_SI = 8.9875517923e9


def two_grain_deck(x2, *, units="lj", seed=3, p=1.0, cutoff="", q=0.1, radius=0.5):
    b = 10.0 * radius
    return f"""
units {units}
atom_style sphere
boundary f f f
region box block -{b} {b} -{b} {b} -{b} {b}
create_box 1 box
create_atoms 1 single 0 0 0
create_atoms 1 single {x2[0]} {x2[1]} {x2[2]}
set type 1 diameter {2 * radius}
set type 1 density 1.0
pair_style coul/patch tp {cutoff}
pair_coeff * *
fix tp all tribo/patch npatch 1 p {p} seed {seed} dq {q} qmax_count 10 presaturate yes electrostatics yes
thermo_modify norm no
"""


def forces(lmp):
    n = lmp.extract_global("nlocal")
    order = np.argsort(lmp.numpy.extract_atom("id")[:n])
    f = lmp.numpy.extract_atom("f")[:n][order].copy()
    t = lmp.numpy.extract_atom("torque")[:n][order].copy()
    return f, t


def find_seed_with_signs(sign1, sign2):
    for seed in range(1, 200):
        d1, d2 = generate(seed, 1, 1, p=0.5)[2][0], generate(seed, 2, 1, p=0.5)[2][0]
        if (d1, d2) == (sign1, sign2):
            return seed
    raise RuntimeError("no seed")


@pytest.mark.parametrize("units,ke", [("lj", 1.0), ("si", KE_SI)])
@pytest.mark.parametrize("signs", [(1, 1), (1, 0)])
def test_two_patches_coulomb_force_and_torque(lmp, units, ke, signs):
    seed = find_seed_with_signs(*signs)
    radius, q = (0.5, 0.1) if units == "lj" else (0.5e-3, 4e-11)
    # one patch per grain, saturated: charge +-10 dq at x + R g (identity orientation)
    g1, g2 = generate(seed, 1, 1)[1][0], generate(seed, 2, 1)[1][0]
    x2 = np.array([1.1, 0.3, -0.2]) * (2 * radius)
    ra, rb = radius * g1, x2 + radius * g2
    d = ra - rb
    r = np.linalg.norm(d)
    rc = 2.0 * radius * (1.0 if r < 2 * radius else r / (2 * radius) + 0.5)
    cut = "rcut/diameter 1.0" if r < 2 * radius else f"rcut {rc}"
    lmp.commands_string(two_grain_deck(x2, units=units, seed=seed, p=0.5, q=q, radius=radius,
                                       cutoff=cut))
    lmp.command("run 0")
    # Coulomb's constant is LAMMPS' own (si: 8.9876e9, lj: 1)
    assert np.isclose(lmp.extract_global("qqrd2e"), ke, rtol=1e-5)
    ke = lmp.extract_global("qqrd2e")
    qa = 10 * q * (1 if signs[0] else -1)
    qb = 10 * q * (1 if signs[1] else -1)
    fexp = ke * qa * qb * d / r ** 3
    f, t = forces(lmp)
    assert np.allclose(f[0], fexp, rtol=1e-12, atol=0)
    assert np.allclose(f[1], -fexp, rtol=1e-12, atol=0)
    assert np.allclose(t[0], np.cross(ra, fexp), rtol=1e-11, atol=1e-20 * ke)
    assert np.allclose(t[1], np.cross(rb - x2, -fexp), rtol=1e-11, atol=1e-20 * ke)
    # energy and single(): compute pair/local p1..p9 = force on i, torque on i, torque on j
    e = lmp.get_thermo("pe")
    assert np.isclose(e, ke * qa * qb / r, rtol=1e-12)


def test_zero_beyond_cutoff(lmp):
    seed = find_seed_with_signs(1, 1)
    g1, g2 = generate(seed, 1, 1)[1][0], generate(seed, 2, 1)[1][0]
    x2 = np.array([1.2, 0.0, 0.0])
    r = np.linalg.norm(0.5 * g1 - (x2 + 0.5 * g2))
    lmp.commands_string(two_grain_deck(x2, seed=seed, p=0.5, cutoff=f"rcut {0.999 * r}"))
    lmp.command("run 0")
    f, t = forces(lmp)
    assert not f.any() and not t.any() and lmp.get_thermo("pe") == 0.0
    lmp.command(f"pair_style coul/patch tp rcut {1.001 * r}")
    lmp.command("pair_coeff * *")
    lmp.command("run 0")
    assert np.abs(forces(lmp)[0]).max() > 0


def cpu_flags() -> set[str]:
    for line in open("/proc/cpuinfo"):
        if line.startswith("flags"):
            return set(line.split(":", 1)[1].split())
    return set()


def widest_kernel() -> str:
    flags = cpu_flags()
    if {"avx512f", "avx512vl", "avx512dq"} <= flags:
        return "avx512"
    return "avx2" if {"avx2", "fma"} <= flags else "generic"


MIXED_FALLBACK = ("Pair coul/patch: precision mixed needs AVX2 or AVX-512 and the hard or shifted cut-off; "
                  "using the double kernel")


@pytest.mark.parametrize("allowed,cutoff,expected", [
    ("", "", "widest"), ("avx2", "", "avx2"), ("generic", "", "generic"), ("avx512", "", "widest"),
    ("", "cutoff screened 0.4", "generic"), ("", "precision mixed", "widest"), ("avx2", "precision mixed", "avx2"),
    ("generic", "precision mixed", "generic"), ("", "cutoff screened 0.4 precision mixed", "generic"),
    ("", "patchlist no", "widest"), ("avx2", "patchlist no", "avx2"), ("generic", "patchlist no", "generic"),
    ("", "cutoff screened 0.4 patchlist no", "generic"), ("", "precision mixed patchlist no", "widest"),
    ("", "every 5", "widest"), ("", "every 5 patchlist yes", "widest"), ("generic", "every 5", "generic")])
def test_the_log_names_the_kernel_the_cpu_and_tribodem_kernel_allow(tmp_path, monkeypatch, allowed, cutoff,
                                                                    expected):
    """docs/pair_coul_patch.md, "Kernels": the widest vector code the CPU has, at most TRIBODEM_KERNEL,
    named once in the log; the screened law has only the generic code. The double forces come from
    the patch-pair list ("Patch-pair list"; its vector code is AVX2 also on AVX-512 CPUs), or with
    `patchlist no`, and by default with `every K > 1`, from the direct kernels. `precision mixed` runs the mixed-precision code of that
    width, and where it is the generic code, the double kernel with a warning ("Precision")."""
    from driver.lammps_env import new_lammps

    monkeypatch.setenv("TRIBODEM_KERNEL", allowed)
    if expected == "widest":
        expected = widest_kernel()
    elif expected == "avx2" and widest_kernel() == "generic":
        expected = "generic"
    mixed = "precision mixed" in cutoff
    fallback = mixed and expected == "generic"
    if mixed and not fallback:
        expected += " mixed-precision"
    elif "patchlist no" not in cutoff and ("every" not in cutoff or "patchlist yes" in cutoff):
        expected = ("generic" if expected == "generic" else "avx2") + " patch-pair list"
    log = tmp_path / "log.lammps"
    lmp = new_lammps(("-screen", "none", "-log", str(log)))
    lmp.commands_string(two_grain_deck([1.1, 0.0, 0.0], cutoff=cutoff))
    lmp.command("run 0")
    lmp.command("run 0")
    lmp.close()
    text = log.read_text()
    lines = [line for line in text.splitlines() if "patch forces by the" in line]
    assert lines == [f"Pair coul/patch: patch forces by the {expected} kernel"]
    assert (MIXED_FALLBACK in text) == fallback


def test_the_old_generic_kernel_variable_is_named_with_its_replacement(tmp_path, monkeypatch):
    """TRIBODEM_GENERIC_KERNEL=1 (earlier versions) no longer forces the generic code: a warning says so."""
    from driver.lammps_env import new_lammps

    monkeypatch.delenv("TRIBODEM_KERNEL", raising=False)
    monkeypatch.setenv("TRIBODEM_GENERIC_KERNEL", "1")
    log = tmp_path / "log.lammps"
    lmp = new_lammps(("-screen", "none", "-log", str(log)))
    lmp.commands_string(two_grain_deck([1.1, 0.0, 0.0]))
    lmp.command("run 0")
    lmp.close()
    assert ("WARNING: Pair coul/patch: environment variable TRIBODEM_GENERIC_KERNEL is no longer read; "
            "TRIBODEM_KERNEL=generic forces the generic kernel") in log.read_text()


def test_a_tribodem_kernel_value_outside_the_list_is_an_error(lmp, monkeypatch):
    monkeypatch.setenv("TRIBODEM_KERNEL", "sse2")
    lmp.commands_string(two_grain_deck([1.1, 0.0, 0.0]))
    with pytest.raises(Exception, match="environment variable TRIBODEM_KERNEL must be generic, avx2 or avx512, "
                                        "got 'sse2'"):
        lmp.command("run 0")


@pytest.mark.parametrize("cutoff", ["cutoff hard", "cutoff shifted", "cutoff screened 0.4"])
def test_energy_consistent_with_force_and_single(lmp, cutoff):
    seed = find_seed_with_signs(1, 0)
    x2 = np.array([0.9, 0.25, 0.1])
    lmp.commands_string(two_grain_deck(x2, seed=seed, p=0.5, cutoff=f"{cutoff} rcut 1.5"))
    lmp.command("compute pl all pair/local eng p1 p2 p3 p4 p5 p6 p7 p8 p9")
    lmp.command("thermo_style custom step pe")
    lmp.command("thermo_modify norm no")
    lmp.command("run 0")
    f, t = forces(lmp)
    h = 1e-6
    energies = []
    for dx in (h, -2 * h):
        lmp.command(f"displace_atoms all move 0 0 0 units box")
        lmp.command(f"group two id 2")
        lmp.command(f"displace_atoms two move {dx} 0 0 units box")
        lmp.command("run 0")
        energies.append(lmp.get_thermo("pe"))
    # grain 2 moved by +h then -h: dU/dx2 = -F2x
    dudx = (energies[0] - energies[1]) / (2 * h)
    assert np.isclose(-dudx, f[1][0], rtol=1e-5)
    lmp.command(f"displace_atoms two move {h} 0 0 units box")
    lmp.command("run 0")
    local = lmp.numpy.extract_compute("pl", 2, 2)
    row = np.atleast_2d(local)[0]
    # pair/local lists the pair as (i, j) in neighbour-list order: check both ways
    fi = row[1:4]
    assert np.isclose(row[0], lmp.get_thermo("pe"), rtol=1e-12)
    assert np.allclose(fi, f[0], rtol=1e-9) or np.allclose(fi, f[1], rtol=1e-9)
    assert np.allclose(np.sort(np.concatenate([row[4:7], row[7:10]])),
                       np.sort(np.concatenate([t[0], t[1]])), rtol=1e-9)


# the jittered lattice of 8- and 16-patch grains in a periodic box (CREATE: jittered_lattice())
LATTICE = """
units lj
atom_style sphere
boundary p p p
comm_modify vel yes
NEWTON
region box block 0 6 0 6 0 6
create_box 2 box
CREATE
set group all density 1.0
"""

MANY_GRAINS = r"""
import json, sys
import numpy as np
from mpi4py import MPI
from driver.lammps_env import new_lammps
comm = MPI.COMM_WORLD
lmp = new_lammps()
lmp.commands_string('''""" + LATTICE + r"""pair_style coul/patch tp CUTOFF
pair_coeff * *
fix tp all tribo/patch npatch/type 1 8 npatch/type 2 16 p 0.5 seed 21 dq 0.05 presaturate yes
fix nve all nve/sphere
timestep 0.001
thermo_modify norm no
run 60
unfix nve
run 0
''')
def gather(a):
    parts = comm.gather(np.asarray(a), root=0)
    return np.concatenate(parts) if comm.rank == 0 else None
n = lmp.extract_global("nlocal")
ids = gather(lmp.numpy.extract_atom("id")[:n].copy())
data = {k: gather(lmp.numpy.extract_atom(k)[:n].copy()) for k in ("x", "f", "torque", "radius")}
fixarr = gather(lmp.numpy.extract_fix("tp", 1, 2)[:n].copy())
pe = lmp.get_thermo("pe")
if comm.rank == 0:
    o = np.argsort(ids)
    out = {k: v[o].tolist() for k, v in data.items()}
    out["fix"] = fixarr[o].tolist()
    out["id"] = ids[o].tolist()
    out["pe"] = pe
    json.dump(out, open("result.json", "w"))
"""


# precision mixed (float32 lanes): its largest force and torque error, relative to the largest
# force and torque, stays below this (docs/pair_coul_patch.md, "Precision")
MIXED_TOLERANCE = 1e-5


def jittered_lattice(seed=4, L=6.0, m=4):
    """`create_atoms single` and `set atom` lines: a 4x4x4 lattice with random gaps, every 4th
    grain large, random spins (the same on any number of ranks, unlike create_atoms random
    or atom-style random variables)."""
    rng = np.random.default_rng(seed)
    lines, spins = [], []
    a = L / m
    for k, (i, j, l) in enumerate(np.ndindex(m, m, m)):
        if k % 3 == 2:
            continue
        pos = (np.array([i, j, l]) + 0.5) * a + rng.uniform(-0.08, 0.08, 3)
        lines.append(f"create_atoms {2 if k % 4 == 0 else 1} single {pos[0]} {pos[1]} {pos[2]}")
        w = rng.uniform(-20, 20, 3)
        spins.append(f"set atom {len(lines)} omega {w[0]} {w[1]} {w[2]}")
    return "\n".join(lines + ["set type 1 diameter 1.0", "set type 2 diameter 1.4"] + spins)


def brute_force(res, style, rc_factor, lam=0.3, L=6.0, soften=0.0):
    """Independent O(N^2 n^2) sum over all patch pairs (all periodic images); soften: Plummer
    length in units of the pair's mean radius (soften/radius)."""
    x = np.array(res["x"])
    rad = np.array(res["radius"])
    fixarr = np.array(res["fix"])
    ids = res["id"]
    n = len(ids)
    patches = []
    for k in range(n):
        npat = int(fixarr[k, COL_NPATCH])
        g = generate(21, ids[k], npat)[1]
        rot = quat_to_matrix(fixarr[k, COL_QUAT])
        q = fixarr[k, COL_PATCH0:COL_PATCH0 + npat]
        patches.append((rad[k] * (rot @ g.T).T, q))
    f = np.zeros((n, 3))
    t = np.zeros((n, 3))
    energy = 0.0
    shifts = [L * np.array(s) for s in np.ndindex(3, 3, 3)]
    pairs = [(a, b, s) for a in range(n) for b in range(a + 1, n) for s in shifts]
    for a, b, shift in pairs:
        dx = x[a] - x[b] + shift - L
        rc = rc_factor * (rad[a] + rad[b])
        if np.linalg.norm(dx) > rc + rad[a] + rad[b]:
            continue
        la, qa = patches[a]
        lb, qb = patches[b]
        d = dx + la[:, None, :] - lb[None, :, :]
        r = np.linalg.norm(d, axis=2)
        qq = qa[:, None] * qb[None, :] * (r < rc)
        eps2 = (soften * 0.5 * (rad[a] + rad[b])) ** 2
        s = np.sqrt(r ** 2 + eps2)
        if style == "hard":
            fs, e = qq / s ** 3, qq / s
        elif style == "shifted":
            sc = np.sqrt(rc ** 2 + eps2)
            fs = qq * (1 / s ** 3 - rc / sc ** 3 / r)
            e = qq * (1 / s - 1 / sc + (r - rc) * rc / sc ** 3)
        else:
            s = np.exp(-r / lam)
            fs, e = qq * s * (1 / r ** 2 + 1 / (lam * r)) / r, qq * s / r
        fab = fs[:, :, None] * d
        fa = fab.sum(axis=1)
        fb = -fab.sum(axis=0)
        f[a] += fa.sum(axis=0)
        f[b] += fb.sum(axis=0)
        t[a] += np.cross(la, fa).sum(axis=0)
        t[b] += np.cross(lb, fb).sum(axis=0)
        energy += e.sum()
    return f, t, energy


@pytest.mark.parametrize("style,cut,newton,kernel,npatch2", [
    ("hard", "rcut/diameter 1.0", "on", "auto", 16),
    ("hard", "rcut/diameter 1.0", "on", "generic", 16),
    ("hard", "rcut/diameter 1.0", "on", "avx2", 16),
    ("shifted", "cutoff shifted rcut/diameter 1.0 soften/radius 0.5", "on", "auto", 16),
    ("shifted", "cutoff shifted rcut/diameter 1.0 soften/radius 0.5", "on", "generic", 16),
    ("shifted", "cutoff shifted rcut/diameter 1.0 soften/radius 0.5", "on", "avx2", 16),
    ("hard", "rcut/diameter 1.0 soften/radius 0.5", "on", "auto", 16),
    ("yukawa", "cutoff screened 0.3 rcut/diameter 1.2", "on", "auto", 16),
    ("hard", "rcut/diameter 1.0 every 4", "on", "auto", 16),
    ("hard", "rcut/diameter 1.0", "off", "auto", 16),
    ("hard", "rcut/diameter 1.0 precision mixed", "on", "auto", 16),
    ("hard", "rcut/diameter 1.0 soften/radius 0.5 precision mixed", "on", "auto", 16),
    ("shifted", "cutoff shifted rcut/diameter 1.0 soften/radius 0.5 precision mixed", "on", "auto", 16),
    ("hard", "rcut/diameter 1.0 precision mixed", "off", "auto", 16),
    ("hard", "rcut/diameter 1.0 soften/radius 0.5 precision mixed", "on", "avx2", 16),
    ("shifted", "cutoff shifted rcut/diameter 1.0 soften/radius 0.5 precision mixed", "on", "avx2", 16),
    ("hard", "rcut/diameter 1.0", "on", "auto", 72),
    ("hard", "rcut/diameter 1.0", "on", "avx2", 72),
    # the direct kernels (no patch-pair list), and the list with a small skin (its rebuilds: the
    # tests of spinning and charging grains below)
    ("hard", "rcut/diameter 1.0 patchlist no", "on", "auto", 16),
    ("hard", "rcut/diameter 1.0 patchlist no", "on", "generic", 16),
    ("shifted", "cutoff shifted rcut/diameter 1.0 soften/radius 0.5 patchlist no", "on", "avx2", 16),
    ("hard", "rcut/diameter 1.0 patchlist no", "off", "auto", 72),
    ("hard", "rcut/diameter 1.0 patchlist/skin 0.02", "on", "auto", 16),
    ("hard", "rcut/diameter 1.0 patchlist/skin 0.02", "off", "generic", 16)])
def test_many_grains_brute_force_1_and_2_ranks(mpi_python, tmp_path, monkeypatch, style, cut, newton, kernel,
                                               npatch2):
    """Mixed 8- and 16-patch grains (one and two blocks of the direct vector kernels; 72 patches: nine
    blocks, which they take one at a time against all neighbours), every kernel path: the
    patch-pair list (the default) and the direct kernels (`patchlist no`); `auto` is the widest
    vector code the CPU has (AVX-512 or AVX2; the list's is AVX2), `avx2` the AVX2 code
    (TRIBODEM_KERNEL caps the width), `generic` the portable one; and the
    mixed-precision kernel (`precision mixed`, AVX-512 or AVX2) within its stated tolerance
    (docs/pair_coul_patch.md, "Precision": MIXED_TOLERANCE of the largest force and torque)."""
    if kernel != "auto":
        monkeypatch.setenv("TRIBODEM_KERNEL", kernel)
    results = {}
    script = (MANY_GRAINS.replace("CUTOFF", cut).replace("CREATE", jittered_lattice())
              .replace("NEWTON", f"newton {newton}").replace("npatch/type 2 16", f"npatch/type 2 {npatch2}"))
    for nprocs in (1, 2):
        mpi_python(script, nprocs=nprocs)
        results[nprocs] = json.loads((tmp_path / "result.json").read_text())
    tol = MIXED_TOLERANCE if "mixed" in cut else 1e-9
    r1, r2 = results[1], results[2]
    f1, t1 = np.array(r1["f"]), np.array(r1["torque"])
    fscale = np.abs(f1).max()
    assert fscale > 0
    # the same configuration on 1 and 2 ranks (after 60 steps of spinning) gives the same forces
    assert np.allclose(np.array(r2["f"]), f1, rtol=0, atol=tol * fscale)
    assert np.allclose(np.array(r2["torque"]), t1, rtol=0, atol=tol * np.abs(t1).max())
    # Newton's third law overall, and agreement with the independent sum (patches rotated
    # by the fix's quaternions)
    assert np.allclose(f1.sum(axis=0), 0.0, atol=max(1e-12, tol) * fscale)
    fb, tb, eb = brute_force(r1, style, 1.2 if style == "yukawa" else 1.0,
                             soften=0.5 if "soften" in cut else 0.0)
    for name, got, want in (("force", f1, fb), ("torque", t1, tb)):
        err = np.abs(got - want).max() / np.abs(want).max()
        print(f"{cut}: max {name} error {err:.2e} of the largest")
        assert err <= tol
    assert np.isclose(r1["pe"], eb, rtol=max(1e-10, tol))
    # the grains really turned (quaternions away from identity)
    quats = np.array(r1["fix"])[:, COL_QUAT]
    assert np.all(np.abs(quats[:, 0]) < 0.9999)


def spinning_gas(pair_style: str, thermo: str, extra: str = ""):
    """A gas of 64 spinning grains held in place (no time integration: fix tribo/patch keeps turning
    the patches with the grains' spins, so every run sees the same configurations), every patch
    charged, pair coul/patch given as `pair_style` (the part after hybrid/overlay granular), `compute
    cp` of it in thermo, then the commands `extra`; after `run 0`."""
    from driver.lammps_env import new_lammps
    from tribo_common import gas_deck

    lmp = new_lammps()
    deck = gas_deck(n_side=4, spacing=1.3, pair="coul", spin=20.0,
                    fix_args="npatch 8 p 0.5 seed 2 dq 0.02 presaturate yes")
    # (radii that may change: fix adapt)
    deck = deck.replace("atom_style sphere\n", "atom_style sphere 1\n").replace("coul/patch tp\n", f"{pair_style}\n")
    lmp.commands_string(deck)
    lmp.commands_string(f"unfix nve\ncompute cp all pair coul/patch\nthermo_style custom step {thermo}\n{extra}")
    lmp.command("run 0")
    return lmp


def test_the_patch_list_follows_turning_patches_and_gives_the_direct_kernels_forces():
    """docs/pair_coul_patch.md, "Patch-pair list": grains that spin in place (no translation: LAMMPS
    never rebuilds its neighbour list) carry their patches into and out of range; the list is
    rebuilt when two patches of different grains may together have moved the skin (c_cp[6] counts
    the builds), and its forces and torques are those of the direct kernel step by step. With a
    skin larger than any patch motion it is built once."""

    def run(options, extra=""):
        lmp = spinning_gas(f"coul/patch tp {options}", "c_cp[6]",
                           "compute pea all pe/atom pair\nvariable e atom c_pea\n" + extra)
        forces = []
        for _ in range(40):
            lmp.command("run 1 pre no post no")
            forces.append(np.hstack([lmp.numpy.extract_atom("f")[:64], lmp.numpy.extract_atom("torque")[:64],
                                     lmp.numpy.extract_variable("e", "all", 1)[:64, None]]))
        builds = lmp.extract_compute("cp", 0, 1)[5]
        lmp.close()
        return np.array(forces), builds

    direct, _ = run("patchlist no")
    small, small_builds = run("patchlist/skin 0.05")
    large, large_builds = run("patchlist/skin 2.0")
    scale = np.abs(direct[:, :, :6]).max(), np.abs(direct[:, :, 6]).max()
    assert min(scale) > 0
    # the patches really moved relative to each other: the forces changed over the 40 steps
    assert np.abs(direct[-1] - direct[0])[:, :6].max() > 0.1 * scale[0]
    for got in (small, large):    # forces, torques and per-atom energies
        assert np.allclose(got[:, :, :6], direct[:, :, :6], rtol=0, atol=1e-12 * scale[0])
        assert np.allclose(got[:, :, 6], direct[:, :, 6], rtol=0, atol=1e-12 * scale[1])
    assert small_builds > 3
    assert large_builds == 1
    # held forces of the multi-rate update (the list only if asked for)
    held_list, _ = run("every 3 patchlist yes patchlist/skin 0.05")
    held_direct, _ = run("every 3")
    assert np.allclose(held_list, held_direct, rtol=0, atol=1e-12 * max(scale))
    # growing grains (fix adapt): the pair laws follow the radii (a rebuild each step, whatever the skin)
    adapt = "variable d equal 1.0+0.002*step\nfix grow all adapt 1 atom diameter v_d reset no"
    grown_list, grown_builds = run("patchlist/skin 2.0 rmax 0.6", adapt)
    grown_direct, _ = run("patchlist no rmax 0.6", adapt)
    assert np.allclose(grown_list[:, :, :6], grown_direct[:, :, :6], rtol=0, atol=1e-12 * scale[0])
    assert grown_builds > 30


@pytest.mark.parametrize("npatch", [8, 2])
def test_the_patch_list_follows_charging_grains(npatch):
    """A gas charging by contact (patches become charged during the run, so the numbering of the
    charged patches changes): the forces and per-atom energies are those of the direct kernel along
    the run, with `patchlist yes` and with `patchlist` not given (docs/pair_coul_patch.md, "Patch-pair
    list"). With `patchlist yes` the list names all patches from the first change on, so charging
    does not rebuild it: it is rebuilt far less often than the charges change. Not given, the direct
    kernels compute the steps while the grains charge (c_cp[7], decided at LAMMPS' neighbour builds)
    until half the patches are charged (the 8-patch gas stays below that in these 160 steps, the
    2-patch gas passes it), then the list of all patches, also while the charges still change."""
    from driver.lammps_env import new_lammps
    from tribo_common import COL_PATCH0, gas_deck

    def run(options):
        lmp = new_lammps()
        deck = gas_deck(n_side=4, spacing=1.2, pair="coul", speed=3.0,
                        fix_args=f"npatch {npatch} p 0.5 seed 5 dq 0.02")
        lmp.commands_string(deck.replace("coul/patch tp\n", f"coul/patch tp {options}\n"))
        lmp.commands_string("compute cp all pair coul/patch\ncompute pea all pe/atom pair\nvariable e atom c_pea\n"
                            "thermo_style custom step f_tp[3] c_cp[6] c_cp[7]")
        forces, transfers, charging_steps, charged, direct_steps = [], [], 0, [], []
        lmp.command("run 0")
        for _ in range(160):
            lmp.command("run 1 pre no post no")
            order = np.argsort(lmp.numpy.extract_atom("id")[:64])
            forces.append(np.hstack([lmp.numpy.extract_atom("f")[:64], lmp.numpy.extract_atom("torque")[:64],
                                     lmp.numpy.extract_variable("e", "all", 1)[:64, None]])[order])
            transfers.append(lmp.extract_fix("tp", 0, 1, 2))
            charging_steps += len(transfers) > 1 and transfers[-1] > transfers[-2]
            charged.append(int((lmp.numpy.extract_fix("tp", 1, 2)[:64, COL_PATCH0:COL_PATCH0 + npatch] != 0).sum()))
            direct_steps.append(lmp.extract_compute("cp", 0, 1)[6])
        builds = lmp.extract_compute("cp", 0, 1)[5]
        lmp.close()
        return np.array(forces), transfers, charging_steps, builds, np.array(charged), np.array(direct_steps)

    direct, transfers, charging_steps, _, charged, _ = run("patchlist no")
    assert transfers[0] < transfers[-1] and charging_steps >= 20, charging_steps    # charging went on
    scale = np.abs(direct[:, :, :6]).max(), np.abs(direct[:, :, 6]).max()
    for options in ("patchlist yes", ""):
        got, got_transfers, _, builds, _, direct_steps = run(options)
        assert got_transfers == transfers
        assert np.allclose(got[:, :, :6], direct[:, :, :6], rtol=0, atol=1e-9 * scale[0])
        assert np.allclose(got[:, :, 6], direct[:, :, 6], rtol=0, atol=1e-9 * scale[1])
        if options:    # the list of all patches from the first change on
            assert builds < charging_steps / 2, (builds, charging_steps)
            continue
        last_direct = int(np.flatnonzero(np.diff(direct_steps, prepend=0) > 0).max())
        if npatch == 8:    # below half charged: the direct kernels while charging (from the first decision)
            assert direct_steps[-1] > 140 and builds < charging_steps / 4, (direct_steps[-1], builds)
            assert charged[-1] < 0.5 * 64 * npatch
        else:    # past half charged: the list of all patches serves steps whose charged patches change
            assert 20 < direct_steps[-1] < 120 and builds > 2, (direct_steps[-1], builds)
            assert charged[0] < 0.5 * 64 * npatch <= charged[-1]
            assert np.any(np.diff(charged[last_direct:-1]) > 0)


def test_multirate_holds_forces_and_measures_their_change():
    """every K: forces held between refreshes, and the reported changes between refreshes (RMS
    and largest grain, force and torque) equal the ones computed from an every-step run.
    Translation is frozen (no nve) while the fix keeps turning the patches with the grains'
    spins, so both runs see the same configurations and the patch forces are the only forces."""

    def run(every):
        lmp = spinning_gas(f"coul/patch tp every {every}", "c_cp[1]")
        forces, torques = [], []
        for _ in range(10):
            lmp.command("run 1 pre no post no")    # no re-init: the multi-rate clock runs on
            forces.append(lmp.numpy.extract_atom("f")[:64].copy())
            torques.append(lmp.numpy.extract_atom("torque")[:64].copy())
        measures = [lmp.extract_compute("cp", 0, 1)[k] for k in range(5)]
        lmp.close()
        return forces, torques, measures

    exact, exact_t, measures1 = run(1)
    held, held_t, measures5 = run(5)
    assert measures1 == [0.0] * 5
    # run 0 refreshes at step 0; steps 1-4 hold those forces, step 5 refreshes, ...
    assert np.array_equal(held[0], held[3]) and not np.array_equal(exact[0], exact[3])
    assert np.allclose(held[4], exact[4], rtol=0, atol=1e-12 * np.abs(exact[4]).max())
    assert np.array_equal(held[4], held[8])

    def changes(new, old):
        """RMS change relative to the RMS, largest grain's change relative to the RMS"""
        d, rms = np.linalg.norm(new - old, axis=1), np.sqrt((new ** 2).sum(axis=1).mean())
        return np.sqrt((d ** 2).mean()) / rms, d.max() / rms

    # the refreshes at steps 5 and 10 measured the change since steps 0 and 5
    force = [changes(exact[4], held[0]), changes(exact[9], exact[4])]
    torque = [changes(exact_t[4], held_t[0]), changes(exact_t[9], exact_t[4])]
    assert min(force[0][0], torque[0][0]) > 1e-4
    expected = [force[1][0], np.mean([f[0] for f in force]), np.mean([t[0] for t in torque]),
                np.mean([f[1] for f in force]), np.mean([t[1] for t in torque])]
    assert np.allclose(measures5, expected, rtol=1e-8, atol=0)


MULTIRATE_MEASURES = r"""
import json
from driver.lammps_env import new_lammps
lmp = new_lammps()
lmp.commands_string('''""" + LATTICE.replace("NEWTON", "") + r"""pair_style coul/patch tp cutoff shifted rcut/diameter 1.0 soften/radius 0.5 every 4
pair_coeff * *
fix tp all tribo/patch npatch/type 1 8 npatch/type 2 16 p 0.5 seed 21 dq 0.05 presaturate yes
fix nve all nve/sphere
timestep 0.001
compute cp all pair coul/patch
thermo_style custom step c_cp[*]
thermo_modify norm no
run 60
''')
values = [lmp.extract_compute("cp", 0, 1)[k] for k in range(5)]
if lmp.extract_setting("world_rank") == 0:
    json.dump(values, open("result.json", "w"))
"""


def test_multirate_measures_are_the_same_on_1_and_2_ranks(mpi_python, tmp_path):
    """The five values of `compute pair coul/patch` under `every K` (the held forces' change at
    the refreshes) do not depend on the number of ranks (compute pair sums them over the ranks)."""
    script = MULTIRATE_MEASURES.replace("CREATE", jittered_lattice())
    values = {}
    for nprocs in (1, 2):
        mpi_python(script, nprocs=nprocs)
        values[nprocs] = json.loads((tmp_path / "result.json").read_text())
    assert all(v > 1e-6 for v in values[1]), values[1]
    # the largest grain's change is at least the RMS change
    assert values[1][3] >= values[1][1] and values[1][4] >= values[1][2]
    assert np.allclose(values[2], values[1], rtol=1e-7, atol=0), values
