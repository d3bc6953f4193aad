# Inclined tube (docs/tube.md), figure 65 of the table in studies/README.md: net charge of the
# grains (all and cup) against the tube length L / L_0 (L_0 = 10 R_d) at 25 deg; otherwise the
# scenario defaults (150 grains, p = 0, p_D = 1, grounded tube). L/L_0 in 0.75..3 (150 grains
# need L/L_0 >= 0.6), 2 repeats, 2 ranks each: 12 runs. Longer tubes need longer to drain: 3 s.
study: tube-length
description: net grain charge vs tube length, grounded tube at 25 deg, p = 0, p_D = 1
scenario: tube
preset: grounded
base:
  angle: 25
  time_limit: 3.0
sweep:
  length_factor: [0.75, 1.0, 1.5, 2.0, 2.5, 3.0]
repeats: 2
base_seed: 72
ranks: 2
results: runs/study-tube-length
plots:
  results: [Q_all, Q_cup, n_cup, n_stuck]
quick:
  base: {n_grains: 30, tube_radius: 0.004, time_limit: 0.1}
  sweep:
    length_factor: [1.0, 1.5]
  repeats: 1
  ranks: 1
