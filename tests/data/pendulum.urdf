<?xml version="1.0"?>
<robot name="pendulum">
  <!-- A single frictionless pendulum for physics tests: the base link "world" is fixed; the continuous joint
       "hinge" turns about +y at the origin; link "bob" carries a point-like 1 kg mass at (0, 0, -1) m
       (inertia 1e-6 kg m^2 about its COM), no damping, no collision shape.
       Small-oscillation period 2 pi sqrt((m l^2 + 1e-6) / (m g l)) = 2.00607 s for g = 9.81 m/s^2.
       Units: m, kg, kg m^2, rad. -->
  <link name="world"/>
  <link name="bob">
    <inertial>
      <origin xyz="0 0 -1" rpy="0 0 0"/>
      <mass value="1"/>
      <inertia ixx="1e-6" ixy="0" ixz="0" iyy="1e-6" iyz="0" izz="1e-6"/>
    </inertial>
  </link>
  <joint name="hinge" type="continuous">
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <parent link="world"/>
    <child link="bob"/>
    <axis xyz="0 1 0"/>
    <dynamics damping="0"/>
  </joint>
</robot>
