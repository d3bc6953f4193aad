"""Star-shaped grains of the 2D drum (issue 17, docs/grain_shape.md): the clump's geometry against
the star polygon, no forces inside a clump, a star bed on 1 and 2 ranks, the dilatancy measure,
and bad shape parameters refused before the run."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from driver import star

# issue 17's grains: 2R (mm) and C of R/R_0 = 6/5, 3/2, 2 at the area of the 5.3 mm disk
TABLE = [(6 / 5, 6.0, 0.89), (3 / 2, 6.65, 0.68), (2.0, 7.75, 0.46)]


def _regular_polygon_area(n: int, r: float) -> float:
    return n / 2 * r * r * math.sin(2 * math.pi / n)


@pytest.mark.parametrize("ratio, diameter_mm, c_table", TABLE)
def test_the_star_has_the_disk_area_and_the_circularity_of_the_table(ratio, diameter_mm, c_table):
    clump = star.star_clump(ratio, 8)
    r_eq = 5.3e-3 / 2
    vertices = star.star_vertices(clump.outer * r_eq, ratio, 8)
    # n R R_0 sin(pi/n), against the shoelace area
    outer, inner = clump.outer * r_eq, clump.outer * r_eq / ratio
    assert star.polygon_area(vertices) == pytest.approx(8 * outer * inner * math.sin(math.pi / 8), rel=1e-12)
    assert star.polygon_area(vertices) == pytest.approx(math.pi * r_eq**2, rel=1e-12)
    # the table's sizes and circularities are those of straight-edged stars of equal area, within 3 %
    assert 2 * outer * 1e3 == pytest.approx(diameter_mm, rel=0.03)
    assert clump.star_circularity == pytest.approx(c_table, abs=0.025)


@pytest.mark.parametrize("ratio", [1.0, 1.2, 1.5, 2.0])
def test_the_clump_outline_reproduces_the_star_area_and_circularity(ratio):
    clump = star.star_clump(ratio, 8)
    assert clump.clump_area == pytest.approx(clump.star_area, rel=1e-9)
    assert clump.clump_circularity == pytest.approx(clump.star_circularity, rel=0.02)
    assert 0.9 < clump.scale < 1.0  # the chain is scaled a little, not reshaped
    # the exact union area against a fine raster of the spheres
    h = 0.005
    grid = np.arange(-1.6, 1.6, h) + h / 2
    gy, gz = np.meshgrid(grid, grid)
    inside = np.zeros_like(gy, dtype=bool)
    for (x, y), r in zip(clump.offsets, clump.radii):
        inside |= (gy - x) ** 2 + (gz - y) ** 2 <= r * r
    assert inside.sum() * h * h == pytest.approx(clump.clump_area, rel=5e-3)


def test_union_of_two_disks_is_exact():
    centres = np.array([[0.0, 0.0], [1.0, 0.0]])
    area, perimeter = star.union_area_perimeter(centres, np.array([1.0, 1.0]))
    lens = 2 * math.acos(0.5) - 0.5 * math.sqrt(3)  # overlap of two unit disks at distance 1
    assert area == pytest.approx(2 * math.pi - lens, rel=1e-12)
    assert perimeter == pytest.approx(2 * (2 * math.pi - 2 * math.pi / 3), rel=1e-12)


def test_mass_and_inertia_are_those_of_the_star_plate():
    clump = star.star_clump(1.5, 8)
    radius, density = 2e-3, 2500.0
    body = clump.body(radius, density)
    thickness = 4 / 3 * radius
    assert body["mass"] == pytest.approx(4 / 3 * math.pi * radius**3 * density, rel=1e-12)  # the equal-area disk grain's
    # polar moment of the star: 2n triangles (centre, tip, notch), each r^2 integral by the triangle formula
    outer, inner = clump.outer * radius, clump.outer * radius / 1.5
    polar = 0.0
    for k in range(16):
        a, b = (outer, inner) if k % 2 == 0 else (inner, outer)
        p1 = np.array([math.cos(k * math.pi / 8), math.sin(k * math.pi / 8)]) * a
        p2 = np.array([math.cos((k + 1) * math.pi / 8), math.sin((k + 1) * math.pi / 8)]) * b
        tri = 0.5 * abs(p1[0] * p2[1] - p1[1] * p2[0])
        polar += tri / 6 * (p1 @ p1 + p1 @ p2 + p2 @ p2)
    assert body["izz"] == pytest.approx(density * thickness * polar, rel=1e-12)
    assert body["ixx"] == pytest.approx(body["izz"] / 2 + body["mass"] * thickness**2 / 12, rel=1e-12)
    # the overlapping spheres would give another mass: that is why the deck reads the infile
    spheres = density * 4 / 3 * math.pi * float(np.sum((clump.radii * radius) ** 3))
    assert abs(spheres / body["mass"] - 1) > 0.1
    # a regular 16-gon (R/R_0 = 1): polar moment n R^4 sin(2 pi/n) (2 + cos(2 pi/n)) / 12
    c1 = star.star_clump(1.0, 8)
    assert c1.polar_moment == pytest.approx(16 * c1.outer**4 * math.sin(math.pi / 8) * (2 + math.cos(math.pi / 8)) / 12,
                                            rel=1e-12)
    assert c1.star_area == pytest.approx(_regular_polygon_area(16, c1.outer), rel=1e-12)


def _one_star_forces(tmp_path, exclude: bool) -> np.ndarray:
    from driver.datafile import write_clump_data
    from driver.lammps_env import new_lammps

    clump = star.star_clump(1.5, 8)
    box = ((-0.01, 0.01), (-0.01, 0.01), (-0.002, 0.002))
    write_clump_data(tmp_path / "one.data", box=box, positions=np.zeros((1, 3)), angles=np.array([0.3]),
                     radii=np.array([1e-3]), offsets=clump.offsets, sphere_radii=clump.radii, density=2500.0,
                     title="one star")
    lmp = new_lammps()
    try:
        for line in ["units si", "dimension 2", "atom_style sphere", "boundary f f p", "atom_modify map array",
                     "fix ids all property/atom mol ghost yes",
                     f"read_data {tmp_path / 'one.data'} fix ids NULL Molecules",
                     "pair_style granular", "pair_coeff * * hooke 200 0.7 tangential linear_history 57 0.28 0.6",
                     "comm_modify vel yes", *(["neigh_modify exclude molecule/intra all"] if exclude else []),
                     "timestep 1e-6", "run 0"]:
            lmp.command(line)
        return np.array(lmp.numpy.extract_atom("f")[: lmp.get_natoms()], dtype=float)
    finally:
        lmp.close()


def test_no_forces_between_the_spheres_of_one_clump(tmp_path):
    free = _one_star_forces(tmp_path, exclude=True)
    assert np.all(free == 0.0)
    overlapping = _one_star_forces(tmp_path, exclude=False)  # the test can fail: without it they push apart
    assert np.abs(overlapping).max() > 1e-3


@pytest.mark.parametrize("setting, word", [
    ("shape=cube", "shape"), ("star_ratio=0.5", "star_ratio"), ("star_spikes=2", "star_spikes"),
    ("dimension=3", "shape = 'star'"), ("bidisperse=true", "shape = 'star'"),
    ("tribo=true", "coulomb = false")])    # stars charge, but without patch forces (docs/grain_shape.md)
def test_bad_shape_parameters_are_refused_before_the_run(driver_cli, tmp_path, setting, word):
    args = ["drum", "--preset", "granular2d", "--set", "shape=star", "--set", setting, "--out", "bad"]
    out = driver_cli(*args)
    assert out.returncode == 2, out.stdout + out.stderr
    lines = [line for line in out.stderr.splitlines() if line.strip()]
    assert len(lines) == 1 and word in lines[0], out.stderr
    assert not (tmp_path / "bad").exists()


def _expanded_block(stretch: float, n: int = 30, r: float = 1e-3):
    """A synthetic bed: n x n disks on a square lattice of spacing 2.2 r (gaps bridged by the closing),
    each shifted at random by up to 0.05 r (no two overlap; no alignment with the grid), the lattice
    spacing stretched by `stretch` about the block's centre, the shifts kept."""
    k = np.arange(n) - (n - 1) / 2
    y, z = np.meshgrid(k * 2.2 * r * stretch, k * 2.2 * r * stretch)
    shift = np.random.default_rng(17).uniform(-0.05 * r, 0.05 * r, (2, n * n))
    return y.ravel() + shift[0], z.ravel() - 0.02 + shift[1], np.full(n * n, r)


