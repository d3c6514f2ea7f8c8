# Unitree G1 on a fixed base running the learned shaking skill (thesis ch. 5): one posture
# task over the upper body (waist and both arms, the joints of the model) whose target,
# feed-forward and weight the configuration-space skill sets every tick — the product of
# the frames' candidate configurations (the bottle frame (5.15) through the upper-body
# pseudo-inverse, the joint frame (5.13)) and its precision (docs/method.md §5,
# docs/shaking.md); a low-weight posture on all joints and the joint limits.
# The model file is the one `tpgmm-wbc run shaking` learns (out/shaking/model/shaking.npz);
# the shipped copy lets the stack run without the scenario.
description: G1, fixed base, the learned shaking skill as one joint-space task (ch. 5)
robot: g1
base: fixed
tick: 0.002          # s (two physics steps at 1 kHz)
solver: daqp
damping: 1.0e-9
tasks:
  - name: configuration
    type: posture
    joints: [waist, left_arm, right_arm]   # the model's joints, in its order
    gain: 20.0       # 1/s: feedback on the product (its rate is the feed-forward); 1/tick lands on it
    weight: 1.0      # replaced every tick by the learned precision
  - name: posture
    type: posture
    joints: all
    gain: 1.0
    weight: 1.0e-3
limits:
  configuration: {gain: 0.9, margin: 0.02}
  velocity: {scale: 1.0}
skills:
  - type: configuration
    model: models/g1_shaking.npz
    task: configuration
    object: {position: [0.36, 0.0, 0.9], orientation: [1.0, 0.0, 0.0, 0.0]}   # the nominal bottle (tray) pose
