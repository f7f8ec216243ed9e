<?xml version="1.0"?>
<!-- The product's default mobile manipulator (plant preset "default", docs/plant.md) as a URDF:
     a differential-drive base with the seed's planar 3R arm mounted 0.10 m ahead of the axle
     and 0.25 m above it, turning in the vertical plane of the heading. Loading it with
       "plant": { "urdf": { "file": "default_robot.urdf", "tip_link": "tool0",
                            "wheels": { "right": "right_wheel_joint", "left": "left_wheel_joint" } } }
     gives the preset's dynamics (tests/plant/urdf_test.cpp checks them to 1e-12).
     Frames: base_link sits at the midpoint of the wheel centres, x forward, y left, z up. -->
<robot name="default_mobile_manipulator">
  <link name="base_link">
    <!-- Chassis: 16 kg, centre of mass 0.05 m ahead of the axle; 0.0537 kg m^2 about the
         vertical through it (only the yaw inertia enters a planar base's dynamics). -->
    <inertial>
      <origin xyz="0.05 0 0.08" rpy="0 0 0"/>
      <mass value="16.0"/>
      <inertia ixx="0.2" ixy="0" ixz="0" iyy="0.2" iyz="0" izz="0.0537"/>
    </inertial>
    <collision>
      <origin xyz="0.05 0 0.08" rpy="0 0 0"/>
      <geometry><box size="0.5 0.4 0.16"/></geometry>
    </collision>
  </link>

  <!-- Drive wheels: radius 0.095 m, 0.25 kg, 0.0011 kg m^2 about the axle and 0.0023 kg m^2
       (wheel and motor) about a diameter; motors saturate at 10 N m. -->
  <joint name="right_wheel_joint" type="continuous">
    <parent link="base_link"/>
    <child link="right_wheel"/>
    <origin xyz="0 -0.24 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit effort="10.0" velocity="30.0"/>
    <dynamics damping="0.01" friction="0.05"/>
  </joint>
  <link name="right_wheel">
    <inertial>
      <mass value="0.25"/>
      <inertia ixx="0.0023" ixy="0" ixz="0" iyy="0.0011" iyz="0" izz="0.0023"/>
    </inertial>
    <collision>
      <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.095" length="0.04"/></geometry>
    </collision>
  </link>
  <joint name="left_wheel_joint" type="continuous">
    <parent link="base_link"/>
    <child link="left_wheel"/>
    <origin xyz="0 0.24 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit effort="10.0" velocity="30.0"/>
    <dynamics damping="0.01" friction="0.05"/>
  </joint>
  <link name="left_wheel">
    <inertial>
      <mass value="0.25"/>
      <inertia ixx="0.0023" ixy="0" ixz="0" iyy="0.0011" iyz="0" izz="0.0023"/>
    </inertial>
    <collision>
      <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.095" length="0.04"/></geometry>
    </collision>
  </link>

  <!-- The arm: three revolute joints about the mount's z axis (the base's -y), links of
       0.30, 0.25 and 0.15 m as slender rods of 2.0, 1.5 and 0.5 kg (I = m L^2 / 12 about the
       centre, none about the rod), joint torque limits 20, 10 and 5 N m. -->
  <joint name="shoulder" type="revolute">
    <parent link="base_link"/>
    <child link="upper_arm"/>
    <origin xyz="0.10 0 0.25" rpy="1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.14159" upper="3.14159" effort="20.0" velocity="5.0"/>
    <dynamics damping="0.02" friction="0.05"/>
  </joint>
  <link name="upper_arm">
    <inertial>
      <origin xyz="0.15 0 0" rpy="0 0 0"/>
      <mass value="2.0"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0.015" iyz="0" izz="0.015"/>
    </inertial>
  </link>
  <joint name="elbow" type="revolute">
    <parent link="upper_arm"/>
    <child link="forearm"/>
    <origin xyz="0.30 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.14159" upper="3.14159" effort="10.0" velocity="5.0"/>
    <dynamics damping="0.02" friction="0.05"/>
  </joint>
  <link name="forearm">
    <inertial>
      <origin xyz="0.125 0 0" rpy="0 0 0"/>
      <mass value="1.5"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0.0078125" iyz="0" izz="0.0078125"/>
    </inertial>
  </link>
  <joint name="wrist" type="revolute">
    <parent link="forearm"/>
    <child link="hand"/>
    <origin xyz="0.25 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.14159" upper="3.14159" effort="5.0" velocity="5.0"/>
    <dynamics damping="0.02" friction="0.05"/>
  </joint>
  <link name="hand">
    <inertial>
      <origin xyz="0.075 0 0" rpy="0 0 0"/>
      <mass value="0.5"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0.0009375" iyz="0" izz="0.0009375"/>
    </inertial>
  </link>
  <!-- The end effector: the far end of the hand. -->
  <joint name="tool_joint" type="fixed">
    <parent link="hand"/>
    <child link="tool0"/>
    <origin xyz="0.15 0 0" rpy="0 0 0"/>
  </joint>
  <link name="tool0"/>
</robot>
