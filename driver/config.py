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
from typing import Any, ClassVar, Literal, Self, TypeVar

from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator, model_validator

from . import geometry, limits
from .console import ConfigError
from .contact import ContactModel

__all__ = ["ConfigError", "DrumParameters", "RecoaterParameters", "TubeParameters", "build", "load_file",
           "parse_assignments", "check_values", "value_range"]


def field(default: Any, unit: str, description: str, **constraints: Any) -> Any:
    return Field(default, description=description, json_schema_extra={"unit": unit}, **constraints)


# the physical lower bounds of the lengths (below them areas and volumes underflow to 0 in the geometry)
GRAIN_RADIUS_MIN = 1e-6   # m: 1 um, the finest powder that contact mechanics and gravity alone describe
CONTAINER_MIN = 1e-4      # m: a drum radius, a drum width or a tube radius of 0.1 mm


# ----------------------------------------------------------------------------------------------
# the one range check of every number: finite, not a boolean, within the field's declared range
# ----------------------------------------------------------------------------------------------

def _numeric(annotation: Any) -> bool:
    """int or float (optionally `| None`), not bool."""
    kinds = getattr(annotation, "__args__", None) or (annotation,)
    return any(k in (int, float) for k in kinds) and bool not in kinds


def value_range(info) -> tuple[tuple[float, bool] | None, tuple[float, bool] | None]:
    """((lower, inclusive) | None, (upper, inclusive) | None) of a field, from its ge/gt/le/lt."""
    lower = upper = None
    for item in info.metadata:
        for name, inclusive, is_lower in (("ge", True, True), ("gt", False, True), ("le", True, False),
                                          ("lt", False, False)):
            bound = getattr(item, name, None)
            if bound is not None:
                if is_lower:
                    lower = (bound, inclusive)
                else:
                    upper = (bound, inclusive)
    return lower, upper


def range_text(info) -> str:
    """A field's range as an interval, e.g. `(0, 1]` or `[1, 500000]` ("" if not numeric)."""
    if not _numeric(info.annotation):
        return ""
    lower, upper = value_range(info)
    shown = lambda v: str(v) if isinstance(v, int) else f"{v:g}"  # noqa: E731
    lo = f"{'[' if lower[1] else '('}{shown(lower[0])}" if lower else "(-inf"
    hi = f"{shown(upper[0])}{']' if upper[1] else ')'}" if upper else "inf)"
    return f"{lo}, {hi}"


class Bounded(BaseModel):
    """Base of every parameter schema: every number is finite (inf / nan refused), a boolean is
    never taken for a number (true is not 1 grain), and every numeric field must declare a lower
    and an upper bound (checked when a schema class is defined), shown in `--help`."""

    model_config = ConfigDict(extra="forbid", validate_assignment=True, frozen=False, allow_inf_nan=False)

    @classmethod
    def __pydantic_init_subclass__(cls, **kwargs: Any) -> None:
        super().__pydantic_init_subclass__(**kwargs)
        for name, info in cls.model_fields.items():
            if _numeric(info.annotation):
                lower, upper = value_range(info)
                if lower is None or upper is None:
                    raise TypeError(f"{cls.__name__}.{name}: a numeric parameter needs a lower and an upper "
                                    "bound (ge/gt and le/lt), see driver/config.py")

    @field_validator("*", mode="before")
    @classmethod
    def _no_booleans_for_numbers(cls, value: Any, info) -> Any:
        field_info = cls.model_fields.get(info.field_name)
        if isinstance(value, bool) and field_info is not None and _numeric(field_info.annotation):
            raise ValueError(f"a number in {range_text(field_info)}, not {str(value).lower()}")
        return value

    def inert(self) -> dict[str, str]:
        """{parameter: what it needs} of the parameters that have no effect with the other values
        (`size_ratio` without `bidisperse`): the CLI warns of those a user set, a study refuses to
        sweep them. Each schema adds its own rules (cooperatively, through super())."""
        return {}


def _needs(out: dict[str, str], names, condition: str) -> None:
    """Note in `out` that each of `names` needs `condition` (joined with what it already needs)."""
    for name in names:
        out[name] = f"{out[name]} and {condition}" if name in out else condition


