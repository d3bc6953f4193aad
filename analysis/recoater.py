"""Analyse one recoater run: top-surface roughness and packing of every layer (docs/recoater.md).

Inputs (a run folder, see driver/recoater.py): DIR/params.json and DIR/layer_<k>.lammpstrj, one
`write_dump` frame of the whole system after pass k (columns id type radius x y z ...; SI units).
Grains are topped up between passes and overflow is deleted, so the number of grains changes from
frame to frame; MDAnalysis trajectories need a fixed atom count, so `open_layers` builds a
Universe over every grain id that ever exists (MemoryReader), with NaN positions for the grains
absent from a frame. Ids are stable (LAMMPS `delete_atoms ... compress no`).

Measurements (one AnalysisBase class each), on the frame after pass k:
- SurfaceProfile: the container 0 <= x <= L is cut into bins one mean diameter d wide; in each
  bin the highest grain top y + R_i is the surface height h(x) (a bin with no grain reads the
  floor top). sigma_k = std over the bins of h (population std), sigma*_k = sigma_k / R.
- LayerPacking: layer j was spread between the bed surface left by pass j-1 and the rim; after
  pass k it lies in the band -(k-j+1) t <= y <= -(k-j) t (t the layer thickness: the bed goes
  down with the floor). Its packing fraction is the area of the disks inside the band (each disk
  cut exactly by the band's two lines) over L t. Reported for each layer on the frame of its own
  pass (`packing_fraction`) and on the last frame (`packing_fraction_final`).
Outputs, each atomic: DIR/layers.csv, DIR/profiles.csv, DIR/bed.png, DIR/sigma.png and, last,
DIR/summary.json (sigma_star per layer, sigma_mean, packing per layer ...). A tribocharged run
(the frames carry each grain's charge q) adds the charge per layer, on the machine's walls and
its bookkeeping (analysis/recoater_charge.py), DIR/charge_layers.png and DIR/charge_time.png.
"""

from __future__ import annotations

import math
import os
from pathlib import Path

import MDAnalysis as mda
import numpy as np
import pandas as pd
from MDAnalysis.analysis.base import AnalysisBase
from MDAnalysis.coordinates.memory import MemoryReader

from .deck_values import provenance
from .dump import DumpFrame, read_dump_frames, read_params
from .interface import highest_per_bin
from .io import save_figure_atomic, write_csv_atomic, write_json_atomic

SUMMARY_FILE = "summary.json"
REQUIRED_PARAMS = ("scenario", "radius", "diameter", "container_length", "layer_m", "n_layers", "bond",
                   "pass_end_steps", "layer_dumps", "floor_levels", "dt")
OUTPUT_FILES = ("layers.csv", "profiles.csv", "bed.png", "sigma.png", SUMMARY_FILE)
CHARGE_OUTPUT_FILES = ("charge_layers.png", "charge_time.png")  # tribo = true


# ----------------------------------------------------------------------------------------------
# reading
# ----------------------------------------------------------------------------------------------

def load_params(run_dir: str | os.PathLike) -> dict:
    """The parameters of a recoater run (DIR/params.json, with the keys the analysis needs,
    overlaid with the values its deck ran with: dump.read_params). The pass end steps and floor
    levels follow from the deck's own phase steps and layer thickness; the machine's lengths in
    diameters from its lengths in m."""
    params = read_params(run_dir, "recoater", REQUIRED_PARAMS)
    n = len(params["layer_dumps"])
    if "pass_steps" in params:
        params["pass_end_steps"] = [k * int(params["pass_steps"]) for k in range(1, n + 1)]
    params["floor_levels"] = [-k * float(params["layer_m"]) for k in range(1, n + 1)]
    d = float(params["diameter"])
    for key, metres in (("length", "container_length"), ("depth", "container_depth"), ("gap", "gap_m"),
                        ("layer_thickness", "layer_m")):
        if metres in params and params.get(key) is not None:
            params[key] = float(params[metres]) / d
    return params


