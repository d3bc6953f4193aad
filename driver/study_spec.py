"""Study files: moved to driver/study/spec.py; this name stays importable (older imports)."""

from .study.spec import *  # noqa: F401,F403
from .study.spec import Source, _apply_quick, _settings, expand, parse_sweep, read_study_file  # noqa: F401