class GrainParameters(Bounded):
    """Grain material and contact mechanics shared by every scenario (docs/model.md, "Contacts",
    "Time step" and "Cohesion")."""

    seed: int = field(12345, "-", "random seed for insertion and patches", ge=1, le=2**31 - 1)
    density: float = field(2500.0, "kg/m^3", "grain density (glass)", ge=1, le=1e5)
    k_n: float = field(200.0, "N/m", "normal contact stiffness (linear spring, `hooke`)", ge=1e-3, le=1e9)
    restitution: float = field(0.7, "-", "normal coefficient of restitution e", gt=0, le=1)
    kt_ratio: float = field(2 / 7, "-", "k_t / k_n, also the tangential / normal damping ratio", gt=0, le=1)
    mu: float = field(0.6, "-", "sliding friction coefficient (LAMMPS has one: the dynamic 0.6)", ge=0, le=10)
    mu_roll: float = field(0.005, "-", "rolling friction coefficient (`rolling sds`)", ge=0, le=1)
    mu_spin: float = field(0.005, "-", "spinning friction coefficient (`twisting sds`, times R)", ge=0, le=1)
    bond: float = field(0.0, "-", "Bond number Bo = F_0/(m g) of the cohesion (0 = none)", ge=0, le=1000)
    gravity: float = field(9.81, "m/s^2", "gravitational acceleration", gt=0, le=1000)
    steps_per_contact: float = field(20.0, "-", "time steps per contact duration t_c", ge=5, le=1000)
    movie: bool = field(False, "-", "also render the dump frames to a movie at the end of the run "
                        "(`python -m driver movie` with its defaults)")

    def contact(self) -> ContactModel:
        return ContactModel(
            k_n=self.k_n, restitution=self.restitution, kt_ratio=self.kt_ratio, mu=self.mu,
            mu_roll=self.mu_roll, mu_spin=self.mu_spin, density=self.density,
        )

    def resolved(self) -> Self:
        """A copy with every derived default filled in; each scenario's schema overrides this."""
        return self

    def check_analysable(self) -> None:
        """ConfigError if the resolved run cannot give its scenario's results (scenarios.check_run,
        when the run is to be analysed); each scenario's schema adds its own."""


