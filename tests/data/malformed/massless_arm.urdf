<?xml version="1.0"?>
<robot name="ok_robot">
  <!-- Defect: link "arm" has no <inertial>, so joint "hinge" moves nothing with mass. -->
  <link name="base">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="2"/>
      <inertia ixx="0.02" ixy="0" ixz="0" iyy="0.02" iyz="0" izz="0.02"/>
    </inertial>
    <collision name="base_box">
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><box size="0.2 0.2 0.1"/></geometry>
    </collision>
  </link>
  <link name="arm">
    <collision name="arm_capsule">
      <origin xyz="0 0 -0.25" rpy="0 0 0"/>
      <geometry><capsule radius="0.05" length="0.4"/></geometry>
    </collision>
  </link>
  <joint name="hinge" type="revolute">
    <origin xyz="0 0 -0.05" rpy="0 0 0"/>
    <parent link="base"/>
    <child link="arm"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.5" upper="1.5" effort="10" velocity="100"/>
    <dynamics damping="0.1"/>
  </joint>
</robot>
