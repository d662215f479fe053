<!-- A biped whose ankles end in 74 g links driven at 35 N·m (the mass and effort of the Unitree G1
     ankle link issue 26 names): without armature, random torques pass 500 rad/s at the ankle within a few control
     steps; with the derived companion's 0.01 kg·m² they do not (tests/robot_derived.rs). -->
<robot name="light_ankles">
  <link name="torso"><inertial><mass value="10"/><inertia ixx="0.1" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.1"/></inertial>
    <collision><geometry><box size="0.2 0.3 0.3"/></geometry></collision></link>
  <link name="l_thigh"><inertial><origin xyz="0 0 -0.15"/><mass value="2"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>
    <collision><origin xyz="0 0 -0.15"/><geometry><capsule radius="0.04" length="0.2"/></geometry></collision></link>
  <joint name="l_hip" type="revolute"><origin xyz="0 0.1 -0.1"/><parent link="torso"/><child link="l_thigh"/><axis xyz="0 1 0"/>
    <limit lower="-2.5" upper="2.8" effort="88" velocity="32"/></joint>
  <link name="l_shin"><inertial><origin xyz="0 0 -0.15"/><mass value="1.5"/><inertia ixx="0.008" ixy="0" ixz="0" iyy="0.008" iyz="0" izz="0.008"/></inertial>
    <collision><origin xyz="0 0 -0.15"/><geometry><capsule radius="0.035" length="0.2"/></geometry></collision></link>
  <joint name="l_knee" type="revolute"><origin xyz="0 0 -0.3"/><parent link="l_thigh"/><child link="l_shin"/><axis xyz="0 1 0"/>
    <limit lower="-0.087" upper="2.87" effort="139" velocity="20"/></joint>
  <link name="l_ankle_pitch_link"><inertial><mass value="0.074"/><inertia ixx="1.9e-06" ixy="0" ixz="0" iyy="1.9e-06" iyz="0" izz="1.9e-06"/></inertial></link>
  <joint name="l_ankle_pitch" type="revolute"><origin xyz="0 0 -0.3"/><parent link="l_shin"/><child link="l_ankle_pitch_link"/><axis xyz="0 1 0"/>
    <limit lower="-0.87" upper="0.52" effort="35" velocity="30"/></joint>
  <link name="l_foot"><inertial><origin xyz="0.03 0 -0.03"/><mass value="0.074"/><inertia ixx="1.9e-6" ixy="0" ixz="0" iyy="1.9e-6" iyz="0" izz="1.9e-6"/></inertial>
    <collision><origin xyz="0.03 0 -0.03"/><geometry><box size="0.2 0.07 0.03"/></geometry></collision></link>
  <joint name="l_ankle_roll" type="revolute"><parent link="l_ankle_pitch_link"/><child link="l_foot"/><axis xyz="1 0 0"/>
    <limit lower="-0.26" upper="0.26" effort="35" velocity="30"/></joint>
  <link name="r_thigh"><inertial><origin xyz="0 0 -0.15"/><mass value="2"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>
    <collision><origin xyz="0 0 -0.15"/><geometry><capsule radius="0.04" length="0.2"/></geometry></collision></link>
  <joint name="r_hip" type="revolute"><origin xyz="0 -0.1 -0.1"/><parent link="torso"/><child link="r_thigh"/><axis xyz="0 1 0"/>
    <limit lower="-2.5" upper="2.8" effort="88" velocity="32"/></joint>
  <link name="r_shin"><inertial><origin xyz="0 0 -0.15"/><mass value="1.5"/><inertia ixx="0.008" ixy="0" ixz="0" iyy="0.008" iyz="0" izz="0.008"/></inertial>
    <collision><origin xyz="0 0 -0.15"/><geometry><capsule radius="0.035" length="0.2"/></geometry></collision></link>
  <joint name="r_knee" type="revolute"><origin xyz="0 0 -0.3"/><parent link="r_thigh"/><child link="r_shin"/><axis xyz="0 1 0"/>
    <limit lower="-0.087" upper="2.87" effort="139" velocity="20"/></joint>
  <link name="r_ankle_pitch_link"><inertial><mass value="0.074"/><inertia ixx="1.9e-06" ixy="0" ixz="0" iyy="1.9e-06" iyz="0" izz="1.9e-06"/></inertial></link>
  <joint name="r_ankle_pitch" type="revolute"><origin xyz="0 0 -0.3"/><parent link="r_shin"/><child link="r_ankle_pitch_link"/><axis xyz="0 1 0"/>
    <limit lower="-0.87" upper="0.52" effort="35" velocity="30"/></joint>
  <link name="r_foot"><inertial><origin xyz="0.03 0 -0.03"/><mass value="0.074"/><inertia ixx="1.9e-6" ixy="0" ixz="0" iyy="1.9e-6" iyz="0" izz="1.9e-6"/></inertial>
    <collision><origin xyz="0.03 0 -0.03"/><geometry><box size="0.2 0.07 0.03"/></geometry></collision></link>
  <joint name="r_ankle_roll" type="revolute"><parent link="r_ankle_pitch_link"/><child link="r_foot"/><axis xyz="1 0 0"/>
    <limit lower="-0.26" upper="0.26" effort="35" velocity="30"/></joint>
</robot>