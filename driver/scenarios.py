"""The scenarios the driver knows: schema, presets, deck template, initial grains and analysis of each.

A scenario's code is a module (driver/drum.py, driver/recoater.py, driver/tube.py) that satisfies
`ScenarioModule`: a reader (and a type checker) follows a parameter from the command line
(`Scenario.resolve` -> the schema `P`) through `derived(params)` and `context(params)` to the deck
`TEMPLATE`, and from the run folder to `analyze(folder)`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Generic, Protocol, TypeVar

from . import drum, recoater, tube
from .config import ConfigError, DrumParameters, GrainParameters, RecoaterParameters, TubeParameters, value_range

P = TypeVar("P", bound=GrainParameters)
P_contra = TypeVar("P_contra", bound=GrainParameters, contravariant=True)


class ScenarioModule(Protocol[P_contra]):
    """What the driver needs of a scenario's module; `P_contra` is the scenario's parameter schema."""

    TEMPLATE: str   # the Jinja deck template, in templates/
    DECK_NAME: str  # the rendered deck's file name in the run folder
    DUMP_FILE: str  # the main dump, which the analysis needs

    def derived(self, params: P_contra) -> dict[str, Any]:
        """Quantities the deck and the analysis share (steps, time step, counts), from the parameters."""
        ...

    def context(self, params: P_contra) -> dict[str, Any]:
        """The template's context: every value the deck uses."""
        ...

    def write_initial_grains(self, params: P_contra, folder: Path) -> Path:
        """Write the initial grains (a LAMMPS data file) into the run folder; its path."""
        ...

    def analyze(self, folder: Path) -> dict[str, Any]:
        """Analyse a finished run folder (summary + plots); the summary."""
        ...


@dataclass(frozen=True)
class Scenario(Generic[P]):
    name: str
    summary: str
    schema: type[P]
    module: ScenarioModule[P]
    presets: dict[str, dict[str, Any]] = field(default_factory=dict)
    default_preset: str | None = None
    # the keys its analysis writes to summary.json (the results columns of a study's table), as
    # names or fnmatch patterns (Q_by_type.*: a dict's entries); a study's plots are checked
    # against them (and the parameters) before anything runs
    results: tuple[str, ...] = ()

    def is_result(self, name: str) -> bool:
        from fnmatch import fnmatchcase

        return any(fnmatchcase(name, pattern) for pattern in self.results)

    def analyze(self, folder: Path) -> dict[str, Any]:
        return self.module.analyze(Path(folder))

    def preset(self, name: str | None) -> dict[str, Any]:
        """The preset's values; None means the default preset (an empty name is refused, not defaulted)."""
        name = self.default_preset if name is None else name
        if name is None:
            return {}
        if name not in self.presets:
            raise ConfigError(f"--preset {name!r}: unknown for {self.name}; allowed: {', '.join(self.presets)}"
                              " (or 'none' for the plain defaults)")
        return dict(self.presets[name])

    def resolve(self, *layers: dict[str, Any], analysis: bool = True) -> P:
        """Validated, resolved parameters of one run from its layers (later wins), checked against the
        size limits of driver/limits.py and (when the run is to be analysed) for settings that cannot
        give a result; ConfigError else. The one validation path of the command line and of studies."""
        from .config import build

        from .tribo import check_coulomb

        params = build(self.schema, *layers).resolved()
        check_run(self, params, analysis=analysis)
        check_coulomb(params)  # the Coulomb keywords the deck will carry, as the styles parse them
        return params

    def deck_path(self, folder: Path) -> Path:
        return Path(folder) / self.module.DECK_NAME