class TriboParameters(Bounded):
    """Patch tribocharging (docs/model.md, "Patch model" and "Transfer rule") and patch Coulomb
    forces; off unless `tribo`."""

    tribo: bool = field(False, "-", "patch tribocharging of the grains (fix tribo/patch + pair coul/patch)")
    p: float = field(0.5, "-", "donor density: probability that a grain patch is a donor", ge=0, le=1)
    n_patches: int = field(8, "-", "patches per (small) grain; larger grains get n (R/R_S)^2 (constant area)",
                           ge=1, le=1000)
    dq: float = field(4e-11, "C", "charge quantum moved by one transfer", gt=0, le=1e-6)
    q_max: float = field(4e-10, "C", "saturation charge of a patch (a multiple of dq)", gt=0, le=1e-6)
    transfer_rule: Literal["onset", "every-step"] = field(
        "onset", "-", "onset: at contact onset and when a touching patch changes; every-step: every step")
    coulomb: bool = field(True, "-", "Coulomb forces between charged patches (pair coul/patch)")
    coulomb_cutoff: float = field(1.0, "d", "patch-patch cut-off distance in grain diameters", gt=0, le=10)
    screening: Literal["hard", "shifted", "screened", "yukawa"] = field(
        "hard", "-", "hard cut-off, shifted-force cut-off, or Debye (Yukawa) screening with the cut-off "
        "(screened; yukawa is the same)")
    debye_length: float = field(1.0, "d", "Debye screening length in grain diameters (screening = screened)",
                                gt=0, le=100)
    patch_softening: float = field(
        0.5, "R", "Plummer softening length of the patch charges, in grain radii (0 = point charges)", ge=0, le=10)
    coulomb_every: int = field(
        1, "steps", "multi-rate: patch forces recomputed every K steps and held in between (1 = exact; "
        "its error is in summary.json, docs/pair_coul_patch.md)", ge=1, le=1000)
    coulomb_precision: Literal["double", "mixed"] = field(
        "double", "-", "patch force kernel: double, or mixed (float32 lanes, relative error ~3e-7 of the largest "
        "force, 2x the SIMD lanes: docs/pair_coul_patch.md, \"Precision\")")

    # the charging model (docs/model.md, "Condenser model", "Trapped-electron model"); its parameters
    charging: Literal["patch", "condenser", "trapped"] = field(
        "patch", "-", "charging model (needs tribo): patch (fix tribo/patch), condenser = work functions "
        "(fix tribo/condenser) or trapped electrons (fix tribo/trapped); the last two keep one charge per grain "
        "and use pair coul/cut, coul/debye (screened) or coul/dsf (shifted)")
    work_function: float = field(4.5, "eV", "condenser: work function of the (small) grains, type 1", ge=0, le=20)
    work_function_2: float | None = field(
        None, "eV", "condenser: work function of the large grains, type 2 (null = work_function)", ge=0, le=20)
    wall_work_function: float = field(5.0, "eV", "condenser: work function of the charged wall (wall != none)",
                                      ge=0, le=20)
    z0: float = field(5e-7, "m", "condenser: tunnelling gap z0", gt=0, le=1e-3)
    rho_H: float = field(1e6, "1/m^2", "trapped: high-energy electrons per area of the (small) grains, type 1",
                         ge=0, le=1e12)
    rho_H_2: float | None = field(None, "1/m^2", "trapped: rho_H of the large grains, type 2 (null = rho_H)",
                                  ge=0, le=1e12)
    e_q: float = field(4e-11, "C", "trapped: charge of one transferred packet", gt=0, le=1e-6)

    @model_validator(mode="after")
    def _charging(self) -> "TriboParameters":
        if self.charging != "patch" and not self.tribo:
            raise ValueError(f"charging = {self.charging!r}: needs tribo = true (charging on); or charging = 'patch'")
        if self.charging != "patch" and self.coulomb_every > 1:
            raise ValueError(f"coulomb_every = {self.coulomb_every}: the multi-rate update is pair coul/patch's "
                             f"(charging = patch); with charging = {self.charging} use coulomb_every = 1")
        return self

    def inert(self) -> dict[str, str]:
        out = super().inert()
        if not self.tribo:
            _needs(out, (n for n in TriboParameters.model_fields if n != "tribo"), "tribo = true")
            return out
        if self.charging != "patch":  # one charge per grain: no patches, no patch kernel
            _needs(out, ("p", "n_patches", "dq", "q_max", "transfer_rule", "patch_softening", "coulomb_precision"),
                   "charging = patch")
        if self.charging != "condenser":
            _needs(out, ("work_function", "work_function_2", "wall_work_function", "z0"), "charging = condenser")
        if self.charging != "trapped":
            _needs(out, ("rho_H", "rho_H_2", "e_q"), "charging = trapped")
        if not getattr(self, "bidisperse", False):  # type 2's material (driver/tribo.py per_type)
            _needs(out, ("work_function_2", "rho_H_2"),
                   "bidisperse = true" if "bidisperse" in type(self).model_fields else "two grain types (a bidisperse drum)")
        if not self.coulomb:
            _needs(out, ("coulomb_cutoff", "screening", "debye_length", "patch_softening", "coulomb_every",
                         "coulomb_precision"), "coulomb = true")
        elif self.screening not in ("screened", "yukawa"):
            _needs(out, ("debye_length",), "screening = screened")
        return out

    @model_validator(mode="after")
    def _quantum(self) -> "TriboParameters":
        ratio = self.q_max / self.dq
        if ratio > limits.MAX_QUANTA:
            raise ValueError(f"q_max = {self.q_max}: q_max / dq = {ratio:.3g} charge quanta per patch, more than the "
                             f"limit of {limits.MAX_QUANTA:,} (driver/limits.py); use a larger dq = {self.dq} C")
        if abs(ratio - round(ratio)) > 1e-6 * ratio or round(ratio) < 1:
            raise ValueError(f"q_max = {self.q_max}: must be a whole multiple (>= 1) of dq = {self.dq} C")
        return self


class WallParameters(Bounded):
    """Charged container walls (docs/model.md, "Charged walls"; fix tribo/wall, docs/fix_tribo_wall.md):
    wall patches with donor density p_D, insulating or grounded; needs `tribo`. The drum's side,
    the tube, the recoater's blades, floor and banks (one choice for the whole machine)."""

    p_D: float = field(0.5, "-", "donor density of the container wall patches (recoater: of all its walls)",
                       ge=0, le=1)
    wall: Literal["none", "insulating", "grounded"] = field(
        "none", "-", "container wall patches (recoater: blades, floor and banks): none, insulating (they keep "
        "their charge) or grounded metal (never charged; image charges)")
    wall_patch_area: float | None = field(
        None, "m^2", "area of a wall patch (null = the grain patch area 4 pi R^2 / n_patches)", gt=0, le=1)
    wall_softening: float = field(
        0.5, "R", "Plummer softening of the wall-patch and image forces, in grain radii (0 = point charges, "
        "whose image diverges at the wall)", ge=0, le=10)

    def inert(self) -> dict[str, str]:
        from .wall import wall_is_charged

        out = super().inert()
        if not wall_is_charged(self):  # the patch wall of fix tribo/wall
            _needs(out, ("p_D", "wall_patch_area", "wall_softening"),
                   "a patch wall (tribo = true, charging = patch, wall = insulating or grounded)")
        elif not getattr(self, "coulomb", True):  # fix tribo/wall's electrostatics off
            _needs(out, ("wall_softening",), "coulomb = true")
        if self.wall == "none":
            _needs(out, ("wall_work_function",), "wall = insulating or grounded")
        return out


