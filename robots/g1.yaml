# Unitree G1 (example-robot-data g1_29dof_rev_1_0.urdf): 3 waist joints shared by two 7-DoF
# arms, 6-DoF legs; about 35 kg. The COMAN analogue.
name: g1
description: Unitree G1 humanoid, 29 joints (3 waist + 2 x 7 arm + 2 x 6 leg)
source:
  package: example-robot-data
  path: robots/g1_description/urdf/g1_29dof_rev_1_0.urdf
base:
  link: pelvis
  mode: floating
  fixed_clearance: 0.01
joint_groups:
  waist: [waist_yaw_joint, waist_roll_joint, waist_pitch_joint]
  left_arm: [left_shoulder_pitch_joint, left_shoulder_roll_joint, left_shoulder_yaw_joint, left_elbow_joint,
             left_wrist_roll_joint, left_wrist_pitch_joint, left_wrist_yaw_joint]
  right_arm: [right_shoulder_pitch_joint, right_shoulder_roll_joint, right_shoulder_yaw_joint, right_elbow_joint,
              right_wrist_roll_joint, right_wrist_pitch_joint, right_wrist_yaw_joint]
  left_leg: [left_hip_pitch_joint, left_hip_roll_joint, left_hip_yaw_joint, left_knee_joint,
             left_ankle_pitch_joint, left_ankle_roll_joint]
  right_leg: [right_hip_pitch_joint, right_hip_roll_joint, right_hip_yaw_joint, right_knee_joint,
              right_ankle_pitch_joint, right_ankle_roll_joint]
frames:
  left_hand: {link: left_rubber_hand, role: hand}
  right_hand: {link: right_rubber_hand, role: hand}
  # tool centre point: the palm, 8 cm out of the wrist flange along the hand's x axis
  left_tool: {link: left_rubber_hand, role: tool, position: [0.08, 0.0, 0.0]}
  right_tool: {link: right_rubber_hand, role: tool, position: [0.08, 0.0, 0.0]}
  # sole centre: the four contact spheres of each foot span x in [-0.05, 0.12] at z = -0.035
  left_foot: {link: left_ankle_roll_link, role: foot, position: [0.035, 0.0, -0.035]}
  right_foot: {link: right_ankle_roll_link, role: foot, position: [0.035, 0.0, -0.035]}
# Knees slightly bent with flat feet (hip + knee + ankle pitch = 0); forearms forward.
home:
  left_hip_pitch_joint: -0.2
  left_knee_joint: 0.42
  left_ankle_pitch_joint: -0.22
  right_hip_pitch_joint: -0.2
  right_knee_joint: 0.42
  right_ankle_pitch_joint: -0.22
  left_shoulder_roll_joint: 0.15
  right_shoulder_roll_joint: -0.15
  left_elbow_joint: 0.3
  right_elbow_joint: 0.3
actuators:
  default: {frequency: 8.0, damping_ratio: 1.0, armature: 0.01, damping: 0.1}
  groups:
    waist: {frequency: 5.0, armature: 0.02}  # waist roll and pitch motors give 35 N m
    left_leg: {frequency: 8.0, armature: 0.03}
    right_leg: {frequency: 8.0, armature: 0.03}
view:
  lookat: [0.0, 0.0, 0.6]
  distance: 2.2
  azimuth: 150.0
  elevation: -12.0
