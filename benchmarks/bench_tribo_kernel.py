"""Cost of patch tribocharging in a flowing 3D granular system (issue item 5).

A half-filled rotating drum (axis x, periodic along the axis, lj units, grain diameter 1)
is filled on a lattice, settled while rotating, then timed for `--steps` steps in three
configurations from the same state:

  plain          pair granular + fix wall/gran/region (the reference)
  tribo          + fix tribo/patch (contacts, transfers), no electrostatics
  coulomb        + fix tribo/patch presaturate yes (p = 0.5: every patch charged at q_max)
                   + pair coul/patch (hard cut-off one diameter): the worst case
  coulomb_every  the same with the multi-rate update `every K` (--every), which also
                   reports the RMS change of the patch forces between refreshes

and reports atom-steps/s and the cost relative to `plain`. Run on 1 or 2 ranks:

    python benchmarks/bench_tribo_kernel.py --grains 8000
    mpirun -np 2 python benchmarks/bench_tribo_kernel.py --grains 8000

Needs the plugin on LAMMPS_PLUGIN_PATH (installed package, or TRIBODEM_PLUGIN_DIR).
"""

from __future__ import annotations

import argparse
import json
import math
import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from driver.lammps_env import mpi_comm, new_lammps  # noqa: E402

GRAN = ("hooke 2000 0.3 tangential linear_history 571.4 0.3 0.5 damping mass_velocity "
        "rolling sds 571.4 0.3 0.005 twisting marshall")


def drum_deck(grains: int, width: float) -> str:
    # lower half of the drum on a simple cubic lattice (packing fraction 0.44, ~0.6 once
    # settled): N ~ 0.44 * (pi R^2 W / 2) / (pi / 6)
    radius = math.sqrt(grains / (0.44 * 0.5 * width * 6.0))
    box = radius + 1.0
    # lattice spacing ~1.06 diameters, commensurate with the periodic axis (no overlaps there)
    spacing = width / round(width / 1.06)
    return f"""
units lj
atom_style sphere
boundary p f f
comm_modify vel yes
region box block 0 {width} -{box} {box} -{box} {box}
create_box 1 box
region inner cylinder x 0 0 {radius - 0.6} INF INF side in units box
region lower block INF INF INF INF INF 0.0 units box
region fill intersect 2 inner lower
lattice sc {1.0 / spacing ** 3}    # lj: reduced density, i.e. spacing {spacing:.4f}
create_atoms 1 region fill
set type 1 diameter 1.0
set type 1 density 1.0
variable theta equal 0.5*elapsed*dt
region drum cylinder x 0 0 {radius} INF INF side in units box rotate v_theta 0 0 0 1 0 0
pair_style granular
pair_coeff * * {GRAN}
fix wall all wall/gran/region granular {GRAN} region drum
fix g all gravity 1.0 vector 0 0 -1
fix nve all nve/sphere
timestep 0.002
"""


def timed_run(lmp, steps: int) -> float:
    comm = mpi_comm()
    comm.Barrier()
    t0 = time.perf_counter()
    lmp.command(f"run {steps}")
    comm.Barrier()
    return time.perf_counter() - t0


def configure(lmp, name: str, coul: str, every: int) -> None:
    """Switch the running drum to one configuration (from any other)."""
    lmp.command("pair_style granular")
    lmp.command(f"pair_coeff * * {GRAN}")
    if lmp.has_id("fix", "tp"):
        lmp.command("unfix tp")
    if lmp.has_id("compute", "cp"):
        lmp.command("thermo_style one")
        lmp.command("uncompute cp")
    if name == "plain":
        return
    if name == "tribo":
        lmp.command("fix tp all tribo/patch npatch 8 p 0.5 seed 3 electrostatics no")
        return
    rate = f"every {every}" if name == "coulomb_every" else ""
    lmp.commands_string(f"""
fix tp all tribo/patch npatch 8 p 0.5 seed 3 presaturate yes dq 1e-3
pair_style hybrid/overlay granular coul/patch tp {coul} {rate}
pair_coeff * * granular {GRAN}
pair_coeff * * coul/patch
compute cp all pair coul/patch
thermo_style custom step c_cp[1] c_cp[2]
""")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--grains", type=int, default=8000, help="approximate number of grains")
    ap.add_argument("--width", type=float, default=10.0, help="drum length along its axis (diameters)")
    ap.add_argument("--settle", type=int, default=4000, help="settling steps before timing")
    ap.add_argument("--steps", type=int, default=1000, help="timed steps per measurement")
    ap.add_argument("--repeat", type=int, default=3, help="measurements per configuration (median)")
    ap.add_argument("--every", type=int, default=10, help="K of the multi-rate configuration")
    ap.add_argument("--coul", default="", help="extra pair_style coul/patch arguments")
    ap.add_argument("--json", type=Path, help="write the results here")
    args = ap.parse_args()

    comm = mpi_comm()
    lmp = new_lammps(("-screen", "none", "-log", "none"))
    lmp.commands_string(drum_deck(args.grains, args.width))
    natoms = lmp.get_natoms()
    if comm.size > 1:
        lmp.command("balance 1.0 shift yz 10 1.05")
    lmp.command(f"run {args.settle}")

    names = ["plain", "tribo", "coulomb", "coulomb_every"]
    times = {name: [] for name in names}
    stale = []
    # configurations measured in turn, so that load from other processes hits all of them
    for _ in range(args.repeat):
        for name in names:
            configure(lmp, name, args.coul, args.every)
            lmp.command("run 50")    # settles the new pair/fix setup outside the timing
            times[name].append(timed_run(lmp, args.steps))
            if name == "coulomb_every":
                stale.append(lmp.extract_compute("cp", 0, 1)[1])

    results = {"natoms": natoms, "nprocs": comm.size, "steps": args.steps, "every": args.every,
               "multirate_force_error_mean": float(statistics.mean(stale))}
    t_plain = statistics.median(times["plain"])
    for name in names:
        t = statistics.median(times[name])
        results[name] = t
        results[f"{name}_atom_steps_per_s"] = natoms * args.steps / t
        results[f"{name}_cost_vs_plain"] = t / t_plain
    results["us_per_grain_step_plain"] = 1e6 * t_plain / (natoms * args.steps) * comm.size
    if comm.rank == 0:
        for name in names:
            print(f"{name:14s} {results[name]:8.2f} s  {results[name + '_atom_steps_per_s'] / 1e6:6.2f} "
                  f"M atom-steps/s  x{results[name + '_cost_vs_plain']:.2f}")
        print(f"multi-rate (every {args.every}) relative RMS force change per refresh: "
              f"{results['multirate_force_error_mean']:.3g}")
        print(json.dumps(results))
        if args.json:
            args.json.write_text(json.dumps(results, indent=1))
    lmp.close()


if __name__ == "__main__":
    main()
