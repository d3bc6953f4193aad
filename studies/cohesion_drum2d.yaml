# Cohesion in the 2D drum (README.md "The rotating drum", preset cohesion2d; README.md "Analysis").
# Bo in 0..4, omega 10..70 rpm, mu 0.1..0.9, 5 repeats with distinct seeds: 6 x 4 x 4 x 5 = 480 runs.
#   python -m driver study studies/cohesion_drum2d.yaml plan       (count and cost, writes nothing)
#   python -m driver study studies/cohesion_drum2d.yaml submit     (Slurm job arrays) or: run (locally)
#   python -m driver study studies/cohesion_drum2d.yaml plot       (theta, sigma*(y), <sigma*>, Dury fits)
# --quick: 2 x 2 x 1 points x 2 repeats of a 150-grain drum, a few seconds each (used by the tests).
study: cohesion-drum2d
description: dynamic angle of repose and interface fluctuations of a cohesive 2D drum
scenario: drum
preset: cohesion2d            # 1000 disks, R_d = 50 R, radius +-5 %, half-filled
base:
  settle_time: 0.5
  run_time: 6.0
  transient_time: 1.5
sweep:
  bond: [0, 0.5, 1, 2, 3, 4]
  omega_rpm: {start: 10, stop: 70, num: 4}    # 10, 30, 50, 70
  mu: [0.1, 0.3, 0.6, 0.9]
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
  theory: [dury]              # cohesive Dury model fitted beside theta(omega), one c per (Bo, mu)
  profiles:
    - {file: interface.csv, x: y_over_Rd, y: sigma_star, by: bond, at: {omega_rpm: 30, mu: 0.6}}
quick:
  base: {n_grains: 150, drum_radius: 0.02, settle_time: 0.15, run_time: 0.4, transient_time: 0.12, dump_interval: 0.04}
  sweep:
    bond: [0, 2]
    omega_rpm: [30, 60]
    mu: [0.6]
  repeats: 2