def test_dilatancy_of_a_bed_at_rest_is_one_and_of_an_expanded_bed_the_area_ratio():
    from analysis.shape import bed_area

    r, n = 1e-3, 30
    side = (n - 1) * 2.2 * r + 2 * r  # the block's square envelope
    rest, grains = bed_area(*_expanded_block(1.0, n, r), drum_radius=0.08, radius=r)
    again, _ = bed_area(*_expanded_block(1.0, n, r), drum_radius=0.08, radius=r)
    assert again / rest == 1.0
    assert rest == pytest.approx(side**2, rel=0.01)
    assert grains == pytest.approx(n * n * math.pi * r * r, rel=0.01)
    stretch = 1.1  # the square grows by ((n-1) 2.2 r stretch + 2 r)^2 / side^2
    moved, _ = bed_area(*_expanded_block(stretch, n, r), drum_radius=0.08, radius=r)
    assert moved / rest == pytest.approx(((n - 1) * 2.2 * r * stretch + 2 * r) ** 2 / side**2, rel=0.01)


@pytest.mark.mpi
@pytest.mark.parametrize("ranks", [1, 2])
def test_a_star_bed_runs_settles_turns_and_is_measured(star_beds, ranks):
    """conftest.star_beds: 24 stars of R/R_0 = 1.5 (charging, which does not move them: no patch forces)."""
    run = star_beds[ranks]
    params = json.loads((run / "params.json").read_text())
    summary = json.loads((run / "summary.json").read_text())
    deck = json.loads((run / "deck_values.json").read_text())
    assert deck["n_grains"] == 24 and summary["edited_in_deck"] == {}
    assert abs(params["clump_area_error"]) < 1e-9 and abs(params["clump_circularity_error"]) < 0.02
    for key in ("circularity", "dilatancy", "packing_fraction_rest", "theta", "theta_centres"):
        assert math.isfinite(summary[key]), key
    assert summary["circularity"] == pytest.approx(params["circularity"])
    assert 0.5 < summary["packing_fraction_rest"] < 0.95
    assert 0.9 < summary["dilatancy"] < 1.3
    assert (run / "snapshot.png").stat().st_size > 10_000


