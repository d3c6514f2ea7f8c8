# PAL Robotics Talos (example-robot-data talos_reduced.urdf): 2 torso joints shared by two
# 7-DoF arms, 6-DoF legs, 2-DoF head, 1-DoF grippers; about 95 kg. The WALK-MAN analogue.
name: talos
description: PAL Talos humanoid, 32 joints (2 torso + 2 x 7 arm + 2 x 6 leg + 2 head + 2 gripper)
source:
  package: example-robot-data
  path: robots/talos_data/robots/talos_reduced.urdf
base:
  link: base_link
  mode: floating
  fixed_clearance: 0.01
joint_groups:
  torso: [torso_1_joint, torso_2_joint]
  head: [head_1_joint, head_2_joint]
  left_arm: [arm_left_1_joint, arm_left_2_joint, arm_left_3_joint, arm_left_4_joint,
             arm_left_5_joint, arm_left_6_joint, arm_left_7_joint]
  right_arm: [arm_right_1_joint, arm_right_2_joint, arm_right_3_joint, arm_right_4_joint,
              arm_right_5_joint, arm_right_6_joint, arm_right_7_joint]
  grippers: [gripper_left_joint, gripper_right_joint]
  left_leg: [leg_left_1_joint, leg_left_2_joint, leg_left_3_joint, leg_left_4_joint,
             leg_left_5_joint, leg_left_6_joint]
  right_leg: [leg_right_1_joint, leg_right_2_joint, leg_right_3_joint, leg_right_4_joint,
              leg_right_5_joint, leg_right_6_joint]
frames:
  left_hand: {link: gripper_left_base_link, role: hand}
  right_hand: {link: gripper_right_base_link, role: hand}
  # tool centre point: between the fingertips, 12 cm below the gripper base
  left_tool: {link: gripper_left_base_link, role: tool, position: [0.0, 0.0, -0.12]}
  right_tool: {link: gripper_right_base_link, role: tool, position: [0.0, 0.0, -0.12]}
  left_foot: {link: left_sole_link, role: foot}
  right_foot: {link: right_sole_link, role: foot}
# The SRDF's half-sitting legs; shoulders turned in and elbows bent so that both forearms
# point forward, hands in front of the torso.
home:
  torso_2_joint: 0.006761
  arm_left_1_joint: 0.0
  arm_left_2_joint: 0.173046
  arm_left_3_joint: -0.0002
  arm_left_4_joint: -1.3
  arm_left_7_joint: 0.1
  arm_right_1_joint: 0.0
  arm_right_2_joint: -0.173046
  arm_right_3_joint: 0.0002
  arm_right_4_joint: -1.3
  arm_right_7_joint: 0.1
  leg_left_3_joint: -0.411354
  leg_left_4_joint: 0.859395
  leg_left_5_joint: -0.448041
  leg_left_6_joint: -0.001708
  leg_right_3_joint: -0.411354
  leg_right_4_joint: 0.859395
  leg_right_5_joint: -0.448041
  leg_right_6_joint: -0.001708
# Joint impedance (docs/robots.md, "Joint layer"): every joint's tracking error is a
# critically damped second-order system of this natural frequency, through the model's own
# inertia (inverse dynamics), so light wrists and heavy shoulders respond alike.
actuators:
  default: {frequency: 8.0, damping_ratio: 1.0, armature: 0.05, damping: 0.5}
  groups:
    torso: {frequency: 8.0, armature: 0.1}
    head: {frequency: 5.0, armature: 0.01}
    grippers: {frequency: 5.0, armature: 0.001, damping: 0.05}
    left_leg: {frequency: 8.0, armature: 0.1}
    right_leg: {frequency: 8.0, armature: 0.1}
view:
  lookat: [0.0, 0.0, 0.85]
  distance: 3.0
  azimuth: 150.0
  elevation: -12.0
