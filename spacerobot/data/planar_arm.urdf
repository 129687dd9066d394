<?xml version="1.0"?>
<!-- A 2-joint planar arm (two links of 0.8 m and 0.6 m turning in the mount's xy plane) for the
     free-flying base: the smallest URDF robot of the tests (tests/test_robot_table.py,
     tests/test_native_robots.py). Joint 2 turns about -z, so pinocchio makes it a
     RevoluteUnaligned joint: the native FMUs' unaligned joint is exercised by a real robot. -->
<robot name="planar_arm">
  <link name="mount"/>
  <link name="upper">
    <inertial>
      <origin xyz="0.4 0 0" rpy="0 0 0"/>
      <mass value="6.0"/>
      <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.33" iyz="0" izz="0.33"/>
    </inertial>
  </link>
  <link name="fore">
    <inertial>
      <origin xyz="0.3 0.01 0" rpy="0 0 0"/>
      <mass value="4.0"/>
      <inertia ixx="0.008" ixy="0.001" ixz="0" iyy="0.125" iyz="0" izz="0.125"/>
    </inertial>
  </link>
  <link name="hand"/>
  <joint name="shoulder" type="revolute">
    <parent link="mount"/>
    <child link="upper"/>
    <origin xyz="0 0 0.1" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.5" upper="2.5" effort="50" velocity="2"/>
  </joint>
  <joint name="elbow" type="revolute">
    <parent link="upper"/>
    <child link="fore"/>
    <origin xyz="0.8 0 0" rpy="0 0 0.3"/>
    <axis xyz="0 0 -1"/>
    <limit lower="-2.0" upper="2.0" effort="30" velocity="2"/>
  </joint>
  <joint name="wrist" type="fixed">
    <parent link="fore"/>
    <child link="hand"/>
    <origin xyz="0.6 0 0" rpy="0 0 0"/>
  </joint>
</robot>
