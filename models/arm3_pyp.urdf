<?xml version="1.0"?>
<!-- A quadrotor (1.5 kg, a 450 mm frame) with a 3-joint arm under its body in the common
     aerial-manipulator layout: shoulder pitch (y), wrist yaw (z), wrist pitch (y). At
     q = 0 the arm reaches forward along +x_B; a gripper is fixed to the last link (merged
     into it). Link masses include their servos; inertias are those of slender rods with the
     servo's mass at the joint. -->
<robot name="arm3_pyp">
  <link name="base">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="1.5"/>
      <inertia ixx="0.029" ixy="0" ixz="0" iyy="0.029" iyz="0" izz="0.055"/>
    </inertial>
    <visual>
      <geometry><box size="0.45 0.45 0.08"/></geometry>
    </visual>
  </link>

  <joint name="shoulder_pitch" type="revolute">
    <parent link="base"/>
    <child link="upper_arm"/>
    <origin xyz="0.02 0 -0.06" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.57" upper="1.57" effort="3" velocity="6"/>
  </joint>

  <link name="upper_arm">
    <inertial>
      <origin xyz="0.06 0 0" rpy="0 0 0"/>
      <mass value="0.09"/>
      <inertia ixx="0.000006" ixy="0" ixz="0" iyy="0.00021" iyz="0" izz="0.00021"/>
    </inertial>
    <visual>
      <origin xyz="0.075 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.012" length="0.15"/></geometry>
    </visual>
  </link>

  <joint name="wrist_yaw" type="revolute">
    <parent link="upper_arm"/>
    <child link="wrist"/>
    <origin xyz="0.15 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.57" upper="1.57" effort="1.5" velocity="6"/>
  </joint>

  <link name="wrist">
    <inertial>
      <origin xyz="0.02 0 0" rpy="0 0 0"/>
      <mass value="0.06"/>
      <inertia ixx="0.000008" ixy="0" ixz="0" iyy="0.000018" iyz="0" izz="0.000018"/>
    </inertial>
    <visual>
      <origin xyz="0.025 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.012" length="0.05"/></geometry>
    </visual>
  </link>

  <joint name="wrist_pitch" type="revolute">
    <parent link="wrist"/>
    <child link="forearm"/>
    <origin xyz="0.05 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.57" upper="1.57" effort="1.5" velocity="6"/>
  </joint>

  <link name="forearm">
    <inertial>
      <!-- A rod along x written in its own principal frame, turned by rpy. -->
      <origin xyz="0.05 0 0" rpy="0 1.5707963267948966 0"/>
      <mass value="0.045"/>
      <inertia ixx="0.00006" ixy="0" ixz="0" iyy="0.00006" iyz="0" izz="0.000003"/>
    </inertial>
    <visual>
      <origin xyz="0.05 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.01" length="0.1"/></geometry>
    </visual>
  </link>

  <joint name="gripper_mount" type="fixed">
    <parent link="forearm"/>
    <child link="gripper"/>
    <origin xyz="0.1 0 0" rpy="0 0 0"/>
  </joint>

  <link name="gripper">
    <inertial>
      <origin xyz="0.02 0 0" rpy="0 0 0"/>
      <mass value="0.03"/>
      <inertia ixx="0.000005" ixy="0" ixz="0" iyy="0.000004" iyz="0" izz="0.000006"/>
    </inertial>
    <visual>
      <origin xyz="0.02 0 0"/>
      <geometry><box size="0.04 0.05 0.02"/></geometry>
    </visual>
  </link>
</robot>
