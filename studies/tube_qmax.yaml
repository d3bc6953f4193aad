# Inclined tube (docs/tube.md), figure 66 of the table in studies/README.md: net charge of the
# grains (all and cup) against the patch saturation charge q_max at the default 30 deg; otherwise
# the scenario defaults (150 grains, p = 0, p_D = 1, grounded tube, dq = 0.04 nC, so q_max is
# 5..40 quanta per patch). 5 values x 2 repeats = 10 runs, 2 ranks each.
study: tube-qmax
description: net grain charge vs patch saturation charge q_max, grounded tube at 30 deg, p = 0, p_D = 1
scenario: tube
preset: grounded
base:
  angle: 30
  time_limit: 2.0
sweep:
  q_max: [2.0e-10, 4.0e-10, 8.0e-10, 1.2e-9, 1.6e-9]
repeats: 2
base_seed: 73
ranks: 2
results: runs/study-tube-qmax
plots:
  results: [Q_all, Q_cup, n_cup, n_stuck]
quick:
  base: {n_grains: 30, tube_radius: 0.004, time_limit: 0.1}
  sweep:
    q_max: [4.0e-10, 8.0e-10]
  repeats: 1
  ranks: 1
