<!-- A <mimic> on a fixed joint (`camera_mount`), as Unitree H1-2's and TALOS's files have: other tools
     ignore it; the loader warns and ignores it too. -->
<robot name="fixed_mimic">
  <link name="base"><inertial><mass value="2"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>
    <collision><origin xyz="0 0 0.05"/><geometry><box size="0.2 0.2 0.1"/></geometry></collision></link>
  <link name="arm"><inertial><origin xyz="0.1 0 0"/><mass value="0.5"/><inertia ixx="0.001" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.001"/></inertial></link>
  <joint name="shoulder" type="revolute"><origin xyz="0 0 0.2"/><parent link="base"/><child link="arm"/><axis xyz="0 0 1"/>
    <limit lower="-1" upper="1" effort="2" velocity="3"/></joint>
  <link name="camera"><inertial><mass value="0.05"/><inertia ixx="1e-5" ixy="0" ixz="0" iyy="1e-5" iyz="0" izz="1e-5"/></inertial></link>
  <joint name="camera_mount" type="fixed"><origin xyz="0.2 0 0"/><parent link="arm"/><child link="camera"/>
    <mimic joint="shoulder" multiplier="1" offset="0"/></joint>
</robot>
