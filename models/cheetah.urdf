<?xml version="1.0"?>
<robot name="cheetah">
  <!--
    cheetah: dm_control's suite model (google-deepmind/dm_control cheetah.xml, HEAD 985d0940) re-expressed as
    URDF. Generated from tests/data/robots-urdf-tables.txt (link frames on the joint axes; COMs, inertias about the
    COM in link axes, and collision shapes in link frames; checked there against MuJoCo 4.0.1 forward
    kinematics). Where the tables print an angle, axis or length rounded to 5 digits and its exact source is
    known (XML degrees, a normalised integer axis, a fromto segment), the exact value is written; every such
    value rounds to the tables' number. Masses, COMs and inertias are the tables' numbers as printed.
    Units: m, kg, kg m^2, rad, N m (effort), N m s/rad (damping). rpy is fixed-axis roll-pitch-yaw (R = Rz Ry Rx).
    Links keep MuJoCo's body order. Links named world or <body>__<joint> are massless frames between the
    joints of one MuJoCo body: no inertial, no collision. <capsule length> is the cylinder part only.
    Not in URDF (see cheetah.toml): joint stiffness (spring to 0), armature, gears and actuators, contact rules.
  -->
  <!-- Planar root: world -slide-> -slide-> -hinge y-> torso, as dm_control. URDF requires <limit> on a prismatic
       joint; +-10000 m stands for dm_control's unlimited root slides (effort 0: unactuated). -->
  <link name="world"/>
  <link name="torso__rootx"/>
  <link name="torso__rootz"/>
  <link name="torso">
    <inertial>
      <origin xyz="0.15239 0 0.0253983" rpy="0 0 0"/>
      <mass value="6.25021"/>
      <inertia ixx="0.0252186" ixy="0" ixz="-0.0792518" iyy="0.897118" iyz="0" izz="0.878398"/>
    </inertial>
    <collision name="torso">
      <origin xyz="0 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><capsule radius="0.046" length="1"/></geometry>
    </collision>
    <collision name="head">
      <origin xyz="0.6 0 0.1" rpy="0 0.8726646259971648 0"/>
      <geometry><capsule radius="0.046" length="0.3"/></geometry>
    </collision>
  </link>
  <link name="bthigh">
    <inertial>
      <origin xyz="0.1 0 -0.13" rpy="0 0 0"/>
      <mass value="1.54351"/>
      <inertia ixx="0.0110571" ixy="0" ixz="0.00740739" iyy="0.0168443" iyz="0" izz="0.00736331"/>
    </inertial>
    <collision name="bthigh">
      <origin xyz="0.1 0 -0.13" rpy="0 -0.6632251157578452 0"/>
      <geometry><capsule radius="0.046" length="0.29"/></geometry>
    </collision>
  </link>
  <link name="bshin">
    <inertial>
      <origin xyz="-0.14 0 -0.07" rpy="0 0 0"/>
      <mass value="1.58745"/>
      <inertia ixx="0.00482114" ixy="0" ixz="-0.00655819" iyy="0.0182674" iyz="0" izz="0.0150688"/>
    </inertial>
    <collision name="bshin">
      <origin xyz="-0.14 0 -0.07" rpy="0 1.117010721276371 0"/>
      <geometry><capsule radius="0.046" length="0.3"/></geometry>
    </collision>
  </link>
  <link name="bfoot">
    <inertial>
      <origin xyz="0.03 0 -0.097" rpy="0 0 0"/>
      <mass value="1.0954"/>
      <inertia ixx="0.00600071" ixy="0" ixz="0.00131263" iyy="0.00635242" iyz="0" izz="0.00145363"/>
    </inertial>
    <collision name="bfoot">
      <origin xyz="0.03 0 -0.097" rpy="0 -0.2617993877991494 0"/>
      <geometry><capsule radius="0.046" length="0.188"/></geometry>
    </collision>
  </link>
  <link name="fthigh">
    <inertial>
      <origin xyz="-0.07 0 -0.12" rpy="0 0 0"/>
      <mass value="1.43808"/>
      <inertia ixx="0.0106708" ixy="0" ixz="-0.00531531" iyy="0.0137396" iyz="0" izz="0.00453326"/>
    </inertial>
    <collision name="fthigh">
      <origin xyz="-0.07 0 -0.12" rpy="0 0.5235987755982988 0"/>
      <geometry><capsule radius="0.046" length="0.266"/></geometry>
    </collision>
  </link>
  <link name="fshin">
    <inertial>
      <origin xyz="0.065 0 -0.09" rpy="0 0 0"/>
      <mass value="1.20084"/>
      <inertia ixx="0.00603053" ixy="0" ixz="0.00324915" iyy="0.00822211" iyz="0" izz="0.00340505"/>
    </inertial>
    <collision name="fshin">
      <origin xyz="0.065 0 -0.09" rpy="0 -0.5934119456780721 0"/>
      <geometry><capsule radius="0.046" length="0.212"/></geometry>
    </collision>
  </link>
  <link name="ffoot">
    <inertial>
      <origin xyz="0.045 0 -0.07" rpy="0 0 0"/>
      <mass value="0.884519"/>
      <inertia ixx="0.00270037" ixy="0" ixz="0.00122866" iyy="0.00352911" iyz="0" izz="0.00170755"/>
    </inertial>
    <collision name="ffoot">
      <origin xyz="0.045 0 -0.07" rpy="0 -0.5934119456780721 0"/>
      <geometry><capsule radius="0.046" length="0.14"/></geometry>
    </collision>
  </link>
  <joint name="rootx" type="prismatic">
    <origin xyz="0 0 0.7" rpy="0 0 0"/>
    <parent link="world"/>
    <child link="torso__rootx"/>
    <axis xyz="1 0 0"/>
    <limit lower="-10000" upper="10000" effort="0" velocity="100"/>
    <dynamics damping="0"/>
  </joint>
  <joint name="rootz" type="prismatic">
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <parent link="torso__rootx"/>
    <child link="torso__rootz"/>
    <axis xyz="0 0 1"/>
    <limit lower="-10000" upper="10000" effort="0" velocity="100"/>
    <dynamics damping="0"/>
  </joint>
  <joint name="rooty" type="continuous">
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <parent link="torso__rootz"/>
    <child link="torso"/>
    <axis xyz="0 1 0"/>
    <dynamics damping="0"/>
  </joint>
  <joint name="bthigh" type="revolute">
    <origin xyz="-0.5 0 0" rpy="0 0 0"/>
    <parent link="torso"/>
    <child link="bthigh"/>
    <axis xyz="0 1 0"/>
    <limit lower="-0.5235987755982988" upper="1.0471975511965976" effort="120" velocity="100"/>
    <dynamics damping="6"/>
  </joint>
  <joint name="bshin" type="revolute">
    <origin xyz="0.16 0 -0.25" rpy="0 0 0"/>
    <parent link="bthigh"/>
    <child link="bshin"/>
    <axis xyz="0 1 0"/>
    <limit lower="-0.8726646259971648" upper="0.8726646259971648" effort="90" velocity="100"/>
    <dynamics damping="4.5"/>
  </joint>
  <joint name="bfoot" type="revolute">
    <origin xyz="-0.28 0 -0.14" rpy="0 0 0"/>
    <parent link="bshin"/>
    <child link="bfoot"/>
    <axis xyz="0 1 0"/>
    <limit lower="-4.014257279586958" upper="0.8726646259971648" effort="60" velocity="100"/>
    <dynamics damping="3"/>
  </joint>
  <joint name="fthigh" type="revolute">
    <origin xyz="0.5 0 0" rpy="0 0 0"/>
    <parent link="torso"/>
    <child link="fthigh"/>
    <axis xyz="0 1 0"/>
    <limit lower="-0.9948376736367678" upper="0.006981317007977318" effort="90" velocity="100"/>
    <dynamics damping="4.5"/>
  </joint>
  <joint name="fshin" type="revolute">
    <origin xyz="-0.14 0 -0.24" rpy="0 0 0"/>
    <parent link="fthigh"/>
    <child link="fshin"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.2217304763960306" upper="0.8726646259971648" effort="60" velocity="100"/>
    <dynamics damping="3"/>
  </joint>
  <joint name="ffoot" type="revolute">
    <origin xyz="0.13 0 -0.18" rpy="0 0 0"/>
    <parent link="fshin"/>
    <child link="ffoot"/>
    <axis xyz="0 1 0"/>
    <limit lower="-0.4886921905584123" upper="0.4886921905584123" effort="30" velocity="100"/>
    <dynamics damping="1.5"/>
  </joint>
</robot>
