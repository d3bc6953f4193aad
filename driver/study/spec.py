"""Study files: parse (keeping line numbers), validate, and expand into runs.

A study file (YAML or TOML) names a scenario, base parameters, the swept parameters, the number
of repeats and where results go (see studies/README.md for the full format):

    study: cohesion-drum2d          # name: letters, digits, . _ -
    scenario: drum
    preset: cohesion2d              # optional; "none" = the schema defaults
    base: {n_grains: 1000}          # parameters over the preset
    sweep:                          # grid axes (cartesian product), zipped lists, explicit points
      bond: [0, 1, 2, 4]                      # a list of values
      omega_rpm: {start: 10, stop: 70, num: 4} # inclusive linspace (or step: instead of num:)
      zip: {radius: [...], drum_radius: [...]} # varied together (a list of such groups is allowed)
      points: [{mu: 0.1, restitution: 0.9}]    # explicit combinations
    repeats: 5                      # each point run this many times with distinct seeds
    base_seed: 1                    # seeds derive deterministically from it
    ranks: 1                        # MPI ranks per run
    results: runs/cohesion          # relative to the current folder (or --results)
    cluster: {...}                  # batch settings (ClusterSettings)
    plots: {...}                    # PlotSettings
    quick: {...}                    # overrides of base/sweep/repeats/... for `--quick`

Every error names the file and line: `FILE:LINE: reason`. Expansion follows signac: the
resolved parameters of a run (its state point) hash to its folder name; the seed of repeat r of
a point is a hash of (base_seed, the point's parameters, r), so adding points or repeats never
changes the seeds (hence the folders) of the runs already there.
"""

from __future__ import annotations

import difflib
import hashlib
import itertools
import json
import math
import os
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator, model_validator

from ..config import ConfigError
from ..limits import MAX_STUDY_RUNS, count_text
from ..scenarios import SCENARIOS, Scenario

Path_ = tuple  # a location in the file: keys and list indices, e.g. ("sweep", "bond", 2)
SEED_MAX = 2**31 - 1
MAX_ERRORS = 20
SPECIAL_SWEEP_KEYS = ("zip", "points")


class StudyError(ConfigError):
    """Problems of a study file, one `FILE:LINE: reason` per line."""


# ----------------------------------------------------------------------------------------------
# reading, with line numbers
# ----------------------------------------------------------------------------------------------

@dataclass
class Source:
    """The raw data of a study file and the line of every key / list item in it."""

    path: Path
    data: dict[str, Any]
    lines: dict[Path_, int] = field(default_factory=dict)

    def line(self, loc: Path_) -> int:
        """Line of `loc`, or of its nearest enclosing entry that has one (1 if none)."""
        loc = tuple(loc)
        while loc:
            if loc in self.lines:
                return self.lines[loc]
            loc = loc[:-1]
        return 1

    def where(self, loc: Path_) -> str:
        return f"{self.path}:{self.line(loc)}"


def _walk_yaml(node, loc: Path_, lines: dict, errors: list[str], path: Path) -> None:
    import yaml

    if isinstance(node, yaml.MappingNode):
        seen: dict[str, int] = {}
        for key_node, value_node in node.value:
            key = key_node.value
            line = key_node.start_mark.line + 1
            if key in seen:
                errors.append(f"{path}:{line}: duplicate key '{key}' (first at line {seen[key]})")
            seen[key] = line
            lines[loc + (key,)] = line
            _walk_yaml(value_node, loc + (key,), lines, errors, path)
    elif isinstance(node, yaml.SequenceNode):
        for i, item in enumerate(node.value):
            lines[loc + (i,)] = item.start_mark.line + 1
            _walk_yaml(item, loc + (i,), lines, errors, path)


def _read_yaml(path: Path, text: str) -> Source:
    """Parsed by safe_yaml (alias bombs and recursive aliases refused before anything is built),
    then walked for the line of every entry and the duplicate keys (all of them reported)."""
    from ..safe_yaml import YamlError, compose, construct

    try:
        node = compose(text)
    except YamlError as exc:
        if not str(exc).startswith("duplicate key"):
            raise StudyError(f"{path}:{exc.line}: {exc}") from None
        import yaml  # duplicates: reported below, all of them, with their lines

        loader = yaml.SafeLoader(text)
        try:
            node = loader.get_single_node()
        finally:
            loader.dispose()
    try:
        data = construct(node) if node is not None else {}
    except YamlError as exc:
        raise StudyError(f"{path}:{exc.line}: {exc}") from None
    lines: dict[Path_, int] = {}
    errors: list[str] = []
    if node is not None:
        _walk_yaml(node, (), lines, errors, path)
    if errors:
        raise StudyError("\n".join(errors))
    return Source(path, data, lines)


