"""Atomic output files: a reader never sees a half-written file.

Every output is written to a temporary file in the destination's own folder (so that the final
`os.replace` is a rename inside one file system, atomic on POSIX) and renamed over the
destination only once it is complete and flushed to disk. If writing fails or the process is
killed, the destination keeps its previous content (or stays absent) and the temporary file is
removed (or, after a kill, left under a dot-name that no reader looks for).
"""

from __future__ import annotations

import contextlib
import json
import math
import os
import tempfile
from collections.abc import Iterator, Mapping
from pathlib import Path
from typing import Any

import numpy as np


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike) -> Iterator[Path]:
    """Yield a temporary path beside `path`; on normal exit it replaces `path` atomically.

    The temporary name keeps `path`'s suffix so tools that infer the format from it work, e.g.
    ``with atomic_path("a.png") as tmp: fig.savefig(tmp)``. On an exception the temporary file
    is deleted and `path` is left untouched.
    """
    path = Path(path)
    fd, tmp_name = tempfile.mkstemp(prefix=f".{path.name}.", suffix=f".tmp{path.suffix}", dir=path.parent)
    os.close(fd)
    tmp = Path(tmp_name)
    os.chmod(tmp, 0o644)  # mkstemp makes it private (0600); outputs are meant to be shared
    try:
        yield tmp
        _fsync(tmp)
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def _fsync(path: Path) -> None:
    """Flush a finished file to disk before the rename, so a crash cannot expose an empty file."""
    with open(path, "rb+") as handle:
        os.fsync(handle.fileno())


def json_ready(obj: Any) -> Any:
    """Convert numpy scalars/arrays to Python types and non-finite floats to None (strict JSON)."""
    if isinstance(obj, Mapping):
        return {str(key): json_ready(value) for key, value in obj.items()}
    if isinstance(obj, (list, tuple, np.ndarray)):
        return [json_ready(value) for value in obj]
    if isinstance(obj, (bool, np.bool_)):
        return bool(obj)
    if isinstance(obj, (int, np.integer)):
        return int(obj)
    if isinstance(obj, (float, np.floating)):
        value = float(obj)
        return value if math.isfinite(value) else None
    return obj


def write_json_atomic(path: str | os.PathLike, obj: Any) -> None:
    """Write `obj` as strict JSON (NaN/inf become null) to `path` atomically."""
    text = json.dumps(json_ready(obj), indent=2, sort_keys=True, allow_nan=False) + "\n"
    with atomic_path(path) as tmp:
        tmp.write_text(text)


def write_csv_atomic(path: str | os.PathLike, frame) -> None:
    """Write a pandas DataFrame to CSV at `path` atomically (no index column)."""
    with atomic_path(path) as tmp:
        frame.to_csv(tmp, index=False)


def save_figure_atomic(fig, path: str | os.PathLike, dpi: int = 150, tight: bool = True,
                       metadata: dict[str, str] | None = None) -> None:
    """Save a matplotlib figure to `path` atomically; the format follows `path`'s suffix.
    tight=False keeps the figure's own size (snapshot.png: the size of a movie frame); metadata:
    text entries of the file (PNG: tEXt chunks, e.g. Description)."""
    path = Path(path)
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=dpi, format=path.suffix.lstrip(".") or None, bbox_inches="tight" if tight else None,
                    metadata=metadata)