class DrumParameters(WallParameters, TriboParameters, GrainParameters):
    """Rotating drum, 2D (disks in the x-y plane) or 3D (axis along x), README.md "The rotating drum"."""

    scenario: ClassVar[str] = "drum"

    dimension: Literal[2, 3] = field(2, "-", "2 = monolayer of spheres in a plane, 3 = 3D drum")
    drum_radius: float = field(0.05, "m", "inner radius R_d of the drum", ge=CONTAINER_MIN, le=10)
    width: float = field(0.01, "m", "axial width W of a 3D drum (ignored in 2D)", ge=CONTAINER_MIN, le=10)
    ends: Literal["periodic", "frictional", "frictionless"] = field(
        "periodic", "-", "3D drum ends: periodic axis, or end walls with / without friction")
    n_grains: int | None = field(1000, "-", "number of grains (null = from fill and radius)", ge=1,
                                 le=limits.MAX_GRAINS)
    radius: float | None = field(0.001, "m", "mean (small) grain radius R (null = from fill and n_grains)",
                                 ge=GRAIN_RADIUS_MIN, le=1)
    fill: float | None = field(None, "-", "filled fraction of the drum (null = from n_grains and radius)", gt=0, lt=1)
    polydispersity: float = field(0.05, "-", "radii uniform in R (1 +- this)", ge=0, lt=0.5)
    bidisperse: bool = field(False, "-", "equal numbers of small (R) and large (size_ratio R) grains")
    size_ratio: float = field(2.0, "-", "R_L / R_S of a bidisperse drum", ge=1, le=10)
    omega_rpm: float = field(30.0, "rpm", "drum rotation rate (counter-clockwise about the axis)", ge=0, le=1e4)
    settle_time: float = field(0.4, "s", "settling under gravity before the drum turns", gt=0, le=1e4)
    run_time: float = field(4.0, "s", "duration of the rotation phase", gt=0, le=1e5)
    transient_time: float = field(1.0, "s", "start of rotation not used by the analysis", ge=0, le=1e5)
    dump_interval: float = field(0.02, "s", "time between saved frames (<= run_time - transient_time)",
                                 gt=0, le=1e5)
    thermo_interval: float = field(0.05, "s", "time between thermo lines in the log", gt=0, le=1e5)
    shape: Literal["disk", "star"] = field(
        "disk", "-", "grain shape of a 2D drum: disk (one sphere), or star (a rigid clump of spheres with the "
        "outline of a star of star_spikes spikes, the area of the disk of radius R), docs/grain_shape.md")
    star_ratio: float = field(1.5, "-", "R / R_0 of a star: outer (tip) over inner (notch) radius", ge=1, le=4)
    star_spikes: int = field(8, "-", "spikes of a star", ge=3, le=32)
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
        if self.shape == "star":
            _check_star(self)
        if self.transient_time >= self.run_time:
            raise ValueError(f"transient_time = {self.transient_time}: must be < run_time = {self.run_time} s")
        return self

    def inert(self) -> dict[str, str]:
        out = super().inert()
        if self.bidisperse:  # two sizes, R and size_ratio R (driver/geometry.py grain_radii)
            _needs(out, ("polydispersity",), "bidisperse = false")
        else:
            _needs(out, ("size_ratio",), "bidisperse = true")
        if self.dimension == 2:
            _needs(out, ("width", "ends"), "dimension = 3")
        if self.shape != "star":
            _needs(out, ("star_ratio", "star_spikes"), "shape = star")
        return out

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
                    f"n_grains = {self.n_grains} with radius = {self.radius} m fill {fill:.3g} of the drum: "
                    "must be < 1 (fewer or smaller grains, or a larger drum_radius)"
                )
            object.__setattr__(out, "fill", fill)
        elif self.n_grains is None:
            object.__setattr__(out, "n_grains", geometry.drum_count(fill=self.fill, radius=self.radius, **kwargs))
        else:
            radius = geometry.drum_radius_from_count(fill=self.fill, n_grains=self.n_grains, **kwargs)
            if radius < GRAIN_RADIUS_MIN:  # the range of `radius`, for a radius the fill gives
                raise ConfigError(f"fill = {self.fill:.3g} with n_grains = {self.n_grains}: gives grains of radius "
                                  f"{radius:.3g} m, below the smallest of {GRAIN_RADIUS_MIN:g} m; a larger fill or "
                                  "fewer n_grains")
            object.__setattr__(out, "radius", radius)
        limits.check("n_grains", out.n_grains if self.n_grains is not None else f"(from fill = {self.fill})",
                     out.n_grains, limits.MAX_GRAINS, "gives grains:")
        big = out.max_radius
        # sizes before anything is allocated: the insertion lattice and LAMMPS' bins scale with these cells
        cells = geometry.box_cells(dimension=self.dimension, drum_radius=self.drum_radius, width=self.width,
                                   max_radius=big)
        limits.check("drum_radius", f"{self.drum_radius} m" + (f" (width {self.width} m)" if self.dimension == 3 else "")
                     + f" with grains of radius {out.radius:.4g} m", cells, limits.MAX_SITES,
                     "holds grain-sized cells (insertion sites, neighbour bins):",
                     "a smaller drum or larger grains")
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
        if self.dimension == 3:  # the charged cylinder wall and its two end walls
            limits.check_wall_patches(out, 2 * math.pi * self.drum_radius * (self.width + self.drum_radius))
        return out

    def check_analysable(self) -> None:
        """A bed deep enough for a free surface, whose angle of repose, interface and velocity profile the
        analysis measures (geometry.FREE_SURFACE_LAYERS, FREE_SURFACE_DEPTH); else ConfigError naming the
        fewest grains of this radius that make one."""
        layer = 2 * self.radius * ((1 + self.size_ratio) / 2 if self.bidisperse else 1.0)  # mean diameter
        depth = geometry.bed_depth(self.fill) * self.drum_radius
        need = max(geometry.FREE_SURFACE_LAYERS * layer, geometry.FREE_SURFACE_DEPTH * self.drum_radius)
        if depth >= need:
            return
        fill = geometry.segment_fraction(need / self.drum_radius)
        fewest = math.ceil(self.n_grains * fill / self.fill * (1 + 1e-9))  # fill grows as n_grains (this radius)
        fewest += fewest % 2 if self.bidisperse else 0
        raise ConfigError(
            f"n_grains = {self.n_grains}, fill = {self.fill:.3g}: too shallow a bed for a free surface (the angle of "
            f"repose): depth {depth / layer:.2g} d at the drum's centre (d the mean grain diameter, radius "
            f"{self.radius:.3g} m); a free surface needs at least {geometry.FREE_SURFACE_LAYERS:g} grain layer and a bed "
            f"spanning the central half of the drum ({geometry.FREE_SURFACE_DEPTH:.3f} drum_radius deep): fill >= "
            f"{fill:.3g}, i.e. n_grains >= {fewest} grains of this radius (or a smaller drum_radius)")

    @property
    def max_radius(self) -> float:
        """The largest distance from a grain's centre to its edge (a star: to its farthest tip sphere)."""
        largest = self.radius * (self.size_ratio if self.bidisperse else 1 + self.polydispersity)
        return largest * self.clump().reach if self.shape == "star" else largest

    @property
    def time_step_radius(self) -> float:
        """Radius of the sphere whose mass sets the time step (base.lmp.j2 `min_radius`): the smallest
        grain, or for stars the sphere of the smallest star's effective contact mass (driver/star.py)."""
        if self.shape != "star":
            return self.min_radius
        return self.min_radius * self.clump().contact_mass_fraction() ** (1 / 3)

    def clump(self):
        """The star clump of R_eq = 1 (driver/star.py), cached per (ratio, spikes)."""
        from .star import cached_clump

        return cached_clump(self.star_ratio, self.star_spikes)

    @property
    def min_radius(self) -> float:
        return self.radius * (1.0 if self.bidisperse else 1 - self.polydispersity)

    @property
    def omega(self) -> float:
        """rad/s"""
        return self.omega_rpm * 2 * math.pi / 60


