# Which pushes the sweeping skill survives: the right hand pushed along -y and twisted about
# z (the scenario's push is -40 N, 4 N m for 1 s from 3 s), on the stiff joint layer.
#   tpgmm-wbc sweep sweeping_push
scenario: sweeping
experiment: perturb
design: grid
parameters:
  push_force_y_N: [-80, -60, -40, -20, 0]
  push_torque_z_Nm: [0, 4, 8]
fixed: {duration_s: 6.0}
metrics: [relative_position_error_m, relative_angle_error_deg, right_hand_displacement_m, recovery_time_s]
figures:
  - {kind: heatmap, x: push_force_y_N, y: push_torque_z_Nm, metric: relative_position_error_m}
