# Figures 52-56 of the table in studies/README.md.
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
  against: [p]
  theory: [saturation, bidisperse]
  samples:                          # columns read from each run's charge.dat
    - {name: Q_abs_at_4s, y: Q_abs, at: 4.0}     # |Q| at t = 4 s (figure 53)
    - {name: Q_abs_type1, y: Q_abs_type1}        # |Q| of the small (mono: all) grains at the end
    - {name: Q_abs_type2, y: Q_abs_type2}        # |Q| of the large grains at the end (bi-disperse)
  figures:
    - {x: p, y: [Q_abs_at_4s], name: fig53_Q_at_4s_vs_p, at: {bidisperse: false}}
    - {x: p, y: [Q_by_type.1, Q_by_type.2], name: fig56_net_charge_by_size_vs_p, at: {bidisperse: true}}
    - {x: p, y: [Q_abs_type1, Q_abs_type2], name: transferred_by_size_vs_p, at: {bidisperse: true}}
  timeseries:
    - {name: fig52_Q_abs, y: [Q_abs], by: p, at: {bidisperse: false}}
    - {name: fig55_net_charge_by_size, y: [Q_net_type1, Q_net_type2], by: p, values: [0.3, 0.5, 0.7],
       at: {bidisperse: true}}
  histograms:
    - {name: fig54_grain_charge, by: p, values: [0.3, 0.5, 0.9], at: {bidisperse: false}}
quick:
  base: {settle_time: 0.05, run_time: 0.2, transient_time: 0.05}
  sweep:
    p: [0.3, 0.5]
    zip: {bidisperse: [false, true], drum_radius: [0.01, 0.02], width: [0.006667, 0.013333]}
  repeats: 1
