<?xml version="1.0"?>
<!-- The paper's vehicle (Xu et al., Drones 2023, 7(2), 88, Table 1): a quadrotor body with a
     planar two-link arm hanging along -z_B at q = 0, both joint axes y_B, joint 1 at the
     body's centre of mass. Gives exactly the `paper` preset's model (sim::ModelParams{}):
     links of 0.015 m (as printed), centres of mass at half length, link inertias
     diag(Ix, Iy, Iz) with Iz = 0. tests/test_urdf_model.cpp holds the equality. -->
<robot name="paper">
  <link name="base">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="2"/>
      <inertia ixx="1.24" ixy="0" ixz="0" iyy="1.24" iyz="0" izz="2.48"/>
    </inertial>
    <visual>
      <geometry><box size="0.45 0.45 0.08"/></geometry>
    </visual>
  </link>

  <joint name="q1" type="continuous">
    <parent link="base"/>
    <child link="link1"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
  </joint>

  <link name="link1">
    <inertial>
      <origin xyz="0 0 -0.0075" rpy="0 0 0"/>
      <mass value="0.049"/>
      <inertia ixx="0.0011" ixy="0" ixz="0" iyy="0.0011" iyz="0" izz="0"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.0075"/>
      <geometry><cylinder radius="0.004" length="0.015"/></geometry>
    </visual>
  </link>

  <joint name="q2" type="continuous">
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="0 0 -0.015" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
  </joint>

  <link name="link2">
    <inertial>
      <origin xyz="0 0 -0.0075" rpy="0 0 0"/>
      <mass value="0.05"/>
      <inertia ixx="0.0000125" ixy="0" ixz="0" iyy="0.0000125" iyz="0" izz="0"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.0075"/>
      <geometry><cylinder radius="0.004" length="0.015"/></geometry>
    </visual>
  </link>
</robot>