def _toml_lines(text: str, data: dict) -> dict[Path_, int]:
    """Best-effort lines for TOML (tomllib keeps none): `[table]` headers, then `key =` below them."""
    rows = text.splitlines()
    lines: dict[Path_, int] = {}

    def find(pattern: str, start: int) -> int | None:
        rx = re.compile(pattern)
        for n in range(start, len(rows)):
            if rx.match(rows[n]):
                return n
        return None

    def walk(obj: Any, loc: Path_, start: int) -> None:
        if not isinstance(obj, dict):
            return
        for key, value in obj.items():
            sub = loc + (key,)
            quoted = re.escape(key)
            header = find(rf"^\s*\[+\s*{re.escape('.'.join(sub))}\s*\]+", 0)
            row = header if header is not None else find(rf'^\s*(?:"{quoted}"|{quoted})\s*=', start)
            if row is None:
                row = find(rf'(?:^|[{{,\s])(?:"{quoted}"|{quoted})\s*=', start)
            if row is not None:
                lines[sub] = row + 1
            walk(value, sub, row if row is not None else start)

    walk(data, (), 0)
    return lines


def read_study_file(path: Path) -> Source:
    from ..config import read_input_file

    path = Path(path)
    if not path.is_file():
        raise StudyError(f"{path}: no such study file")
    try:
        text = read_input_file(path, "study file")
    except ConfigError as exc:
        raise StudyError(str(exc)) from None
    if path.suffix in (".yaml", ".yml"):
        source = _read_yaml(path, text)
    elif path.suffix == ".toml":
        import tomllib

        try:
            data = tomllib.loads(text)
        except (ValueError, RecursionError) as exc:  # TOMLDecodeError, huge integers, deep nesting
            line = re.search(r"line (\d+)", str(exc))
            raise StudyError(f"{path}:{line.group(1) if line else 1}: cannot parse TOML: {exc}") from None
        source = Source(path, data, _toml_lines(text, data))
    else:
        raise StudyError(f"{path}: a study file must end in .yaml, .yml or .toml")
    if not isinstance(source.data, dict):
        raise StudyError(f"{path}:1: a study file is a table of settings (study, scenario, base, sweep, ...)")
    return source


# ----------------------------------------------------------------------------------------------
# schema of the settings
# ----------------------------------------------------------------------------------------------

NAME = r"^[A-Za-z0-9][A-Za-z0-9_.-]*$"
WALL_TIME = re.compile(r"^(?:(\d+)-)?(\d{1,3}):(\d{2}):(\d{2})$")


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid")


class ClusterSettings(_Strict):
    """How batch scripts run each study run (templates/slurm.sh.j2, templates/pbs.sh.j2)."""

    scheduler: Literal["slurm", "pbs"] = Field("slurm", description="batch system of `submit`")
    partition: str | None = Field(None, pattern=NAME, description="Slurm partition / PBS queue")
    account: str | None = Field(None, pattern=NAME, description="account / project charged")
    wall_time: str = Field("auto", description="per run, [D-]HH:MM:SS, or auto = 3x the estimate + 10 min")
    memory: str | None = Field(None, pattern=r"^\d+[KMGT]?$", description="memory per run, e.g. 4G")
    modules: list[str] = Field(default_factory=list, description="environment modules to load")
    venv: str | None = Field(None, description="virtual environment to activate (its folder)")
    setup: list[str] = Field(default_factory=list, description="extra shell lines run before each run")
    launcher: Literal["mpirun", "srun"] = Field("mpirun", description="MPI launcher of each run")
    lmp: str | None = Field(None, description="the site's LAMMPS executable: each run's deck runs with it "
                                               "(`launcher` ... lmp -in DECK) instead of the venv's lammps module; "
                                               "docs/cluster.md")
    plugin_path: str | None = Field(None, description="LAMMPS_PLUGIN_PATH for `lmp`: the folder of the plugins built "
                                                       "for it (default: the installed toolkit's plugin folder)")
    max_concurrent: int | None = Field(None, ge=1, le=100_000, strict=True,
                                       description="array throttle: at most this many runs at once")
    max_array_size: int = Field(1000, ge=1, le=1_000_000, strict=True,
                                description="runs per job array (the cluster's MaxArraySize - 1)")

    @field_validator("venv", "lmp", "plugin_path")
    @classmethod
    def _home(cls, value: str | None) -> str | None:
        """`~` expanded, as in `results` (the batch scripts quote every path, so no shell would expand it)."""
        return os.path.expanduser(value) if value is not None else None

    @field_validator("modules")
    @classmethod
    def _module_names(cls, value: list[str]) -> list[str]:
        for name in value:
            if not re.fullmatch(r"[\w./+@-]+", name):
                raise ValueError(f"module name {name!r}: letters, digits and . / + @ _ - only")
        return value

    @field_validator("wall_time")
    @classmethod
    def _wall_time(cls, value: str) -> str:
        if value != "auto" and not WALL_TIME.match(value):
            raise ValueError(f"wall_time {value!r}: must be [D-]HH:MM:SS (e.g. 02:00:00, 1-12:00:00) or auto")
        if value != "auto" and wall_seconds(value) == 0:  # Slurm reads a zero time limit as none
            raise ValueError(f"wall_time {value!r}: must be longer than 0 (e.g. 02:00:00) or auto")
        return value


