<?xml version="1.0"?>
<!-- A quadrotor (2 kg) with two 2-joint arms mounted left (+y_B) and right (-y_B) of its body, 0.05 m
     below it: shoulder and elbow pitch (axes y_B), hanging along -z_B at q = 0. Each arm: 0.12 m and
     0.10 m links of 0.07 kg and 0.05 kg (servos included). -->
<robot name="dual_arm">
  <link name="base">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="2.0"/>
      <inertia ixx="0.045" ixy="0" ixz="0" iyy="0.045" iyz="0" izz="0.085"/>
    </inertial>
    <visual>
      <geometry><box size="0.5 0.5 0.1"/></geometry>
    </visual>
  </link>

  <joint name="left_shoulder" type="revolute">
    <parent link="base"/>
    <child link="left_upper"/>
    <origin xyz="0 0.15 -0.05" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.9" upper="2.9" effort="3" velocity="4"/>
  </joint>

  <link name="left_upper">
    <inertial>
      <origin xyz="0 0 -0.06" rpy="0 0 0"/>
      <mass value="0.07"/>
      <inertia ixx="8.65e-05" ixy="0" ixz="0" iyy="8.65e-05" iyz="0" izz="5.04e-06"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.06"/>
      <geometry><cylinder radius="0.012" length="0.12"/></geometry>
    </visual>
  </link>

  <joint name="left_elbow" type="revolute">
    <parent link="left_upper"/>
    <child link="left_lower"/>
    <origin xyz="0 0 -0.12" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.9" upper="2.9" effort="1.5" velocity="4"/>
  </joint>

  <link name="left_lower">
    <inertial>
      <origin xyz="0 0 -0.05" rpy="0 0 0"/>
      <mass value="0.05"/>
      <inertia ixx="4.29e-05" ixy="0" ixz="0" iyy="4.29e-05" iyz="0" izz="2.5e-06"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.05"/>
      <geometry><cylinder radius="0.01" length="0.1"/></geometry>
    </visual>
  </link>

  <joint name="right_shoulder" type="revolute">
    <parent link="base"/>
    <child link="right_upper"/>
    <origin xyz="0 -0.15 -0.05" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.9" upper="2.9" effort="3" velocity="4"/>
  </joint>

  <link name="right_upper">
    <inertial>
      <origin xyz="0 0 -0.06" rpy="0 0 0"/>
      <mass value="0.07"/>
      <inertia ixx="8.65e-05" ixy="0" ixz="0" iyy="8.65e-05" iyz="0" izz="5.04e-06"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.06"/>
      <geometry><cylinder radius="0.012" length="0.12"/></geometry>
    </visual>
  </link>

  <joint name="right_elbow" type="revolute">
    <parent link="right_upper"/>
    <child link="right_lower"/>
    <origin xyz="0 0 -0.12" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.9" upper="2.9" effort="1.5" velocity="4"/>
  </joint>

  <link name="right_lower">
    <inertial>
      <origin xyz="0 0 -0.05" rpy="0 0 0"/>
      <mass value="0.05"/>
      <inertia ixx="4.29e-05" ixy="0" ixz="0" iyy="4.29e-05" iyz="0" izz="2.5e-06"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.05"/>
      <geometry><cylinder radius="0.01" length="0.1"/></geometry>
    </visual>
  </link>
</robot>
