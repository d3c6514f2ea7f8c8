# Talos standing on its feet (floating base in physics): the feet are hard equality
# constraints, the centre of mass stays over the support, both hands follow targets and a
# posture regularises the rest.
description: Talos, floating base, feet fixed, CoM, both hands, posture
robot: talos
base: floating
tick: 0.002
solver: daqp
damping: 1.0e-9
tasks:
  - name: left_foot
    type: frame_pose
    frame: left_foot
    hard: true       # J v = -K e exactly: the foot stays where it stands
    gain: 20.0       # 1/s: corrects contact creep without fighting the contact (100 does)
  - name: right_foot
    type: frame_pose
    frame: right_foot
    hard: true
    gain: 20.0
  - name: com
    type: com
    gain: 50.0
    weight: [100.0, 100.0, 10.0]   # horizontal CoM (balance) before height
  - name: left_hand
    type: position
    frame: left_tool
    gain: 100.0      # K dt = 0.2 at the 2 ms tick; the feed-forward does the rest
    weight: 10.0
  - name: right_hand
    type: position
    frame: right_tool
    gain: 100.0      # K dt = 0.2 at the 2 ms tick; the feed-forward does the rest
    weight: 10.0
  - name: torso
    type: orientation
    frame: torso_2_link
    gain: 10.0
    weight: 1.0
  - name: posture
    type: posture
    joints: all
    gain: 2.0
    weight: 1.0e-2
limits:
  configuration: {gain: 0.9, margin: 0.02}
  velocity: {scale: 0.5}
