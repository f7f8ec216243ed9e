<?xml version="1.0"?>
<!-- A six-joint industrial arm with the kinematics of a UR5 (shoulder offsets, 0.425 m upper arm,
     0.392 m forearm, three wrist joints) and round-number inertial data written for the tests
     and the fixed-base tuning example; not the manufacturer's inertial parameters. The axes
     alternate between z and y of the joint frames, the inertia tensors have products of
     inertia, and a camera hangs off the forearm on a fixed joint (merged into the forearm). -->
<robot name="ur5_like">
  <link name="world"/>
  <joint name="world_joint" type="fixed">
    <parent link="world"/>
    <child link="base_link"/>
    <origin xyz="0 0 0.1" rpy="0 0 0.3"/>
  </joint>
  <link name="base_link">
    <inertial>
      <mass value="4.0"/>
      <inertia ixx="0.0061" ixy="0" ixz="0" iyy="0.0061" iyz="0" izz="0.0056"/>
    </inertial>
  </link>

  <joint name="shoulder_pan_joint" type="revolute">
    <parent link="base_link"/>
    <child link="shoulder_link"/>
    <origin xyz="0 0 0.089159" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.2832" upper="6.2832" effort="150.0" velocity="3.15"/>
    <dynamics damping="0.5" friction="1.0"/>
  </joint>
  <link name="shoulder_link">
    <inertial>
      <origin xyz="0 0.002 0.001" rpy="0 0 0"/>
      <mass value="3.7"/>
      <inertia ixx="0.0103" ixy="0.0001" ixz="0" iyy="0.0103" iyz="0.0002" izz="0.0067"/>
    </inertial>
  </link>

  <joint name="shoulder_lift_joint" type="revolute">
    <parent link="shoulder_link"/>
    <child link="upper_arm_link"/>
    <origin xyz="0 0.13585 0" rpy="0 1.5707963267948966 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-6.2832" upper="6.2832" effort="150.0" velocity="3.15"/>
    <dynamics damping="0.5" friction="1.0"/>
  </joint>
  <link name="upper_arm_link">
    <inertial>
      <origin xyz="0 0 0.28" rpy="0.05 0 0"/>
      <mass value="8.393"/>
      <inertia ixx="0.2269" ixy="0.0005" ixz="-0.0011" iyy="0.2269" iyz="0" izz="0.0151"/>
    </inertial>
  </link>

  <joint name="elbow_joint" type="revolute">
    <parent link="upper_arm_link"/>
    <child link="forearm_link"/>
    <origin xyz="0 -0.1197 0.425" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-3.1416" upper="3.1416" effort="150.0" velocity="3.15"/>
    <dynamics damping="0.3" friction="0.8"/>
  </joint>
  <link name="forearm_link">
    <inertial>
      <origin xyz="0 0 0.25" rpy="0 0 0"/>
      <mass value="2.275"/>
      <inertia ixx="0.0494" ixy="0" ixz="0.0003" iyy="0.0494" iyz="0" izz="0.004"/>
    </inertial>
  </link>
  <joint name="camera_joint" type="fixed">
    <parent link="forearm_link"/>
    <child link="camera_link"/>
    <origin xyz="0.04 0.03 0.2" rpy="0.3 -0.2 1.0"/>
  </joint>
  <link name="camera_link">
    <inertial>
      <origin xyz="0.01 0 0.005" rpy="0 0 0"/>
      <mass value="0.15"/>
      <inertia ixx="0.0001" ixy="0" ixz="0" iyy="0.00012" iyz="0" izz="0.00008"/>
    </inertial>
  </link>

  <joint name="wrist_1_joint" type="revolute">
    <parent link="forearm_link"/>
    <child link="wrist_1_link"/>
    <origin xyz="0 0 0.39225" rpy="0 1.5707963267948966 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-6.2832" upper="6.2832" effort="28.0" velocity="3.2"/>
    <dynamics damping="0.1" friction="0.3"/>
  </joint>
  <link name="wrist_1_link">
    <inertial>
      <origin xyz="0 0.093 0" rpy="0 0 0"/>
      <mass value="1.219"/>
      <inertia ixx="0.0022" ixy="0" ixz="0" iyy="0.0021" iyz="0.0001" izz="0.0022"/>
    </inertial>
  </link>

  <joint name="wrist_2_joint" type="revolute">
    <parent link="wrist_1_link"/>
    <child link="wrist_2_link"/>
    <origin xyz="0 0.093 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.2832" upper="6.2832" effort="28.0" velocity="3.2"/>
    <dynamics damping="0.1" friction="0.3"/>
  </joint>
  <link name="wrist_2_link">
    <inertial>
      <origin xyz="0 0 0.09465" rpy="0 0 0"/>
      <mass value="1.219"/>
      <inertia ixx="0.0022" ixy="0" ixz="0" iyy="0.0022" iyz="0" izz="0.0021"/>
    </inertial>
  </link>

  <joint name="wrist_3_joint" type="revolute">
    <parent link="wrist_2_link"/>
    <child link="wrist_3_link"/>
    <origin xyz="0 0 0.09465" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-6.2832" upper="6.2832" effort="28.0" velocity="3.2"/>
    <dynamics damping="0.1" friction="0.3"/>
  </joint>
  <link name="wrist_3_link">
    <inertial>
      <origin xyz="0 0.065 0" rpy="0 0 0"/>
      <mass value="0.1879"/>
      <inertia ixx="0.00017" ixy="0" ixz="0" iyy="0.00027" iyz="0" izz="0.00017"/>
    </inertial>
  </link>

  <joint name="ee_fixed_joint" type="fixed">
    <parent link="wrist_3_link"/>
    <child link="tool0"/>
    <origin xyz="0 0.0823 0" rpy="0 0 1.5707963267948966"/>
  </joint>
  <link name="tool0"/>
</robot>
