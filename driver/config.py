"""Validated, typed run parameters: one pydantic schema per scenario.

Every field carries its unit in `json_schema_extra` and a description; the same schema produces
the `--help` text, the validation errors (one line, naming the parameter and the allowed values)
and the resolved parameters written to a run's params.json. Values are numbers, booleans or
members of fixed sets, so nothing a user types can reach the LAMMPS deck as text.

Precedence when parameters are merged: scenario defaults < preset < config file < --set.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any, ClassVar, Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from . import geometry
from .contact import ContactModel


class ConfigError(ValueError):
    """A parameter problem a user can fix; the CLI prints it on one line and exits with code 2."""


def field(default: Any, unit: str, description: str, **constraints: Any) -> Any:
    return Field(default, description=description, json_schema_extra={"unit": unit}, **constraints)


class GrainParameters(BaseModel):
    """Grain material and contact mechanics shared by every scenario (physics.md sections 1-2)."""

    model_config = ConfigDict(extra="forbid", validate_assignment=True, frozen=False)

    seed: int = field(12345, "-", "random seed for insertion and patches", ge=1, le=2**31 - 1)
    density: float = field(2500.0, "kg/m^3", "grain density (glass)", gt=0)
    k_n: float = field(200.0, "N/m", "normal contact stiffness (linear spring, `hooke`)", gt=0)
    restitution: float = field(0.7, "-", "normal coefficient of restitution e", gt=0, le=1)
    kt_ratio: float = field(2 / 7, "-", "k_t / k_n, also the tangential / normal damping ratio", gt=0, le=1)
    mu: float = field(0.6, "-", "sliding friction coefficient (LAMMPS has one: the dynamic 0.6)", ge=0)
    mu_roll: float = field(0.005, "-", "rolling friction coefficient (`rolling sds`)", ge=0)
    mu_spin: float = field(0.005, "-", "spinning friction coefficient (`twisting sds`, times R)", ge=0)
    bond: float = field(0.0, "-", "Bond number Bo = F_0/(m g) of the cohesion (0 = none)", ge=0)
    gravity: float = field(9.81, "m/s^2", "gravitational acceleration", gt=0)
    steps_per_contact: float = field(20.0, "-", "time steps per contact duration t_c", ge=5)

    def contact(self) -> ContactModel:
        return ContactModel(
            k_n=self.k_n, restitution=self.restitution, kt_ratio=self.kt_ratio, mu=self.mu,
            mu_roll=self.mu_roll, mu_spin=self.mu_spin, density=self.density,
        )


class TriboParameters(BaseModel):
    """Patch tribocharging (physics.md section 3) and patch Coulomb forces; off unless `tribo`."""

    tribo: bool = field(False, "-", "patch tribocharging of the grains (fix tribo/patch + pair coul/patch)")
    p: float = field(0.5, "-", "donor density: probability that a grain patch is a donor", ge=0, le=1)
    n_patches: int = field(8, "-", "patches per (small) grain; larger grains get n (R/R_S)^2 (constant area)", ge=1)
    dq: float = field(4e-11, "C", "charge quantum moved by one transfer", gt=0)
    q_max: float = field(4e-10, "C", "saturation charge of a patch (a multiple of dq)", gt=0)
    transfer_rule: Literal["onset", "every-step"] = field(
        "onset", "-", "onset: at contact onset and when a touching patch changes; every-step: every step")
    coulomb: bool = field(True, "-", "Coulomb forces between charged patches (pair coul/patch)")
    coulomb_cutoff: float = field(1.0, "d", "patch-patch cut-off distance in grain diameters", gt=0)
    screening: Literal["hard", "shifted", "screened", "yukawa"] = field(
        "hard", "-", "hard cut-off, shifted-force cut-off, or Debye (Yukawa) screening with the cut-off "
        "(screened; yukawa is the same)")
    debye_length: float = field(1.0, "d", "Debye screening length in grain diameters (screening = screened)", gt=0)
    patch_softening: float = field(
        0.5, "R", "Plummer softening length of the patch charges, in grain radii (0 = point charges)", ge=0)
    coulomb_every: int = field(
        1, "steps", "multi-rate: patch forces recomputed every K steps and held in between (1 = exact; "
        "its error is in summary.json, docs/pair_coul_patch.md)", ge=1)

    @model_validator(mode="after")
    def _quantum(self) -> "TriboParameters":
        ratio = self.q_max / self.dq
        if abs(ratio - round(ratio)) > 1e-6 * ratio or round(ratio) < 1:
            raise ValueError(f"q_max = {self.q_max}: must be a whole multiple (>= 1) of dq = {self.dq} C")
        return self


class WallParameters(BaseModel):
    """Charged container walls (physics.md section 4; fix tribo/wall, docs/fix_tribo_wall.md):
    wall patches with donor density p_D, insulating or grounded; needs `tribo`. The drum's side,
    the tube, the recoater's blades, floor and banks (one choice for the whole machine)."""

    p_D: float = field(0.5, "-", "donor density of the container wall patches (recoater: of all its walls)",
                       ge=0, le=1)
    wall: Literal["none", "insulating", "grounded"] = field(
        "none", "-", "container wall patches (recoater: blades, floor and banks): none, insulating (they keep "
        "their charge) or grounded metal (never charged; image charges)")
    wall_patch_area: float | None = field(
        None, "m^2", "area of a wall patch (null = the grain patch area 4 pi R^2 / n_patches)", gt=0)
    wall_softening: float = field(
        0.5, "R", "Plummer softening of the wall-patch and image forces, in grain radii (0 = point charges, "
        "whose image diverges at the wall)", ge=0)