DRUM_PRESETS: dict[str, dict[str, Any]] = {
    # README.md "The rotating drum", 2D cohesion studies: R_d = 50 R, 1000 grains (radius +-5 %), half-filled, 30 rpm
    "cohesion2d": dict(dimension=2, drum_radius=0.05, radius=0.001, n_grains=1000, fill=None, polydispersity=0.05,
                       omega_rpm=30.0, mu=0.6, bond=2.0),
    # the same drum without cohesion, the reference of the cohesion2d runs
    "granular2d": dict(dimension=2, drum_radius=0.05, radius=0.001, n_grains=1000, fill=None, polydispersity=0.05,
                       omega_rpm=30.0, mu=0.6, bond=0.0),
    # README.md "The rotating drum", 3D tribocharging: 100 identical grains (d = 4 mm), 8 patches,
    # R_d = 5 d, W = 10/3 d, omega = 2 pi rad/s, dq = 4e-11 C, q_max = 4e-10 C, p = 0.5
    "tribo-mono": dict(dimension=3, drum_radius=0.02, width=0.04 / 3, n_grains=100, radius=0.002, fill=None,
                       polydispersity=0.0, omega_rpm=60.0, bond=0.0, ends="periodic", tribo=True, p=0.5,
                       n_patches=8, dq=4e-11, q_max=4e-10, settle_time=0.3, run_time=6.0, transient_time=1.0,
                       dump_interval=0.05, thermo_interval=0.05),
    # bi-disperse: equal numbers of small and large grains, R_L/R_S = 2, 8 and 32 patches, p = 0.3
    "tribo-bi": dict(dimension=3, drum_radius=0.02, width=0.021, n_grains=60, radius=0.0015, fill=None,
                     polydispersity=0.0, bidisperse=True, size_ratio=2.0, omega_rpm=60.0, bond=0.0, ends="periodic",
                     tribo=True, p=0.3, n_patches=8, dq=4e-11, q_max=4e-10, settle_time=0.3, run_time=6.0,
                     transient_time=1.0, dump_interval=0.05, thermo_interval=0.05),
    # charged flow: 800 grains, 8 patches, half-filled (R from the fill), 30 rpm, q_max = 0.18 nC, p = 0.5
    "tribo-flow": dict(dimension=3, drum_radius=0.02, width=0.01, n_grains=800, radius=None, fill=0.5,
                       polydispersity=0.05, omega_rpm=30.0, bond=0.0, ends="periodic", tribo=True, p=0.5,
                       n_patches=8, dq=1.8e-11, q_max=1.8e-10, settle_time=0.4, run_time=12.0, transient_time=6.0,
                       dump_interval=0.02, thermo_interval=0.05),
    # 3D drum, periodic along its axis, half-filled with 2000 grains, no cohesion
    "granular3d": dict(dimension=3, drum_radius=0.025, width=0.01, n_grains=2000, radius=None, fill=0.5,
                       polydispersity=0.05, omega_rpm=30.0, bond=0.0, ends="periodic"),
}

# tribo-mono's drum with a charged wall (docs/model.md, "Charged walls"): grains p = 0.3, wall patches p_D = 0.7,
# insulating (--set wall=grounded for a metal drum): the grains end negative, the wall positive
DRUM_PRESETS["tribo-wall"] = dict(DRUM_PRESETS["tribo-mono"], p=0.3, p_D=0.7, wall="insulating")
# the same drum with the condenser model (docs/model.md, "Condenser model"): glass-like grains of work function
# 4.5 eV against an insulating wall of 5.0 eV: each grain tends to q = R (phi_w - phi) / (e k_e) > 0
DRUM_PRESETS["condenser-wall"] = dict(DRUM_PRESETS["tribo-mono"], charging="condenser", work_function=4.5,
                                      wall_work_function=5.0, wall="insulating")
# tribo-bi's bed with the trapped-electron model (docs/model.md, "Trapped-electron model"): one material,
# rho_H = 1e6 per m^2; once the small grains' reservoirs are empty the small end negative, the large positive
DRUM_PRESETS["trapped-bi"] = dict(DRUM_PRESETS["tribo-bi"], charging="trapped", rho_H=1e6, e_q=4e-11)

RECOATER_PRESETS: dict[str, dict[str, Any]] = {
    # docs/recoater.md, "Geometry": L = 300 d, h = 15 d, gap L/10, L/4 per second, layers of 3 d;
    # a mildly cohesive powder
    "cohesive": dict(length=300.0, depth=15.0, layer_thickness=3.0, bond=1.0),
    # the same machine with a free-flowing powder (no cohesion)
    "free": dict(length=300.0, depth=15.0, layer_thickness=3.0, bond=0.0),
    # the free-flowing powder tribocharged by a charged machine (docs/recoater.md "Charging"): grains
    # p = 0.3, blades, floor and banks of one insulating material p_D = 0.7 (the drum's tribo-wall
    # pair): the grains charge negative, the walls keep the opposite charge (--set wall=grounded: metal)
    "tribo": dict(length=300.0, depth=15.0, layer_thickness=3.0, bond=0.0, tribo=True, p=0.3, p_D=0.7,
                  wall="insulating"),
}

TUBE_PRESETS: dict[str, dict[str, Any]] = {
    # docs/tube.md defaults: p = 0, p_D = 1 (all transfers grain-tube), grounded metal tube
    "grounded": dict(p=0.0, p_D=1.0, wall="grounded"),
    # the same tube made of an insulator: its patches keep their charge
    "insulating": dict(p=0.0, p_D=1.0, wall="insulating"),
}

