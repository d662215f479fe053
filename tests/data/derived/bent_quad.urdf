<!-- A quadruped whose knees cannot straighten (range [-1.5, -1.0] rad, as Unitree Go1's calves): it
     starts with each knee at its nearer limit, -1.0 rad, where its feet are 0.092 m higher than at the
     zero pose; its spawn height must come from that pose (tests/robot_derived.rs). -->
<robot name="bent_quad">
  <link name="world"/>
  <link name="torso"><inertial><mass value="4"/><inertia ixx="0.02" ixy="0" ixz="0" iyy="0.04" iyz="0" izz="0.05"/></inertial>
    <collision><geometry><box size="0.4 0.2 0.1"/></geometry></collision></link>
  <joint name="root" type="floating"><parent link="world"/><child link="torso"/></joint>
  <link name="fl_thigh"><inertial><origin xyz="0 0 -0.1"/><mass value="0.3"/><inertia ixx="0.001" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.001"/></inertial>
    <collision><origin xyz="0 0 -0.1"/><geometry><capsule radius="0.02" length="0.2"/></geometry></collision></link>
  <joint name="fl_hip" type="revolute"><origin xyz="0.15 0.1 -0.05"/><parent link="torso"/><child link="fl_thigh"/>
    <axis xyz="0 1 0"/><limit lower="-0.5" upper="0.5" effort="10" velocity="10"/></joint>
  <link name="fl_calf"><inertial><origin xyz="0 0 -0.1"/><mass value="0.2"/><inertia ixx="0.001" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.001"/></inertial>
    <collision><origin xyz="0 0 -0.2"/><geometry><sphere radius="0.02"/></geometry></collision></link>
  <joint name="fl_knee" type="revolute"><origin xyz="0 0 -0.2"/><parent link="fl_thigh"/><child link="fl_calf"/>
    <axis xyz="0 1 0"/><limit lower="-1.5" upper="-1.0" effort="10" velocity="10"/></joint>
  <link name="fr_thigh"><inertial><origin xyz="0 0 -0.1"/><mass value="0.3"/><inertia ixx="0.001" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.001"/></inertial>
    <collision><origin xyz="0 0 -0.1"/><geometry><capsule radius="0.02" length="0.2"/></geometry></collision></link>
  <joint name="fr_hip" type="revolute"><origin xyz="0.15 -0.1 -0.05"/><parent link="torso"/><child link="fr_thigh"/>
    <axis xyz="0 1 0"/><limit lower="-0.5" upper="0.5" effort="10" velocity="10"/></joint>
  <link name="fr_calf"><inertial><origin xyz="0 0 -0.1"/><mass value="0.2"/><inertia ixx="0.001" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.001"/></inertial>
    <collision><origin xyz="0 0 -0.2"/><geometry><sphere radius="0.02"/></geometry></collision></link>
  <joint name="fr_knee" type="revolute"><origin xyz="0 0 -0.2"/><parent link="fr_thigh"/><child link="fr_calf"/>
    <axis xyz="0 1 0"/><limit lower="-1.5" upper="-1.0" effort="10" velocity="10"/></joint>
  <link name="hl_thigh"><inertial><origin xyz="0 0 -0.1"/><mass value="0.3"/><inertia ixx="0.001" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.001"/></inertial>
    <collision><origin xyz="0 0 -0.1"/><geometry><capsule radius="0.02" length="0.2"/></geometry></collision></link>
  <joint name="hl_hip" type="revolute"><origin xyz="-0.15 0.1 -0.05"/><parent link="torso"/><child link="hl_thigh"/>
    <axis xyz="0 1 0"/><limit lower="-0.5" upper="0.5" effort="10" velocity="10"/></joint>
  <link name="hl_calf"><inertial><origin xyz="0 0 -0.1"/><mass value="0.2"/><inertia ixx="0.001" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.001"/></inertial>
    <collision><origin xyz="0 0 -0.2"/><geometry><sphere radius="0.02"/></geometry></collision></link>
  <joint name="hl_knee" type="revolute"><origin xyz="0 0 -0.2"/><parent link="hl_thigh"/><child link="hl_calf"/>
    <axis xyz="0 1 0"/><limit lower="-1.5" upper="-1.0" effort="10" velocity="10"/></joint>
  <link name="hr_thigh"><inertial><origin xyz="0 0 -0.1"/><mass value="0.3"/><inertia ixx="0.001" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.001"/></inertial>
    <collision><origin xyz="0 0 -0.1"/><geometry><capsule radius="0.02" length="0.2"/></geometry></collision></link>
  <joint name="hr_hip" type="revolute"><origin xyz="-0.15 -0.1 -0.05"/><parent link="torso"/><child link="hr_thigh"/>
    <axis xyz="0 1 0"/><limit lower="-0.5" upper="0.5" effort="10" velocity="10"/></joint>
  <link name="hr_calf"><inertial><origin xyz="0 0 -0.1"/><mass value="0.2"/><inertia ixx="0.001" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.001"/></inertial>
    <collision><origin xyz="0 0 -0.2"/><geometry><sphere radius="0.02"/></geometry></collision></link>
  <joint name="hr_knee" type="revolute"><origin xyz="0 0 -0.2"/><parent link="hr_thigh"/><child link="hr_calf"/>
    <axis xyz="0 1 0"/><limit lower="-1.5" upper="-1.0" effort="10" velocity="10"/></joint>
</robot>
