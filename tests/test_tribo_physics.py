"""Unit tests of the patch-model physics (docs/model.md, "Patch model", "Transfer rule" and
"Electrostatics") through tribodem_physics.so.

No LAMMPS run: the same C++ the plugin uses (tribo_patch_geometry, tribo_transfer,
tribo_coulomb) is called through ctypes and checked against independent numpy code.
"""

from __future__ import annotations

import ctypes

import numpy as np
import pytest

from tribo_common import dptr, generate, physics, quat_to_matrix

RULE_ONSET, RULE_EVERY_STEP = 0, 1
CUT_HARD, CUT_SHIFTED, CUT_YUKAWA = 0, 1, 2


# ---------------------------------------------------------------- generators

@pytest.mark.parametrize("n", [8, 32])
def test_generators_uniform_on_sphere(n):
    pts = np.concatenate([generate(5, tag, n)[1] for tag in range(1, 1501)])
    assert np.allclose(np.linalg.norm(pts, axis=1), 1.0)
    m = len(pts)
    # uniform on the sphere: mean 0 (sd 1/sqrt(3 m) per component), <x^2> = 1/3
    assert np.all(np.abs(pts.mean(axis=0)) < 4.0 / np.sqrt(3 * m))
    assert np.allclose((pts ** 2).mean(axis=0), 1.0 / 3.0, atol=0.02)
    # z = cos(phi) uniform in [-1, 1]: compare a 10-bin histogram with m/10 per bin
    hist, _ = np.histogram(pts[:, 2], bins=10, range=(-1, 1))
    assert np.all(np.abs(hist - m / 10) < 5 * np.sqrt(m / 10))


@pytest.mark.parametrize("n,factor", [(8, 0.5), (8, 0.8), (32, 0.5), (32, 0.75)])
def test_minimum_distance_respected(n, factor):
    min_angle = factor * np.sqrt(4 * np.pi / n)
    closest = np.inf
    for tag in range(1, 301):
        status, g, _ = generate(9, tag, n, d0_factor=factor)
        assert status == 0
        dots = np.clip(g @ g.T, -1, 1)
        np.fill_diagonal(dots, -1)
        closest = min(closest, np.arccos(dots.max()))
    assert closest >= min_angle
    # rejection really acts: without it, some of 300 x C(n,2) pairs would come closer
    assert closest < 1.3 * min_angle


def test_generators_2d_on_circle():
    n = 8
    min_angle = 0.5 * 2 * np.pi / n
    angles = []
    for tag in range(1, 1001):
        _, g, _ = generate(3, tag, n, dim=2)
        assert np.allclose(g[:, 2], 0.0) and np.allclose(np.linalg.norm(g, axis=1), 1.0)
        a = np.sort(np.arctan2(g[:, 1], g[:, 0]))
        gaps = np.diff(np.concatenate([a, [a[0] + 2 * np.pi]]))
        assert gaps.min() >= min_angle
        angles.append(a)
    hist, _ = np.histogram(np.concatenate(angles), bins=8, range=(-np.pi, np.pi))
    assert np.all(np.abs(hist - 1000) < 5 * np.sqrt(1000))


@pytest.mark.parametrize("p", [0.0, 0.2, 0.5, 0.9, 1.0])
def test_donor_fraction(p):
    donors = np.concatenate([generate(17, tag, 8, p=p)[2] for tag in range(1, 2001)])
    m = donors.size
    assert abs(donors.mean() - p) <= 4 * np.sqrt(p * (1 - p) / m) + 1e-12


def test_reproducible_and_distinct():
    a = generate(1, 42, 8)
    b = generate(1, 42, 8)
    c = generate(1, 43, 8)
    d = generate(2, 42, 8)
    assert np.array_equal(a[1], b[1]) and np.array_equal(a[2], b[2])
    assert not np.allclose(a[1], c[1]) and not np.allclose(a[1], d[1])


