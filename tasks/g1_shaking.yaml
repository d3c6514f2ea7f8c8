# Unitree G1 on a fixed base grasping and shaking a bottle (thesis ch. 5, Fig. 5.3): a
# position and an orientation task per tool frame (the palms), the elbows' lateral position
# for the arms' self-motion, the waist held upright (weight 1), the right palm's pose
# relative to the left one and a posture of the upper body (both weight 0 until the teacher shakes: the posture then drives the
# shoulder pitch joints on a sine and holds the other arm and waist joints), a
# low-weight posture on all joints and the joint limits. The scripted teacher
# (tpgmm_wbc.scenarios.shaking.teacher) sets the targets, feed-forwards and weights every
# tick (docs/method.md, docs/task_stacks.md).
description: G1, fixed base, both palms' poses, elbows, upper-body posture, posture (shaking)
robot: g1
base: fixed
tick: 0.002          # s (two physics steps at 1 kHz)
solver: daqp
damping: 1.0e-9
tasks:
  - name: left_position
    type: position
    frame: left_tool
    gain: 50.0       # 1/s (the teacher's)
    weight: 10.0
  - name: left_orientation
    type: orientation
    frame: left_tool
    weight_axes: world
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
  - name: left_elbow
    type: position
    frame: left_elbow_link
    rows: [1]        # the elbow's lateral position: keeps the elbows out of the torso
    gain: 5.0
    weight: 0.05
  - name: right_elbow
    type: position
    frame: right_elbow_link
    rows: [1]
    gain: 5.0
    weight: 0.05
  - name: waist
    type: posture
    joints: [waist]
    gain: 5.0
    weight: 1.0      # keeps the torso upright (target: the start posture's waist)
  - name: hands
    type: relative_pose
    frame: right_tool
    root: left_tool
    gain: 50.0
    weight: 0.0      # the teacher raises it while shaking: the palms keep their grasp of the bottle
  - name: upper_body
    type: posture
    joints: [waist, left_arm, right_arm]
    gain: 50.0
    weight: 0.0      # the teacher raises it while shaking
  - name: posture
    type: posture
    joints: all
    gain: 1.0
    weight: 1.0e-3
limits:
  configuration: {gain: 0.9, margin: 0.02}
  velocity: {scale: 1.0}
