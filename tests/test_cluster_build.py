"""The plugins built outside pip, as on a cluster with its own LAMMPS (issue 18, docs/cluster.md):
CMake directly on lammps_plugins/ against given LAMMPS headers (here the wheel's, with its MPI's
mpicxx), then that build loaded by the wheel's `lmp` executable from LAMMPS_PLUGIN_PATH alone
(not the pip-installed plugin), on 1 and 2 ranks; a build for another LAMMPS version refuses to
load with a message naming both versions."""

from __future__ import annotations

import importlib.util
import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
BIN = Path(sys.executable).parent
WHEEL = Path(importlib.util.find_spec("lammps").origin).parent
LMP_BINARY = WHEEL / "lmp"  # the executable itself: the `lmp` console script would add the pip-installed plugin

DECK = """\
units           si
atom_style      sphere
comm_modify     vel yes
region          box block 0 0.02 0 0.02 0 0.02
create_box      1 box
create_atoms    1 single 0.008 0.01 0.01
create_atoms    1 single 0.0121 0.01 0.01
set             type 1 diameter 0.004 density 2500
pair_style      hybrid/overlay granular cohesion/bond
pair_coeff      * * granular hooke 200 0.5 tangential linear_history 57 0.5 0.6
pair_coeff      * * cohesion/bond 1e-4 0.002
fix             integrate all nve/sphere
timestep        1e-6
thermo_style    custom step ke
run             100
"""


def cmake(*args: str, cwd: Path) -> subprocess.CompletedProcess:
    env = {**os.environ, "MAKEFLAGS": "-j2"}
    return subprocess.run(["cmake", *args], capture_output=True, text=True, cwd=cwd, timeout=1800, env=env)


def lmp(plugin_dir: Path, folder: Path, nprocs: int) -> subprocess.CompletedProcess:
    env = {**os.environ, "LAMMPS_PLUGIN_PATH": str(plugin_dir),
           "LD_LIBRARY_PATH": os.pathsep.join(filter(None, [str(BIN.parent / "lib"), os.environ.get("LD_LIBRARY_PATH")]))}
    env.pop("TRIBODEM_PLUGIN_DIR", None)
    return subprocess.run([str(BIN / "mpirun"), "-np", str(nprocs), str(LMP_BINARY), "-in", "in.deck", "-log",
                           "log.lammps"], capture_output=True, text=True, cwd=folder, timeout=300, env=env)


@pytest.fixture(scope="module")
def builds(tmp_path_factory):
    """(plugin folder of the build for this LAMMPS, one of a build for another version)."""
    if shutil.which("cmake") is None:
        pytest.skip("cmake is not installed (apt-get install cmake)")
    root = tmp_path_factory.mktemp("cluster-build")
    build = root / "build"
    # a Debug build without -g: the same sources, flags and link at -O0, which compiles much faster
    # (what is tested here is that this project builds a plugin that loads and runs, not its speed);
    # the second configure, for another version, recompiles only the registration file
    configure = ["-S", str(ROOT / "lammps_plugins"), "-B", str(build), "-DCMAKE_BUILD_TYPE=Debug",
                 "-DCMAKE_CXX_FLAGS_DEBUG=-O0",
                 f"-DLAMMPS_HEADERS={WHEEL / 'include' / 'lammps'}", f"-DMPI_CXX_COMPILER={BIN / 'mpicxx'}",
                 f"-DPython3_EXECUTABLE={sys.executable}"]
    folders = []
    for name, extra in (("same", []), ("other", ["-DLAMMPS_VERSION=2 Aug 2023"])):
        out = cmake(*configure, *extra, cwd=root)
        assert out.returncode == 0, out.stdout + out.stderr
        out = cmake("--build", str(build), "--target", "tribodemplugin", cwd=root)
        assert out.returncode == 0, out.stdout[-3000:] + out.stderr
        folder = root / name
        folder.mkdir()
        shutil.copy(build / "tribodemplugin.so", folder)
        folders.append(folder)
    return folders


