# Where the learned priority decides (docs/priorities.md, docs/sweeps.md): both hands' targets
# moved outwards from 20 to 50 cm, for the left-first and the right-first demonstration
# (two learnings); G1 on a fixed base. The scenario's own cases are 0.30 m (both reachable)
# and 0.40 m (not both: the demonstrated first hand should keep its target).
#   tpgmm-wbc sweep priorities_reach
scenario: priorities
experiment: reproduce
design: grid
parameters:
  right_first: [0, 1]
  lateral_m: {start: 0.2, stop: 0.5, num: 7}
metrics: [primary_error_max_m, secondary_error_max_m, secondary_error_mean_m, qp_not_ok_ticks]
figures:
  - {kind: curve, x: lateral_m, metric: secondary_error_max_m}
  - {kind: curve, x: lateral_m, metric: primary_error_max_m}