def _check_star(p: "DrumParameters") -> None:
    """shape = star: a 2D drum of one kind of grain (tribo: patches on the clumps' spheres, charging
    only: docs/grain_shape.md, "Tribocharging")."""
    if p.dimension != 2:
        raise ValueError(f"shape = 'star': needs dimension = 2 (a monolayer), got dimension = {p.dimension}; "
                         "or shape = 'disk'")
    if p.bidisperse:
        raise ValueError("shape = 'star': bidisperse = true is not allowed (one star shape, radii R (1 +- "
                         "polydispersity)); or shape = 'disk'")
    if p.tribo and p.charging != "patch":
        raise ValueError(f"shape = 'star': charging = {p.charging!r} is not available for stars; use charging = "
                         "'patch' or shape = 'disk'")
    if p.tribo and p.coulomb:
        raise ValueError("shape = 'star': tribo = true needs coulomb = false (patch forces on the clumps' small "
                         "spheres blow the bed up, docs/grain_shape.md); or shape = 'disk'")


def parse_value(text: str) -> Any:
    """A --set value: YAML scalars (numbers, true/false, null); anything else stays a string."""
    from .safe_yaml import YamlError, load

    try:
        value = load(text)
    except YamlError:
        return text
    return value if isinstance(value, (int, float, bool, str)) or value is None else text