def test_infeasible_d0_reported():
    # caps of angular diameter 1.5 x ideal spacing cannot hold 32 points on a sphere
    assert generate(1, 1, 32, d0_factor=1.5, max_tries=2000)[0] == 1
    assert generate(1, 1, 8, dim=2, d0_factor=1.01, max_tries=2000)[0] == 1


def test_nearest_patch_matches_great_circle():
    lib = physics()
    rng = np.random.default_rng(0)
    _, g, _ = generate(4, 7, 8)
    g = np.ascontiguousarray(g)
    for _ in range(500):
        d = rng.normal(size=3)
        d /= np.linalg.norm(d)
        expected = np.argmin(np.arccos(np.clip(g @ d, -1, 1)))
        assert lib.tribodem_nearest_patch(dptr(g), 8, dptr(d)) == expected


# ---------------------------------------------------------------- orientation

@pytest.mark.parametrize("dt,nsteps", [(1e-3, 12345), (0.07, 177)])    # series / sin-cos branch
def test_constant_spin_turns_by_w_t(dt, nsteps):
    lib = physics()
    w = np.array([0.3, -1.2, 2.0])
    q = np.array([1.0, 0.0, 0.0, 0.0])
    lib.tribodem_quat_integrate(dptr(q), dptr(w), dt, nsteps)
    angle = np.linalg.norm(w) * dt * nsteps
    axis = w / np.linalg.norm(w)
    expected = np.concatenate([[np.cos(angle / 2)], np.sin(angle / 2) * axis])
    assert abs(np.linalg.norm(q) - 1.0) < 1e-14
    assert np.allclose(q, expected, atol=1e-10) or np.allclose(q, -expected, atol=1e-10)
    # the rotation of a body vector is Rodrigues' rotation by |w| t about w
    v = np.array([0.2, 0.5, -0.7])
    out = np.zeros(3)
    lib.tribodem_quat_rotate(dptr(q), dptr(v), dptr(out))
    rod = (v * np.cos(angle) + np.cross(axis, v) * np.sin(angle)
           + axis * axis.dot(v) * (1 - np.cos(angle)))
    assert np.allclose(out, rod, atol=1e-10)
    assert np.allclose(out, quat_to_matrix(q) @ v, atol=1e-12)


def test_quaternion_stays_unit_under_changing_spin():
    lib = physics()
    rng = np.random.default_rng(1)
    q = np.array([1.0, 0.0, 0.0, 0.0])
    for _ in range(2000):
        w = rng.normal(scale=50.0, size=3)
        lib.tribodem_quat_integrate(dptr(q), dptr(w), 1e-3, 10)
    assert abs(np.linalg.norm(q) - 1.0) < 1e-14


def test_2d_spin_about_z():
    lib = physics()
    q = np.array([1.0, 0.0, 0.0, 0.0])
    w = np.array([0.0, 0.0, 3.0])
    lib.tribodem_quat_integrate(dptr(q), dptr(w), 1e-4, 5000)
    out = np.zeros(3)
    lib.tribodem_quat_rotate(dptr(q), dptr(np.array([1.0, 0.0, 0.0])), dptr(out))
    assert np.allclose(out, [np.cos(1.5), np.sin(1.5), 0.0], atol=1e-12)


# ---------------------------------------------------------------- transfer rule

def test_transfer_direction_table():
    f = physics().tribodem_transfer_direction
    cap = 10
    assert f(1, 0, 0, 0, cap) == 1            # donor A, acceptor B
    assert f(0, 0, 1, 0, cap) == -1           # acceptor A, donor B
    assert f(1, 3, 1, 0, cap) == 0            # two donors
    assert f(0, -3, 0, 0, cap) == 0           # two acceptors
    assert f(1, 10, 0, -2, cap) == 0          # donor saturated
    assert f(1, 9, 0, -10, cap) == 0          # acceptor saturated
    assert f(1, 9, 0, -9, cap) == 1
    assert f(0, -10, 1, 4, cap) == 0 and f(0, -9, 1, 9, cap) == -1


