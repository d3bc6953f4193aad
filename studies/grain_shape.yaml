# Grain shape in the 2D drum (docs/grain_shape.md): disks and 8-spike stars of R/R_0 = 6/5, 3/2, 2 at the
# area of the 5.3 mm disk, in a 20 cm drum; the dynamic angle of repose and the dilatancy S/S_0 against the
# rotation speed, one curve per circularity C (1.00, 0.89, 0.68, 0.46 for the straight-edged stars).
#   python -m driver study studies/grain_shape.yaml plan     (count and cost, writes nothing)
#   python -m driver study studies/grain_shape.yaml run      (locally) or: submit (Slurm job arrays)
#   python -m driver study studies/grain_shape.yaml plot     (theta_vs_omega_rpm.png, dilatancy_vs_omega_rpm.png)
# 524 grains of every shape (constant grain area): the largest count of R/R_0 = 2 stars the insertion lattice
# holds in this drum; at the stars' packing (about 0.66 at rest) the bed fills about half the drum.
# --quick: a disk and a R/R_0 = 6/5 star drum of 30 grains at two speeds, a few tens of seconds each (tests).
study: grain-shape
description: angle of repose and dilatancy of disks and stars (R/R_0 = 6/5, 3/2, 2) against rotation speed
scenario: drum
preset: granular2d
base:
  drum_radius: 0.1
  radius: 0.00265             # R_eq: every grain has the area of the 5.3 mm disk
  n_grains: 524
  fill: null
  polydispersity: 0.0
  star_spikes: 8
  settle_time: 1.5
  run_time: 10.0
  transient_time: 3.0
  dump_interval: 0.05
sweep:
  zip: {shape: [disk, star, star, star], star_ratio: [1.0, 1.2, 1.5, 2.0]}
  omega_rpm: [1, 3, 6, 10, 15, 20, 30]
repeats: 2
base_seed: 1717
ranks: 2
results: runs/study-grain-shape
cluster:
  scheduler: slurm
  wall_time: auto
  memory: 2G
plots:
  results: [theta, dilatancy]
  against: [omega_rpm]
  figures:
    - {x: omega_rpm, y: [theta], series: [circularity], name: theta_by_circularity}
    - {x: omega_rpm, y: [dilatancy], series: [circularity], name: dilatancy_by_circularity}
    - {x: circularity, y: [packing_fraction_rest], name: packing_by_circularity}
quick:
  base: {n_grains: 30, drum_radius: 0.012, radius: 0.001, settle_time: 0.08, run_time: 0.12, transient_time: 0.04,
         dump_interval: 0.01}
  sweep:
    zip: {shape: [disk, star], star_ratio: [1.0, 1.2]}
    omega_rpm: [20, 40]
  repeats: 1
  ranks: 1
