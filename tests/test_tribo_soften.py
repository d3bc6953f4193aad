"""Plummer softening of pair coul/patch (keywords soften EPS, soften/radius F;
docs/pair_coul_patch.md, "Softening"): the kernels through tribodem_physics.so against
independent numpy formulas, and the pair style in LAMMPS runs."""

from __future__ import annotations


import numpy as np
import pytest

from tribo_common import dptr, generate, physics

CUT_HARD, CUT_SHIFTED, CUT_YUKAWA = 0, 1, 2
KE, LAM = 2.5, 0.7


def soft_force(style, rc, eps, ra, rb, qa=0.7, qb=1.3, lam=LAM):
    lib = physics()
    fn = lib.tribodem_patch_force_soft
    f = np.zeros(3)
    e = np.zeros(1)
    inside = fn(style, KE, lam, eps, rc, dptr(np.asarray(ra, float)), dptr(np.asarray(rb, float)), qa, qb,
                dptr(f), dptr(e))
    return inside, f, e[0]


def plummer_reference(style, r, rc, eps, kq, lam=LAM):
    """(force magnitude along r_a - r_b, energy), written from the documented formulas."""
    s = np.hypot(r, eps)
    if style == CUT_HARD:
        return kq * r / s ** 3, kq / s
    if style == CUT_SHIFTED:
        sc = np.hypot(rc, eps)
        return kq * (r / s ** 3 - rc / sc ** 3), kq * (1 / s - 1 / sc + (r - rc) * rc / sc ** 3)
    screen = np.exp(-s / lam)
    return kq * screen * (1 / s ** 2 + 1 / (lam * s)) * r / s, kq * screen / s


U = np.array([0.6, -0.48, 0.64])


@pytest.mark.parametrize("style", [CUT_HARD, CUT_SHIFTED, CUT_YUKAWA])
def test_softened_kernels_match_formula_and_energy_gradient(style):
    rc, eps, kq = 2.0, 0.3, KE * 0.7 * 1.3
    for r in (0.05, 0.3, 0.9, 1.6, 1.95):
        inside, f, e = soft_force(style, rc, eps, r * U, np.zeros(3))
        fmag, eref = plummer_reference(style, r, rc, eps, kq)
        assert inside == 1
        assert np.allclose(f, fmag * U, rtol=1e-12, atol=0)
        assert np.isclose(e, eref, rtol=1e-12)
        h = 1e-6
        ep = soft_force(style, rc, eps, (r + h) * U, np.zeros(3))[2]
        em = soft_force(style, rc, eps, (r - h) * U, np.zeros(3))[2]
        assert np.isclose(f @ U, -(ep - em) / (2 * h), rtol=1e-6)


@pytest.mark.parametrize("style", [CUT_HARD, CUT_SHIFTED, CUT_YUKAWA])
def test_softened_force_finite_and_zero_at_contact(style):
    """Two patches on top of each other: no force (the direction is 0), a finite energy, and
    the force stays bounded as r -> 0 (pure Coulomb diverges)."""
    eps = 0.2
    inside, f, e = soft_force(style, 2.0, eps, np.zeros(3), np.zeros(3))
    assert inside == 1 and np.all(f == 0.0) and np.isfinite(e)
    near = [np.linalg.norm(soft_force(style, 2.0, eps, r * U, np.zeros(3))[1]) for r in (1e-8, 1e-4, 1e-2)]
    bound = KE * 0.7 * 1.3 * 2 / eps ** 2    # |F| <= k q q r / s^3 (+ the shift) << k q q / eps^2
    assert all(np.isfinite(near)) and max(near) < bound
    assert np.linalg.norm(soft_force(style, 2.0, 0.0, 1e-4 * U, np.zeros(3))[1]) > 1e6


@pytest.mark.parametrize("style", [CUT_HARD, CUT_SHIFTED, CUT_YUKAWA])
def test_softening_reduces_to_coulomb(style):
    r, rc = 0.8, 2.0
    _, f0, e0 = soft_force(style, rc, 0.0, r * U, np.zeros(3))
    # eps = 0 is the unsoftened kernel of the specification (the original entry point)
    lib = physics()
    f_ref, e_ref = np.zeros(3), np.zeros(1)
    lib.tribodem_patch_force(style, KE, LAM, rc, dptr(r * U), dptr(np.zeros(3)), 0.7, 1.3, dptr(f_ref),
                             dptr(e_ref))
    assert np.array_equal(f0, f_ref) and e0 == e_ref[0]
    for eps in (1e-3, 1e-5):
        _, f, e = soft_force(style, rc, eps, r * U, np.zeros(3))
        assert np.allclose(f, f0, rtol=3 * (eps / r) ** 2) and np.isclose(e, e0, rtol=3 * (eps / r) ** 2)
        assert not np.array_equal(f, f0)


def test_softened_shifted_vanishes_at_cutoff():
    rc, eps = 2.0, 0.4
    _, f, e = soft_force(CUT_SHIFTED, rc, eps, (rc - 1e-9) * U, np.zeros(3))
    assert np.linalg.norm(f) < 1e-8 and abs(e) < 1e-8
    assert soft_force(CUT_SHIFTED, rc, eps, (rc + 1e-9) * U, np.zeros(3))[0] == 0


# ---------------------------------------------------------------- in LAMMPS