def test_closed_grain_pairs_never_transfer():
    """open_sides/can_transfer (which lets fix tribo/patch skip contacts) agree with
    transfer_direction on random grain states: a pair is skipped exactly when none of its
    patch pairs can transfer."""
    lib = physics()
    rng = np.random.default_rng(3)
    cap, n = 3, 4
    ip = ctypes.POINTER(ctypes.c_int)
    skipped = kept = 0
    for _ in range(3000):
        donors = rng.integers(0, 2, size=(2, n)).astype(np.intc)
        # counts of the right sign, often at the cap
        counts = (rng.integers(cap - 1, cap + 1, size=(2, n)) * np.where(donors == 1, 1, -1)).astype(np.intc)
        open_ab = [lib.tribodem_open_sides(donors[g].ctypes.data_as(ip), counts[g].ctypes.data_as(ip), n, cap)
                   for g in (0, 1)]
        any_pair = any(lib.tribodem_transfer_direction(int(donors[0, a]), int(counts[0, a]), int(donors[1, b]),
                                                       int(counts[1, b]), cap) != 0
                       for a in range(n) for b in range(n))
        assert lib.tribodem_can_transfer(*open_ab) == int(any_pair)
        skipped += not any_pair
        kept += any_pair
    assert skipped > 300 and kept > 300    # both branches exercised


def test_attempt_rules():
    f = physics().tribodem_attempt_due
    no_pair = -1
    assert f(RULE_ONSET, no_pair, 5) == 1       # onset of contact
    assert f(RULE_ONSET, 5, 5) == 0             # persisting on the same patches
    assert f(RULE_ONSET, 5, 6) == 1             # a touching patch changed
    assert f(RULE_EVERY_STEP, 5, 5) == 1


# ---------------------------------------------------------------- contact candidates

def contact_candidates(x, radius, nlocal, skin, wanted=None, body=None):
    lib = physics()
    x = np.ascontiguousarray(x, dtype=float)
    radius = np.ascontiguousarray(radius, dtype=float)
    room = len(x) * 64
    pairs = np.zeros(2 * room, dtype=np.intc)
    int_p = ctypes.POINTER(ctypes.c_int)
    flags = None if wanted is None else np.ascontiguousarray(wanted, dtype=np.intc)
    ids = None if body is None else np.ascontiguousarray(body, dtype=np.longlong)
    n = lib.tribodem_contact_candidates(dptr(x), dptr(radius), nlocal, len(x), skin,
                                        None if flags is None else flags.ctypes.data_as(int_p),
                                        None if ids is None else ids.ctypes.data_as(ctypes.POINTER(ctypes.c_longlong)),
                                        pairs.ctypes.data_as(int_p), room)
    assert n <= room
    return [tuple(p) for p in pairs[:2 * n].reshape(-1, 2)]


def brute_force_candidates(x, radius, nlocal, skin, wanted=None):
    d = np.linalg.norm(x[:, None, :] - x[None, :, :], axis=2)
    near = d <= radius[:, None] + radius[None, :] + skin
    if wanted is not None:
        near &= np.outer(wanted, wanted).astype(bool)
    return {(i, j) for i in range(nlocal) for j in range(len(x))
            if near[i, j] and j != i and (j >= nlocal or j > i)}


@pytest.mark.parametrize("dim, box, n, masked", [(3, 1.0, 600, False), (2, 1.0, 400, False),
                                                 (3, 40.0, 300, False), (3, 1.0, 600, True)])
