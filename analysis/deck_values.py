"""The values a run actually ran with: DIR/deck_values.json, written by the deck itself.

A rendered deck (templates/base.lmp.j2) holds its parameters as LAMMPS variables at the top, and
users edit them there. Before its first `run` the deck prints the values it runs with, evaluated
by LAMMPS from its own variables, to DIR/deck_values.json (keys named as in params.json: omega,
p, q_max, dt, settle_steps, analysis_start_step, dump_every, radius, n_grains, ...). params.json
is the request, what the driver rendered. The analysis measures what ran: `ran_parameters`
overlays the deck's values on params.json and lists every requested value the deck changed,
which summary.json reports as `edited_in_deck` ({name: {"requested": x, "ran": y}}).

A folder without deck_values.json (a deck from before this file existed) is analysed with
params.json alone; summary.json then says `"parameters_from": "params.json"`.
"""

from __future__ import annotations

import json
import math
import os
from pathlib import Path
from typing import Any

DECK_VALUES_FILE = "deck_values.json"  # driver/files.py DECK_VALUES (analysis does not import the driver)
# the deck's values are LAMMPS' evaluations of the rendered numbers (12 significant digits) and of
# formulas of them (dt, step counts), so an unedited deck agrees with params.json to ~1e-12
RELATIVE_TOLERANCE = 1e-9
# deck value -> the params.json key it is requested as, where the names differ
REQUESTED_AS = {"patch_seed": "seed"}
# bookkeeping keys added to the parameters (not deck values)
EDITED_KEY = "edited_in_deck"
SOURCE_KEY = "parameters_from"


def read_deck_values(run_dir: str | os.PathLike) -> dict[str, Any] | None:
    """DIR/deck_values.json as a dict of numbers (None if the deck wrote none)."""
    path = Path(run_dir) / DECK_VALUES_FILE
    if not path.is_file():
        return None
    try:
        values = json.loads(path.read_text())
    except json.JSONDecodeError as exc:
        raise ValueError(f"{path}: not valid JSON ({exc}); was the deck's `print ... file {DECK_VALUES_FILE}` "
                         "line edited?") from None
    if not isinstance(values, dict):
        raise ValueError(f"{path}: expected a JSON object of deck values")
    return {key: value for key, value in values.items() if key != "deck"}


def _as_number(value: Any) -> Any:
    """Whole floats as ints (LAMMPS prints step counts as numbers without a type)."""
    if isinstance(value, float) and value.is_integer() and abs(value) < 2**53:
        return int(value)
    return value


def differs(requested: Any, ran: Any) -> bool:
    """True when the deck ran with another value than the one requested (None: derived by the
    driver, nothing to compare; booleans compare as 0/1)."""
    if requested is None or isinstance(requested, (str, list, dict)):
        return False
    try:
        requested, ran = float(requested), float(ran)
    except (TypeError, ValueError):
        return True
    if requested == ran:
        return False
    return not math.isclose(requested, ran, rel_tol=RELATIVE_TOLERANCE, abs_tol=0.0)


def ran_parameters(params: dict[str, Any], run_dir: str | os.PathLike) -> dict[str, Any]:
    """params.json overlaid with the deck's own values, plus the bookkeeping keys
    `edited_in_deck` ({name: {"requested": x, "ran": y}}, sorted) and `parameters_from`."""
    values = read_deck_values(run_dir)
    ran = dict(params)
    if values is None:
        ran[EDITED_KEY] = {}
        ran[SOURCE_KEY] = "params.json"
        return ran
    edited = {}
    for key, value in values.items():
        value = _as_number(value)
        requested_key = REQUESTED_AS.get(key, key)
        if requested_key in params and differs(params[requested_key], value):
            edited[key] = {"requested": params[requested_key], "ran": value}
        ran[key] = value
    ran[EDITED_KEY] = dict(sorted(edited.items()))
    ran[SOURCE_KEY] = DECK_VALUES_FILE
    return ran


def provenance(params: dict[str, Any]) -> dict[str, Any]:
    """The summary.json entries that say which values the analysis used."""
    return {EDITED_KEY: params.get(EDITED_KEY, {}), SOURCE_KEY: params.get(SOURCE_KEY, "params.json")}
