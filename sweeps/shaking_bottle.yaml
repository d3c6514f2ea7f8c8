# Where the learned grasp-and-shake holds (docs/shaking.md, docs/sweeps.md): the bottle and its
# tray shifted from the nominal pose by -8 ... +12 cm along the base's x (away from the robot)
# and by -15 ... +15 cm along y (15 cells); the demonstrations' bottles lie within +-6 cm and +-20 deg of
# it. The scenario's learning (10 demonstrations, K = 10), learned once; full reproductions.
#   tpgmm-wbc sweep shaking_bottle
scenario: shaking
experiment: reproduce
design: grid
parameters:
  shift_x_m: [-0.08, 0.0, 0.12]
  shift_y_m: [-0.15, -0.075, 0.0, 0.075, 0.15]
metrics:
  - grasp_position_error_m
  - grasped
  - carry_position_error_m
  - shoulder_amplitude_ratio
  - shoulder_frequency_ratio
  - joint_margin_min_rad
  - qp_not_ok_ticks
figures:
  - {kind: heatmap, x: shift_x_m, y: shift_y_m, metric: grasp_position_error_m}
  - {kind: heatmap, x: shift_x_m, y: shift_y_m, metric: carry_position_error_m}
  - {kind: heatmap, x: shift_x_m, y: shift_y_m, metric: grasped}