class DrumParameters(WallParameters, TriboParameters, GrainParameters):
    """Rotating drum, 2D (disks in the x-y plane) or 3D (axis along x), scenarios.md "drum"."""

    scenario: ClassVar[str] = "drum"

    dimension: Literal[2, 3] = field(2, "-", "2 = monolayer of spheres in a plane, 3 = 3D drum")
    drum_radius: float = field(0.05, "m", "inner radius R_d of the drum", gt=0)
    width: float = field(0.01, "m", "axial width W of a 3D drum (ignored in 2D)", gt=0)
    ends: Literal["periodic", "frictional", "frictionless"] = field(
        "periodic", "-", "3D drum ends: periodic axis, or end walls with / without friction")
    n_grains: int | None = field(1000, "-", "number of grains (null = from fill and radius)", ge=1)
    radius: float | None = field(0.001, "m", "mean (small) grain radius R (null = from fill and n_grains)", gt=0)
    fill: float | None = field(None, "-", "filled fraction of the drum (null = from n_grains and radius)", gt=0, lt=1)
    polydispersity: float = field(0.05, "-", "radii uniform in R (1 +- this)", ge=0, lt=0.5)
    bidisperse: bool = field(False, "-", "equal numbers of small (R) and large (size_ratio R) grains")
    size_ratio: float = field(2.0, "-", "R_L / R_S of a bidisperse drum", ge=1)
    omega_rpm: float = field(30.0, "rpm", "drum rotation rate (counter-clockwise about the axis)", ge=0)
    settle_time: float = field(0.4, "s", "settling under gravity before the drum turns", gt=0)
    run_time: float = field(4.0, "s", "duration of the rotation phase", gt=0)
    transient_time: float = field(1.0, "s", "start of rotation not used by the analysis", ge=0)
    dump_interval: float = field(0.02, "s", "time between saved frames", gt=0)
    thermo_interval: float = field(0.05, "s", "time between thermo lines in the log", gt=0)
    load_balance: Literal["atoms", "time"] = field(
        "atoms", "-", "how the ranks' domains are rebalanced every 200 steps of rotation: atoms = equal atom "
        "counts (runs repeat exactly), time = by the measured time per rank (faster on several ranks, "
        "but no two runs are then identical)")

    @model_validator(mode="after")
    def _consistent(self) -> "DrumParameters":
        given = {k: getattr(self, k) for k in ("n_grains", "radius", "fill")}
        unset = [k for k, v in given.items() if v is None]
        if len(unset) != 1:
            raise ValueError(
                "n_grains, radius, fill: give exactly two of them (set the third to null), "
                f"got {'none' if len(unset) == 3 else 'all three' if not unset else 'only one'}"
            )
        if self.wall != "none" and (not self.tribo or self.dimension != 3):
            raise ValueError(f"wall = {self.wall!r}: a charged drum wall needs tribo = true and dimension = 3 "
                             f"(got tribo = {str(self.tribo).lower()}, dimension = {self.dimension}); or wall = 'none'")
        if self.transient_time >= self.run_time:
            raise ValueError(f"transient_time = {self.transient_time}: must be < run_time = {self.run_time} s")
        return self

    # ----- derived quantities (not stored: computed from the fields) -----

    @property
    def packing_fraction(self) -> float:
        return geometry.BED_PACKING[self.dimension]

    def resolved(self) -> "DrumParameters":
        """A copy with n_grains, radius and fill all filled in, or ConfigError if it cannot fit."""
        out = self.model_copy()
        kwargs = dict(dimension=self.dimension, drum_radius=self.drum_radius, width=self.width,
                      bidisperse=self.bidisperse, size_ratio=self.size_ratio, polydispersity=self.polydispersity)
        if self.fill is None:
            fill = geometry.drum_fill(n_grains=self.n_grains, radius=self.radius, **kwargs)
            if fill >= 1:
                raise ConfigError(
                    f"n_grains = {self.n_grains} with radius = {self.radius} m fill {fill:.2f} of the drum: "
                    "must be < 1 (fewer or smaller grains, or a larger drum_radius)"
                )
            object.__setattr__(out, "fill", fill)
        elif self.n_grains is None:
            object.__setattr__(out, "n_grains", geometry.drum_count(fill=self.fill, radius=self.radius, **kwargs))
        else:
            object.__setattr__(out, "radius", geometry.drum_radius_from_count(fill=self.fill, n_grains=self.n_grains, **kwargs))
        big = out.max_radius
        if 4 * big > self.drum_radius:
            raise ConfigError(
                f"radius = {out.radius:.4g} m: grains too large for drum_radius = {self.drum_radius} m "
                "(need drum_radius >= 4 largest grain radii)"
            )
        if self.dimension == 3 and self.width < 4 * big:
            raise ConfigError(f"width = {self.width} m: a 3D drum needs width >= 4 largest grain radii ({4 * big:.3g} m)")
        capacity = geometry.insertion_capacity(dimension=self.dimension, drum_radius=self.drum_radius,
                                               width=self.width, max_radius=big)
        if out.n_grains > capacity:
            raise ConfigError(
                f"fill = {out.fill:.3f} ({out.n_grains} grains): cannot be inserted without overlap, at most "
                f"{capacity} grains of this size fit (fill <= {out.fill * capacity / out.n_grains:.3f})"
            )
        return out

    @property
    def max_radius(self) -> float:
        return self.radius * (self.size_ratio if self.bidisperse else 1 + self.polydispersity)

    @property
    def min_radius(self) -> float:
        return self.radius * (1.0 if self.bidisperse else 1 - self.polydispersity)

    @property
    def omega(self) -> float:
        """rad/s"""
        return self.omega_rpm * 2 * math.pi / 60


