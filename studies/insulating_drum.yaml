# Figure 59 of the table in studies/README.md: the insulating charged drum (docs/model.md,
# "Charged walls"; preset tribo-wall = tribo-mono, 100 identical grains, 8 patches, R_d = 5 d,
# W = 10/3 d, omega = 2 pi rad/s, dq = 0.04 nC, q_max = 0.4 nC, with an insulating drum wall whose
# patches have donor density p_D and keep their charge). Grain-grain and grain-wall transfers,
# Coulomb forces on. p in 0..1 (5) x p_D in 0, 0.5, 1, 2 repeats = 30 runs.
# Plots: the grains' net charge Q_net_grains (= -Q_net_wall: charge is conserved) against p, one curve per p_D.
study: insulating-drum
description: net grain charge of an insulating charged drum vs p, one curve per wall donor density p_D
scenario: drum
preset: tribo-wall
base:
  run_time: 6.0
sweep:
  p: [0, 0.25, 0.5, 0.75, 1]
  p_D: [0, 0.5, 1]
repeats: 2
base_seed: 59
ranks: 1
results: runs/study-insulating-drum
cluster:
  scheduler: slurm
  wall_time: auto
plots:
  results: [Q_net_grains, Q_transferred]   # Q_net_grains: net charge of the grains (wall_final.json)
  against: [p]
quick:
  base: {settle_time: 0.05, run_time: 0.2, transient_time: 0.05}
  sweep:
    p: [0.25, 0.75]
    p_D: [1]
  repeats: 1
