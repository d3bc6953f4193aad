# Inclined tube (docs/tube.md), figures 61 and 63 of the table in studies/README.md: net charge
# of all grains (Q_all) and of the cup grains (Q_cup) against the tube angle, for the reference
# tube and two variants, q_max x 2 and mu_roll x 20.
# Defaults of the scenario: 150 grains of 1 mm radius dropped at the upper end of a closed tube
# (R_d = 5 mm, L = L_0 = 10 R_d), p = 0, p_D = 1 (every transfer is grain-tube), grounded tube
# with image charges (docs/model.md, "Charged walls"); q_max = 0.4 nC, mu_roll = 0.005.
# alpha in 5..80 deg (6 angles) x 3 variants x 2 repeats = 36 runs, 2 ranks each.
# Plots: Q_all and Q_cup (and n_cup, n_stuck) against the angle, one curve per variant.
study: tube-angle
description: net grain charge vs tube angle (reference, q_max x 2, mu_roll x 20), grounded tube, p = 0, p_D = 1
scenario: tube
preset: grounded
base:
  time_limit: 2.0
sweep:
  angle: [5, 15, 30, 45, 60, 80]
  points:                       # the reference, q_max x 2, mu_roll x 20
    - {q_max: 4.0e-10, mu_roll: 0.005}
    - {q_max: 8.0e-10, mu_roll: 0.005}
    - {q_max: 4.0e-10, mu_roll: 0.1}
repeats: 2
base_seed: 71
ranks: 2
results: runs/study-tube-angle
plots:
  results: [Q_all, Q_cup, n_cup, n_stuck]
  against: [angle]
quick:
  base: {n_grains: 30, tube_radius: 0.004, time_limit: 0.1}
  sweep:
    angle: [20, 60]
    points:
      - {q_max: 8.0e-10, mu_roll: 0.1}
  repeats: 1
  ranks: 1