def parse_value(text: str) -> Any:
    """A --set value: YAML scalars (numbers, true/false, null); anything else stays a string."""
    import yaml

    try:
        value = yaml.safe_load(text)
    except yaml.YAMLError:
        return text
    return value if isinstance(value, (int, float, bool, str)) or value is None else text


def parse_assignments(items: list[str]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for item in items:
        if "=" not in item:
            raise ConfigError(f"--set {item!r}: expected key=value, e.g. --set omega_rpm=20")
        key, _, value = item.partition("=")
        out[key.strip()] = parse_value(value.strip())
    return out


def load_file(path: Path) -> dict[str, Any]:
    """Parameters from a YAML (.yaml/.yml) or TOML (.toml) file: a flat table of key = value."""
    path = Path(path)
    if not path.is_file():
        raise ConfigError(f"--config {path}: no such file")
    text = path.read_text()
    try:
        if path.suffix == ".toml":
            import tomllib

            data = tomllib.loads(text)
        elif path.suffix in (".yaml", ".yml"):
            import yaml

            data = yaml.safe_load(text) or {}
        else:
            raise ConfigError(f"--config {path}: must end in .yaml, .yml or .toml")
    except ConfigError:
        raise
    except Exception as exc:  # parse errors of either library
        raise ConfigError(f"--config {path}: cannot parse: {exc}".splitlines()[0]) from exc
    if not isinstance(data, dict) or any(isinstance(v, (dict, list)) for v in data.values()):
        raise ConfigError(f"--config {path}: must be a flat table of parameter = value")
    return data


def describe_error(exc: ValidationError, schema: type[BaseModel]) -> str:
    """One line per problem: `name = value: what is allowed [unit]`."""
    lines = []
    for err in exc.errors():
        loc = ".".join(str(p) for p in err["loc"])
        value = err.get("input")
        if err["type"] == "extra_forbidden":
            names = ", ".join(sorted(schema.model_fields))
            lines.append(f"unknown parameter '{loc}' for {schema.scenario}; allowed: {names}")
            continue
        if not loc:  # model-level validator
            lines.append(err["msg"].removeprefix("Value error, "))
            continue
        info = schema.model_fields.get(loc)
        unit = (info.json_schema_extra or {}).get("unit", "") if info else ""
        allowed = err["msg"].removeprefix("Input should be ").removeprefix("Value error, ")
        lines.append(f"{loc} = {value!r}: must be {allowed}" + (f" [{unit}]" if unit not in ("", "-") else ""))
    return "; ".join(lines)


def build(schema: type[GrainParameters], *layers: dict[str, Any]) -> GrainParameters:
    """Merge parameter layers (later wins) and validate; ConfigError with a readable message."""
    merged: dict[str, Any] = {}
    for layer in layers:
        merged.update(layer)
    try:
        return schema(**merged)
    except ValidationError as exc:
        raise ConfigError(describe_error(exc, schema)) from None


class RecoaterParameters(WallParameters, TriboParameters, GrainParameters):
    """Powder spreading by a hopper recoater, 2D (disks in x-y, gravity -y), scenarios.md "recoater".

    Lengths of the machine are in mean grain diameters d = 2R (the spec gives them so); the
    recoater speed is in m/s. `gap`, `speed` and `heap_grains` left null take the spec's values
    (L/10, L/4 per second) and a heap of `heap_factor` layers' worth of grains; `resolved()` fills them in.
    `wall` (WallParameters) charges the whole machine, blades, floor and banks, alike (needs tribo).
    """

    scenario: ClassVar[str] = "recoater"

    radius: float = field(0.0015, "m", "mean grain radius R (d = 2R: 3 mm glass beads, a scaled powder)", gt=0)
    polydispersity: float = field(0.1, "-", "radii uniform in R (1 +- this)", ge=0, lt=0.5)
    length: float = field(300.0, "d", "container length L in grain diameters", gt=0)
    depth: float = field(15.0, "d", "container depth h in grain diameters (room for the lowered floor)", gt=0)
    gap: float | None = field(None, "d", "distance between the two recoater walls (null = L/10)")
    layer_thickness: float = field(3.0, "d", "floor lowering per pass, the nominal layer thickness")
    speed: float | None = field(None, "m/s", "recoater sweep speed, both ways (null = L/4 per second)")
    n_layers: int = field(2, "-", "number of passes (forward and back), one layer each", ge=1)
    heap_grains: int | None = field(None, "-", "grains in the recoater after each top-up (null = heap_factor layers)")
    heap_factor: float = field(1.2, "-", "heap size in nominal layers' worth of grains (when heap_grains is null)", ge=1)
    fill_time: float = field(0.3, "s", "parked phase before each pass: top-up falls in, the floor goes down", gt=0)
    lower_time: float = field(0.1, "s", "duration of the floor lowering, within fill_time", gt=0)
    rest_time: float = field(0.1, "s", "parked rest after each pass before the layer is measured", gt=0)
    dump_interval: float = field(0.2, "s", "time between saved frames of the movie dump", gt=0)
    thermo_interval: float = field(0.1, "s", "time between thermo lines in the log", gt=0)

    @model_validator(mode="after")
    def _machine(self) -> "RecoaterParameters":
        largest = 1 + self.polydispersity  # the largest grain diameter, in d
        gap = self.gap if self.gap is not None else self.length / 10
        if gap < 2 * largest:
            raise ValueError(f"gap = {gap:g} d: must be >= {2 * largest:g} d (two of the largest grains, "
                             f"diameter {largest:g} d), or the recoater holds no heap")
        if gap > self.length / 2:
            raise ValueError(f"gap = {gap:g} d: must be <= length/2 = {self.length / 2:g} d")
        if self.layer_thickness < largest:
            raise ValueError(f"layer_thickness = {self.layer_thickness:g} d: must be >= {largest:g} d "
                             "(the largest grain diameter)")
        if self.n_layers * self.layer_thickness > self.depth:
            raise ValueError(f"n_layers = {self.n_layers} of layer_thickness = {self.layer_thickness:g} d need "
                             f"depth >= {self.n_layers * self.layer_thickness:g} d, got depth = {self.depth:g} d")
        if self.length < 10 * self.layer_thickness:
            raise ValueError(f"length = {self.length:g} d: must be >= 10 layer_thickness = "
                             f"{10 * self.layer_thickness:g} d")
        if self.speed is not None and not self.speed > 0:
            raise ValueError(f"speed = {self.speed!r}: must be > 0 m/s (or null for L/4 per second)")
        if self.heap_grains is not None and self.heap_grains < 1:
            raise ValueError(f"heap_grains = {self.heap_grains}: must be >= 1 (or null)")
        if self.lower_time >= self.fill_time:
            raise ValueError(f"lower_time = {self.lower_time:g} s: must be < fill_time = {self.fill_time:g} s")
        if self.wall != "none" and not self.tribo:
            raise ValueError(f"wall = {self.wall!r}: a charged recoater (blades, floor, banks) needs tribo = true "
                             "(got tribo = false); or wall = 'none'")
        return self

    @property
    def diameter(self) -> float:
        return 2 * self.radius

    @property
    def max_radius(self) -> float:
        return self.radius * (1 + self.polydispersity)

    @property
    def min_radius(self) -> float:
        return self.radius * (1 - self.polydispersity)

    def layer_grains(self) -> int:
        """Grains of one nominal layer (L x layer_thickness) at the random packing BED_PACKING[2]."""
        area = self.length * self.layer_thickness * self.diameter**2
        grain = math.pi * self.radius**2 * (1 + self.polydispersity**2 / 3)
        return round(area * geometry.BED_PACKING[2] / grain)

    def resolved(self) -> "RecoaterParameters":
        """A copy with gap, speed and heap_grains filled in; ConfigError if a phase is shorter than a time step."""
        dt = self.contact().time_step(self.min_radius, self.steps_per_contact)
        for name in ("lower_time", "rest_time"):
            if getattr(self, name) < dt:
                raise ConfigError(f"{name} = {getattr(self, name):g} s: must be >= one time step dt = {dt:.3g} s")
        out = self.model_copy()
        if self.gap is None:
            object.__setattr__(out, "gap", self.length / 10)
        if self.speed is None:
            object.__setattr__(out, "speed", self.length * self.diameter / 4)
        if self.heap_grains is None:
            object.__setattr__(out, "heap_grains", math.ceil(self.heap_factor * self.layer_grains()))
        return out


class TubeParameters(WallParameters, TriboParameters, GrainParameters):
    """Closed inclined tube, scenarios.md "tube": grains dropped at the upper end slide and roll down,
    charging against the tube wall (physics.md section 4, fix tribo/wall); axis along x, lower end
    cap at x = 0, upper cap at x = L, gravity tilted by `angle` from the horizontal."""

    scenario: ClassVar[str] = "tube"

    tribo: bool = field(True, "-", "patch tribocharging of the grains (fix tribo/patch + pair coul/patch)")
    p: float = field(0.0, "-", "donor density of the grain patches", ge=0, le=1)
    p_D: float = field(1.0, "-", "donor density of the tube wall patches", ge=0, le=1)
    wall: Literal["grounded", "insulating"] = field(
        "grounded", "-", "grounded metal tube (image charges) or insulating tube (wall patches keep charge)")
    angle: float = field(30.0, "deg", "tilt of the tube axis from the horizontal", ge=0, le=90)
    tube_radius: float = field(0.005, "m", "inner radius R_d of the tube", gt=0)
    length_factor: float = field(1.0, "-", "tube length L / L_0, L_0 = 10 R_d", gt=0)
    n_grains: int = field(150, "-", "number of grains dropped at the upper end", ge=1)
    radius: float = field(0.001, "m", "grain radius R (mono-disperse)", gt=0)
    cup_length: float = field(8.0, "R", "the 'Faraday cup': grains within this distance of the lower end cap", gt=0)
    time_limit: float = field(2.0, "s", "longest simulated time (the run stops earlier once all grains rest)", gt=0)
    rest_speed: float = field(0.005, "m/s", "grains rest when their RMS speed stays below this", gt=0)
    rest_window: float = field(0.05, "s", "the RMS speed is averaged over this time", gt=0)
    dump_interval: float = field(0.02, "s", "time between saved frames", gt=0)
    thermo_interval: float = field(0.01, "s", "time between thermo lines and charge records", gt=0)

    @property
    def length(self) -> float:
        """L = length_factor * L_0, L_0 = 10 R_d (m)."""
        return self.length_factor * 10 * self.tube_radius

    @property
    def max_radius(self) -> float:
        return self.radius

    @property
    def min_radius(self) -> float:
        return self.radius

    def drop_zone(self) -> float:
        """Axial length at the upper end that holds the grains on a lattice (m)."""
        from .tube_geometry import drop_zone

        return drop_zone(n_grains=self.n_grains, tube_radius=self.tube_radius, radius=self.radius)

    def resolved(self) -> "TubeParameters":
        """The parameters themselves, or ConfigError when the grains do not fit the tube."""
        if self.tube_radius < 2.5 * self.radius:
            raise ConfigError(f"tube_radius = {self.tube_radius} m: must be >= 2.5 grain radii "
                              f"({2.5 * self.radius:.3g} m)")
        zone = self.drop_zone()
        room = self.length - self.cup_length * self.radius
        if zone > room:
            raise ConfigError(
                f"length_factor = {self.length_factor}: the tube (L = {self.length:.4g} m) is too short for "
                f"{self.n_grains} grains: they need {zone:.4g} m at the upper end above the cup "
                f"({self.cup_length:g} R), i.e. length_factor >= "
                f"{(zone + self.cup_length * self.radius) / (10 * self.tube_radius):.3g}")
        return self.model_copy()