@pytest.mark.mpi
def test_the_clumps_stay_rigid_and_in_the_plane_on_1_and_2_ranks(star_beds):
    from analysis.dump import open_run

    params = json.loads((star_beds[1] / "params.json").read_text())
    k = params["spheres_per_grain"]
    assert isinstance(k, int) and k == star.star_clump(params["star_ratio"], 8).n_spheres
    for run in star_beds.values():
        universe, _ = open_run(run)
        shapes = []
        for frame in (0, len(universe.trajectory) - 1):
            universe.trajectory[frame]
            order = np.argsort(universe.atoms.ids)
            xyz = universe.atoms.positions[order].astype(float).reshape(-1, k, 3)
            assert np.all(xyz[:, :, 2] == 0.0)
            shapes.append(np.linalg.norm(xyz - xyz[:, :1], axis=2))  # distances to each clump's central sphere
        # the dump's 6 significant digits: 1e-8 m on coordinates of mm; a clump that deformed would differ by far more
        assert np.allclose(shapes[0], shapes[1], rtol=0, atol=1e-7)
        final = xyz[:, 0, :2]
        assert np.all(np.hypot(*final.T) < 0.01)
    # the same bed on 1 and 2 ranks: the same number of stars, packed alike
    s1, s2 = (json.loads((star_beds[r] / "summary.json").read_text()) for r in (1, 2))
    assert s1["packing_fraction_rest"] == pytest.approx(s2["packing_fraction_rest"], abs=0.05)


@pytest.mark.mpi
def test_quick_grain_shape_study_runs_and_plots_theta_and_dilatancy_per_circularity(tmp_path):
    import subprocess
    import sys
    from pathlib import Path

    import pandas as pd

    path = Path(__file__).resolve().parents[1] / "studies" / "grain_shape.yaml"
    results = tmp_path / "res"
    base = [sys.executable, "-P", "-m", "driver", "study", str(path)]
    out = subprocess.run([*base, "run", "--quick", "--quiet", "--results", str(results)], cwd=tmp_path,
                         capture_output=True, text=True, timeout=900)
    assert out.returncode == 0, out.stdout + out.stderr
    out = subprocess.run([*base, "plot", "--quick", "--results", str(results)], cwd=tmp_path,
                         capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    for name in ("theta_by_circularity.png", "dilatancy_by_circularity.png", "theta_vs_omega_rpm.png",
                 "dilatancy_vs_omega_rpm.png"):
        assert (results / "plots" / name).stat().st_size > 5000, name
    table = pd.read_csv(results / "results.csv")
    assert len(table) == 4 and set(table["state"]) == {"complete"}
    assert sorted(table["circularity"].round(2).unique()) == [0.9, 1.0]
    assert table["dilatancy"].between(0.8, 1.4).all() and table["packing_fraction_rest"].between(0.4, 0.95).all()


def test_star_outlines_are_drawn_by_the_one_grain_picture_coloured_per_star():
    """plots.grain_picture with outlines: one polygon per star carrying the star's own colour value,
    the clumps' spheres drawn unfilled beneath (the snapshot of a star run, analysis/summary.py)."""
    from matplotlib.collections import EllipseCollection, PolyCollection

    from analysis import plots

    params = {"scenario": "drum", "dimension": 2, "drum_radius": 0.01, "omega": 1.0}
    outlines = [star.star_vertices(1e-3, 1.5, 8) + centre for centre in ([-3e-3, 0.0], [3e-3, 0.0])]
    positions = np.array([[-3e-3, 0, 0], [-2.5e-3, 0, 0], [3e-3, 0, 0], [3.5e-3, 0, 0]])
    colouring = plots.speed_colouring(np.array([0.1, 0.7]))
    fig, ax = plots.grain_picture(positions, np.full(4, 5e-4), colouring, params, 0, "stars", outlines=outlines)
    stars = [c for c in ax.collections if isinstance(c, PolyCollection)]
    spheres = [c for c in ax.collections if isinstance(c, EllipseCollection)]
    assert len(stars) == 1 and len(stars[0].get_paths()) == 2
    assert np.allclose(stars[0].get_array(), [0.1, 0.7])
    assert np.allclose(stars[0].get_paths()[1].vertices[:-1].mean(axis=0), [3.0, 0.0], atol=0.3)  # mm
    assert len(spheres) == 1 and np.allclose(spheres[0].get_facecolor()[:, 3], 0)
