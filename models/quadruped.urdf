<?xml version="1.0"?>
<robot name="quadruped">
  <!--
    quadruped: dm_control's suite model (google-deepmind/dm_control quadruped.xml, HEAD 985d0940) re-expressed as
    URDF. Generated from tests/data/robots-urdf-tables.txt (link frames on the joint axes; COMs, inertias about the
    COM in link axes, and collision shapes in link frames; checked there against MuJoCo 4.0.1 forward
    kinematics). Where the tables print an angle, axis or length rounded to 5 digits and its exact source is
    known (XML degrees, a normalised integer axis, a fromto segment), the exact value is written; every such
    value rounds to the tables' number. Masses, COMs and inertias are the tables' numbers as printed.
    Units: m, kg, kg m^2, rad, N m (effort), N m s/rad (damping). rpy is fixed-axis roll-pitch-yaw (R = Rz Ry Rx).
    Links keep MuJoCo's body order. Links named world or <body>__<joint> are massless frames between the
    joints of one MuJoCo body: no inertial, no collision. <capsule length> is the cylinder part only.
    Not in URDF (see quadruped.toml): joint stiffness (spring to 0), armature, gears and actuators, contact rules.
  -->
  <!--
    Torso collision: MuJoCo's ellipsoid, semi-axes (0.3, 0.27, 0.2) m, centred at the link origin. URDF has
    no ellipsoid, so it is approximated by the union of two capsules whose union has exactly the ellipsoid's
    extents along x, y and z (see the report for the surface error):
      torso_capsule_x: radius 0.2, length 0.2 (cylinder part), axis x: spans x in [-0.3, 0.3], |y|,|z| <= 0.2
      torso_capsule_y: radius 0.2, length 0.14 (cylinder part), axis y: spans y in [-0.27, 0.27], |x|,|z| <= 0.2
    The torso's mass and inertia are the tables' values for the ellipsoid (density 1000), not the capsules'.
    eye_r / eye_l are massless collidable cylinders, as in MuJoCo (mass 0).
  -->
  <!-- Hinge effort = 10000: a bound the position servos never reach (MuJoCo sets no forcerange; the servo
       force is 1000 (activation - length), about 2.2 kN m at most). The servos are in quadruped.toml. -->
  <link name="world"/>
  <link name="torso">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="67.8584"/>
      <inertia ixx="1.53224" ixy="0" ixz="0" iyy="1.76432" iyz="0" izz="2.21083"/>
    </inertial>
    <collision name="eye_r">
      <origin xyz="0.205 -0.07 0.1" rpy="0 -1.382574821490126 0"/>
      <geometry><cylinder radius="0.05" length="0.21377558326431947"/></geometry>
    </collision>
    <collision name="eye_l">
      <origin xyz="0.205 0.07 0.1" rpy="0 -1.382574821490126 0"/>
      <geometry><cylinder radius="0.05" length="0.21377558326431947"/></geometry>
    </collision>
    <!-- MuJoCo ellipsoid (0.3, 0.27, 0.2) approximated by two capsules: see the note at the top. -->
    <collision name="torso_capsule_x">
      <origin xyz="0 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><capsule radius="0.2" length="0.2"/></geometry>
    </collision>
    <collision name="torso_capsule_y">
      <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
      <geometry><capsule radius="0.2" length="0.14"/></geometry>
    </collision>
  </link>
  <link name="hip_front_left__yaw_front_left"/>
  <link name="hip_front_left">
    <inertial>
      <origin xyz="0.15 0 0.055" rpy="0 0 0"/>
      <mass value="4.28461"/>
      <inertia ixx="0.0201164" ixy="0" ixz="-0.0193417" iyy="0.0728664" iyz="0" izz="0.0657745"/>
    </inertial>
    <collision name="thigh_front_left">
      <origin xyz="0.15 0 0.055" rpy="0 1.219351532791345 0"/>
      <geometry><capsule radius="0.08" length="0.3195309061734091"/></geometry>
    </collision>
  </link>
  <link name="knee_front_left">
    <inertial>
      <origin xyz="0.125 0 -0.125" rpy="0 0 0"/>
      <mass value="2.92157"/>
      <inertia ixx="0.0283759" ixy="0" ixz="0.0224471" iyy="0.050823" iyz="0" izz="0.0283759"/>
    </inertial>
    <collision name="shin_front_left">
      <origin xyz="0.125 0 -0.125" rpy="0 -0.7853981633974483 0"/>
      <geometry><capsule radius="0.065" length="0.3535533905932738"/></geometry>
    </collision>
  </link>
  <link name="ankle_front_left">
    <inertial>
      <origin xyz="0 0 -0.125" rpy="0 0 0"/>
      <mass value="1.53637"/>
      <inertia ixx="0.0147484" ixy="0" ixz="0" iyy="0.0147484" iyz="0" izz="0.00221835"/>
    </inertial>
    <collision name="foot_front_left">
      <origin xyz="0 0 -0.125" rpy="0 0 0"/>
      <geometry><capsule radius="0.055" length="0.25"/></geometry>
    </collision>
  </link>
  <link name="toe_front_left">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="1.07233"/>
      <inertia ixx="0.00274517" ixy="0" ixz="0" iyy="0.00274517" iyz="0" izz="0.00274517"/>
    </inertial>
    <collision name="toe_front_left">
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.08"/></geometry>
    </collision>
  </link>
  <link name="hip_front_right__yaw_front_right"/>
  <link name="hip_front_right">
    <inertial>
      <origin xyz="0.15 0 0.055" rpy="0 0 0"/>
      <mass value="4.28461"/>
      <inertia ixx="0.0201164" ixy="0" ixz="-0.0193417" iyy="0.0728664" iyz="0" izz="0.0657745"/>
    </inertial>
    <collision name="thigh_front_right">
      <origin xyz="0.15 0 0.055" rpy="0 1.219351532791345 0"/>
      <geometry><capsule radius="0.08" length="0.3195309061734091"/></geometry>
    </collision>
  </link>
  <link name="knee_front_right">
    <inertial>
      <origin xyz="0.125 0 -0.125" rpy="0 0 0"/>
      <mass value="2.92157"/>
      <inertia ixx="0.0283759" ixy="0" ixz="0.0224471" iyy="0.050823" iyz="0" izz="0.0283759"/>
    </inertial>
    <collision name="shin_front_right">
      <origin xyz="0.125 0 -0.125" rpy="0 -0.7853981633974483 0"/>
      <geometry><capsule radius="0.065" length="0.3535533905932738"/></geometry>
    </collision>
  </link>
  <link name="ankle_front_right">
    <inertial>
      <origin xyz="0 0 -0.125" rpy="0 0 0"/>
      <mass value="1.53637"/>
      <inertia ixx="0.0147484" ixy="0" ixz="0" iyy="0.0147484" iyz="0" izz="0.00221835"/>
    </inertial>
    <collision name="foot_front_right">
      <origin xyz="0 0 -0.125" rpy="0 0 0"/>
      <geometry><capsule radius="0.055" length="0.25"/></geometry>
    </collision>
  </link>
  <link name="toe_front_right">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="1.07233"/>
      <inertia ixx="0.00274517" ixy="0" ixz="0" iyy="0.00274517" iyz="0" izz="0.00274517"/>
    </inertial>
    <collision name="toe_front_right">
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.08"/></geometry>
    </collision>
  </link>
  <link name="hip_back_right__yaw_back_right"/>
  <link name="hip_back_right">
    <inertial>
      <origin xyz="0.15 0 0.055" rpy="0 0 0"/>
      <mass value="4.28461"/>
      <inertia ixx="0.0201164" ixy="0" ixz="-0.0193417" iyy="0.0728664" iyz="0" izz="0.0657745"/>
    </inertial>
    <collision name="thigh_back_right">
      <origin xyz="0.15 0 0.055" rpy="0 1.219351532791345 0"/>
      <geometry><capsule radius="0.08" length="0.3195309061734091"/></geometry>
    </collision>
  </link>
  <link name="knee_back_right">
    <inertial>
      <origin xyz="0.125 0 -0.125" rpy="0 0 0"/>
      <mass value="2.92157"/>
      <inertia ixx="0.0283759" ixy="0" ixz="0.0224471" iyy="0.050823" iyz="0" izz="0.0283759"/>
    </inertial>
    <collision name="shin_back_right">
      <origin xyz="0.125 0 -0.125" rpy="0 -0.7853981633974483 0"/>
      <geometry><capsule radius="0.065" length="0.3535533905932738"/></geometry>
    </collision>
  </link>
  <link name="ankle_back_right">
    <inertial>
      <origin xyz="0 0 -0.125" rpy="0 0 0"/>
      <mass value="1.53637"/>
      <inertia ixx="0.0147484" ixy="0" ixz="0" iyy="0.0147484" iyz="0" izz="0.00221835"/>
    </inertial>
    <collision name="foot_back_right">
      <origin xyz="0 0 -0.125" rpy="0 0 0"/>
      <geometry><capsule radius="0.055" length="0.25"/></geometry>
    </collision>
  </link>
  <link name="toe_back_right">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="1.07233"/>
      <inertia ixx="0.00274517" ixy="0" ixz="0" iyy="0.00274517" iyz="0" izz="0.00274517"/>
    </inertial>
    <collision name="toe_back_right">
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.08"/></geometry>
    </collision>
  </link>
  <link name="hip_back_left__yaw_back_left"/>
  <link name="hip_back_left">
    <inertial>
      <origin xyz="0.15 0 0.055" rpy="0 0 0"/>
      <mass value="4.28461"/>
      <inertia ixx="0.0201164" ixy="0" ixz="-0.0193417" iyy="0.0728664" iyz="0" izz="0.0657745"/>
    </inertial>
    <collision name="thigh_back_left">
      <origin xyz="0.15 0 0.055" rpy="0 1.219351532791345 0"/>
      <geometry><capsule radius="0.08" length="0.3195309061734091"/></geometry>
    </collision>
  </link>
  <link name="knee_back_left">
    <inertial>
      <origin xyz="0.125 0 -0.125" rpy="0 0 0"/>
      <mass value="2.92157"/>
      <inertia ixx="0.0283759" ixy="0" ixz="0.0224471" iyy="0.050823" iyz="0" izz="0.0283759"/>
    </inertial>
    <collision name="shin_back_left">
      <origin xyz="0.125 0 -0.125" rpy="0 -0.7853981633974483 0"/>
      <geometry><capsule radius="0.065" length="0.3535533905932738"/></geometry>
    </collision>
  </link>
  <link name="ankle_back_left">
    <inertial>
      <origin xyz="0 0 -0.125" rpy="0 0 0"/>
      <mass value="1.53637"/>
      <inertia ixx="0.0147484" ixy="0" ixz="0" iyy="0.0147484" iyz="0" izz="0.00221835"/>
    </inertial>
    <collision name="foot_back_left">
      <origin xyz="0 0 -0.125" rpy="0 0 0"/>
      <geometry><capsule radius="0.055" length="0.25"/></geometry>
    </collision>
  </link>
  <link name="toe_back_left">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="1.07233"/>
      <inertia ixx="0.00274517" ixy="0" ixz="0" iyy="0.00274517" iyz="0" izz="0.00274517"/>
    </inertial>
    <collision name="toe_back_left">
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.08"/></geometry>
    </collision>
  </link>
  <joint name="root" type="floating">
    <origin xyz="0 0 0.57" rpy="0 0 0"/>
    <parent link="world"/>
    <child link="torso"/>
  </joint>
  <joint name="yaw_front_left" type="revolute">
    <origin xyz="0.2 0.2 0" rpy="0 0 0.7853981633974483"/>
    <parent link="torso"/>
    <child link="hip_front_left__yaw_front_left"/>
    <axis xyz="0 0 1"/>
    <limit lower="-0.8726646259971648" upper="0.8726646259971648" effort="10000" velocity="100"/>
    <dynamics damping="30"/>
  </joint>
  <joint name="pitch_front_left" type="revolute">
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <parent link="hip_front_left__yaw_front_left"/>
    <child link="hip_front_left"/>
    <axis xyz="0 1 0"/>
    <limit lower="-0.3490658503988659" upper="1.0471975511965976" effort="10000" velocity="100"/>
    <dynamics damping="30"/>
  </joint>
  <joint name="knee_front_left" type="revolute">
    <origin xyz="0.3 0 0.11" rpy="0 0 0"/>
    <parent link="hip_front_left"/>
    <child link="knee_front_left"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.0471975511965976" upper="0.8726646259971648" effort="10000" velocity="100"/>
    <dynamics damping="30"/>
  </joint>
  <joint name="ankle_front_left" type="revolute">
    <origin xyz="0.25 0 -0.25" rpy="0 0 0"/>
    <parent link="knee_front_left"/>
    <child link="ankle_front_left"/>
    <axis xyz="0 1 0"/>
    <limit lower="-0.7853981633974483" upper="0.9599310885968813" effort="10000" velocity="100"/>
    <dynamics damping="30"/>
  </joint>
  <joint name="toe_front_left_fixed" type="fixed">
    <origin xyz="0 0 -0.3" rpy="0 0 0"/>
    <parent link="ankle_front_left"/>
    <child link="toe_front_left"/>
  </joint>
  <joint name="yaw_front_right" type="revolute">
    <origin xyz="0.2 -0.2 0" rpy="0 0 -0.7853981633974483"/>
    <parent link="torso"/>
    <child link="hip_front_right__yaw_front_right"/>
    <axis xyz="0 0 1"/>
    <limit lower="-0.8726646259971648" upper="0.8726646259971648" effort="10000" velocity="100"/>
    <dynamics damping="30"/>
  </joint>
  <joint name="pitch_front_right" type="revolute">
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <parent link="hip_front_right__yaw_front_right"/>
    <child link="hip_front_right"/>
    <axis xyz="0 1 0"/>
    <limit lower="-0.3490658503988659" upper="1.0471975511965976" effort="10000" velocity="100"/>
    <dynamics damping="30"/>
  </joint>
  <joint name="knee_front_right" type="revolute">
    <origin xyz="0.3 0 0.11" rpy="0 0 0"/>
    <parent link="hip_front_right"/>
    <child link="knee_front_right"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.0471975511965976" upper="0.8726646259971648" effort="10000" velocity="100"/>
    <dynamics damping="30"/>
  </joint>
  <joint name="ankle_front_right" type="revolute">
    <origin xyz="0.25 0 -0.25" rpy="0 0 0"/>
    <parent link="knee_front_right"/>
    <child link="ankle_front_right"/>
    <axis xyz="0 1 0"/>
    <limit lower="-0.7853981633974483" upper="0.9599310885968813" effort="10000" velocity="100"/>
    <dynamics damping="30"/>
  </joint>
  <joint name="toe_front_right_fixed" type="fixed">
    <origin xyz="0 0 -0.3" rpy="0 0 0"/>
    <parent link="ankle_front_right"/>
    <child link="toe_front_right"/>
  </joint>
  <joint name="yaw_back_right" type="revolute">
    <origin xyz="-0.2 -0.2 0" rpy="0 0 -2.356194490192345"/>
    <parent link="torso"/>
    <child link="hip_back_right__yaw_back_right"/>
    <axis xyz="0 0 1"/>
    <limit lower="-0.8726646259971648" upper="0.8726646259971648" effort="10000" velocity="100"/>
    <dynamics damping="30"/>
  </joint>
  <joint name="pitch_back_right" type="revolute">
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <parent link="hip_back_right__yaw_back_right"/>
    <child link="hip_back_right"/>
    <axis xyz="0 1 0"/>
    <limit lower="-0.3490658503988659" upper="1.0471975511965976" effort="10000" velocity="100"/>
    <dynamics damping="30"/>
  </joint>
  <joint name="knee_back_right" type="revolute">
    <origin xyz="0.3 0 0.11" rpy="0 0 0"/>
    <parent link="hip_back_right"/>
    <child link="knee_back_right"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.0471975511965976" upper="0.8726646259971648" effort="10000" velocity="100"/>
    <dynamics damping="30"/>
  </joint>
  <joint name="ankle_back_right" type="revolute">
    <origin xyz="0.25 0 -0.25" rpy="0 0 0"/>
    <parent link="knee_back_right"/>
    <child link="ankle_back_right"/>
    <axis xyz="0 1 0"/>
    <limit lower="-0.7853981633974483" upper="0.9599310885968813" effort="10000" velocity="100"/>
    <dynamics damping="30"/>
  </joint>
  <joint name="toe_back_right_fixed" type="fixed">
    <origin xyz="0 0 -0.3" rpy="0 0 0"/>
    <parent link="ankle_back_right"/>
    <child link="toe_back_right"/>
  </joint>
  <joint name="yaw_back_left" type="revolute">
    <origin xyz="-0.2 0.2 0" rpy="0 0 2.356194490192345"/>
    <parent link="torso"/>
    <child link="hip_back_left__yaw_back_left"/>
    <axis xyz="0 0 1"/>
    <limit lower="-0.8726646259971648" upper="0.8726646259971648" effort="10000" velocity="100"/>
    <dynamics damping="30"/>
  </joint>
  <joint name="pitch_back_left" type="revolute">
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <parent link="hip_back_left__yaw_back_left"/>
    <child link="hip_back_left"/>
    <axis xyz="0 1 0"/>
    <limit lower="-0.3490658503988659" upper="1.0471975511965976" effort="10000" velocity="100"/>
    <dynamics damping="30"/>
  </joint>
  <joint name="knee_back_left" type="revolute">
    <origin xyz="0.3 0 0.11" rpy="0 0 0"/>
    <parent link="hip_back_left"/>
    <child link="knee_back_left"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.0471975511965976" upper="0.8726646259971648" effort="10000" velocity="100"/>
    <dynamics damping="30"/>
  </joint>
  <joint name="ankle_back_left" type="revolute">
    <origin xyz="0.25 0 -0.25" rpy="0 0 0"/>
    <parent link="knee_back_left"/>
    <child link="ankle_back_left"/>
    <axis xyz="0 1 0"/>
    <limit lower="-0.7853981633974483" upper="0.9599310885968813" effort="10000" velocity="100"/>
    <dynamics damping="30"/>
  </joint>
  <joint name="toe_back_left_fixed" type="fixed">
    <origin xyz="0 0 -0.3" rpy="0 0 0"/>
    <parent link="ankle_back_left"/>
    <child link="toe_back_left"/>
  </joint>
</robot>