def two_grains(lmp, x2, pair_args, radius2=0.5, seed=7):
    lmp.commands_string(f"""
units lj
atom_style sphere
boundary f f f
region box block -5 5 -5 5 -5 5
create_box 2 box
create_atoms 1 single 0 0 0
create_atoms 2 single {x2[0]} {x2[1]} {x2[2]}
set type 1 diameter 1.0
set type 2 diameter {2 * radius2}
set group all density 1.0
pair_style coul/patch tp {pair_args}
pair_coeff * *
fix tp all tribo/patch npatch 1 p 0.5 seed {seed} dq 0.1 qmax_count 10 presaturate yes
thermo_style custom step pe
thermo_modify norm no
run 0
""")
    n = lmp.extract_global("nlocal")
    order = np.argsort(lmp.numpy.extract_atom("id")[:n])
    return (lmp.numpy.extract_atom("f")[:n][order].copy(), lmp.numpy.extract_atom("torque")[:n][order].copy(),
            lmp.get_thermo("pe"))


def patch_geometry(x2, radius2=0.5, seed=7):
    """World positions and charges of the single patch of each grain (identity orientation)."""
    g1, g2 = generate(seed, 1, 1)[1][0], generate(seed, 2, 1)[1][0]
    d1, d2 = generate(seed, 1, 1, p=0.5)[2][0], generate(seed, 2, 1, p=0.5)[2][0]
    ra, rb = 0.5 * g1, np.asarray(x2) + radius2 * g2
    return ra, rb, (1.0 if d1 else -1.0), (1.0 if d2 else -1.0)


@pytest.mark.parametrize("cutoff", ["cutoff hard", "cutoff shifted", "cutoff screened 0.7"])
def test_pair_soften_force_newton_and_energy(lmp, cutoff):
    x2 = np.array([0.95, 0.2, -0.1])
    eps = 0.25
    f, t, pe = two_grains(lmp, x2, f"{cutoff} rcut 1.5 soften {eps}")
    ra, rb, sa, sb = patch_geometry(x2)
    d = ra - rb
    r = np.linalg.norm(d)
    style = {"cutoff hard": CUT_HARD, "cutoff shifted": CUT_SHIFTED, "cutoff screened 0.7": CUT_YUKAWA}[cutoff]
    fmag, eref = plummer_reference(style, r, 1.5, eps, sa * sb * 1.0 * 1.0)    # q = 10 dq = 1
    assert np.allclose(f[0], fmag * d / r, rtol=1e-10, atol=0)
    assert np.array_equal(f[1], -f[0])                      # Newton's third law
    assert np.allclose(t[0], np.cross(ra, f[0]), rtol=1e-10)
    assert np.allclose(t[1], np.cross(rb - x2, f[1]), rtol=1e-10)
    assert np.isclose(pe, eref, rtol=1e-10)


def test_pair_soften_radius_and_zero(lmp):
    """soften/radius F is soften with eps = F (R_i + R_j) / 2; soften 0 is no softening."""
    from driver.lammps_env import new_lammps

    x2 = np.array([1.0, 0.15, 0.05])

    def run(args):
        other = new_lammps()
        out = two_grains(other, x2, args, radius2=0.7)
        other.close()
        return out

    by_radius = run("soften/radius 0.4")
    explicit = run(f"soften {0.4 * (0.5 + 0.7) / 2}")
    assert np.allclose(by_radius[0], explicit[0], rtol=1e-13) and np.isclose(by_radius[2], explicit[2], rtol=1e-13)
    plain, zero = run(""), run("soften 0")
    assert np.array_equal(plain[0], zero[0]) and plain[2] == zero[2]
    assert not np.allclose(plain[0], explicit[0])


@pytest.mark.parametrize("args,word", [("soften -1", "soften must be >= 0"),
                                       ("soften/radius", "soften/radius must be >= 0 .a finite number., got nothing"),
                                       ("cutoff yukawa 0.5", "now spelled cutoff screened"),
                                       ("cutoff", "cutoff needs hard, shifted or screened"),
                                       ("soften 1e300", "soften must be <= 1e100, got 1e300"),  # eps^2 overflowed
                                       ("every 0", r"every must be an integer in \[1, 1000000\], got '0'"),
                                       ("every 2147483648", r"every must be an integer in \[1, 1000000\]"),
                                       ("rcut 2 rcut/diameter 1", "rcut and rcut/diameter both set the cut-off"),
                                       ("soften 0.1 soften/radius 0.5", "soften and soften/radius both set"),
                                       ("softer 1", "unknown keyword softer"),
                                       ("patchlist maybe", "patchlist must be yes or no, got maybe"),
                                       ("patchlist/skin -1", r"patchlist/skin \(distance units\) must be a finite "
                                                             r"number in \[0, 1e\+100\], got '-1'"),
                                       ("patchlist/skin", r"patchlist/skin \(distance units\) must be a finite "
                                                          r"number in \[0, 1e\+100\], got ''")])
def test_pair_soften_errors(lmp, args, word):
    lmp.commands_string("units lj\natom_style sphere\nregion box block -2 2 -2 2 -2 2\ncreate_box 1 box")
    with pytest.raises(Exception, match=word):
        lmp.command(f"pair_style coul/patch tp {args}")


def test_a_pair_style_name_after_cutoff_under_hybrid_is_explained(lmp):
    """`cutoff soft` under hybrid/overlay: LAMMPS takes `soft` for its pair style soft, so coul/patch
    sees `cutoff` with no value; the message says why."""
    lmp.commands_string("units lj\natom_style sphere\nregion box block -2 2 -2 2 -2 2\ncreate_box 1 box")
    with pytest.raises(Exception, match="a word that names a LAMMPS pair style, such as yukawa or soft, ends"):
        lmp.command("pair_style hybrid/overlay granular coul/patch tp cutoff soft")
