"""OVITO (issue 18, docs/ovito.md): the grain and patch dumps of a real short tribo run load in
a headless OVITO pipeline (the PyPI `ovito` module) with the right counts and properties, the
patch charges add up to the grain charges frame by frame, and examples/ovito_render.py renders
a frame to PNG with OVITO's software ray tracer."""

from __future__ import annotations

import ctypes.util
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]

try:
    import ovito  # noqa: F401
    from ovito.io import import_file
    OVITO_ERROR = None
except Exception as exc:  # the wheel may not load on every machine (glibc, Qt libraries)
    OVITO_ERROR = f"the ovito module cannot load here: {type(exc).__name__}: {exc}"

pytestmark = pytest.mark.skipif(OVITO_ERROR is not None, reason=OVITO_ERROR or "")


@pytest.fixture(scope="module")
def run(short_tribo_run):
    return short_tribo_run


@pytest.mark.mpi
def test_grain_dump_loads_with_its_properties(run):
    params = json.loads((run / "params.json").read_text())
    pipeline = import_file(str(run / "dump.lammpstrj"))
    assert pipeline.source.num_frames == 11
    data = pipeline.compute(10)
    assert data.particles.count == params["n_grains"] == 100
    for name in ("Particle Identifier", "Particle Type", "Radius", "Position", "Velocity", "Charge", "f_tribo[1]"):
        assert name in data.particles, name
    assert np.allclose(data.particles["Radius"][...], params["radius"])
    assert np.array_equal(data.particles["Charge"][...], data.particles["f_tribo[1]"][...])


@pytest.mark.mpi
def test_patch_dump_one_particle_per_patch_whose_charges_add_up_to_the_grains(run):
    params = json.loads((run / "params.json").read_text())
    grains = import_file(str(run / "dump.lammpstrj"))
    patches = import_file(str(run / "patch_frames.lammpstrj"))
    assert patches.source.num_frames == grains.source.num_frames == 11
    n = params["n_patches"]
    for frame in (0, 5, 10):
        g, p = grains.compute(frame), patches.compute(frame)
        assert p.particles.count == n * g.particles.count == 800
        for name in ("grain", "patch", "donor", "Charge", "Position", "Radius"):
            assert name in p.particles, name
        grain_id, index = p.particles["grain"][...].astype(int), p.particles["patch"][...].astype(int)
        assert set(np.unique(index)) == set(range(1, n + 1))
        assert set(np.unique(p.particles["donor"][...])) <= {0, 1}
        q = p.particles["Charge"][...]
        donor = p.particles["donor"][...] == 1
        assert (q[donor] >= 0).all() and (q[~donor] <= 0).all()  # the model's sign invariant
        ids = g.particles["Particle Identifier"][...]
        per_grain = {int(i): 0.0 for i in ids}
        for i, value in zip(grain_id, q):
            per_grain[int(i)] += value
        assert np.allclose([per_grain[int(i)] for i in ids], g.particles["Charge"][...], atol=1e-22)
        # every patch lies on its grain's surface, one radius from the centre
        centres = dict(zip(ids.astype(int), g.particles["Position"][...]))
        distance = np.linalg.norm(p.particles["Position"][...] - np.array([centres[int(i)] for i in grain_id]), axis=1)
        assert np.allclose(distance, params["radius"], rtol=1e-6)
    assert (q != 0).any()  # the run charged


def _vulkan() -> str | None:
    """Why OVITO cannot render here, or None: it renders through Vulkan, software renderers included."""
    if ctypes.util.find_library("vulkan") is None:
        return ("OVITO renders through Vulkan and this machine has no Vulkan loader: install libvulkan1 and "
                "mesa-vulkan-drivers (bash .ci/setup-ovito.sh, as root)")
    return None


@pytest.mark.mpi
def test_a_frame_renders_to_png_with_the_software_renderer(run, tmp_path):
    reason = _vulkan()
    if reason:
        pytest.skip(reason)
    out = tmp_path / "view.png"
    done = subprocess.run([sys.executable, str(ROOT / "examples" / "ovito_render.py"), str(run), str(out), "10"],
                          capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stdout + done.stderr
    assert "frame 10: 100 grains, 800 patches" in done.stdout
    import imageio.v2 as imageio

    image = imageio.imread(out)
    assert image.shape[:2] == (480, 640)
    rgb = image[..., :3].astype(int)
    red = (rgb[..., 0] > 150) & (rgb[..., 1] < 90) & (rgb[..., 2] < 90)
    blue = (rgb[..., 2] > 150) & (rgb[..., 0] < 90) & (rgb[..., 1] < 90)
    assert red.sum() > 500 and blue.sum() > 500  # donor and acceptor patches are drawn