def open_layers(run_dir: str | os.PathLike) -> tuple[mda.Universe, dict]:
    """The layer frames of DIR as one Universe (one frame per pass) and the run's params.

    Atoms are all grain ids present in any frame (sorted); positions are NaN where a grain does
    not exist in a frame. `universe.atoms.radii` holds the radii, `universe.trajectory.steps` the
    frame steps, `universe.trajectory.charges` the grains' charges (n_frames, n_atoms; NaN where
    absent; None when the frames have no q column). ValueError if a frame is missing or its step
    is not the pass's end step.
    """
    run_dir = Path(run_dir)
    params = load_params(run_dir)
    frames = []
    for k, (name, expected) in enumerate(zip(params["layer_dumps"], params["pass_end_steps"]), start=1):
        path = run_dir / name
        if not path.is_file():
            raise FileNotFoundError(f"no {name} in run folder {run_dir} (the frame after pass {k})")
        frame = read_dump_frames(path)[-1]
        if frame.step != int(expected):
            raise ValueError(f"{path}: frame at step {frame.step}, expected the end of pass {k} at step {expected}")
        frames.append(frame)
    return layer_universe(frames), params


def layer_universe(frames: list[DumpFrame]) -> mda.Universe:
    """A Universe over the union of the frames' grain ids (NaN where absent), in memory; the
    grains' charges per frame (the q column of every frame, else None) as trajectory.charges."""
    ids = np.unique(np.concatenate([f.columns["id"] for f in frames]).astype(np.int64))
    radii = np.full(ids.size, np.nan)
    coordinates = np.full((len(frames), ids.size, 3), np.nan, dtype=np.float64)
    charged = all("q" in f.columns for f in frames)
    charges = np.full((len(frames), ids.size), np.nan) if charged else None
    for k, frame in enumerate(frames):
        index = np.searchsorted(ids, frame.columns["id"].astype(np.int64))
        z = frame.columns.get("z", np.zeros_like(frame.columns["x"]))
        coordinates[k, index] = np.column_stack([frame.columns["x"], frame.columns["y"], z])
        radii[index] = frame.columns["radius"]
        if charged:
            charges[k, index] = frame.columns["q"]
    universe = mda.Universe.empty(ids.size, trajectory=False)
    universe.add_TopologyAttr("ids", ids)
    universe.add_TopologyAttr("radii", radii)
    universe.load_new(coordinates, format=MemoryReader, order="fac")  # SI numbers kept, no unit conversion
    universe.trajectory.steps = np.array([f.step for f in frames], dtype=np.int64)
    universe.trajectory.charges = charges
    return universe


# ----------------------------------------------------------------------------------------------
# measurements
# ----------------------------------------------------------------------------------------------

def _present(positions: np.ndarray) -> np.ndarray:
    return np.isfinite(positions[:, 0])


def band_area(y: np.ndarray, radius: np.ndarray, lo: float, hi: float) -> np.ndarray:
    """Area of each disk (centre height y, radius) between the horizontal lines y = lo and y = hi."""

    def below(c: float) -> np.ndarray:  # area of the disk under the line y = c
        u = np.clip((c - y) / radius, -1.0, 1.0)
        return radius**2 * (u * np.sqrt(1.0 - u**2) + np.arcsin(u) + math.pi / 2)

    return below(hi) - below(lo)


class SurfaceProfile(AnalysisBase):
    """Top surface h(x) of the bed after each pass, its fluctuation sigma and sigma* = sigma/R.

    Parameters: `universe` (open_layers), `params` (params.json: radius, diameter,
    container_length, floor_levels). Results: bin_edges, bin_centers (n_bins); heights
    (n_frames, n_bins) in m; empty (n_frames,) bins with no grain (read as the floor);
    mean_height, sigma, sigma_star (n_frames,); steps.
    """

    def __init__(self, universe, params: dict, **kwargs):
        super().__init__(universe.trajectory, **kwargs)
        self._atoms = universe.atoms
        self.radius = float(params["radius"])
        self.diameter = float(params["diameter"])
        self.length = float(params["container_length"])
        self.floor_levels = np.asarray(params["floor_levels"], dtype=np.float64)
        if not (self.radius > 0 and self.length >= 2 * self.diameter):
            raise ValueError(f"need radius > 0 and container_length >= 2 diameters, got radius={self.radius}, "
                             f"container_length={self.length}")

    def _prepare(self):
        n_bins = max(1, math.floor(self.length / self.diameter + 1e-9))
        self.results.bin_edges = np.linspace(0.0, n_bins * self.diameter, n_bins + 1)
        self.results.heights = np.full((self.n_frames, n_bins), np.nan)
        self.results.empty = np.zeros(self.n_frames, dtype=np.int64)
        self.results.steps = np.zeros(self.n_frames, dtype=np.int64)

    def _single_frame(self):
        positions = self._atoms.positions
        radii = self._atoms.radii
        keep = _present(positions) & (positions[:, 0] >= 0.0) & (positions[:, 0] <= self.length)
        height, _ = highest_per_bin(positions[keep, 0], positions[keep, 1] + radii[keep], self.results.bin_edges)
        empty = ~np.isfinite(height)
        height[empty] = self.floor_levels[self._frame_index]  # no grain: the surface is the floor
        self.results.heights[self._frame_index] = height
        self.results.empty[self._frame_index] = int(empty.sum())
        self.results.steps[self._frame_index] = self._trajectory.steps[self._frame_index]

    def _conclude(self):
        res = self.results
        res.bin_centers = 0.5 * (res.bin_edges[:-1] + res.bin_edges[1:])
        res.mean_height = res.heights.mean(axis=1)
        res.sigma = res.heights.std(axis=1)
        res.sigma_star = res.sigma / self.radius


