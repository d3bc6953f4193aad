# Does the result depend on the charging model? The same two drums with each of the three models
# (docs/model.md, "Patch model", "Condenser model", "Trapped-electron model"), the net charge per
# atom type against each model's own parameter (the summary's charging_parameter: patch p,
# condenser phi_2 - phi_1 of the bi-disperse bed or phi_wall - phi of the wall drum, trapped rho_H):
# - bi-disperse drum of one material (no charged wall): patch -> sign set by p, trapped -> small
#   grains negative, large positive, condenser -> no charge (equal work functions at the middle point);
# - insulating-wall drum (mono-disperse, wall p_D = 0.5, work function phi_wall): patch -> sign of p - p_D,
#   condenser -> sign of phi_wall - phi, trapped -> no net charge (grain-grain only).
# One figure per drum (by: wall) with the three models side by side (panels_by: charging), each
# panel the net charge per type against that model's own parameter (their units and scales differ).
study: charging_models
description: net charge per type against each model's parameter, patch / condenser / trapped, two drums
scenario: drum
preset: none
base:
  dimension: 3
  ends: periodic
  drum_radius: 0.02
  width: 0.021
  n_grains: 60
  radius: 0.0015
  fill: null
  polydispersity: 0.0
  size_ratio: 2.0
  omega_rpm: 60
  tribo: true
  n_patches: 8
  dq: 4.0e-11
  q_max: 4.0e-10
  work_function: 4.5
  e_q: 4.0e-11
  settle_time: 0.3
  run_time: 6.0
  transient_time: 1.0
  dump_interval: 0.05
sweep:
  zip:
    - {bidisperse: [true, false], wall: [none, insulating]}
    - charging: [patch, patch, patch, condenser, condenser, condenser, trapped, trapped, trapped]
      p: [0.3, 0.5, 0.7, 0.5, 0.5, 0.5, 0.5, 0.5, 0.5]
      work_function_2: [4.5, 4.5, 4.5, 4.3, 4.5, 4.7, 4.5, 4.5, 4.5]
      wall_work_function: [4.5, 4.5, 4.5, 4.3, 4.5, 4.7, 4.5, 4.5, 4.5]
      rho_H: [1.0e+6, 1.0e+6, 1.0e+6, 1.0e+6, 1.0e+6, 1.0e+6, 3.0e+5, 1.0e+6, 3.0e+6]
repeats: 1
base_seed: 11
ranks: 1
results: runs/study-charging-models
plots:
  results: [Q_transferred]
  against: [wall_work_function]      # the condenser's parameter in the wall drum
  figures:
    - x: charging_parameter
      y: [Q_net_type1, Q_net_type2]
      panels_by: charging
      by: wall
      name: net_charge_by_model
      panel_x_labels: {patch: "p, donor density of the grain patches",
                       condenser: "work-function difference φ_2 − φ_1 or φ_wall − φ (eV)",
                       trapped: "ρ_H, high-energy electrons per area (1/m²)"}
quick:
  base: {n_grains: 40, settle_time: 0.05, run_time: 0.12, transient_time: 0.02, dump_interval: 0.02}  # one grain layer at least (the mono-disperse bed)
  sweep:
    zip:
      - {bidisperse: [true, false], wall: [none, insulating]}
      - {charging: [patch, condenser, trapped], work_function_2: [4.5, 4.7, 4.5], wall_work_function: [4.5, 4.7, 4.5]}
