"""Creating LAMMPS instances with the tribodem plugin loaded, without the import traps.

README.md "Running the decks by hand, and on clusters": `import lammps` alone fails with
"libmpi.so.12: cannot open shared object file" because the wheel's liblammps links the PyPI
MPICH library, which is not on the loader path. Importing `mpi4py.MPI` first loads libmpi. The
wheel's `lmp` puts our plugin folder on LAMMPS_PLUGIN_PATH through the `lammps.plugins` entry
point, but `import lammps` does not, so it is done here before any instance is created.
Everything that needs LAMMPS goes through `new_lammps()`.
"""

from __future__ import annotations

import os
from typing import Sequence


def _prepend_plugin_path() -> str:
    from lammps_plugins import plugin_dir

    folder = plugin_dir()
    paths = [p for p in os.environ.get("LAMMPS_PLUGIN_PATH", "").split(":") if p]
    if folder not in paths:
        os.environ["LAMMPS_PLUGIN_PATH"] = ":".join([folder] + paths)
    return folder


def mpi_comm():
    """The MPI world communicator (initialises MPI on first use)."""
    from mpi4py import MPI  # noqa: F401  (loads libmpi.so.12 before liblammps)

    return MPI.COMM_WORLD


def new_lammps(args: Sequence[str] = ("-screen", "none", "-log", "none"), comm=None):
    """A `lammps.lammps` instance on `comm` (default: MPI world) with the plugins available."""
    comm = comm if comm is not None else mpi_comm()
    _prepend_plugin_path()
    import lammps

    return lammps.lammps(cmdargs=list(args), comm=comm)