class FigureSpec(_Strict):
    """An extra figure: results against any table column (e.g. Bo_q, the collapse plot)."""

    x: str
    y: list[str] = Field(min_length=1)
    name: str | None = Field(None, pattern=NAME)
    logx: bool = False
    series: list[str] | None = Field(None, description="columns that separate curves (default: none)")
    at: dict[str, Any] = Field(default_factory=dict, description="only the runs with these values of swept parameters")
    panels_by: str | None = Field(None, description="a column: one panel per value, side by side, each with its own "
                                                    "x range (e.g. charging: each model against its own parameter)")
    by: str | None = Field(None, description="a column: one figure per value (with panels_by)")
    panel_x_labels: dict[str, str] = Field(default_factory=dict,
                                           description="x label of the panel of a panels_by value (default: x's own)")

    @model_validator(mode="after")
    def _by_needs_panels(self) -> "FigureSpec":
        if self.by is not None and self.panels_by is None:
            raise ValueError(f"figure by = {self.by!r}: needs panels_by (one figure per value of by, "
                             "its panels one per value of panels_by)")
        return self


class ProfileSpec(_Strict):
    """Per-run profile curves (a CSV in each run folder), mean over repeats, one curve per value of `by`."""

    file: str = "interface.csv"
    x: str = "y_over_Rd"
    y: str = "sigma_star"
    by: str
    at: dict[str, Any] = Field(default_factory=dict, description="values of the other swept parameters")


class TimeSeriesSpec(_Strict):
    """Per-run time series (a file of each run folder, e.g. charge.dat), mean +- std over repeats,
    one curve per level of `by` (and per y); analysis/study_series.py."""

    file: str = "charge.dat"
    x: str = "time"
    y: list[str] = Field(min_length=1)
    by: str
    values: list[Any] | None = Field(None, description="levels of `by` drawn (default: all)")
    at: dict[str, Any] = Field(default_factory=dict, description="values of the other swept parameters")
    name: str | None = Field(None, pattern=NAME)


class HistogramSpec(_Strict):
    """Histogram of a per-grain column at the end of each run (pooled over repeats), one per level of `by`."""

    file: str = "patches.lammpstrj"
    column: str = "net_charge"
    by: str
    values: list[Any] | None = Field(None, description="levels of `by` drawn (default: all)")
    at: dict[str, Any] = Field(default_factory=dict, description="values of the other swept parameters")
    split: str | None = Field(None, description="a per-grain column separating histograms, e.g. type")
    bins: int = Field(30, ge=2, le=1000, strict=True)
    name: str | None = Field(None, pattern=NAME)


class SampleSpec(_Strict):
    """A results column read from each run's time series: y at x = at (default: the last row)."""

    name: str = Field(pattern=NAME)
    file: str = "charge.dat"
    x: str = "time"
    y: str
    at: float | None = None


class PlotSettings(_Strict):
    results: list[str] = Field(default_factory=lambda: ["theta", "sigma_mean"], min_length=1)
    against: list[str] | None = Field(None, description="x axes (default: every swept parameter; [] none)")
    theory: list[Literal["dury", "saturation", "bidisperse"]] = Field(default_factory=list)
    figures: list[FigureSpec] = Field(default_factory=list)
    profiles: list[ProfileSpec] = Field(default_factory=list)
    timeseries: list[TimeSeriesSpec] = Field(default_factory=list)
    histograms: list[HistogramSpec] = Field(default_factory=list)
    samples: list[SampleSpec] = Field(default_factory=list)


