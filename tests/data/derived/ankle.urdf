<!-- A leg on a fixed base whose 1 mg foot hangs, unlimited, on a 100 N·m/rad spring (ankle_blowup.toml): the
     ankle diverges first, the knee above it only after; a blow-up must name the ankle and the foot. -->
<robot name="ankle">
  <link name="base"><inertial><mass value="5"/><inertia ixx="0.02" ixy="0" ixz="0" iyy="0.02" iyz="0" izz="0.02"/></inertial>
    <collision><origin xyz="0 0 0.05"/><geometry><box size="0.2 0.2 0.1"/></geometry></collision></link>
  <link name="shin"><inertial><origin xyz="0 0 0.2"/><mass value="1"/><inertia ixx="0.005" ixy="0" ixz="0" iyy="0.005" iyz="0" izz="0.001"/></inertial></link>
  <joint name="knee" type="revolute"><origin xyz="0 0 0.1"/><parent link="base"/><child link="shin"/><axis xyz="0 1 0"/>
    <limit lower="-1" upper="1" effort="5" velocity="10"/></joint>
  <link name="foot"><inertial><origin xyz="0.05 0 0"/><mass value="0.000001"/><inertia ixx="1e-10" ixy="0" ixz="0" iyy="1e-10" iyz="0" izz="1e-10"/></inertial></link>
  <joint name="ankle" type="continuous"><origin xyz="0 0 0.4"/><parent link="shin"/><child link="foot"/><axis xyz="0 1 0"/>
    <limit effort="8" velocity="10"/></joint>
</robot>
