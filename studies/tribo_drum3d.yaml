# Tribocharged flow in the 3D drum (README.md "The rotating drum", preset granular3d + patches:
# ~800 grains, 8 patches each, half-filled, 30 rpm; docs/model.md, "Patch model" and "Bond numbers"),
# figures 69, 70 and 71 of the table in studies/README.md. Four one-parameter sweeps, as the panels:
#   p 0..1 at q_max 0.18 nC  |  q_max 0.05..0.3 nC at p 0.5  |  R_0 .. 2 R_0 at fill 0.5 (801, 237,
#   100 grains)  |  p at q_max 0.3 nC (p = 0 and 1 carry no charge, so they are the 0.18 nC runs)
# dq = q_max / 10 (the default cap of 10 transfers per patch); 16 points x 3 repeats = 48 runs.
# Plots: theta_top, theta_bottom, Delta_theta (69) and <sigma*> (70) against p, q_max and R, and
# <sigma*> against the charged Bond number Bo_q (71, the collapse); a strongly charged bed that
# turns as one ball is marked (flow_regime aggregate, docs/regime.md), not read as an angle.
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
  points:
    # p sweep at q_max 0.18 nC (69, 70)
    - {p: 0, q_max: 1.80e-10, dq: 1.80e-11, radius: 0.00138}
    - {p: 0.1, q_max: 1.80e-10, dq: 1.80e-11, radius: 0.00138}
    - {p: 0.25, q_max: 1.80e-10, dq: 1.80e-11, radius: 0.00138}
    - {p: 0.5, q_max: 1.80e-10, dq: 1.80e-11, radius: 0.00138}
    - {p: 0.75, q_max: 1.80e-10, dq: 1.80e-11, radius: 0.00138}
    - {p: 0.9, q_max: 1.80e-10, dq: 1.80e-11, radius: 0.00138}
    - {p: 1, q_max: 1.80e-10, dq: 1.80e-11, radius: 0.00138}
    # q_max sweep at p 0.5 (70, 71)
    - {p: 0.5, q_max: 5.00e-11, dq: 5.00e-12, radius: 0.00138}
    - {p: 0.5, q_max: 1.00e-10, dq: 1.00e-11, radius: 0.00138}
    - {p: 0.5, q_max: 3.00e-10, dq: 3.00e-11, radius: 0.00138}
    # R_0 .. 2 R_0 at half fill (70, 71)
    - {p: 0.5, q_max: 1.80e-10, dq: 1.80e-11, radius: 0.00207}
    - {p: 0.5, q_max: 1.80e-10, dq: 1.80e-11, radius: 0.00276}
    # p sweep at q_max 0.3 nC (71)
    - {p: 0.1, q_max: 3.00e-10, dq: 3.00e-11, radius: 0.00138}
    - {p: 0.25, q_max: 3.00e-10, dq: 3.00e-11, radius: 0.00138}
    - {p: 0.75, q_max: 3.00e-10, dq: 3.00e-11, radius: 0.00138}
    - {p: 0.9, q_max: 3.00e-10, dq: 3.00e-11, radius: 0.00138}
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
  against: []                 # drawn by `figures`, each sweep at the others' reference values
  figures:
    - {x: p, y: [theta_top, theta_bottom, delta_theta, sigma_mean], name: vs_p, series: [q_max, radius]}
    - {x: q_max, y: [theta_top, theta_bottom, delta_theta, sigma_mean], name: vs_q_max, series: [radius],
       at: {p: 0.5}}
    - {x: radius, y: [theta_top, theta_bottom, delta_theta, sigma_mean], name: vs_radius,
       at: {p: 0.5, q_max: 1.8e-10}}
    - {x: bond_q, y: [sigma_mean], name: collapse_sigma_vs_bond_q, logx: true}
quick:
  base: {drum_radius: 0.02, width: 0.01, settle_time: 0.1, run_time: 0.3, transient_time: 0.1}
  sweep:
    points:
      - {p: 0.25, q_max: 1.0e-10, dq: 1.0e-11, radius: 0.002}
      - {p: 0.5, q_max: 1.0e-10, dq: 1.0e-11, radius: 0.002}
      - {p: 0.5, q_max: 3.0e-10, dq: 3.0e-11, radius: 0.002}
  repeats: 1
  ranks: 1