class StudySettings(_Strict):
    study: str = Field(pattern=NAME)
    description: str = ""
    scenario: str
    preset: str | None = None
    base: dict[str, Any] = Field(default_factory=dict)
    sweep: dict[str, Any]
    repeats: int = Field(1, ge=1, le=1000, strict=True)
    base_seed: int = Field(1, ge=1, le=SEED_MAX, strict=True)
    ranks: int = Field(1, ge=1, le=4096, strict=True)
    results: str | None = None
    cluster: ClusterSettings = Field(default_factory=ClusterSettings)
    plots: PlotSettings = Field(default_factory=PlotSettings)
    quick: dict[str, Any] | None = None

    @field_validator("sweep", mode="before")
    @classmethod
    def _sweep_table(cls, value: Any) -> Any:
        return {} if value is None else value  # `sweep:` with nothing under it: reported as empty

    @field_validator("results")
    @classmethod
    def _results_named(cls, value: str | None) -> str | None:
        if value is not None and not value.strip():  # refused as `--results ""` is, not taken for the default
            raise ValueError("must name a folder (omit `results` for the default runs/study-NAME)")
        return value

    @field_validator("scenario")
    @classmethod
    def _known_scenario(cls, value: str) -> str:
        if value not in SCENARIOS:
            raise ValueError(f"unknown scenario {value!r}; allowed: {', '.join(SCENARIOS)}")
        return value


QUICK_KEYS = ("base", "sweep", "repeats", "ranks", "base_seed", "results", "cluster")


def _apply_quick(source: Source) -> Source:
    """The `quick` variant: quick.base merges into base, the other quick keys replace theirs."""
    quick = source.data.get("quick")
    if not isinstance(quick, dict):
        raise StudyError(f"{source.path}: --quick: this study file has no `quick:` table of overrides")
    unknown = [k for k in quick if k not in QUICK_KEYS]
    if unknown:
        raise StudyError(f"{source.where(('quick', unknown[0]))}: quick.{unknown[0]}: unknown key; "
                         f"allowed: {', '.join(QUICK_KEYS)}")
    data = {k: v for k, v in source.data.items() if k != "quick"}
    lines = {loc: n for loc, n in source.lines.items() if loc[:1] != ("quick",)}
    for key, value in quick.items():
        if key == "base" and isinstance(value, dict) and isinstance(data.get("base"), dict):
            data["base"] = {**data["base"], **value}
        else:
            data[key] = value
            lines = {loc: n for loc, n in lines.items() if loc[:1] != (key,)}
        for loc, n in source.lines.items():
            if loc[:2] == ("quick", key):
                lines[loc[1:]] = n
    if "results" not in quick and data.get("results"):
        data["results"] = f"{data['results']}-quick"
    return Source(source.path, data, lines)


def _model_at(loc: Path_):
    """The settings model that holds the keys at `loc` (list indices skipped), or None."""
    model = StudySettings
    for part in loc:
        if isinstance(part, int):
            continue
        info = model.model_fields.get(part) if model else None
        if info is None:
            return None
        kinds = [info.annotation, *getattr(info.annotation, "__args__", ())]
        model = next((k for k in kinds if isinstance(k, type) and issubclass(k, BaseModel)), None)
        if model is None:
            return None
    return model


def _settings(source: Source) -> StudySettings:
    try:
        return StudySettings(**source.data)
    except ValidationError as exc:
        messages = []
        for err in exc.errors()[:MAX_ERRORS]:
            loc = tuple(err["loc"])
            name = ".".join(str(p) for p in loc)
            if err["type"] == "extra_forbidden":
                parent = _model_at(loc[:-1])
                allowed = f"; allowed: {', '.join(parent.model_fields)}" if parent else ""
                messages.append(f"{source.where(loc)}: unknown key '{name}'{allowed}")
            elif err["type"] == "missing":
                messages.append(f"{source.path}:1: missing key '{name}'")
            else:
                msg = err["msg"].removeprefix("Value error, ")
                messages.append(f"{source.where(loc)}: {name} = {err.get('input')!r}: {msg}")
        raise StudyError("\n".join(messages)) from None


# ----------------------------------------------------------------------------------------------
# the sweep
# ----------------------------------------------------------------------------------------------

@dataclass
class Factor:
    """One factor of the cartesian product: a grid axis, a zipped group, or explicit points."""

    names: list[str]
    rows: list[dict[str, Any]]           # one dict of parameter values per level
    lines: list[dict[str, int]]          # the line of each value


def _clean(value: Any) -> Any:
    """Values computed from ranges, rounded to 12 significant digits (no 30.000000000000004)."""
    if isinstance(value, float) and math.isfinite(value) and value != 0:
        return float(f"{value:.12g}")
    return value


