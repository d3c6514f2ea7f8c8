# The generalisation map of the sweeping skill (docs/sweeps.md): the demonstrated area turned
# about the torso axis from -90 to +45 deg (the scenario's extrapolation is -45), then shifted
# along the base's y both ways, up to 30 cm; per cell, how well the hands keep the
# demonstrated motion in the area's frame and how close the broom head comes to the sweep
# point. 50 cells of a full 8 s reproduction, one learning (the scenario's: 4
# demonstrations, K = 10).
#   tpgmm-wbc sweep sweeping_extrapolation
scenario: sweeping
experiment: extrapolate
design: grid
parameters:
  turn_deg: {start: -90, stop: 45, num: 10}
  shift_y_m: [-0.3, -0.15, 0.0, 0.15, 0.3]
fixed: {duration_s: 8.0}
metrics: [area_position_rmse_m, area_orientation_rmse_deg, head_to_sweep_point_m, joint_margin_min_rad, qp_not_ok_ticks]
figures:
  - {kind: heatmap, x: turn_deg, y: shift_y_m, metric: area_position_rmse_m}
  - {kind: heatmap, x: turn_deg, y: shift_y_m, metric: head_to_sweep_point_m}
  - {kind: heatmap, x: turn_deg, y: shift_y_m, metric: joint_margin_min_rad}
