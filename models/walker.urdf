<?xml version="1.0"?>
<robot name="walker">
  <!--
    walker: dm_control's suite model (google-deepmind/dm_control walker.xml, HEAD 985d0940) re-expressed as
    URDF. Generated from tests/data/robots-urdf-tables.txt (link frames on the joint axes; COMs, inertias about the
    COM in link axes, and collision shapes in link frames; checked there against MuJoCo 4.0.1 forward
    kinematics). Where the tables print an angle, axis or length rounded to 5 digits and its exact source is
    known (XML degrees, a normalised integer axis, a fromto segment), the exact value is written; every such
    value rounds to the tables' number. Masses, COMs and inertias are the tables' numbers as printed.
    Units: m, kg, kg m^2, rad, N m (effort), N m s/rad (damping). rpy is fixed-axis roll-pitch-yaw (R = Rz Ry Rx).
    Links keep MuJoCo's body order. Links named world or <body>__<joint> are massless frames between the
    joints of one MuJoCo body: no inertial, no collision. <capsule length> is the cylinder part only.
    Not in URDF (see walker.toml): joint stiffness (spring to 0), armature, gears and actuators, contact rules.
  -->
  <!-- Planar root: world -slide-> -slide-> -hinge y-> torso, as dm_control. URDF requires <limit> on a prismatic
       joint; +-10000 m stands for dm_control's unlimited root slides (effort 0: unactuated). -->
  <link name="world"/>
  <link name="torso__rootz"/>
  <link name="torso__rootx"/>
  <link name="torso">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="10.673"/>
      <inertia ixx="0.443156" ixy="0" ixz="0" iyy="0.443156" iyz="0" izz="0.0254449"/>
    </inertial>
    <collision name="torso">
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><capsule radius="0.07" length="0.6"/></geometry>
    </collision>
  </link>
  <link name="right_thigh">
    <inertial>
      <origin xyz="0 0 -0.225" rpy="0 0 0"/>
      <mass value="4.05789"/>
      <inertia ixx="0.0932988" ixy="0" ixz="0" iyy="0.0932988" iyz="0" izz="0.00494146"/>
    </inertial>
    <collision name="right_thigh">
      <origin xyz="0 0 -0.225" rpy="0 0 0"/>
      <geometry><capsule radius="0.05" length="0.45"/></geometry>
    </collision>
  </link>
  <link name="right_leg">
    <inertial>
      <origin xyz="0 0 -0.25" rpy="0 0 0"/>
      <mass value="2.78136"/>
      <inertia ixx="0.0723025" ixy="0" ixz="0" iyy="0.0723025" iyz="0" izz="0.00218219"/>
    </inertial>
    <collision name="right_leg">
      <origin xyz="0 0 -0.25" rpy="0 0 0"/>
      <geometry><capsule radius="0.04" length="0.5"/></geometry>
    </collision>
  </link>
  <link name="right_foot">
    <inertial>
      <origin xyz="0.06 0 0" rpy="0 0 0"/>
      <mass value="2.0944"/>
      <inertia ixx="0.00248709" ixy="0" ixz="0" iyy="0.0139408" iyz="0" izz="0.0139408"/>
    </inertial>
    <collision name="right_foot">
      <origin xyz="0.06 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><capsule radius="0.05" length="0.2"/></geometry>
    </collision>
  </link>
  <link name="left_thigh">
    <inertial>
      <origin xyz="0 0 -0.225" rpy="0 0 0"/>
      <mass value="4.05789"/>
      <inertia ixx="0.0932988" ixy="0" ixz="0" iyy="0.0932988" iyz="0" izz="0.00494146"/>
    </inertial>
    <collision name="left_thigh">
      <origin xyz="0 0 -0.225" rpy="0 0 0"/>
      <geometry><capsule radius="0.05" length="0.45"/></geometry>
    </collision>
  </link>
  <link name="left_leg">
    <inertial>
      <origin xyz="0 0 -0.25" rpy="0 0 0"/>
      <mass value="2.78136"/>
      <inertia ixx="0.0723025" ixy="0" ixz="0" iyy="0.0723025" iyz="0" izz="0.00218219"/>
    </inertial>
    <collision name="left_leg">
      <origin xyz="0 0 -0.25" rpy="0 0 0"/>
      <geometry><capsule radius="0.04" length="0.5"/></geometry>
    </collision>
  </link>
  <link name="left_foot">
    <inertial>
      <origin xyz="0.06 0 0" rpy="0 0 0"/>
      <mass value="2.0944"/>
      <inertia ixx="0.00248709" ixy="0" ixz="0" iyy="0.0139408" iyz="0" izz="0.0139408"/>
    </inertial>
    <collision name="left_foot">
      <origin xyz="0.06 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><capsule radius="0.05" length="0.2"/></geometry>
    </collision>
  </link>
  <joint name="rootz" type="prismatic">
    <origin xyz="0 0 1.3" rpy="0 0 0"/>
    <parent link="world"/>
    <child link="torso__rootz"/>
    <axis xyz="0 0 1"/>
    <limit lower="-10000" upper="10000" effort="0" velocity="100"/>
    <dynamics damping="0"/>
  </joint>
  <joint name="rootx" type="prismatic">
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <parent link="torso__rootz"/>
    <child link="torso__rootx"/>
    <axis xyz="1 0 0"/>
    <limit lower="-10000" upper="10000" effort="0" velocity="100"/>
    <dynamics damping="0"/>
  </joint>
  <joint name="rooty" type="continuous">
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <parent link="torso__rootx"/>
    <child link="torso"/>
    <axis xyz="0 1 0"/>
    <dynamics damping="0"/>
  </joint>
  <joint name="right_hip" type="revolute">
    <origin xyz="0 -0.05 -0.3" rpy="0 0 0"/>
    <parent link="torso"/>
    <child link="right_thigh"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-0.3490658503988659" upper="1.7453292519943295" effort="100" velocity="100"/>
    <dynamics damping="0.1"/>
  </joint>
  <joint name="right_knee" type="revolute">
    <origin xyz="0 0 -0.45" rpy="0 0 0"/>
    <parent link="right_thigh"/>
    <child link="right_leg"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-2.6179938779914944" upper="0" effort="50" velocity="100"/>
    <dynamics damping="0.1"/>
  </joint>
  <joint name="right_ankle" type="revolute">
    <origin xyz="0 0 -0.5" rpy="0 0 0"/>
    <parent link="right_leg"/>
    <child link="right_foot"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-0.7853981633974483" upper="0.7853981633974483" effort="20" velocity="100"/>
    <dynamics damping="0.1"/>
  </joint>
  <joint name="left_hip" type="revolute">
    <origin xyz="0 0.05 -0.3" rpy="0 0 0"/>
    <parent link="torso"/>
    <child link="left_thigh"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-0.3490658503988659" upper="1.7453292519943295" effort="100" velocity="100"/>
    <dynamics damping="0.1"/>
  </joint>
  <joint name="left_knee" type="revolute">
    <origin xyz="0 0 -0.45" rpy="0 0 0"/>
    <parent link="left_thigh"/>
    <child link="left_leg"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-2.6179938779914944" upper="0" effort="50" velocity="100"/>
    <dynamics damping="0.1"/>
  </joint>
  <joint name="left_ankle" type="revolute">
    <origin xyz="0 0 -0.5" rpy="0 0 0"/>
    <parent link="left_leg"/>
    <child link="left_foot"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-0.7853981633974483" upper="0.7853981633974483" effort="20" velocity="100"/>
    <dynamics damping="0.1"/>
  </joint>
</robot>
