<?xml version="1.0"?>
<!-- Planar 3-link arm of thesis section 6.3.4, defined by tpgmm-wbc (robots/planar_3link.yaml).
     Links of 0.5, 0.4 and 0.3 m (uniform rods of 1.0, 0.8 and 0.5 kg) moving in the vertical
     x-z plane; every joint turns about -y, so a positive angle turns a link from +x towards +z.
     The base is a pedestal; the arm is mounted 1.3 m above the floor (base.position). -->
<robot name="planar_3link">
  <material name="pedestal"><color rgba="0.35 0.35 0.38 1"/></material>
  <link name="base_link">
    <inertial><origin xyz="0 0 -0.65"/><mass value="10.0"/><inertia ixx="1.0" ixy="0" ixz="0" iyy="1.0" iyz="0" izz="0.1"/></inertial>
    <visual><origin xyz="0 0 -0.65"/><geometry><box size="0.12 0.12 1.3"/></geometry><material name="pedestal"/></visual>
    <visual><origin xyz="0 -0.05 0" rpy="1.5707963267948966 0 0"/><geometry><cylinder radius="0.05" length="0.06"/></geometry><material name="pedestal"/></visual>
  </link>
  <joint name="joint1" type="revolute">
    <parent link="base_link"/><child link="link1"/>
    <origin xyz="0.0 0 0" rpy="0 0 0"/><axis xyz="0 -1 0"/>
    <limit lower="-3.1415926536" upper="3.1415926536" effort="60" velocity="5"/>
  </joint>
  <link name="link1">
    <inertial><origin xyz="0.25 0 0"/><mass value="1.0"/><inertia ixx="0.00045000" ixy="0" ixz="0" iyy="0.02105833" iyz="0" izz="0.02105833"/></inertial>
    <visual><origin xyz="0.25 0 0" rpy="0 1.5707963267948966 0"/><geometry><cylinder radius="0.03" length="0.5"/></geometry><material name="link1"><color rgba="0.85 0.45 0.15 1"/></material></visual>
    <collision><origin xyz="0.25 0 0" rpy="0 1.5707963267948966 0"/><geometry><cylinder radius="0.03" length="0.5"/></geometry></collision>
  </link>
  <joint name="joint2" type="revolute">
    <parent link="link1"/><child link="link2"/>
    <origin xyz="0.5 0 0" rpy="0 0 0"/><axis xyz="0 -1 0"/>
    <limit lower="-3.1415926536" upper="3.1415926536" effort="60" velocity="5"/>
  </joint>
  <link name="link2">
    <inertial><origin xyz="0.2 0 0"/><mass value="0.8"/><inertia ixx="0.00025000" ixy="0" ixz="0" iyy="0.01079167" iyz="0" izz="0.01079167"/></inertial>
    <visual><origin xyz="0.2 0 0" rpy="0 1.5707963267948966 0"/><geometry><cylinder radius="0.025" length="0.4"/></geometry><material name="link2"><color rgba="0.2 0.5 0.8 1"/></material></visual>
    <collision><origin xyz="0.2 0 0" rpy="0 1.5707963267948966 0"/><geometry><cylinder radius="0.025" length="0.4"/></geometry></collision>
  </link>
  <joint name="joint3" type="revolute">
    <parent link="link2"/><child link="link3"/>
    <origin xyz="0.4 0 0" rpy="0 0 0"/><axis xyz="0 -1 0"/>
    <limit lower="-3.1415926536" upper="3.1415926536" effort="60" velocity="5"/>
  </joint>
  <link name="link3">
    <inertial><origin xyz="0.15 0 0"/><mass value="0.5"/><inertia ixx="0.00010000" ixy="0" ixz="0" iyy="0.00380000" iyz="0" izz="0.00380000"/></inertial>
    <visual><origin xyz="0.15 0 0" rpy="0 1.5707963267948966 0"/><geometry><cylinder radius="0.02" length="0.3"/></geometry><material name="link3"><color rgba="0.3 0.7 0.35 1"/></material></visual>
    <collision><origin xyz="0.15 0 0" rpy="0 1.5707963267948966 0"/><geometry><cylinder radius="0.02" length="0.3"/></geometry></collision>
  </link>
</robot>