def _axis_values(src: Source, loc: Path_, spec: Any, errors: list[str]) -> list[tuple[Any, int]] | None:
    """The values of one swept parameter with their lines."""
    name = ".".join(str(p) for p in loc)
    if isinstance(spec, list):
        if not spec:
            errors.append(f"{src.where(loc)}: {name}: empty list of values (a sweep needs at least one)")
            return None
        bad = [v for v in spec if isinstance(v, (dict, list))]
        if bad:
            errors.append(f"{src.where(loc)}: {name}: values must be numbers, booleans or strings, got {bad[0]!r}")
            return None
        return [(v, src.line(loc + (i,))) for i, v in enumerate(spec)]
    if isinstance(spec, dict):
        keys = set(spec)
        if keys not in ({"start", "stop", "num"}, {"start", "stop", "step"}):
            errors.append(f"{src.where(loc)}: {name}: a range is {{start, stop, num}} or {{start, stop, step}}, "
                          f"got keys {sorted(keys)}")
            return None
        try:
            if any(isinstance(v, bool) for v in spec.values()):
                raise ValueError("start, stop, num and step are numbers, not true/false")
            start, stop = float(spec["start"]), float(spec["stop"])
            if not (math.isfinite(start) and math.isfinite(stop)):
                raise ValueError("start and stop must be finite numbers")
            if "num" in spec:
                num = float(spec["num"])
                if not math.isfinite(num) or num < 1 or num != math.floor(num):
                    raise ValueError("num must be a whole number >= 1")
                count = num
            else:
                step = float(spec["step"])
                if not math.isfinite(step) or step <= 0 or stop < start:
                    raise ValueError("step must be a finite number > 0 and stop >= start")
                count = math.floor((stop - start) / step * (1 + 1e-12)) + 1
        except (TypeError, ValueError, OverflowError) as exc:
            errors.append(f"{src.where(loc)}: {name}: bad range {spec}: {exc}")
            return None
        if not math.isfinite(count) or count > MAX_STUDY_RUNS:  # counted before a single value is made
            errors.append(f"{src.where(loc)}: {name}: the range {spec} has {count_text(count)} values, more than the "
                          f"limit of {MAX_STUDY_RUNS:,} runs per study (driver/limits.py)")
            return None
        count = int(count)
        if "num" in spec:
            values = [start] if count == 1 else [start + (stop - start) * i / (count - 1) for i in range(count)]
        else:
            values = [start + i * step for i in range(count)]
        return [(_clean(v), src.line(loc)) for v in values]
    errors.append(f"{src.where(loc)}: {name} = {spec!r}: give a list of values or a range "
                  "{start, stop, num} (a single value belongs in base)")
    return None


def _zip_factor(src: Source, loc: Path_, group: Any, errors: list[str]) -> Factor | None:
    if not isinstance(group, dict) or not group:
        errors.append(f"{src.where(loc)}: {'.'.join(map(str, loc))}: a zipped group is a non-empty table of "
                      "parameter: [values] of equal lengths")
        return None
    columns = {}
    for name, spec in group.items():
        values = _axis_values(src, loc + (name,), spec, errors)
        if values is None:
            return None
        columns[name] = values
    lengths = {name: len(v) for name, v in columns.items()}
    if len(set(lengths.values())) != 1:
        errors.append(f"{src.where(loc)}: {'.'.join(map(str, loc))}: zipped lists differ in length: "
                      + ", ".join(f"{k} has {n}" for k, n in lengths.items()))
        return None
    n = next(iter(lengths.values()))
    rows = [{k: columns[k][i][0] for k in columns} for i in range(n)]
    lines = [{k: columns[k][i][1] for k in columns} for i in range(n)]
    return Factor(list(columns), rows, lines)


def _points_factor(src: Source, loc: Path_, points: Any, errors: list[str]) -> Factor | None:
    if not isinstance(points, list) or not points or not all(isinstance(p, dict) and p for p in points):
        errors.append(f"{src.where(loc)}: sweep.points: a non-empty list of tables parameter: value")
        return None
    names = list(dict.fromkeys(k for p in points for k in p))
    for i, p in enumerate(points):
        missing = [k for k in names if k not in p]
        if missing:
            errors.append(f"{src.where(loc + (i,))}: sweep.points[{i}]: every point must set the same parameters; "
                          f"missing {', '.join(missing)}")
            return None
    lines = [{k: src.line(loc + (i, k)) for k in p} for i, p in enumerate(points)]
    return Factor(names, [dict(p) for p in points], lines)


def parse_sweep(src: Source, sweep: dict[str, Any]) -> tuple[list[Factor], list[str]]:
    errors: list[str] = []
    factors: list[Factor] = []
    if not sweep:
        errors.append(f"{src.where(('sweep',))}: sweep: empty; give at least one swept parameter")
        return factors, errors
    for key, spec in sweep.items():
        loc = ("sweep", key)
        if key == "zip":
            groups = spec if isinstance(spec, list) else [spec]
            for i, group in enumerate(groups):
                factor = _zip_factor(src, loc + ((i,) if isinstance(spec, list) else ()), group, errors)
                if factor:
                    factors.append(factor)
        elif key == "points":
            factor = _points_factor(src, loc, spec, errors)
            if factor:
                factors.append(factor)
        else:
            values = _axis_values(src, loc, spec, errors)
            if values is not None:
                factors.append(Factor([key], [{key: v} for v, _ in values], [{key: n} for _, n in values]))
    return factors, errors


