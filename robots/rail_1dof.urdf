<?xml version="1.0"?>
<!-- The paper's Fig. 4: a 5 kg mass on a frictionless horizontal prismatic rail along +x, a force/torque
     sensor on its right side. The sensor tip (frame "sensor_tip") sits 0.10 m ahead of the slider origin;
     rail_1dof.toml places the wall 0.28 m beyond it. Gravity (-z) is orthogonal to the rail. -->
<robot name="rail_1dof">
  <link name="rail">
    <visual>
      <origin xyz="0.25 0 -0.06" rpy="0 0 0"/>
      <geometry><box size="1.1 0.06 0.02"/></geometry>
      <material name="grey"><color rgba="0.6 0.6 0.6 1"/></material>
    </visual>
  </link>
  <joint name="slider" type="prismatic">
    <parent link="rail"/>
    <child link="cart"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-1.0" upper="1.0" effort="1000" velocity="10"/>
  </joint>
  <link name="cart">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="5.0"/>
      <inertia ixx="0.0104" ixy="0" ixz="0" iyy="0.0104" iyz="0" izz="0.0104"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><box size="0.1 0.1 0.1"/></geometry>
      <material name="blue"><color rgba="0.2 0.4 0.8 1"/></material>
    </visual>
  </link>
  <joint name="sensor_mount" type="fixed">
    <parent link="cart"/>
    <child link="sensor_tip"/>
    <origin xyz="0.10 0 0" rpy="0 0 0"/>
  </joint>
  <link name="sensor_tip">
    <visual>
      <origin xyz="-0.025 0 0" rpy="0 1.5707963 0"/>
      <geometry><cylinder radius="0.02" length="0.05"/></geometry>
      <material name="orange"><color rgba="0.9 0.5 0.1 1"/></material>
    </visual>
  </link>
</robot>
