"""Charge statistics of a tribocharged run (README.md "The rotating drum" and "Analysis";
docs/model.md, "Patch model" and "Saturation charge").

Inputs in a run folder (written by the deck when `tribo` is on):
- charge.dat: `fix ave/time` of the fix tribo/patch global vector, one row per thermo interval:
  step, |Q|, net Q, transfers (cumulative), contacts, net Q per type, |Q| per type;
- dump.lammpstrj: per-frame grain net charge in the `q` column (atom_style hybrid sphere charge);
- patches.lammpstrj: the final patch state, `id type radius x y z f_tribo[*]` = net charge,
  quaternion (w x y z), patch count, patch key, patch charges.

The patches themselves are not stored: `PatchState` regenerates each grain's generators and
donor flags from (seed, patch key, patch count), the key read from the fix's per-atom key column
(docs/model.md, "Patch keys"), with the plugin's own physics library, exactly as fix tribo/patch
does, and turns them with the dumped quaternion.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from pathlib import Path

import MDAnalysis as mda
import numpy as np
import pandas as pd
from MDAnalysis.analysis.base import AnalysisBase, Results

from .columns import patch_log_columns
from .dump import DrumDumpReader

CHARGE_FILE = "charge.dat"
MULTIRATE_FILE = "coulomb_multirate.dat"
PATCH_FILE = "patches.lammpstrj"
SATURATED_FRACTION = 0.95  # saturation time: |Q| first reaches this fraction of its final value


def n_types(params: dict) -> int:
    return 2 if params.get("bidisperse") else 1


def patch_counts(params: dict) -> dict[int, int]:
    """Patches per atom type: the deck's own counts (n_patches, n_patches_2 of deck_values.json),
    else the rule of driver.tribo.patch_counts from the resolved parameters."""
    counts = {1: int(params["n_patches"])}
    if params.get("bidisperse"):
        if "n_patches_2" in params:
            counts[2] = int(params["n_patches_2"])
        else:
            x = params["n_patches"] * params["size_ratio"] ** 2
            counts[2] = max(1, int(np.floor(x + 0.5)))  # LAMMPS' round(), as the deck
    return counts


def patch_seed(params: dict) -> int:
    """The seed of the grain patches: the deck's patch_seed, else the run's seed."""
    return int(params.get("patch_seed", params["seed"]))


def read_charge_log(run_dir: Path, params: dict) -> pd.DataFrame:
    """charge.dat as a table with named columns and the simulated time (s)."""
    path = Path(run_dir) / CHARGE_FILE
    if not path.is_file():
        raise FileNotFoundError(f"no {CHARGE_FILE} in {run_dir} (was the run made with tribo = true?)")
    table = pd.read_csv(path, sep=r"\s+", comment="#", header=None)
    table.columns = patch_log_columns(table.shape[1])  # the fix's vector: 4 + 2 x (number of atom types)
    table["time"] = table["step"] * float(params["dt"])
    return table


def grain_grain_transfers(log: pd.DataFrame) -> pd.Series:
    """The cumulative grain-grain transfers of a charge.dat table (a log of a run made before the
    fixes counted grain-wall transfers apart has only `transfers`, grain-grain then)."""
    return log["transfers_grain_grain"] if "transfers_grain_grain" in log else log["transfers"]


def transfer_summary(log: pd.DataFrame) -> dict:
    """summary.json's transfer counts at the last record: n_transfers (all kinds), and apart
    n_transfers_grain_grain and n_transfers_grain_wall (None for a log without them)."""
    last = log.iloc[-1]
    apart = "transfers_grain_wall" in log
    return {"n_transfers": int(last["transfers"]),
            "n_transfers_grain_grain": int(last["transfers_grain_grain"]) if apart else None,
            "n_transfers_grain_wall": int(last["transfers_grain_wall"]) if apart else None}


def saturation_time(time: np.ndarray, q_abs: np.ndarray, fraction: float = SATURATED_FRACTION) -> float:
    """First time |Q| reaches `fraction` of its final value (nan when no charge moved)."""
    if q_abs.size == 0 or q_abs[-1] <= 0:
        return float("nan")
    return float(time[np.argmax(q_abs >= fraction * q_abs[-1])])


def is_saturated(time: np.ndarray, q_abs: np.ndarray, tail: float = 0.2, tolerance: float = 0.02) -> bool:
    """|Q| changed by less than `tolerance` (relative) over the last `tail` of the run."""
    if q_abs.size < 3 or q_abs[-1] <= 0:
        return False
    start = time[-1] - tail * (time[-1] - time[0])
    q_then = q_abs[np.searchsorted(time, start)]
    return bool((q_abs[-1] - q_then) <= tolerance * q_abs[-1])


@dataclass
class Patches:
    """World-frame patches of every grain of one frame (rows: grains x patches, padded)."""

    ids: np.ndarray        # (N,)
    types: np.ndarray      # (N,)
    centres: np.ndarray    # (N, 3)
    radii: np.ndarray      # (N,)
    net: np.ndarray        # (N,) grain net charge
    positions: np.ndarray  # (N, n_max, 3) patch generator points on the surfaces (nan-padded)
    charges: np.ndarray    # (N, n_max) (nan-padded)
    donor: np.ndarray      # (N, n_max) bool
    bodies: np.ndarray | None = None  # (N,) molecule ID of each sphere's clump (star runs), else None


def rotate(quaternions: np.ndarray, vectors: np.ndarray) -> np.ndarray:
    """Rotate (N, k, 3) body vectors by (N, 4) unit quaternions (w, x, y, z)."""
    w = quaternions[:, None, 0:1]
    u = quaternions[:, None, 1:4]
    t = 2.0 * np.cross(u, vectors)
    return vectors + w * t + np.cross(u, t)


class PatchState(AnalysisBase):
    """The patches of the final frame of patches.lammpstrj, in the world frame.

    results.patches: a `Patches`; results.sign_violations: patches whose charge has the wrong
    sign for their kind (donors must be >= 0, acceptors <= 0; docs/model.md, "Invariants").
    """

    def __init__(self, universe: mda.Universe, params: dict, **kwargs):
        super().__init__(universe.trajectory, **kwargs)
        self.universe = universe
        self.params = params
        self.counts = patch_counts(params)

    def _prepare(self):
        self.results = Results()

    def _single_frame(self):
        ts = self._ts
        atoms = self.universe.atoms
        positions = ts.positions.astype(float)
        columns = {"id": atoms.ids, "type": atoms.types.astype(int), "x": positions[:, 0], "y": positions[:, 1],
                   "z": positions[:, 2], **ts.data}
        self.results.patches = patches_of_frame(columns, self.params)
        self.results.sign_violations = sign_violations(self.results.patches)

    def _conclude(self):
        pass


def sign_violations(patches: Patches) -> int:
    """Patches whose charge has the wrong sign for their kind (donors >= 0, acceptors <= 0)."""
    wrong = np.where(patches.donor, patches.charges < 0, patches.charges > 0) & np.isfinite(patches.charges)
    return int(wrong.sum())


def patches_of_frame(columns, params: dict, cache: dict | None = None) -> Patches:
    """The world-frame patches of one frame of a dump that has fix tribo/patch's per-atom columns
    (`f_tribo[k]`, layout from the C++ via output_columns()): each grain's generators and donor
    flags regenerated from (seed, patch key, patch count) exactly as the fix makes them, turned by
    the grain's quaternion. `cache` (a dict kept across the frames of one run) saves regenerating
    a grain whose key is unchanged. `columns` maps id, type, radius, x, y, z, f_tribo[k] to arrays."""
    from lammps_plugins.patch_physics import generate, output_columns

    cache = {} if cache is None else cache
    counts = patch_counts(params)
    n_max = max(counts.values())
    layout = output_columns()
    col = lambda k: np.asarray(columns[f"f_tribo[{k + 1}]"], dtype=float)  # noqa: E731  (0-based k)
    quats = np.column_stack([col(k) for k in range(layout.quat.start, layout.quat.stop)])
    charges = np.column_stack([col(layout.patch0 + k) for k in range(n_max)])
    keys = col(layout.patch_key).astype(np.int64)
    ids, types = np.asarray(columns["id"]).astype(np.int64), np.asarray(columns["type"]).astype(int)
    gens = np.full((len(ids), n_max, 3), np.nan)
    donor = np.zeros((len(ids), n_max), dtype=bool)
    seed, p, dim = patch_seed(params), float(params["p"]), int(params["dimension"])
    for row, (tag, key, typ) in enumerate(zip(ids, keys, types)):
        n = counts[int(typ)]
        if (key, n) not in cache:
            status, g, d = generate(seed, int(key), n, dim=dim, d0_factor=float(params["d0_factor"]), p=p)
            if status != 0:
                raise RuntimeError(f"patch regeneration failed for grain {tag} (key {key}, status {status})")
            cache[key, n] = (g, d.astype(bool))
        gens[row, :n], donor[row, :n] = cache[key, n]
        charges[row, n:] = np.nan
    radii = np.asarray(columns["radius"], dtype=float)
    centres = np.column_stack([np.asarray(columns[c], dtype=float) for c in ("x", "y", "z")])
    positions = centres[:, None, :] + radii[:, None, None] * rotate(quats, np.nan_to_num(gens))
    positions[np.isnan(gens)] = np.nan
    bodies = np.asarray(columns["mol"]).astype(np.int64) if "mol" in columns else None
    return Patches(ids=ids, types=types, centres=centres, radii=radii, net=col(layout.net_charge),
                   positions=positions, charges=charges, donor=donor, bodies=bodies)


def body_charges(patches: Patches) -> np.ndarray:
    """The net charge of each clump (the sum over its spheres), bodies in ascending molecule ID."""
    _, index = np.unique(patches.bodies, return_inverse=True)
    return np.bincount(index, weights=patches.net)


def body_summary(patches: Patches) -> dict:
    """Per-body charge statistics of a star run (docs/grain_shape.md, "Tribocharging"); empty
    without clumps."""
    if patches.bodies is None:
        return {}
    q = body_charges(patches)
    return {"n_bodies": int(len(q)), "body_charge_mean": float(np.mean(q)), "body_charge_std": float(np.std(q)),
            "body_charge_max_abs": float(np.max(np.abs(q))), "body_charge_sum": float(np.sum(q))}


def open_patches(run_dir: Path, params: dict) -> mda.Universe:
    path = Path(run_dir) / PATCH_FILE
    if not path.is_file():
        raise FileNotFoundError(f"no {PATCH_FILE} in {run_dir}")
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message="Guessed all Masses")
        # DrumDumpReader keeps the simulation's coordinates (the stock reader shifts the box corner to 0)
        return mda.Universe(str(path), topology_format="LAMMPSDUMP", format=DrumDumpReader, additional_columns=True,
                            convert_units=False, dt=float(params["dt"]))


def theory_saturation(params: dict, types: np.ndarray) -> float:
    """|Q|_inf = q_max (total patches) 2 min(p, 1-p), docs/model.md, "Saturation charge"."""
    counts = patch_counts(params)
    total = sum(counts[int(t)] for t in types)
    p = float(params["p"])
    return float(params["q_max"]) * total * 2 * min(p, 1 - p)


def charge_summary(params: dict, log: pd.DataFrame, state: PatchState) -> dict:
    patches = state.results.patches
    time, q_abs = log["time"].to_numpy(), log["Q_abs"].to_numpy()
    theory = theory_saturation(params, patches.types)
    by_type = {str(t): float(log[f"Q_net_type{t}"].iloc[-1]) for t in range(1, n_types(params) + 1)}
    return {
        "Q_transferred": float(q_abs[-1]),
        "Q_net": float(log["Q_net"].iloc[-1]),
        "Q_by_type": by_type,
        "saturation_time": saturation_time(time, q_abs),
        "saturated": is_saturated(time, q_abs),
        "Q_transferred_theory": theory,
        "Q_transferred_over_theory": float(q_abs[-1] / theory) if theory > 0 else None,
        **transfer_summary(log),
        "grain_charge_std": float(np.std(patches.net)),
        "grain_charge_max_abs": float(np.max(np.abs(patches.net))),
        "patch_sign_violations": state.results.sign_violations,
        "patch_charge_max_abs": float(np.nanmax(np.abs(patches.charges))),
        **body_summary(patches),
    }


# the columns of MULTIRATE_FILE after the step (pair coul/patch's vector, docs/pair_coul_patch.md);
# folders written before 2026-12-17 have the first two only
MULTIRATE_COLUMNS = {"last": "coulomb_force_change_last", "mean": "coulomb_force_change_mean",
                     "torque_mean": "coulomb_torque_change_mean", "force_max_mean": "coulomb_force_change_max_mean",
                     "torque_max_mean": "coulomb_torque_change_max_mean"}


def multirate_summary(run_dir: Path, params: dict) -> dict:
    """The error of the multi-rate patch forces (coulomb_every = K > 1): the change of the grains'
    patch forces and torques between refreshes (RMS over grains and largest grain, relative to
    their RMS), the force's at the last refresh and all as means since the last `run` command
    started (the runner's last chunk; the pair style resets them at every `run`;
    docs/pair_coul_patch.md, "Multi-rate update"); empty for K = 1."""
    if int(params.get("coulomb_every", 1)) <= 1 or not params.get("coulomb", True) or not params.get("tribo", True):
        return {}
    path = Path(run_dir) / MULTIRATE_FILE
    out = {"coulomb_every": int(params["coulomb_every"])}
    if not path.is_file():  # K raised by hand in a deck rendered for K = 1: the deck has no error output
        return {**out, **{key: None for key in MULTIRATE_COLUMNS.values()}}
    table = pd.read_csv(path, sep=r"\s+", comment="#", header=None, names=["step", *MULTIRATE_COLUMNS])
    for column, key in MULTIRATE_COLUMNS.items():
        value = table[column].iloc[-1]
        if not pd.isna(value):
            out[key] = float(value)
    return out


def analyze_charge(run_dir: Path, params: dict) -> tuple[dict, dict]:
    """(summary entries, figures) of the charge analysis of a run folder."""
    from . import charge_plots

    log = read_charge_log(run_dir, params)
    state = PatchState(open_patches(run_dir, params), params).run()
    summary = charge_summary(params, log, state)
    summary.update(multirate_summary(run_dir, params))
    figures = {
        "charge_time.png": charge_plots.charge_vs_time(log, params, summary),
        "charge_histogram.png": charge_plots.grain_charge_histogram(state.results.patches, params),
        "patches.png": charge_plots.patch_snapshot(state.results.patches, params),
    }
    return summary, figures
