# Powder spreading vs cohesion (docs/recoater.md).
# Bo in 0..4 on the spec's machine (L = 300 d, h = 15 d, gap L/10, L/4 per second, layers of 3 d),
# 3 layers per run, 3 repeats with distinct seeds: 5 x 3 = 15 runs.
#   python -m driver study studies/recoater_bond.yaml plan       (count and cost, writes nothing)
#   python -m driver study studies/recoater_bond.yaml submit     (Slurm job arrays) or: run (locally)
#   python -m driver study studies/recoater_bond.yaml plot       (sigma_mean and packing_mean vs Bo)
# --quick: a 40 d container, one layer, Bo 0 and 4, a few seconds each.
study: recoater-bond
description: top-surface roughness sigma*/R and packing of spread layers vs the Bond number
scenario: recoater
preset: cohesive              # L = 300 d, h = 15 d, layers of 3 d
base:
  n_layers: 3
sweep:
  bond: [0, 1, 2, 3, 4]
repeats: 3
base_seed: 31337
ranks: 2
results: runs/study-recoater-bond
cluster:
  scheduler: slurm
  wall_time: auto
  memory: 2G
plots:
  results: [sigma_mean, packing_mean]
  against: [bond]
quick:
  base: {length: 40, depth: 6, gap: 8, n_layers: 1, radius: 0.002, speed: 0.4, fill_time: 0.15, rest_time: 0.05}
  sweep:
    bond: [0, 4]
  repeats: 1
  ranks: 1