class LayerPacking(AnalysisBase):
    """Area packing fraction of every deposited layer after each pass.

    Parameters: `universe`, `params` (container_length, layer_m). Results: packing
    (n_frames, n_layers): after pass k (row k-1) the fraction of layer j (column j-1) in its band,
    NaN for j > k; grains (n_frames, n_layers) with centres in the band; packing_fraction
    (n_layers,): each layer on the frame of its own pass; packing_fraction_final: on the last frame.
    """

    def __init__(self, universe, params: dict, **kwargs):
        super().__init__(universe.trajectory, **kwargs)
        self._atoms = universe.atoms
        self.length = float(params["container_length"])
        self.thickness = float(params["layer_m"])

    def _prepare(self):
        self.results.packing = np.full((self.n_frames, self.n_frames), np.nan)
        self.results.grains = np.zeros((self.n_frames, self.n_frames), dtype=np.int64)

    def _single_frame(self):
        k = self._frame_index + 1  # pass number
        positions = self._atoms.positions
        radii = self._atoms.radii
        inside = _present(positions) & (positions[:, 0] >= 0.0) & (positions[:, 0] <= self.length)
        y, r = positions[inside, 1], radii[inside]
        for j in range(1, k + 1):
            lo, hi = -(k - j + 1) * self.thickness, -(k - j) * self.thickness
            self.results.packing[k - 1, j - 1] = band_area(y, r, lo, hi).sum() / (self.length * self.thickness)
            self.results.grains[k - 1, j - 1] = int(((y >= lo) & (y < hi)).sum())

    def _conclude(self):
        res = self.results
        res.packing_fraction = np.diag(res.packing).copy()
        res.packing_fraction_final = res.packing[-1].copy()


def deposit_layer(universe, length: float) -> np.ndarray:
    """Per atom, the pass after which it first lies in the container (0 = never): its layer."""
    layer = np.zeros(universe.atoms.n_atoms, dtype=np.int64)
    for ts in universe.trajectory:
        x = ts.positions[:, 0]
        inside = np.isfinite(x) & (x >= 0.0) & (x <= length) & (ts.positions[:, 1] <= 0.0)
        layer[inside & (layer == 0)] = ts.frame + 1
    return layer


# ----------------------------------------------------------------------------------------------
# tables, summary, plots
# ----------------------------------------------------------------------------------------------

def layers_table(params: dict, profile: SurfaceProfile, packing: LayerPacking) -> pd.DataFrame:
    p, s = packing.results, profile.results
    n = s.sigma.size
    return pd.DataFrame({
        "layer": np.arange(1, n + 1), "step": s.steps, "floor_top_m": np.asarray(params["floor_levels"][:n]),
        "mean_height_m": s.mean_height, "sigma_m": s.sigma, "sigma_star": s.sigma_star, "empty_bins": s.empty,
        "packing_fraction": p.packing_fraction, "packing_fraction_final": p.packing_fraction_final,
        "grains_in_layer": np.diag(p.grains), "bond": float(params["bond"]),
    })