def test_contact_candidates_match_brute_force(dim, box, n, masked):
    """The cells of fix tribo/patch's contact list find exactly the pairs within r_i + r_j + skin
    (owned pairs once, owned-ghost pairs all), dense and dilute (capped cell count), 3D and 2D;
    with a mask (the fix's open grains), exactly the pairs of two wanted grains."""
    rng = np.random.default_rng(dim + n)
    x = rng.uniform(0.0, box, size=(n, 3))
    if dim == 2:
        x[:, 2] = 0.3
    radius = rng.uniform(0.04, 0.07, size=n)
    nlocal = 2 * n // 3    # the rest play ghosts
    skin = 0.01
    wanted = rng.random(n) < 0.6 if masked else None
    found = contact_candidates(x, radius, nlocal, skin, wanted)
    assert len(found) == len(set(found))    # no pair twice
    expected = brute_force_candidates(x, radius, nlocal, skin, wanted)
    assert set(found) == expected
    # the dense cases have many pairs (the masked one keeps ~0.6^2 of them)
    assert box > 10.0 or len(expected) > (n // 2 if masked else n)
    if masked:    # nothing wanted: nothing listed
        assert contact_candidates(x, radius, nlocal, skin, np.zeros(n, bool)) == []


def test_contact_candidates_skip_pairs_of_one_clump():
    """With body IDs (molecule IDs of rigid clumps), exactly the pairs of different bodies, or of
    grains without a body (ID 0), are listed: spheres of one star never charge each other."""
    rng = np.random.default_rng(17)
    n = 500
    x = rng.uniform(0.0, 1.0, size=(n, 3))
    x[:, 2] = 0.0
    radius = rng.uniform(0.04, 0.07, size=n)
    nlocal, skin = 300, 0.01
    body = rng.integers(0, 40, size=n)    # 0: no body
    found = contact_candidates(x, radius, nlocal, skin, body=body)
    everything = brute_force_candidates(x, radius, nlocal, skin)
    expected = {(i, j) for i, j in everything if body[i] == 0 or body[i] != body[j]}
    assert set(found) == expected and len(found) == len(expected)
    assert len(everything) - len(expected) > 50    # many same-body pairs were dropped


# ---------------------------------------------------------------- Coulomb kernels

def patch_force(style, rc, ra, rb, qa, qb, ke=2.5, lam=0.7):
    lib = physics()
    f = np.zeros(3)
    e = np.zeros(1)
    inside = lib.tribodem_patch_force(style, ke, lam, rc, dptr(np.asarray(ra, float)),
                                      dptr(np.asarray(rb, float)), qa, qb, dptr(f), dptr(e))
    return inside, f, e[0]


def test_hard_cutoff_is_coulomb():
    ra, rb = np.array([0.3, 0.1, -0.2]), np.array([-0.4, 0.5, 0.6])
    d = ra - rb
    r = np.linalg.norm(d)
    inside, f, e = patch_force(CUT_HARD, 2.0, ra, rb, 1.5, -0.8)
    assert inside == 1
    assert np.allclose(f, 2.5 * 1.5 * -0.8 * d / r ** 3, rtol=1e-14)
    assert np.isclose(e, 2.5 * 1.5 * -0.8 / r, rtol=1e-14)
    inside, f, e = patch_force(CUT_HARD, 0.99 * r, ra, rb, 1.5, -0.8)
    assert inside == 0 and not f.any() and e == 0.0


@pytest.mark.parametrize("style", [CUT_HARD, CUT_SHIFTED, CUT_YUKAWA])
def test_energy_consistent_with_force(style):
    rc = 2.0
    rb = np.zeros(3)
    for r in (0.3, 0.9, 1.6, 1.95):
        u = np.array([0.6, -0.48, 0.64])
        h = 1e-6
        _, f, _ = patch_force(style, rc, r * u, rb, 0.7, 1.3)
        _, _, ep = patch_force(style, rc, (r + h) * u, rb, 0.7, 1.3)
        _, _, em = patch_force(style, rc, (r - h) * u, rb, 0.7, 1.3)
        assert np.isclose(f @ u, -(ep - em) / (2 * h), rtol=1e-6)
        assert np.allclose(np.cross(f, u), 0.0, atol=1e-12)     # central


def test_shifted_force_vanishes_at_cutoff_and_yukawa_screens():
    rc = 2.0
    u = np.array([0.0, 0.0, 1.0])
    _, f, e = patch_force(CUT_SHIFTED, rc, (rc - 1e-9) * u, np.zeros(3), 1.0, 1.0)
    assert abs(f[2]) < 1e-8 and abs(e) < 1e-8
    r, lam = 0.8, 0.7
    _, f, e = patch_force(CUT_YUKAWA, rc, r * u, np.zeros(3), 1.0, 1.0, lam=lam)
    assert np.isclose(e, 2.5 * np.exp(-r / lam) / r)
    assert np.isclose(f[2], 2.5 * np.exp(-r / lam) * (1 / r ** 2 + 1 / (lam * r)))


def test_python_law_enum_matches_the_cpp_table():
    """CoulombLaw (patch_physics.py) and TRIBODEM_COULOMB_LAWS (tribo_coulomb.h) name the same laws:
    each member's word parses to its value, and a word not in the enum is refused with the table's list."""
    from lammps_plugins.patch_physics import CoulombLaw, parse_coulomb

    for law in CoulombLaw:
        words = ["cutoff", law.name.lower()] + (["0.5"] if law is CoulombLaw.SCREENED else [])
        used, settings, message = parse_coulomb(words)
        assert used == len(words), message
        assert settings["law"] == law.value
    used, _, message = parse_coulomb(["cutoff", "coulomb"])
    assert used == -1
    assert message == "cutoff must be hard, shifted or screened LAMBDA, got coulomb"


# ---------------------------------------------------------------- the patch-pair list's builders

def patch_list(px, py, pz, start, centre, radius, rc, skin, vector):
    lib = physics()
    int_p = ctypes.POINTER(ctypes.c_int)
    arrays = [np.ascontiguousarray(a, dtype=float) for a in (px, py, pz, centre, radius)]
    start = np.ascontiguousarray(start, dtype=np.intc)
    room = len(px) ** 2
    pairs = np.zeros(2 * room, dtype=np.intc)
    n = lib.tribodem_patch_list(dptr(arrays[0]), dptr(arrays[1]), dptr(arrays[2]), start.ctypes.data_as(int_p),
                                len(radius), dptr(arrays[3]), dptr(arrays[4]), rc, skin, vector,
                                pairs.ctypes.data_as(int_p), room)
    if n == -2:
        pytest.skip("the AVX2 builder needs AVX2 and FMA")
    assert 0 <= n <= room
    return [tuple(p) for p in pairs[:2 * n].reshape(-1, 2)]


@pytest.mark.parametrize("vector", [0, 1])
def test_the_patch_list_holds_every_close_pair_once(vector):
    """docs/pair_coul_patch.md, "Patch-pair list": the builders list every pair of patches of two
    grains (each grain against the later ones) closer than r_cut + skin, once, and no other; grains
    of two radii (two laws), 1 to 13 patches (chunks and vectors part-filled), random orientations.
    The portable and the AVX2 builder give the same pairs (the AVX2 one takes the laws one after the
    other, so with two laws its rows come in another order)."""
    rng = np.random.default_rng(7)
    n = 40
    centre = rng.uniform(0.0, 5.0, (n, 3))
    radius = np.where(np.arange(n) % 3 == 0, 0.8, 0.5)
    counts = rng.integers(1, 14, n)
    start = np.concatenate([[0], np.cumsum(counts)])
    grain = np.repeat(np.arange(n), counts)
    u = rng.normal(size=(start[-1], 3))
    p = centre[grain] + radius[grain, None] * u / np.linalg.norm(u, axis=1)[:, None]
    rc, skin = 1.0, 0.15
    got = patch_list(p[:, 0], p[:, 1], p[:, 2], start, centre.ravel(), radius, rc, skin, vector)
    d = np.linalg.norm(p[:, None, :] - p[None, :, :], axis=2)
    want = {(a, b) for a, b in zip(*np.nonzero(d <= rc + skin)) if grain[a] < grain[b]}
    assert len(got) == len(set(got)) and set(got) == want
    assert len(want) > 200 and min(d[a, b] for a, b in want) < 0.5 * rc    # (a real test: close pairs, many)
    if vector:
        portable = patch_list(p[:, 0], p[:, 1], p[:, 2], start, centre.ravel(), radius, rc, skin, 0)
        assert sorted(got) == sorted(portable)
