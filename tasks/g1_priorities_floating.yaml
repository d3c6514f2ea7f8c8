# Unitree G1 standing on its feet (floating base), both palms' positions blended as two
# candidate strict hierarchies (thesis ch. 6) as in g1_priorities.yaml: left hand first,
# right hand first, each proposing its strict solution with the covariance of its learned
# Gaussian (form: product); the priorities skill sets those covariances from the model file
# (docs/priorities.md). Both feet and the horizontal CoM are hard constraints; the candidates
# are built in their null space (each candidate's strict solution keeps the feet), and the
# QP enforces them.
description: G1, floating base, feet fixed, CoM, both hands as two candidate strict hierarchies with learned priorities
robot: g1
base: floating
tick: 0.002
solver: daqp
damping: 10.0        # as tasks/g1_priorities.yaml: each candidate's weight has rank 6 on 35 velocity coordinates
tasks:
  - name: left_foot
    type: frame_pose
    frame: left_foot
    hard: true       # J v = -K e exactly: the foot stays where it stands
    gain: 20.0
  - name: right_foot
    type: frame_pose
    frame: right_foot
    hard: true
    gain: 20.0
  - name: com
    type: com
    rows: [0, 1]     # the horizontal CoM only (balance over the support); its height is free
    hard: true       # a constraint like the feet (a soft CoM lets the arms pull it away)
    gain: 20.0
  - name: left_hand
    type: position
    frame: left_tool
    gain: 10.0
  - name: right_hand
    type: position
    frame: right_tool
    gain: 10.0
  - name: left_first
    type: hierarchy
    order: [left_hand, right_hand]
    form: product
    pinv_damping: 0.05
    saturation: true    # joints its strict solution drives past a limit stand still; the others take over
  - name: right_first
    type: hierarchy
    order: [right_hand, left_hand]
    form: product
    pinv_damping: 0.05
    saturation: true    # joints its strict solution drives past a limit stand still; the others take over
  - name: posture
    type: posture
    joints: all
    gain: 2.0
    weight: 1.0e-2   # (1e-3: the knees fold and the pelvis sinks 4 cm in physics)
limits:
  configuration: {gain: 0.9, margin: 0.02}
  velocity: {scale: 1.0}
skills:
  - type: priorities
    model: models/g1_priorities_left.npz   # learned from a left-first demonstration (fixed base)
    candidates: [left_first, right_first]
    # each task's own block of the learned covariances: their cross-task correlation comes
    # from the symmetric demonstration and bound one hand to the other (docs/priorities.md)
    covariance: per_task
