# Planar 3-link arm of thesis 6.3.4: "vertical position" (the tool's height) and "point
# downwards" (the tool's rotation about the arm's axis) blended as two candidate strict
# hierarchies (6.6) with precisions w_orient I and w_pos I. Sweep the weights at run time
# with stack.controller.priority.set_weights((w_orient, w_pos)) (HierarchyBlend). The two
# tasks are components of the hierarchies only, not objectives of their own. The numbers
# are those of tpgmm_wbc/scenarios/planar_priorities.py (Figs. 6.9, 6.10).
description: Planar 3-link arm, soft weighting of two strict hierarchies
robot: planar_3link
tick: 0.01
solver: daqp
damping: 1.0e-2          # the candidates' weights A Gamma A^T have rank 2 on 3 joints
tasks:
  - name: vertical
    type: position
    frame: tool
    rows: [2]            # the height only
    gain: 5.0
    target: [0.0, 0.0, 2.1]   # 0.8 m above the shoulder (1.3 m): out of reach when pointing down
  - name: pointing
    type: orientation
    frame: tool
    rows: [1]            # the rotation about the arm's axis (world y)
    gain: 5.0
    target: [0.7071067811865476, 0.0, 0.7071067811865476, 0.0]   # tool x axis along -z
  - name: orientation_first
    type: hierarchy
    order: [pointing, vertical]
    form: thesis         # (6.6) as printed, projected means (the scenario's form)
    pinv_damping: 0.05
    weight: 1.0          # Gamma = w_orient I_2
  - name: position_first
    type: hierarchy
    order: [vertical, pointing]
    form: thesis         # (6.6) as printed, projected means (the scenario's form)
    pinv_damping: 0.05
    weight: 0.0          # Gamma = w_pos I_2
limits:
  configuration: {gain: 0.95}
  velocity: {scale: 1.0}
