# Saturation charge of patch tribocharging against the donor density p, mono- and bi-disperse
# (docs/model.md, "Saturation charge"; README.md "The rotating drum", preset tribo-mono: 100 grains, 8 patches,
# R_d = 5 d, W = 10/3 d, omega = 2 pi rad/s, dq = 4e-11 C, q_max = 4e-10 C).
# Grain-grain transfers only, no Coulomb forces: after a long enough run the total transferred
# charge |Q| = sum of |q| over all patches reaches |Q|_inf = q_max N_patches 2 min(p, 1 - p),
# drawn beside the data (N_patches = 100 x 8 mono-disperse; 50 x 8 + 50 x 32 bi-disperse, the
# large grains (R_L = 2 R_S) carrying patches of the same area). The bi-disperse drum is scaled on
# the large grains' diameter (R_d = 5 d_L, W = 10/3 d_L) so that they fit.
study: saturation
description: saturation charge against p, mono- and bi-disperse, with the analytic curves
scenario: drum
preset: none
base:
  dimension: 3
  ends: periodic
  n_grains: 100
  radius: 0.001
  fill: null
  polydispersity: 0.0          # identical grains
  omega_rpm: 60                # 2 pi rad/s
  tribo: true
  n_patches: 8
  dq: 4.0e-11
  q_max: 4.0e-10
  coulomb: false               # charging only: the saturation law does not depend on the forces
  settle_time: 0.3
  run_time: 8.0
  transient_time: 1.0
  dump_interval: 0.05
sweep:
  p: {start: 0, stop: 1, num: 11}
  zip:
    bidisperse: [false, true]
    drum_radius: [0.01, 0.02]      # 5 d_S, 5 d_L
    width: [0.006667, 0.013333]    # 10/3 d_S, 10/3 d_L
repeats: 3
base_seed: 7
ranks: 1
results: runs/study-saturation
cluster:
  scheduler: slurm
  wall_time: auto
plots:
  results: [Q_transferred]          # summary key: sum of |q| over all grain patches at the end (C)
  theory: [saturation]
quick:
  base: {settle_time: 0.05, run_time: 0.2, transient_time: 0.05}
  sweep:
    p: [0, 0.5]
    zip: {bidisperse: [false, true], drum_radius: [0.01, 0.02], width: [0.006667, 0.013333]}
  repeats: 1
