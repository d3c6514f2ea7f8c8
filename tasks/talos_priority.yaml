# Left hand over right hand as strict levels (fixed base): when both targets cannot be
# reached, the left one still is and the right does its best; the posture comes last.
description: Talos, fixed base, left hand strictly over the right hand
robot: talos
base: fixed
tick: 0.002
solver: daqp
damping: 1.0e-12
tasks:
  - name: left_hand
    type: position
    frame: left_tool
    gain: 50.0
  - name: right_hand
    type: position
    frame: right_tool
    gain: 50.0
  - name: posture
    type: posture
    joints: all
    gain: 5.0
    weight: 1.0e-3
levels:
  - [left_hand]
  - [right_hand]
  - [posture]
limits:
  configuration: {gain: 0.95}
  # Without velocity limits an unreachable right-hand target asks for metres per tick; the
  # first-order null space of the left hand then no longer holds over the step.
  velocity: {scale: 1.0}