def profiles_table(profile: SurfaceProfile) -> pd.DataFrame:
    s = profile.results
    n_frames, n_bins = s.heights.shape
    return pd.DataFrame({"layer": np.repeat(np.arange(1, n_frames + 1), n_bins),
                         "x_m": np.tile(s.bin_centers, n_frames), "height_m": s.heights.ravel()})


def summarize(params: dict, table: pd.DataFrame, profile: SurfaceProfile) -> dict:
    return {
        "sigma_star": table["sigma_star"].tolist(),
        "sigma_mean": float(table["sigma_star"].mean()),
        "sigma_m": table["sigma_m"].tolist(),
        "packing_fraction": table["packing_fraction"].tolist(),
        "packing_mean": float(table["packing_fraction"].mean()),
        "packing_fraction_final": table["packing_fraction_final"].tolist(),
        "mean_height_m": table["mean_height_m"].tolist(),
        "empty_bins": table["empty_bins"].tolist(),
        "n_bins": int(profile.results.bin_centers.size),
        "n_layers": int(len(table)),
        "steps": table["step"].tolist(),
        "bond": float(params["bond"]), "radius": float(params["radius"]),
        "container_length": float(params["container_length"]), "layer_m": float(params["layer_m"]),
        "speed": params.get("speed"), "gap": params.get("gap"), "layer_thickness": params.get("layer_thickness"),
        **provenance(params),
    }


def analyze_run(run_dir: str | os.PathLike) -> dict:
    """Analyse DIR, write layers.csv, profiles.csv, bed.png, sigma.png and summary.json (last)."""
    from . import recoater_plots

    run_dir = Path(run_dir)
    (run_dir / SUMMARY_FILE).unlink(missing_ok=True)
    universe, params = open_layers(run_dir)
    profile = SurfaceProfile(universe, params).run()
    packing = LayerPacking(universe, params).run()
    table = layers_table(params, profile, packing)
    layer_of = deposit_layer(universe, float(params["container_length"]))
    charge = None
    if params.get("tribo"):  # the charge of each layer's grains (the frames' q column)
        from . import recoater_charge

        if universe.trajectory.charges is None:
            raise ValueError(f"{run_dir}: a tribocharged run's layer frames need the grains' charge (q column)")
        charge = recoater_charge.layer_charges(universe, universe.trajectory.charges, layer_of,
                                               float(params["container_length"]))
        for name, column in recoater_charge.layer_table_columns(charge).items():
            table[name] = column
    write_csv_atomic(run_dir / "layers.csv", table)
    write_csv_atomic(run_dir / "profiles.csv", profiles_table(profile))
    save_figure_atomic(recoater_plots.bed(universe, params, profile, layer_of), run_dir / "bed.png")
    save_figure_atomic(recoater_plots.sigma_vs_layer(table), run_dir / "sigma.png")
    summary = summarize(params, table, profile)
    if params.get("tribo"):  # tribocharging: the charge moved while spreading, per layer, on the machine
        from .charge import multirate_summary, read_charge_log, transfer_summary
        from .summary import charging_parameter

        log = read_charge_log(run_dir, params)
        charging = params.get("charging", "patch")
        summary.update(Q_transferred=float(log["Q_abs"].iloc[-1]), Q_net=float(log["Q_net"].iloc[-1]),
                       **transfer_summary(log), charging=charging, charging_parameter=charging_parameter(params))
        # the net charge per type, as the drum's flat keys (type 2: top-ups while they are sized, 0 after)
        summary.update({name: float(log[name].iloc[-1]) for name in log.columns if name.startswith("Q_net_type")})
        summary.update(multirate_summary(run_dir, params))  # coulomb_every > 1: the error of the held forces
        summary["wall"] = params.get("wall", "none")
        summary.update(recoater_charge.charge_summary(charge))
        book = recoater_charge.read_final(run_dir)
        summary.update(recoater_charge.bookkeeping(book, params) if charging == "patch"
                       else recoater_charge.model_bookkeeping(book, params))
        walls = recoater_charge.read_wall_log(run_dir, params)
        save_figure_atomic(recoater_plots.charge_vs_layer(table, params), run_dir / "charge_layers.png")
        save_figure_atomic(recoater_plots.charge_vs_time(log, walls, params), run_dir / "charge_time.png")
    write_json_atomic(run_dir / SUMMARY_FILE, summary)
    return summary
