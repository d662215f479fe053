<robot name="tiny">
  <link name="torso"><inertial><mass value="0.000001"/><inertia ixx="1e-10" ixy="0" ixz="0" iyy="1e-10" iyz="0" izz="1e-10"/></inertial>
    <collision><geometry><box size="0.3 0.2 0.1"/></geometry></collision></link>
  <link name="leg"><inertial><origin xyz="0 0 -0.1"/><mass value="0.000001"/><inertia ixx="1e-10" ixy="0" ixz="0" iyy="1e-10" iyz="0" izz="1e-10"/></inertial>
    <collision><origin xyz="0 0 -0.1"/><geometry><capsule radius="0.02" length="0.2"/></geometry></collision></link>
  <joint name="hip" type="revolute"><origin xyz="0 0 -0.05"/><parent link="torso"/><child link="leg"/>
    <axis xyz="0 1 0"/><limit lower="-0.8" upper="0.8" effort="8" velocity="10"/></joint>
</robot>