# summary.json keys of each scenario's analysis (analysis/summary.py, charge.py, charge_models.py,
# regime.py, shape.py, wall.py; recoater.py, recoater_charge.py; tube.py): keep in step with them
PROVENANCE_RESULTS = ("edited_in_deck", "parameters_from")  # analysis/deck_values.py provenance
CHARGE_RESULTS = (
    "charging", "charging_parameter", "Q_transferred", "Q_net", "Q_by_type", "Q_by_type.*", "Q_net_type*",
    "saturation_time", "saturated", "Q_transferred_theory", "Q_transferred_over_theory", "Q_transferred_bound",
    "n_transfers", "n_transfers_grain_grain", "n_transfers_grain_wall", "grain_charge_std", "grain_charge_max_abs",
    "patch_sign_violations", "patch_charge_max_abs", "body_charge_*", "n_bodies", "coulomb_every",
    "coulomb_force_change_*", "coulomb_torque_change_*",
)
DRUM_RESULTS = (
    "theta", "theta_top", "theta_bottom", "delta_theta", "sigma_mean", "n_sigma_bins", "sigma_coverage_min",
    "froude", "bond", "n_frames", "first_step", "last_step", "interface_slope", "interface_intercept_m",
    "velocity_cells", "dimension", "drum_radius", "radius", "omega", "omega_rpm", "n_grains",
    "shape", "star_ratio", "star_spikes", "circularity", "clump_circularity", "theta_centres", "sigma_mean_centres",
    "dilatancy", "dilatancy_std", "packing_fraction_rest", "bed_area_rest", "bed_area_moving", "rest_step",
    "flow_regime", "theta_valid", "regime_*", "missing", "missing.*",
    "Q_net_grains", "Q_net_wall", "Q_net_wall_*", "transfers_grain_wall", "transfers_grain_wall_*",
    *CHARGE_RESULTS, *PROVENANCE_RESULTS,
)
RECOATER_RESULTS = (
    "sigma_star", "sigma_mean", "sigma_m", "packing_fraction", "packing_mean", "packing_fraction_final",
    "mean_height_m", "empty_bins", "n_bins", "n_layers", "steps", "bond", "radius", "container_length", "layer_m",
    "speed", "gap", "layer_thickness", "wall",
    "Q_abs_*", "Q_net_*", "Q_blades", "Q_deleted", "Q_ground", "Q_machine", "Q_walls", "charge_balance_*",
    "charge_final_step", "charged_wall_patches", "grains_by_layer", "grains_final", "n_deleted", "transfers_by_wall",
    "transfers_grain_grain", "transfers_grain_wall", "trapped",
    *CHARGE_RESULTS, *PROVENANCE_RESULTS,
)
TUBE_RESULTS = (
    "scenario", "n_grains", "angle", "length_factor", "tube_length", "wall", "p", "p_D", "Q_all", "Q_cup", "n_cup",
    "n_stuck", "n_elsewhere", "Q_mean_per_grain", "Q_wall", "transfers_grain_wall", "transfers_grain_grain",
    "run_time", "halted", "wall_time", "tribo",
    *CHARGE_RESULTS, *PROVENANCE_RESULTS,
)

SCENARIOS: dict[str, Scenario[Any]] = {
    "drum": Scenario(
        name="drum",
        summary="rotating drum, 2D or 3D: flow, angle of repose, interface fluctuations, velocity profile",
        schema=DrumParameters,
        module=drum,
        presets=DRUM_PRESETS,
        default_preset="tribo-mono",
        results=DRUM_RESULTS,
    ),
    "recoater": Scenario(
        name="recoater",
        summary="2D powder spreading: layer-by-layer surface roughness sigma*/R and packing vs cohesion",
        schema=RecoaterParameters,
        module=recoater,
        presets=RECOATER_PRESETS,
        default_preset="cohesive",
        results=RECOATER_RESULTS,
    ),
    "tube": Scenario(
        name="tube",
        summary="closed inclined tube: grains dropped at the upper end charge against the (grounded) wall",
        schema=TubeParameters,
        module=tube,
        presets=TUBE_PRESETS,
        default_preset="grounded",
        results=TUBE_RESULTS,
    ),
}


def check_durations(params: Any, dt: float) -> None:
    """ConfigError unless every duration (a field in seconds) is 0 or at least one time step: the deck
    counts phases and intervals in whole steps, so a shorter one would silently become 1 step (or 0)."""
    for name, info in type(params).model_fields.items():
        value = getattr(params, name)
        if (info.json_schema_extra or {}).get("unit") == "s" and isinstance(value, (int, float)) and 0 < value < dt:
            allowed = "0 or " if _allows_zero(info) else ""
            raise ConfigError(f"{name} = {value:g} s: shorter than one time step; must be {allowed}>= "
                              f"{_rounded_up(dt):g} s (dt = {dt:.5g} s, from the grains' stiffness and mass and "
                              "steps_per_contact)")


