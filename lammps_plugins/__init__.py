"""Location of the compiled LAMMPS plugin (tribodemplugin.so).

The `lammps.plugins` entry point of this distribution names `plugin_dir`; the wheel's `lmp`
adds the folder it returns to LAMMPS_PLUGIN_PATH, and the driver does the same before it
creates a LAMMPS instance.
"""

from __future__ import annotations

import importlib.metadata
import os
from pathlib import Path

PLUGIN_FILE = "tribodemplugin.so"


def plugin_dir() -> str:
    """Folder holding tribodemplugin.so.

    Normally this package's own folder in site-packages. When Python imports the package
    from a source checkout instead (running from the repository root puts it first on
    sys.path), the installed distribution's file list says where the module went.
    """
    override = os.environ.get("TRIBODEM_PLUGIN_DIR")
    if override:  # a plugin built outside pip (developers' cmake builds)
        return str(Path(override).resolve())
    here = Path(__file__).resolve().parent
    if (here / PLUGIN_FILE).exists():
        return str(here)
    try:
        files = importlib.metadata.files("tribodem") or []
    except importlib.metadata.PackageNotFoundError:
        files = []
    for entry in files:
        if entry.name == PLUGIN_FILE:
            return str(Path(entry.locate()).resolve().parent)
    raise FileNotFoundError(
        f"{PLUGIN_FILE} not found: install the toolkit with `pip install .` (see README.md)"
    )
