"""The installed plugin module loads into LAMMPS and registers every tribodem style."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import lammps_plugins

EXPECTED_STYLES = {("pair", "cohesion/bond"), ("pair", "coul/patch"), ("fix", "tribo/patch"), ("fix", "tribo/wall")}


def test_plugin_folder_holds_the_module():
    folder = Path(lammps_plugins.plugin_dir())
    assert (folder / lammps_plugins.PLUGIN_FILE).is_file()


def test_styles_registered_in_python(lmp):
    loaded = {(style, name) for style, name in lmp.available_plugins()}
    assert EXPECTED_STYLES <= loaded


def test_wheel_lmp_finds_the_plugin_without_plugin_load(tmp_path):
    """The wheel's `lmp` reads our `lammps.plugins` entry point: decks need no `plugin load`."""
    deck = tmp_path / "in.check"
    deck.write_text("plugin list\n")
    lmp_exe = Path(sys.executable).parent / "lmp"
    out = subprocess.run([str(lmp_exe), "-in", str(deck), "-log", "none"], capture_output=True, text=True, cwd=tmp_path,
                         timeout=60)
    assert out.returncode == 0, out.stderr
    assert "cohesion/bond" in out.stdout


def test_import_lammps_after_driver_env_needs_no_ld_library_path(tmp_path):
    """The libmpi.so.12 trap (README.md "Running the decks by hand, and on clusters"): the driver's
    entry point avoids it in a clean process."""
    code = "from driver.lammps_env import new_lammps; l = new_lammps(); print(l.version()); l.close()"
    env = {"PATH": "/usr/bin:/bin", "HOME": str(tmp_path)}
    for passthrough in ("PYTHONPATH", "TRIBODEM_PLUGIN_DIR"):  # developers' source runs
        if passthrough in os.environ:
            env[passthrough] = os.environ[passthrough]
    out = subprocess.run([sys.executable, "-P", "-c", code], capture_output=True, text=True, env=env, timeout=60)
    assert out.returncode == 0, out.stderr
    assert int(out.stdout.strip()) >= 20250722
