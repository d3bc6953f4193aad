# Inclined tube (docs/tube.md): net charge of the grains against the tube angle.
# Defaults of the scenario: 150 grains of 1 mm radius dropped at the upper end of a closed tube
# (R_d = 5 mm, L = L_0 = 10 R_d), p = 0, p_D = 1 (every transfer is grain-tube), grounded tube
# with image charges (docs/model.md, "Charged walls"). alpha in 5..80 deg, one run per angle, 2 ranks.
# Plots: Q_all (all grains) and Q_cup (grains within 8 R of the lower end cap) against the angle,
# and the counts of grains that reached the cup and that stuck to the wall.
study: tube-angle
description: net grain charge vs tube angle, grounded tube, p = 0, p_D = 1
scenario: tube
preset: grounded
base:
  time_limit: 2.0
sweep:
  angle: [5, 15, 30, 45, 60, 80]
repeats: 1
base_seed: 71
ranks: 2
results: runs/study-tube-angle
plots:
  results: [Q_all, Q_cup, n_cup, n_stuck]
quick:
  base: {n_grains: 30, tube_radius: 0.004, time_limit: 0.1}
  sweep:
    angle: [20, 60]
  ranks: 1