# ----------------------------------------------------------------------------------------------
# runs
# ----------------------------------------------------------------------------------------------

def canonical_hash(data: dict[str, Any]) -> str:
    text = json.dumps(data, sort_keys=True, separators=(",", ":"), default=str)
    return hashlib.sha256(text.encode()).hexdigest()


def derive_seed(base_seed: int, point: dict[str, Any], repeat: int) -> int:
    """Seed of repeat `repeat` of a point: a hash of (base seed, the point's parameters, repeat)."""
    digest = canonical_hash({"base_seed": base_seed, "point": point, "repeat": repeat})
    return int(digest[:15], 16) % (SEED_MAX - 1) + 1


@dataclass(frozen=True)
class Run:
    """One simulation of a study: its state point (request), seed and derived quantities."""

    index: int
    point_index: int
    point_id: str              # hash of the point's parameters without the seed: groups repeats
    run_id: str                # hash of the resolved parameters: the run's folder name
    repeat: int
    seed: int
    swept: dict[str, Any]      # the swept values of its point
    request: dict[str, Any]    # every schema field (unresolved form): the --config of the run
    resolved: dict[str, Any]   # resolved parameters + derived (as params.json will hold them)


@dataclass
class Study:
    """A validated study file, expanded: settings, runs, and where they go."""

    source: Source
    settings: StudySettings
    scenario: Scenario
    factors: list[Factor]
    runs: list[Run]
    quick: bool = False

    @property
    def swept(self) -> list[str]:
        return [name for f in self.factors for name in f.names]

    def zip_partners(self, name: str) -> list[str]:
        """Parameters varied together with `name` (its zipped group or points), itself included."""
        for f in self.factors:
            if name in f.names:
                return list(f.names)
        return [name]

    @property
    def n_points(self) -> int:
        return len(self.runs) // self.settings.repeats if self.runs else 0

    def results_dir(self, override: Path | None = None) -> Path:
        if override is not None:
            return Path(override)
        default = f"runs/study-{self.settings.study}" + ("-quick" if self.quick else "")
        return Path(self.settings.results or default)


def _check_names(src: Source, schema, base: dict, factors: list[Factor]) -> list[str]:
    allowed = sorted(schema.model_fields)
    errors = []
    where_swept: dict[str, Path_] = {}
    for f in factors:
        for i, name in enumerate(f.names):
            line = f.lines[0][name]
            if name == "seed":
                errors.append(f"{src.path}:{line}: seed: not sweepable; repeats take seeds derived from base_seed")
            elif name not in schema.model_fields:
                errors.append(f"{src.path}:{line}: unknown parameter '{name}' for {schema.scenario}; "
                              f"allowed: {', '.join(allowed)}")
            elif name in where_swept:
                errors.append(f"{src.path}:{line}: {name}: swept twice (also at line {where_swept[name]})")
            elif name in base:
                errors.append(f"{src.path}:{line}: {name}: both in base (line {src.line(('base', name))}) "
                              "and swept; keep one")
            where_swept.setdefault(name, line)
    for name in base:
        if name == "seed":
            errors.append(f"{src.where(('base', name))}: seed: set base_seed instead (each repeat derives its seed)")
        elif name not in schema.model_fields:
            errors.append(f"{src.where(('base', name))}: unknown parameter '{name}' for {schema.scenario}; "
                          f"allowed: {', '.join(allowed)}")
    return errors


def _point_line(src: Source, lines: dict[str, int], message: str) -> int:
    """The line to blame for a parameter error: the swept value or base entry it names."""
    match = re.match(r"(?:unknown parameter ')?(\w+)", message)
    name = match.group(1) if match else None
    if name in lines:
        return lines[name]
    if name and ("base", name) in src.lines:
        return src.lines[("base", name)]
    return next(iter(lines.values()), src.line(("sweep",)))


def _validate_point(study_src: Source, scenario: Scenario, layers: list[dict], point: dict, lines: dict[str, int],
                    seed: int) -> tuple[Any, str | None]:
    """(resolved parameters, None) or (None, 'FILE:LINE: reason') for one point."""
    from ..config import build

    label = ", ".join(f"{k}={v}" for k, v in point.items())
    try:
        params = build(scenario.schema, *layers, point, {"seed": seed})
        resolved = scenario.resolve(*layers, point, {"seed": seed})  # + the size limits, as the CLI does
    except ConfigError as exc:
        reason = str(exc)
        return None, f"{study_src.path}:{_point_line(study_src, lines, reason)}: {reason} (point {label})"
    return (params, resolved), None


