<?xml version="1.0"?>
<!-- A quadrotor (2.5 kg) with a 7-joint arm under its body (yaw, pitch, yaw, pitch, yaw, pitch, yaw;
     hanging along -z_B at q = 0; the fifth joint's frame turned a quarter turn about z), 0.7 kg in
     all: the general model's benchmark at n = 7. -->
<robot name="arm7">
  <link name="base">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="2.5"/>
      <inertia ixx="0.05" ixy="0" ixz="0" iyy="0.05" iyz="0" izz="0.095"/>
    </inertial>
    <visual>
      <geometry><box size="0.5 0.5 0.1"/></geometry>
    </visual>
  </link>

  <joint name="joint1" type="revolute">
    <parent link="base"/>
    <child link="link1"/>
    <origin xyz="0 0 -0.06" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.9" upper="2.9" effort="4.0" velocity="4"/>
  </joint>

  <link name="link1">
    <inertial>
      <origin xyz="0 0 -0.04" rpy="0 0 0"/>
      <mass value="0.16"/>
      <inertia ixx="9.43e-05" ixy="0" ixz="0" iyy="9.43e-05" iyz="0" izz="1.8e-05"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.04"/>
      <geometry><cylinder radius="0.015" length="0.08"/></geometry>
    </visual>
  </link>

  <joint name="joint2" type="revolute">
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="0 0 -0.08" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.9" upper="2.9" effort="3.6" velocity="4"/>
  </joint>

  <link name="link2">
    <inertial>
      <origin xyz="0 0 -0.05" rpy="0 0 0"/>
      <mass value="0.14"/>
      <inertia ixx="0.000123" ixy="0" ixz="0" iyy="0.000123" iyz="0" izz="1.28e-05"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.05"/>
      <geometry><cylinder radius="0.0135" length="0.1"/></geometry>
    </visual>
  </link>

  <joint name="joint3" type="revolute">
    <parent link="link2"/>
    <child link="link3"/>
    <origin xyz="0 0 -0.1" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.9" upper="2.9" effort="3.2" velocity="4"/>
  </joint>

  <link name="link3">
    <inertial>
      <origin xyz="0 0 -0.04" rpy="0 0 0"/>
      <mass value="0.12"/>
      <inertia ixx="6.83e-05" ixy="0" ixz="0" iyy="6.83e-05" iyz="0" izz="8.64e-06"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.04"/>
      <geometry><cylinder radius="0.012" length="0.08"/></geometry>
    </visual>
  </link>

  <joint name="joint4" type="revolute">
    <parent link="link3"/>
    <child link="link4"/>
    <origin xyz="0 0 -0.08" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.9" upper="2.9" effort="2.8" velocity="4"/>
  </joint>

  <link name="link4">
    <inertial>
      <origin xyz="0 0 -0.05" rpy="0 0 0"/>
      <mass value="0.1"/>
      <inertia ixx="8.61e-05" ixy="0" ixz="0" iyy="8.61e-05" iyz="0" izz="5.51e-06"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.05"/>
      <geometry><cylinder radius="0.010499999999999999" length="0.1"/></geometry>
    </visual>
  </link>

  <joint name="joint5" type="revolute">
    <parent link="link4"/>
    <child link="link5"/>
    <origin xyz="0 0 -0.1" rpy="0 0 1.5707963267948966"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.9" upper="2.9" effort="2.4" velocity="4"/>
  </joint>

  <link name="link5">
    <inertial>
      <origin xyz="0 0 -0.03" rpy="0 0 0"/>
      <mass value="0.08"/>
      <inertia ixx="2.56e-05" ixy="0" ixz="0" iyy="2.56e-05" iyz="0" izz="3.24e-06"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.03"/>
      <geometry><cylinder radius="0.009" length="0.06"/></geometry>
    </visual>
  </link>

  <joint name="joint6" type="revolute">
    <parent link="link5"/>
    <child link="link6"/>
    <origin xyz="0 0 -0.06" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.9" upper="2.9" effort="2.0" velocity="4"/>
  </joint>

  <link name="link6">
    <inertial>
      <origin xyz="0 0 -0.03" rpy="0 0 0"/>
      <mass value="0.06"/>
      <inertia ixx="1.88e-05" ixy="0" ixz="0" iyy="1.88e-05" iyz="0" izz="1.69e-06"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.03"/>
      <geometry><cylinder radius="0.0075" length="0.06"/></geometry>
    </visual>
  </link>

  <joint name="joint7" type="revolute">
    <parent link="link6"/>
    <child link="link7"/>
    <origin xyz="0 0 -0.06" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.9" upper="2.9" effort="1.6" velocity="4"/>
  </joint>

  <link name="link7">
    <inertial>
      <origin xyz="0 0 -0.02" rpy="0 0 0"/>
      <mass value="0.04"/>
      <inertia ixx="5.69e-06" ixy="0" ixz="0" iyy="5.69e-06" iyz="0" izz="7.2e-07"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.02"/>
      <geometry><cylinder radius="0.005999999999999998" length="0.04"/></geometry>
    </visual>
  </link>
</robot>
