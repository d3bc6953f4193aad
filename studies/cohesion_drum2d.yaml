# Cohesion in the 2D drum (README.md "The rotating drum", preset cohesion2d; README.md "Analysis"),
# figures 41, 42, 44 and 46 of the table in studies/README.md. Three one-parameter sweeps through
# the reference point (Bo 2, 30 rpm, mu 0.6), as the source's panels:
#   Bo 0..4 at mu 0.6, 30 rpm  |  omega 10..70 rpm at Bo 2, mu 0.6  |  mu 0.1..0.9 at Bo 2, 30 rpm
# 6 + 3 + 3 = 12 points x 5 repeats with distinct seeds = 60 runs.
#   python -m driver study studies/cohesion_drum2d.yaml plan       (count and cost, writes nothing)
#   python -m driver study studies/cohesion_drum2d.yaml submit     (Slurm job arrays) or: run (locally)
#   python -m driver study studies/cohesion_drum2d.yaml plot
# Plots: velocity profiles u_rot vs depth/R_d per Bo (41), theta vs Bo / omega (with the cohesive
# Dury fit) / mu (42), sigma*(y) per Bo (44), <sigma*> vs Bo (46); points whose bed does not flow
# (flow_regime, docs/regime.md) are marked.
# --quick: 150-grain drum, Bo 0 and 2 at 30 rpm plus 60 rpm at Bo 2, 2 repeats, a few seconds each.
study: cohesion-drum2d
description: dynamic angle of repose, velocity profiles and interface fluctuations of a cohesive 2D drum
scenario: drum
preset: cohesion2d            # 1000 disks, R_d = 50 R, radius +-5 %, half-filled
base:
  settle_time: 0.5
  run_time: 6.0
  transient_time: 1.5
sweep:
  points:
    # Bo sweep at mu 0.6, 30 rpm (figures 41, 44, 46, and theta vs Bo of 42)
    - {bond: 0, omega_rpm: 30, mu: 0.6}
    - {bond: 0.5, omega_rpm: 30, mu: 0.6}
    - {bond: 1, omega_rpm: 30, mu: 0.6}
    - {bond: 2, omega_rpm: 30, mu: 0.6}
    - {bond: 3, omega_rpm: 30, mu: 0.6}
    - {bond: 4, omega_rpm: 30, mu: 0.6}
    # omega sweep at Bo 2, mu 0.6 (30 rpm above)
    - {bond: 2, omega_rpm: 10, mu: 0.6}
    - {bond: 2, omega_rpm: 50, mu: 0.6}
    - {bond: 2, omega_rpm: 70, mu: 0.6}
    # mu sweep at Bo 2, 30 rpm (0.6 above)
    - {bond: 2, omega_rpm: 30, mu: 0.1}
    - {bond: 2, omega_rpm: 30, mu: 0.3}
    - {bond: 2, omega_rpm: 30, mu: 0.9}
repeats: 5
base_seed: 20240
ranks: 1
results: runs/study-cohesion-drum2d
cluster:
  scheduler: slurm
  wall_time: auto             # 3x the benchmark estimate + 10 min per run
  memory: 2G
  max_concurrent: 100
plots:
  results: [theta, theta_top, theta_bottom, delta_theta, sigma_mean]
  against: []                 # the three sweeps are drawn by `figures` (each at the others' reference values)
  theory: [dury]              # cohesive Dury model fitted beside theta(omega)
  figures:
    - {x: bond, y: [theta, delta_theta, sigma_mean], name: vs_bond, at: {omega_rpm: 30, mu: 0.6}}
    - {x: omega_rpm, y: [theta, sigma_mean], name: vs_omega, at: {bond: 2, mu: 0.6}}
    - {x: mu, y: [theta, sigma_mean], name: vs_mu, at: {bond: 2, omega_rpm: 30}}
  profiles:
    - {file: velocity_profile.csv, x: depth_over_Rd, y: u_rot_m_s, by: bond, at: {omega_rpm: 30, mu: 0.6}}
    - {file: interface.csv, x: y_over_Rd, y: sigma_star, by: bond, at: {omega_rpm: 30, mu: 0.6}}
quick:
  base: {n_grains: 150, drum_radius: 0.02, settle_time: 0.15, run_time: 0.4, transient_time: 0.12, dump_interval: 0.04}
  sweep:
    points:
      - {bond: 0, omega_rpm: 30, mu: 0.6}
      - {bond: 2, omega_rpm: 30, mu: 0.6}
      - {bond: 2, omega_rpm: 60, mu: 0.6}
  repeats: 2