def _rounded_up(x: float, digits: int = 3) -> float:
    """x rounded up to `digits` significant digits: a bound the user can type and that holds."""
    scale = 10.0 ** (math.floor(math.log10(x)) - digits + 1)
    return float(f"{math.ceil(x / scale) * scale:.{digits}g}")


def _allows_zero(info) -> bool:
    lower, _ = value_range(info)
    return lower is None or lower[0] < 0 or (lower[0] == 0 and lower[1])


def longest_phase(scenario: str, derived: dict[str, Any]) -> tuple[str, str]:
    """(parameter, how to shorten it) of the phase with the most time steps: the one a too long run
    should change (a recoater's passes are few; their fill, strokes or rest make the steps)."""
    if scenario == "tube":
        return "time_limit", "a shorter time_limit"
    if scenario == "drum":
        if derived["settle_steps"] > derived["run_steps"]:
            return "settle_time", "a shorter settle_time"
        return "run_time", "a shorter run_time"
    phases = {"fill_time": derived["fill_steps"], "speed": 2 * derived["stroke_steps"],
              "rest_time": derived["rest_steps"]}
    name = max(phases, key=phases.__getitem__)
    return name, ("a faster speed" if name == "speed" else f"a shorter {name}") + " or fewer n_layers"


def run_counts(scenario: Scenario[Any], params: Any, derived: dict[str, Any]) -> tuple[float, int]:
    """(grains, time steps) of a resolved run as the limits count them: every sphere LAMMPS holds
    (star clumps, every top-up of the recoater), the settling included."""
    steps = derived.get("settle_steps", 0) + derived["run_steps"]
    grains = derived.get("n_grains", getattr(params, "n_grains", 0)) or 0
    if scenario.name == "recoater":
        grains *= params.n_layers + 1  # every pass tops the heap up again
    grains *= derived.get("spheres_per_grain", 1)  # star clumps: LAMMPS holds every sphere (driver/star.py)
    return grains, steps


def check_run(scenario: Scenario[Any], params: Any, analysis: bool = True) -> None:
    """Arithmetic checks of a resolved run before anything is written: step, frame and grain counts
    within driver/limits.py, and what the analysis needs: the schema's check_analysable (a drum bed
    deep enough for a free surface), at least one thermo record, and (drum) at least one dump frame
    in the part of the run the analysis uses."""
    from .limits import MAX_PATCHES_PER_GRAIN, check, check_run_size, patch_work_scale
    from .tribo import has_patch_forces, patch_counts

    d = scenario.module.derived(params)
    check_durations(params, d["dt"])
    grains, total = run_counts(scenario, params, d)
    patches = 0.0
    if getattr(params, "tribo", False) and params.charging == "patch":
        largest = max(patch_counts(params).values())
        check("n_patches", params.n_patches, largest, MAX_PATCHES_PER_GRAIN,
              "gives a grain patches:" if largest == params.n_patches else
              f"with size_ratio = {params.size_ratio:g} gives the large grains patches:")
        patches = params.n_patches * (params.size_ratio**2 if getattr(params, "bidisperse", False) else 1.0)
    patch_scale = patch_work_scale(params) if has_patch_forces(params) else 0.0
    duration, shorten = longest_phase(scenario.name, d)
    grains_name = "heap_grains" if scenario.name == "recoater" else "n_grains"
    check_run_size(params, grains=grains, grains_name=grains_name, steps=total, duration_name=duration,
                   shorten=shorten, frames=total / d["dump_every"] + 1, thermo_lines=total / d["thermo_every"] + 1,
                   patches_per_grain=patches, patch_scale=patch_scale)
    if not analysis:
        return
    params.check_analysable()
    if d["thermo_every"] > total:
        raise ConfigError(f"thermo_interval = {params.thermo_interval}: longer than the whole run "
                          f"({total * d['dt']:.4g} s), so it records nothing; must be shorter")
    if scenario.name == "tube" and d["dump_every"] > total:
        raise ConfigError(f"dump_interval = {params.dump_interval}: longer than the whole run "
                          f"({total * d['dt']:.4g} s), so the dump holds the first frame only; must be <= time_limit "
                          f"= {params.time_limit} s")
    if "analysis_start_step" in d:  # frames at multiples of dump_every; the analysis reads [start, end]
        start, end, every = d["analysis_start_step"], total, d["dump_every"]
        frames = end // every - -(-start // every) + 1
        if frames < 1:
            window = (end - start) * d["dt"]
            raise ConfigError(f"dump_interval = {params.dump_interval}: gives no dump frame in the analysed part of "
                              f"the run (transient_time = {params.transient_time} s to run_time = {params.run_time} s); "
                              f"must be <= {window:.4g} s")
