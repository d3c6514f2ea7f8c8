# Talos on a fixed base: both tool frames (poses) and a weak posture on every joint.
# The tick and costs of the issue's speed benchmark (hands cost 1, posture 1e-3).
description: Talos, fixed base, two hand pose tasks and a posture
robot: talos
base: fixed
tick: 0.002          # s (two physics steps at 1 kHz)
solver: daqp
damping: 1.0e-12
tasks:
  - name: left_hand
    type: frame_pose
    frame: left_tool
    gain: 50.0       # 1/s: errors decay in ~20 ms
    weight: 1.0      # [m; rad] errors weigh alike
  - name: right_hand
    type: frame_pose
    frame: right_tool
    gain: 50.0
    weight: 1.0
  - name: posture
    type: posture
    joints: all
    gain: 5.0
    weight: 1.0e-3
limits:
  configuration: {gain: 0.95}
  velocity: {scale: 1.0}
