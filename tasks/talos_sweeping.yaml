# Talos on a fixed base holding a broom (thesis ch. 4): a position and an orientation task
# per tool frame, a low-weight posture and the joint limits. The sweeping scenario sets the
# hand tasks every tick: the teacher tracks its scripted motion (gain and feed-forward), the
# learned skill (tpgmm_wbc.skills.BimanualSkill, given to the loop) sets each task's target
# and feed-forward from the spring-dampers (4.6, 4.8) and its weight from the TP-GMM's
# precision. The model is learned at run time; a file naming a saved one would add
# `skills: [{type: bimanual, model: ..., object: ...}]` (docs/task_stacks.md).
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
    weight_axes: world   # the weight in world axes, as skills give orientation covariances (no rotation per
                         # tick; 'target' gives the same QP: tpgmm_wbc.skills.apply turns the covariance)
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
