# Planar 3-link arm of thesis section 6.3.4 (task priorities "vertical position" and
# "point downwards"). Defined by the project: robots/planar_3link.urdf, links 0.5, 0.4 and
# 0.3 m in the vertical x-z plane, mounted on a pedestal 1.3 m above the floor.
name: planar_3link
description: Planar 3-link arm (thesis 6.3.4), links 0.5/0.4/0.3 m, vertical x-z plane
source:
  package: project
  path: planar_3link.urdf
base:
  link: base_link
  mode: fixed
  modes: [fixed]
  position: [0.0, 0.0, 1.3]
joint_groups:
  arm: [joint1, joint2, joint3]
frames:
  tool: {link: link3, role: tool, position: [0.3, 0.0, 0.0]}
  elbow: {link: link2, role: other}
  wrist: {link: link3, role: other}
# q_init of the thesis experiment: [pi/2 + 0.5, -1, -pi/2 + 0.5]
home:
  joint1: 2.0707963267948966
  joint2: -1.0
  joint3: -1.0707963267948966
actuators:
  default: {frequency: 5.0, damping_ratio: 1.0, armature: 0.01}
view:
  lookat: [0.0, 0.0, 1.2]
  distance: 3.2
  azimuth: 90.0
  elevation: -5.0
