# Talos on a fixed base holding a broom (thesis ch. 4): a position and an orientation task
# per tool frame, a low-weight posture and the joint limits. The sweeping scenario sets the
# hand tasks every tick: the teacher tracks its scripted motion (gain and feed-forward), the
# learned skill sets each task's weight from the TP-GMM's precision and its feed-forward
# from the spring-dampers (4.6, 4.8).
description: Talos, fixed base, both hands' positions and orientations, posture (sweeping)
robot: talos
base: fixed
tick: 0.002          # s (two physics steps at 1 kHz)
solver: daqp
damping: 1.0e-9
tasks:
  - name: left_position
    type: position
    frame: left_tool
    gain: 50.0       # 1/s (the teacher's; the learned skill sets its own)
    weight: 10.0
  - name: left_orientation
    type: orientation
    frame: left_tool
    weight_axes: world   # learned covariances are in world axes (quaternion.tangent_covariance)
    gain: 50.0
    weight: 1.0
  - name: right_position
    type: position
    frame: right_tool
    gain: 50.0
    weight: 10.0
  - name: right_orientation
    type: orientation
    frame: right_tool
    weight_axes: world
    gain: 50.0
    weight: 1.0
  - name: posture
    type: posture
    joints: all
    gain: 1.0
    weight: 1.0e-3
limits:
  configuration: {gain: 0.9, margin: 0.02}
  velocity: {scale: 1.0}
