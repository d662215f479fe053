<!-- Motors a derived companion has to guess or leave out (tests/robot_derived.rs): on a fixed base,
     a continuous joint without <limit> (`spin`), a revolute joint locked to [0, 0] (`locked`), one
     with Gazebo's effort="-1" for unlimited (`gazebo`), a spherical joint without an effort (`ball`),
     and one whose <limit> gives everything (`driven`). -->
<robot name="motors">
  <link name="base"><inertial><mass value="5"/><inertia ixx="0.02" ixy="0" ixz="0" iyy="0.02" iyz="0" izz="0.02"/></inertial>
    <collision><origin xyz="0 0 0.05"/><geometry><box size="0.6 0.6 0.1"/></geometry></collision></link>
  <link name="spin_link"><inertial><origin xyz="0.15 0 0"/><mass value="0.5"/><inertia ixx="0.001" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.001"/></inertial></link>
  <joint name="spin" type="continuous"><origin xyz="0 0 0.3"/><parent link="base"/><child link="spin_link"/><axis xyz="0 0 1"/></joint>
  <link name="locked_link"><inertial><origin xyz="0.1 0 0"/><mass value="0.2"/><inertia ixx="0.001" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.001"/></inertial></link>
  <joint name="locked" type="revolute"><origin xyz="0.2 0.2 0.3"/><parent link="base"/><child link="locked_link"/><axis xyz="0 1 0"/>
    <limit lower="0" upper="0" effort="100" velocity="1"/></joint>
  <link name="gazebo_link"><inertial><origin xyz="0 0 0.2"/><mass value="1"/><inertia ixx="0.001" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.001"/></inertial></link>
  <joint name="gazebo" type="revolute"><origin xyz="-0.2 0.2 0.3"/><parent link="base"/><child link="gazebo_link"/><axis xyz="1 0 0"/>
    <limit lower="-1" upper="1" effort="-1" velocity="-1"/></joint>
  <link name="ball_link"><inertial><origin xyz="0.1 0 0"/><mass value="0.3"/><inertia ixx="0.001" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.001"/></inertial></link>
  <joint name="ball" type="spherical"><origin xyz="-0.2 -0.2 0.3"/><parent link="base"/><child link="ball_link"/></joint>
  <link name="driven_link"><inertial><origin xyz="0.1 0 0"/><mass value="0.2"/><inertia ixx="0.001" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.001"/></inertial></link>
  <joint name="driven" type="revolute"><origin xyz="0.2 -0.2 0.3"/><parent link="base"/><child link="driven_link"/><axis xyz="0 0 1"/>
    <limit lower="-1" upper="1" effort="3" velocity="4"/></joint>
</robot>