def parse_assignments(items: list[str]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for item in items:
        if "=" not in item:
            raise ConfigError(f"--set {item!r}: expected key=value, e.g. --set omega_rpm=20")
        key, _, value = item.partition("=")
        key, value = key.strip(), parse_value(value.strip())
        if key in out and out[key] != value:  # the first would be silently dropped
            raise ConfigError(f"--set {item!r}: {key} is already set to {out[key]!r} by an earlier --set; "
                              "give each parameter once")
        out[key] = value
    return out


def read_input_file(path: Path, what: str) -> str:
    """The text of a small input file (--config, a study file): a regular file of at most
    limits.MAX_INPUT_BYTES, UTF-8; ConfigError naming `what` otherwise."""
    path = Path(path)
    try:
        info = path.stat()
    except OSError:
        raise ConfigError(f"{what} {path}: no such file") from None
    import stat

    if not stat.S_ISREG(info.st_mode):
        raise ConfigError(f"{what} {path}: not a regular file")
    if info.st_size > limits.MAX_INPUT_BYTES:
        raise ConfigError(f"{what} {path}: {info.st_size:,} bytes, more than the limit of "
                          f"{limits.MAX_INPUT_BYTES:,} for a parameter file (driver/limits.py)")
    try:
        return path.read_text(encoding="utf-8")
    except UnicodeDecodeError as exc:
        raise ConfigError(f"{what} {path}: not UTF-8 text (byte {exc.start})") from None
    except OSError as exc:
        raise ConfigError(f"{what} {path}: cannot read it: {exc.strerror or exc}") from None


def load_file(path: Path) -> dict[str, Any]:
    """Parameters from a YAML (.yaml/.yml) or TOML (.toml) file: a flat table of key = value.
    YAML is read by safe_yaml (duplicate keys and alias bombs refused), as study files are."""
    path = Path(path)
    if path.suffix not in (".yaml", ".yml", ".toml"):
        raise ConfigError(f"--config {path}: must end in .yaml, .yml or .toml")
    text = read_input_file(path, "--config")
    if path.suffix == ".toml":
        import tomllib

        try:
            data = tomllib.loads(text)
        except (ValueError, RecursionError) as exc:  # TOMLDecodeError, huge integers, deep nesting
            raise ConfigError(f"--config {path}: cannot parse TOML: {str(exc)[:200]}".splitlines()[0]) from None
    else:
        from .safe_yaml import YamlError, load

        try:
            data = load(text) or {}
        except YamlError as exc:
            raise ConfigError(f"--config {path}:{exc.line}: {exc}") from None
    if not isinstance(data, dict):
        raise ConfigError(f"--config {path}: must be a flat table of parameter = value")
    nested = [str(k) for k, v in data.items() if isinstance(v, (dict, list))]
    if nested:
        raise ConfigError(f"--config {path}: {', '.join(nested)}: must be a single value (a number, word or "
                          "true/false), not a list or table; the file is a flat table of parameter = value")
    bad_keys = [k for k in data if not isinstance(k, str)]
    if bad_keys:
        raise ConfigError(f"--config {path}: parameter names are words, got {bad_keys[0]!r}")
    return data


def _shown(value: Any, width: int = 40) -> str:
    text = str(value).lower() if isinstance(value, bool) else repr(value)
    return text if len(text) <= width else text[: width - 3] + "..."


def describe_error(exc: ValidationError, schema: type[BaseModel]) -> str:
    """One line per problem: `name = value: what is allowed [unit]`."""
    lines = []
    for err in exc.errors():
        loc = ".".join(str(p) for p in err["loc"])
        value = err.get("input")
        if err["type"] == "extra_forbidden":
            names = ", ".join(sorted(schema.model_fields))
            shown = loc if len(loc) <= 40 else loc[:37] + "..."
            lines.append(f"unknown parameter {shown!r} for {schema.scenario}; allowed: {names}")
            continue
        if not loc:  # model-level validator
            lines.append(err["msg"].removeprefix("Value error, "))
            continue
        info = schema.model_fields.get(loc)
        unit = (info.json_schema_extra or {}).get("unit", "") if info else ""
        allowed = err["msg"].removeprefix("Input should be ").removeprefix("Value error, ")
        interval = range_text(info) if info is not None else ""
        if err["type"] == "int_parsing_size":  # more digits than Python converts (sys.get_int_max_str_digits)
            allowed = "an integer"
        if interval and err["type"] in ("finite_number", "float_type", "float_parsing", "int_type", "int_parsing",
                                        "int_parsing_size", "int_from_float"):
            allowed += f", in {interval}"
        lines.append(f"{loc} = {_shown(value)}: must be {allowed}" + (f" [{unit}]" if unit not in ("", "-") else ""))
    return "; ".join(lines)


G = TypeVar("G", bound="GrainParameters")


def build(schema: type[G], *layers: dict[str, Any]) -> G:
    """Merge parameter layers (later wins) and validate; ConfigError with a readable message."""
    merged: dict[str, Any] = {}
    for layer in layers:
        merged.update(layer)
    try:
        return schema(**merged)
    except ValidationError as exc:
        raise ConfigError(describe_error(exc, schema)) from None


def check_values(schema: type[BaseModel], values: dict[str, Any], where: str) -> None:
    """Each value of `values` that is a field of `schema` passes that field's validation (range,
    finiteness, type), and every other number is finite; ConfigError `where: name = value: ...`.
    For files the driver wrote (params.json), where the fields are resolved and not re-built."""
    from pydantic import TypeAdapter
    from typing import Annotated

    for name, value in values.items():
        info = schema.model_fields.get(name)
        if info is not None:
            adapter = TypeAdapter(Annotated[info.annotation, info], config=ConfigDict(allow_inf_nan=False))
            if isinstance(value, bool) and _numeric(info.annotation):
                raise ConfigError(f"{where}: {name} = {value!r}: must be a number in {range_text(info)}")
            try:
                adapter.validate_python(value)
            except ValidationError as exc:
                err = exc.errors()[0]
                allowed = err["msg"].removeprefix("Input should be ")
                raise ConfigError(f"{where}: {name} = {_shown(value)}: must be {allowed}") from None
        elif isinstance(value, float) and not math.isfinite(value):
            raise ConfigError(f"{where}: {name} = {value!r}: must be a finite number")


class RecoaterParameters(WallParameters, TriboParameters, GrainParameters):
    """Powder spreading by a hopper recoater, 2D (disks in x-y, gravity -y), docs/recoater.md.

    Lengths of the machine are in mean grain diameters d = 2R (the spec gives them so); the
    recoater speed is in m/s. `gap`, `speed` and `heap_grains` left null take the spec's values
    (L/10, L/4 per second) and a heap of `heap_factor` layers' worth of grains; `resolved()` fills them in.
    `wall` (WallParameters) charges the whole machine, blades, floor and banks, alike (needs tribo).
    """

    scenario: ClassVar[str] = "recoater"

    radius: float = field(0.0015, "m", "mean grain radius R (d = 2R: 3 mm glass beads, a scaled powder)",
                           ge=GRAIN_RADIUS_MIN, le=1)
    polydispersity: float = field(0.1, "-", "radii uniform in R (1 +- this)", ge=0, lt=0.5)
    length: float = field(300.0, "d", "container length L in grain diameters", gt=0, le=1e5)
    depth: float = field(15.0, "d", "container depth h in grain diameters (room for the lowered floor)",
                         gt=0, le=1e4)
    gap: float | None = field(None, "d", "distance between the two recoater walls (null = L/10)", gt=0,
                              le=1e5)
    layer_thickness: float = field(3.0, "d", "floor lowering per pass, the nominal layer thickness", gt=0,
                                   le=1e4)
    speed: float | None = field(None, "m/s", "recoater sweep speed, both ways (null = L/4 per second)",
                                ge=1e-6, le=100)
    n_layers: int = field(2, "-", "number of passes (forward and back), one layer each", ge=1, le=1000)
    heap_grains: int | None = field(None, "-", "grains in the recoater after each top-up (null = heap_factor layers)",
                                    ge=1, le=limits.MAX_GRAINS)
    heap_factor: float = field(1.2, "-", "heap size in nominal layers' worth of grains (when heap_grains is null)",
                              ge=1, le=100)
    fill_time: float = field(0.3, "s", "parked phase before each pass: top-up falls in, the floor goes down",
                             gt=0, le=1e4)
    lower_time: float = field(0.1, "s", "duration of the floor lowering, within fill_time", gt=0, le=1e4)
    rest_time: float = field(0.1, "s", "parked rest after each pass before the layer is measured", gt=0, le=1e4)
    dump_interval: float = field(0.2, "s", "time between saved frames of the movie dump", gt=0, le=1e5)
    thermo_interval: float = field(0.1, "s", "time between thermo lines in the log", gt=0, le=1e5)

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

    def inert(self) -> dict[str, str]:
        out = super().inert()
        if self.heap_grains is not None:
            _needs(out, ("heap_factor",), "heap_grains = null")
        return out

    def resolved(self) -> "RecoaterParameters":
        """A copy with gap, speed and heap_grains filled in; ConfigError if the grains or the box exceed the limits."""
        out = self.model_copy()
        if self.gap is None:
            object.__setattr__(out, "gap", self.length / 10)
        if self.speed is None:
            object.__setattr__(out, "speed", self.length * self.diameter / 4)
        heap = self.heap_grains if self.heap_grains is not None else self.heap_factor * self.layer_grains()
        # sizes before anything is allocated: all grains ever inserted (a heap per pass), the box in cells of d^2
        name, value = ("heap_grains", self.heap_grains) if self.heap_grains is not None else ("length", f"{self.length:g} d")
        limits.check(name, value, heap * (self.n_layers + 1), limits.MAX_GRAINS,
                     f"gives grains (a heap of {heap:,.0f} per pass, {self.n_layers} passes):")
        largest = 1 + self.polydispersity
        blade_top = heap * math.pi / 4 * (1 + self.polydispersity**2 / 3) / (0.35 * (out.gap - largest)) + 2
        cells = (self.length + 4 * out.gap + 40) * (self.depth + blade_top + 10)
        limits.check("length", f"{self.length:g} d (depth {self.depth:g} d, gap {out.gap:g} d)", cells,
                     limits.MAX_SITES, "gives a box of grain-sized cells:")
        if self.heap_grains is None:
            object.__setattr__(out, "heap_grains", math.ceil(heap))
        return out


class TubeParameters(WallParameters, TriboParameters, GrainParameters):
    """Closed inclined tube, docs/tube.md: grains dropped at the upper end slide and roll down,
    charging against the tube wall (docs/model.md, "Charged walls"; fix tribo/wall); axis along x, lower end
    cap at x = 0, upper cap at x = L, gravity tilted by `angle` from the horizontal."""

    scenario: ClassVar[str] = "tube"

    tribo: bool = field(True, "-", "tribocharging of the grains (the model of `charging`)")
    p: float = field(0.0, "-", "donor density of the grain patches", ge=0, le=1)
    p_D: float = field(1.0, "-", "donor density of the tube wall patches", ge=0, le=1)
    wall: Literal["grounded", "insulating"] = field(
        "grounded", "-", "grounded metal tube (image charges) or insulating tube (wall patches keep charge)")
    angle: float = field(30.0, "deg", "tilt of the tube axis from the horizontal", ge=0, le=90)
    tube_radius: float = field(0.005, "m", "inner radius R_d of the tube", ge=CONTAINER_MIN, le=1)
    length_factor: float = field(1.0, "-", "tube length L / L_0, L_0 = 10 R_d", gt=0, le=1e4)
    n_grains: int = field(150, "-", "number of grains dropped at the upper end", ge=1,
                          le=limits.MAX_GRAINS)
    radius: float = field(0.001, "m", "grain radius R (mono-disperse)", ge=GRAIN_RADIUS_MIN, le=1)
    cup_length: float = field(8.0, "R", "the 'Faraday cup': grains within this distance of the lower end cap",
                               gt=0, le=1e4)
    time_limit: float = field(2.0, "s", "longest simulated time (the run stops earlier once all grains rest)",
                               gt=0, le=1e5)
    rest_speed: float = field(0.005, "m/s", "grains rest when their RMS speed stays below this", gt=0, le=100)
    rest_window: float = field(0.05, "s", "the RMS speed is averaged over this time", gt=0, le=1e4)
    dump_interval: float = field(0.02, "s", "time between saved frames (<= time_limit)", gt=0, le=1e5)
    thermo_interval: float = field(0.01, "s", "time between thermo lines and charge records (<= time_limit)",
                                   gt=0, le=1e5)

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
        # sizes before anything is allocated: the cross-section and the whole box in grain-sized cells
        d = 2 * self.radius
        section = (2.04 * self.tube_radius / d) ** 2
        limits.check("tube_radius", f"{self.tube_radius} m with grains of radius {self.radius} m", 8 * section,
                     limits.MAX_SITES, "gives grain-sized cells in 8 layers of the cross-section:",
                     "a thinner tube or larger grains")
        limits.check("length_factor", f"{self.length_factor} (L = {self.length:.4g} m)", section * (self.length / d + 4),
                     limits.MAX_SITES, "gives a box of grain-sized cells:", "a shorter tube or larger grains")
        zone = self.drop_zone()
        room = self.length - self.cup_length * self.radius
        if zone > room:
            raise ConfigError(
                f"length_factor = {self.length_factor}: the tube (L = {self.length:.4g} m) is too short for "
                f"{self.n_grains} grains: they need {zone:.4g} m at the upper end above the cup "
                f"({self.cup_length:g} R), i.e. length_factor >= "
                f"{(zone + self.cup_length * self.radius) / (10 * self.tube_radius):.3g}")
        limits.check_wall_patches(self, 2 * math.pi * self.tube_radius * (self.length + self.tube_radius))
        return self.model_copy()
