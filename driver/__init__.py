"""tribodem's driver: `python -m driver` (cli.py), and the same runs from Python for notebooks
(api.py): `driver.run(scenario, preset=None, out=None, ranks=2, **params)`, `driver.open_run(path)`,
`driver.Study(file)`.

`driver.run` is the API function; the module driver/run.py (the LAMMPS runner) is loaded first so
that this name stays the function: import from the module with `from driver.run import ...`."""

from . import run as _runner  # noqa: F401  (see above)
from .api import DriverError, Run, RunError, Study, open_run, run  # noqa: E402

__all__ = ["DriverError", "Run", "RunError", "Study", "open_run", "run"]
