# Unitree G1 on a fixed base, both palms' positions blended as two candidate strict
# hierarchies (thesis ch. 6): left hand first, right hand first. Each candidate proposes
# its strict solution with the covariance of its learned Gaussian (form: product, the
# Gaussian product of §6.2.2); the priorities skill sets those covariances from the model
# file every tick (docs/priorities.md). The waist is shared by both arms, so when both
# targets cannot be reached the learned priority decides which hand does. A low-weight
# posture and the joint limits complete the QP.
description: G1, fixed base, both hands as two candidate strict hierarchies with learned priorities
robot: g1
base: fixed
tick: 0.002
solver: daqp
# lambda ||v||^2: each learned candidate's precision reaches ~4e6 in its 6 directions and
# leaves the other 17 to the posture (1e-3); at 1e-6 an active bound (the waist pitch) threw
# the solution along them at 11 rad/s (condition number 4e9). Damping slows those directions
# but, unlike a heavier posture, does not move where the hands settle.
damping: 10.0
tasks:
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
    gain: 1.0
    weight: 1.0e-3
limits:
  configuration: {gain: 0.9, margin: 0.02}
  velocity: {scale: 1.0}
skills:
  - type: priorities
    model: models/g1_priorities_left.npz   # learned from a left-first demonstration
    candidates: [left_first, right_first]
    # each task's own block of the learned covariances: their cross-task correlation comes
    # from the symmetric demonstration and bound one hand to the other (docs/priorities.md)
    covariance: per_task