def _duplicate_points(src: Source, same_run: dict[str, list[tuple[int, dict, dict, Any]]]) -> list[str]:
    """One `FILE:LINE: reason` per group of points that are the same run once validated (at the line
    of the group's second point)."""
    errors = []
    for group in (g for g in same_run.values() if len(g) > 1):
        indices, points = [g[0] for g in group], [g[1] for g in group]
        lines, params = group[1][2], group[0][3]
        differs = [k for k in points[1] if repr(points[1][k]) != repr(points[0][k])]  # written differently
        line = lines[(differs or list(points[1]))[0]] if points[1] else src.line(("sweep",))
        validated = ", ".join(f"{k} = {getattr(params, k)!r}" for k in points[0])
        written = " / ".join(", ".join(f"{k}={v!r}" for k, v in p.items()) for p in points)
        errors.append(f"{src.path}:{line}: sweep: points {', '.join(map(str, indices))} are the same run once "
                      f"validated ({validated}; as written: {written}); give each point once")
    return errors


def expand(source: Source, settings: StudySettings, quick: bool = False) -> Study:
    scenario = SCENARIOS[settings.scenario]
    try:
        preset = {} if settings.preset == "none" else scenario.preset(settings.preset)
    except ConfigError as exc:
        raise StudyError(f"{source.where(('preset',))}: {exc}") from None
    factors, errors = parse_sweep(source, settings.sweep)
    errors += _check_names(source, scenario.schema, settings.base, factors)
    if errors:
        raise StudyError("\n".join(errors[:MAX_ERRORS]))
    # the size of the study, counted before a single point is made (each point is validated)
    n_points = math.prod(len(f.rows) for f in factors)
    n_runs = n_points * settings.repeats
    if n_runs > MAX_STUDY_RUNS:
        sizes = " x ".join(str(len(f.rows)) for f in factors)
        raise StudyError(f"{source.where(('sweep',))}: sweep: {sizes} = {count_text(n_points)} points x "
                         f"{settings.repeats} repeat(s) = {count_text(n_runs)} runs, more than the limit of "
                         f"{MAX_STUDY_RUNS:,} runs per study (driver/limits.py); split the study or sweep fewer values")
    runs: list[Run] = []
    same_run: dict[str, list[tuple[int, dict, dict, Any]]] = {}  # parameters but the seed -> its points
    swept = {name for f in factors for name in f.names}
    inert: dict[str, str] | None = None  # swept parameters without effect at every point so far
    for p_index, combo in enumerate(itertools.product(*(range(len(f.rows)) for f in factors))):
        point: dict[str, Any] = {}
        lines: dict[str, int] = {}
        for f, level in zip(factors, combo):
            point.update(f.rows[level])
            lines.update(f.lines[level])
        point_id = canonical_hash({"scenario": scenario.name, "preset": preset, "base": settings.base,
                                   "point": point})[:12]
        for repeat in range(settings.repeats):
            seed = derive_seed(settings.base_seed, {**settings.base, **point}, repeat)
            checked, error = _validate_point(source, scenario, [preset, settings.base], point, lines, seed)
            if error:
                if error not in errors:
                    errors.append(error)
                break  # the other repeats differ only in their seed
            params, resolved = checked
            here = resolved.inert()
            inert = {n: here[n] for n in swept if n in here and (inert is None or n in inert)}
            full = {"scenario": scenario.name, **resolved.model_dump(), **scenario.module.derived(resolved)}
            run_id = canonical_hash(full)[:12]
            if repeat == 0:  # the validated values, not the written ones (40, "4e1" and 40.0 are one run)
                same = same_run.setdefault(canonical_hash({k: v for k, v in full.items() if k != "seed"}), [])
                same.append((p_index, point, lines, params))
                if len(same) > 1:
                    break  # an earlier point's run again: reported once per group (_duplicate_points)
            runs.append(Run(len(runs), p_index, point_id, run_id, repeat, seed, dict(point),
                            params.model_dump(), full))
        if len(errors) >= MAX_ERRORS:
            break
    errors += _duplicate_points(source, same_run)
    if not errors:  # (a point that failed was never asked; its points would differ only in their seeds)
        first_line = {name: f.lines[0][name] for f in factors for name in f.names}
        for name in sorted(inert or {}):
            errors.append(f"{source.path}:{first_line[name]}: {name}: swept, "
                          f"but it has no effect at any point (needs {inert[name]})")
    if errors:
        more = "" if len(errors) < MAX_ERRORS else f"\n(stopped after {MAX_ERRORS} errors)"
        raise StudyError("\n".join(errors[:MAX_ERRORS]) + more)
    _check_plots(source, settings, [f.names for f in factors], scenario)
    _check_plotted_names(source, settings, scenario, runs)
    return Study(source, settings, scenario, factors, runs, quick)


