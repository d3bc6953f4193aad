"""Rendering LAMMPS decks from the Jinja templates (templates/ in the source tree, shipped as
driver/templates in the installed package).

StrictUndefined: a template asking for a variable the driver did not provide fails loudly.
Numbers reach the deck only through the `num` filter, which refuses anything but a real
int/float, so no parameter can inject LAMMPS commands.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any, Mapping

import jinja2

from . import files


def template_dir() -> Path:
    installed = Path(__file__).resolve().parent / "templates"
    if installed.is_dir():
        return installed
    source = Path(__file__).resolve().parents[1] / "templates"  # running from a source checkout
    if source.is_dir():
        return source
    raise FileNotFoundError("deck templates not found (reinstall the toolkit with `pip install .`)")


def lammps_number(value: Any) -> str:
    """A number as LAMMPS reads it: ints exactly, floats with 12 significant digits."""
    if isinstance(value, jinja2.Undefined):
        str(value)  # StrictUndefined raises here, naming the missing variable
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise TypeError(f"deck value {value!r} is not a number")
    if isinstance(value, int):
        return str(value)
    if not math.isfinite(value):
        raise ValueError(f"deck value {value!r} is not finite")
    return f"{value:.12g}"


def environment() -> jinja2.Environment:
    env = jinja2.Environment(
        loader=jinja2.FileSystemLoader(str(template_dir())),
        undefined=jinja2.StrictUndefined,
        trim_blocks=True,
        lstrip_blocks=True,
        keep_trailing_newline=True,
        autoescape=False,
    )
    env.filters["num"] = lammps_number
    env.globals["deck_finished_file"] = files.DECK_FINISHED
    return env


def render(template: str, context: Mapping[str, Any]) -> str:
    return environment().get_template(template).render(**context)
