# Tribocharged flow in the 3D drum (README.md "The rotating drum", preset tribo-flow: 800 grains,
# 8 patches each, half-filled, 30 rpm; docs/model.md, "Patch model" and "Bond numbers").
# p in 0..1, q_max in 0.05..0.3 nC (dq = q_max / 10: the default cap of 10 transfers per patch),
# grain radius R_0 .. 2 R_0 at constant fill 0.5 (801, 237 and 100 grains), 3 repeats: 252 runs.
# Plots: theta_top, theta_bottom, Delta_theta and <sigma*> against p, q_max and R, and <sigma*>
# against the charged Bond number Bo_q (docs/model.md, "Bond numbers"): the collapse plot.
study: tribo-drum3d
description: tribocharged flow in a 3D drum, patch charging with Coulomb forces
scenario: drum
preset: granular3d            # 3D drum, periodic axis, no cohesion
base:
  drum_radius: 0.025
  width: 0.015
  n_grains: null              # from the fill and the radius
  fill: 0.5
  omega_rpm: 30
  tribo: true
  n_patches: 8
  coulomb: true
  coulomb_cutoff: 1.0         # patch-patch cut-off: one grain diameter (r_c of Bo_q)
  settle_time: 0.5
  run_time: 5.0
  transient_time: 1.5
sweep:
  p: [0, 0.1, 0.25, 0.5, 0.75, 0.9, 1]
  zip:                        # q_max = 10 dq at every level
    q_max: [5.0e-11, 1.0e-10, 1.8e-10, 3.0e-10]
    dq: [5.0e-12, 1.0e-11, 1.8e-11, 3.0e-11]
  radius: [0.00138, 0.00207, 0.00276]    # R_0, 1.5 R_0, 2 R_0
repeats: 3
base_seed: 31
ranks: 2
results: runs/study-tribo-drum3d
cluster:
  scheduler: slurm
  wall_time: auto
  memory: 4G
plots:
  results: [theta_top, theta_bottom, delta_theta, sigma_mean]
  figures:
    - {x: bond_q, y: [sigma_mean], name: collapse_sigma_vs_bond_q, logx: true}
quick:
  base: {drum_radius: 0.02, width: 0.01, settle_time: 0.1, run_time: 0.3, transient_time: 0.1}
  sweep:
    p: [0.25, 0.5]
    zip: {q_max: [1.0e-10, 3.0e-10], dq: [1.0e-11, 3.0e-11]}
    radius: [0.002]           # 112 grains
  repeats: 2
  ranks: 1
