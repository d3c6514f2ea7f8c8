# How the extrapolation moves with the learning: K and EM's seed, random design (each cell
# with its own K and seed learns its own model: 12 learnings).
#   tpgmm-wbc sweep sweeping_learning
scenario: sweeping
experiment: extrapolate
design: random
samples: 12
seed: 0
parameters:
  n_components: {low: 4, high: 14}
  seed: [0, 1, 2]
fixed: {duration_s: 8.0, turn_deg: -45.0}
metrics: [area_position_rmse_m, head_to_sweep_point_m]
figures:
  - {kind: heatmap, x: n_components, y: seed, metric: area_position_rmse_m}