@pytest.mark.slow
@pytest.mark.parametrize("nprocs", [1, 2])
def test_the_cmake_build_loads_into_lmp_and_runs_a_deck(builds, tmp_path, nprocs):
    (tmp_path / "in.deck").write_text(DECK)
    done = lmp(builds[0], tmp_path, nprocs)
    out = done.stdout + done.stderr
    assert done.returncode == 0 and "ERROR" not in out, out[-3000:]
    assert f"Loaded 1 plugins from {builds[0]}" in out
    assert "Total wall time" in out and "WARNING: tribodem" not in out


@pytest.mark.slow
def test_a_build_for_another_lammps_version_refuses_to_load(builds, tmp_path):
    (tmp_path / "in.deck").write_text(DECK)
    done = lmp(builds[1], tmp_path, 1)
    out = done.stdout + done.stderr
    assert done.returncode != 0
    assert ("tribodemplugin.so was built against LAMMPS version 2 Aug 2023 but this is LAMMPS version "
            "22 Jul 2025: rebuild the plugins against this LAMMPS' headers") in out, out[-3000:]
    assert "Total wall time" not in out


def test_cmake_refuses_headers_that_are_not_lammps(tmp_path):
    if shutil.which("cmake") is None:
        pytest.skip("cmake is not installed (apt-get install cmake)")
    out = cmake("-S", str(ROOT / "lammps_plugins"), "-B", str(tmp_path / "b"), f"-DLAMMPS_HEADERS={tmp_path}",
                cwd=tmp_path)
    assert out.returncode != 0 and "no pointers.h there" in out.stdout + out.stderr


STUDY = """\
study: site-lmp
scenario: drum
preset: granular2d
base: {{n_grains: 100, drum_radius: 0.02, settle_time: 0.1, run_time: 0.3, transient_time: 0.1, dump_interval: 0.05,
        bond: 1.0}}
sweep:
  omega_rpm: [30]
repeats: 1
ranks: 2
cluster:
  lmp: {lmp}
  plugin_path: {plugins}
  setup: ["export LD_LIBRARY_PATH={lib}"]
"""


@pytest.mark.slow
def test_a_batch_script_runs_the_deck_with_the_sites_lmp_and_the_cmake_build(builds, tmp_path):
    """cluster.lmp + cluster.plugin_path: the Slurm script renders the run folder, runs its deck with
    that executable (the wheel's lmp binary, standing in for a site's) and the plugins of the CMake
    build, then the driver analyses it: the task ends with a complete run (the script is run here
    by bash as Slurm would run the array task)."""
    study = tmp_path / "site.yaml"
    study.write_text(STUDY.format(lmp=LMP_BINARY, plugins=builds[0], lib=BIN.parent / "lib"))
    results = tmp_path / "res"
    done = subprocess.run([sys.executable, "-P", "-m", "driver", "study", str(study), "submit", "--dry-run",
                           "--results", str(results)], capture_output=True, text=True, timeout=300, cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    script = (results / "batch" / "slurm_0.sh").read_text()
    assert f"export LAMMPS_PLUGIN_PATH={builds[0]}" in script
    assert f"-np 2 {LMP_BINARY} -in in.drum.lmp" in script and "-m driver analyze run" in script
    env = {k: v for k, v in os.environ.items() if k not in ("LAMMPS_PLUGIN_PATH", "TRIBODEM_PLUGIN_DIR")}
    env.update(SLURM_ARRAY_TASK_ID="0", SLURM_ARRAY_JOB_ID="1")
    task = subprocess.run(["bash", str(results / "batch" / "slurm_0.sh")], capture_output=True, text=True,
                          timeout=900, cwd=tmp_path, env=env)
    assert task.returncode == 0, task.stdout[-3000:] + task.stderr[-3000:]
    run = next(results.glob("*/run"))
    log = (run / "log.lammps").read_text()
    assert f"Loaded 1 plugins from {builds[0]}" in task.stdout + log and "pair_style      hybrid/overlay" in log
    summary = json.loads((run / "summary.json").read_text())
    assert summary["n_frames"] >= 1 and summary["bond"] == 1.0