def _table_columns(scenario: Scenario, runs: list[Run]) -> set[str]:
    """The columns a study's results table has besides the summary's results: its bookkeeping and
    provenance, every parameter (resolved and derived) and the derived columns (table.run_row)."""
    from .table import BOOKKEEPING, DERIVED, PROVENANCE

    names = {*BOOKKEEPING, *PROVENANCE.values(), *DERIVED, *scenario.schema.model_fields}
    for run in runs:
        names.update(run.resolved)
    return names


def _check_plotted_names(source: Source, settings: StudySettings, scenario: Scenario, runs: list[Run]) -> None:
    """Every column a plot names (plots.results, a figure's x, y, series, panels_by, by) is a result of
    the scenario's summary (Scenario.results), a sample of plots.samples or a column of the table;
    StudyError (one `FILE:LINE: reason` per unknown name) else, before anything runs."""
    plots = settings.plots
    samples = [s.name for s in plots.samples]
    columns = _table_columns(scenario, runs)
    named: list[tuple[Path_, str]] = [(("plots", "results", i), n) for i, n in enumerate(plots.results)]
    for i, spec in enumerate(plots.figures):
        named += [(("plots", "figures", i, "x"), spec.x)]
        named += [(("plots", "figures", i, "y", j), n) for j, n in enumerate(spec.y)]
        named += [(("plots", "figures", i, "series", j), n) for j, n in enumerate(spec.series or [])]
        named += [(("plots", "figures", i, key), getattr(spec, key)) for key in ("panels_by", "by")
                  if getattr(spec, key) is not None]
    errors = []
    for loc, name in named:
        if name in columns or name in samples or scenario.is_result(name.removeprefix("summary.")):
            continue
        key = ".".join(str(p) for p in loc if not isinstance(p, int))
        guess = difflib.get_close_matches(name, [*scenario.results, *samples, *sorted(columns)], n=1)
        errors.append(f"{source.where(loc)}: {key}: '{name}' is not a column of the {scenario.name} results"
                      + (f" (did you mean '{guess[0]}'?)" if guess else "")
                      + f"; allowed: the results {', '.join(scenario.results)}"
                      + (f", the samples {', '.join(samples)}" if samples else "")
                      + f", or a parameter of {scenario.name}")
    if errors:
        raise StudyError("\n".join(errors[:MAX_ERRORS]))


def _check_plots(source: Source, settings: StudySettings, groups: list[list[str]], scenario: Scenario) -> None:
    swept = [n for g in groups for n in g]
    errors = []
    for i, name in enumerate(settings.plots.against or []):
        if name not in swept:
            errors.append(f"{source.where(('plots', 'against', i))}: plots.against: '{name}' is not swept; "
                          f"swept: {', '.join(swept)}")
    for kind in ("profiles", "timeseries", "histograms", "figures"):
        for i, spec in enumerate(getattr(settings.plots, kind)):
            by = getattr(spec, "by", None)
            if by is not None and by not in swept:
                errors.append(f"{source.where(('plots', kind, i, 'by'))}: plots.{kind}.by: '{by}' "
                              f"is not swept; swept: {', '.join(swept)}")
            for name in spec.at:
                if name not in swept:
                    errors.append(f"{source.where(('plots', kind, i, 'at', name))}: plots.{kind}.at: "
                                  f"'{name}' is not swept")
    if errors:
        raise StudyError("\n".join(errors))


def load_study(path: Path, *, quick: bool = False) -> Study:
    """Read, validate and expand a study file; StudyError (`FILE:LINE: reason` lines) if anything is wrong."""
    source = read_study_file(path)
    if quick:
        if "quick" not in source.data:
            raise StudyError(f"{path}: --quick: this study file has no `quick:` table of overrides")
        source = _apply_quick(source)
    settings = _settings(source)
    if quick is False and settings.quick is not None:
        unknown = [k for k in settings.quick if k not in QUICK_KEYS]
        if unknown:
            raise StudyError(f"{source.where(('quick', unknown[0]))}: quick.{unknown[0]}: unknown key; "
                             f"allowed: {', '.join(QUICK_KEYS)}")
    return expand(source, settings, quick)


def wall_seconds(text: str) -> int:
    days, hours, minutes, seconds = WALL_TIME.match(text).groups()
    return ((int(days or 0) * 24 + int(hours)) * 60 + int(minutes)) * 60 + int(seconds)


def format_wall(seconds: float) -> str:
    seconds = int(math.ceil(seconds))
    hours, rest = divmod(seconds, 3600)
    return f"{hours:02d}:{rest // 60:02d}:{rest % 60:02d}"
