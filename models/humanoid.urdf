<?xml version="1.0"?>
<robot name="humanoid">
  <!--
    humanoid: dm_control's suite model (google-deepmind/dm_control humanoid.xml, HEAD 985d0940) re-expressed as
    URDF. Generated from tests/data/robots-urdf-tables.txt (link frames on the joint axes; COMs, inertias about the
    COM in link axes, and collision shapes in link frames; checked there against MuJoCo 4.0.1 forward
    kinematics). Where the tables print an angle, axis or length rounded to 5 digits and its exact source is
    known (XML degrees, a normalised integer axis, a fromto segment), the exact value is written; every such
    value rounds to the tables' number. Masses, COMs and inertias are the tables' numbers as printed.
    Units: m, kg, kg m^2, rad, N m (effort), N m s/rad (damping). rpy is fixed-axis roll-pitch-yaw (R = Rz Ry Rx).
    Links keep MuJoCo's body order. Links named world or <body>__<joint> are massless frames between the
    joints of one MuJoCo body: no inertial, no collision. <capsule length> is the cylinder part only.
    Not in URDF (see humanoid.toml): joint stiffness (spring to 0), armature, gears and actuators, contact rules.
  -->
  <link name="world"/>
  <link name="torso">
    <inertial>
      <origin xyz="-0.00386404 0 -0.0463685" rpy="0 0 0"/>
      <mass value="5.85383"/>
      <inertia ixx="0.0511354" ixy="0" ixz="-0.0016655" iyy="0.0319667" iyz="0" izz="0.0312881"/>
    </inertial>
    <collision name="torso">
      <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
      <geometry><capsule radius="0.07" length="0.14"/></geometry>
    </collision>
    <collision name="upper_waist">
      <origin xyz="-0.01 0 -0.12" rpy="1.5707963267948966 0 0"/>
      <geometry><capsule radius="0.06" length="0.12"/></geometry>
    </collision>
  </link>
  <link name="head">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="3.05363"/>
      <inertia ixx="0.00989375" ixy="0" ixz="0" iyy="0.00989375" iyz="0" izz="0.00989375"/>
    </inertial>
    <collision name="head">
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.09"/></geometry>
    </collision>
  </link>
  <link name="lower_waist__abdomen_z"/>
  <link name="lower_waist">
    <inertial>
      <origin xyz="0 0 -0.065" rpy="0 0 0"/>
      <mass value="2.26195"/>
      <inertia ixx="0.00985304" ixy="0" ixz="0" iyy="0.00374578" iyz="0" izz="0.00985304"/>
    </inertial>
    <collision name="lower_waist">
      <origin xyz="0 0 -0.065" rpy="1.5707963267948966 0 0"/>
      <geometry><capsule radius="0.06" length="0.12"/></geometry>
    </collision>
  </link>
  <link name="pelvis">
    <inertial>
      <origin xyz="-0.02 0 -0.1" rpy="0 0 0"/>
      <mass value="6.61619"/>
      <inertia ixx="0.052318" ixy="0" ixz="0" iyy="0.0243221" iyz="0" izz="0.052318"/>
    </inertial>
    <collision name="butt">
      <origin xyz="-0.02 0 -0.1" rpy="1.5707963267948966 0 0"/>
      <geometry><capsule radius="0.09" length="0.14"/></geometry>
    </collision>
  </link>
  <link name="right_thigh__right_hip_x"/>
  <link name="right_thigh__right_hip_z"/>
  <link name="right_thigh">
    <inertial>
      <origin xyz="0 0.005 -0.17" rpy="0 0 0"/>
      <mass value="4.75175"/>
      <inertia ixx="0.0749517" ixy="0" ixz="0" iyy="0.074894" iyz="0.00196078" izz="0.0082851"/>
    </inertial>
    <collision name="right_thigh">
      <origin xyz="0 0.005 -0.17" rpy="0.029403288204005115 0 0"/>
      <geometry><capsule radius="0.06" length="0.340147027033899"/></geometry>
    </collision>
  </link>
  <link name="right_shin">
    <inertial>
      <origin xyz="0 0 -0.17" rpy="0 0 0"/>
      <mass value="2.7557"/>
      <inertia ixx="0.032608" ixy="0" ixz="0" iyy="0.032608" iyz="0" izz="0.00318989"/>
    </inertial>
    <collision name="right_shin">
      <origin xyz="0 0 -0.17" rpy="0 0 0"/>
      <geometry><capsule radius="0.049" length="0.3"/></geometry>
    </collision>
  </link>
  <link name="right_foot__right_ankle_y"/>
  <link name="right_foot">
    <inertial>
      <origin xyz="0.035 -0.01 -0.04" rpy="0 0 0"/>
      <mass value="1.13114"/>
      <inertia ixx="0.000903017" ixy="0" ixz="0" iyy="0.00594372" iyz="0" izz="0.00644646"/>
    </inertial>
    <collision name="right_right_foot">
      <origin xyz="0.035 -0.03 -0.04" rpy="0 1.5707963267948966 -0.0949517063427563"/>
      <geometry><capsule radius="0.027" length="0.2109502310972899"/></geometry>
    </collision>
    <collision name="left_right_foot">
      <origin xyz="0.035 0.01 -0.04" rpy="0 1.5707963267948966 0.0949517063427563"/>
      <geometry><capsule radius="0.027" length="0.2109502310972899"/></geometry>
    </collision>
  </link>
  <link name="left_thigh__left_hip_x"/>
  <link name="left_thigh__left_hip_z"/>
  <link name="left_thigh">
    <inertial>
      <origin xyz="0 -0.005 -0.17" rpy="0 0 0"/>
      <mass value="4.75175"/>
      <inertia ixx="0.0749517" ixy="0" ixz="0" iyy="0.074894" iyz="-0.00196078" izz="0.0082851"/>
    </inertial>
    <collision name="left_thigh">
      <origin xyz="0 -0.005 -0.17" rpy="-0.029403288204005115 0 0"/>
      <geometry><capsule radius="0.06" length="0.340147027033899"/></geometry>
    </collision>
  </link>
  <link name="left_shin">
    <inertial>
      <origin xyz="0 0 -0.17" rpy="0 0 0"/>
      <mass value="2.7557"/>
      <inertia ixx="0.032608" ixy="0" ixz="0" iyy="0.032608" iyz="0" izz="0.00318989"/>
    </inertial>
    <collision name="left_shin">
      <origin xyz="0 0 -0.17" rpy="0 0 0"/>
      <geometry><capsule radius="0.049" length="0.3"/></geometry>
    </collision>
  </link>
  <link name="left_foot__left_ankle_y"/>
  <link name="left_foot">
    <inertial>
      <origin xyz="0.035 0.01 -0.04" rpy="0 0 0"/>
      <mass value="1.13114"/>
      <inertia ixx="0.000903017" ixy="0" ixz="0" iyy="0.00594372" iyz="0" izz="0.00644646"/>
    </inertial>
    <collision name="left_left_foot">
      <origin xyz="0.035 0.03 -0.04" rpy="0 1.5707963267948966 0.0949517063427563"/>
      <geometry><capsule radius="0.027" length="0.2109502310972899"/></geometry>
    </collision>
    <collision name="right_left_foot">
      <origin xyz="0.035 -0.01 -0.04" rpy="0 1.5707963267948966 -0.0949517063427563"/>
      <geometry><capsule radius="0.027" length="0.2109502310972899"/></geometry>
    </collision>
  </link>
  <link name="right_upper_arm__right_shoulder1"/>
  <link name="right_upper_arm">
    <inertial>
      <origin xyz="0.08 -0.08 -0.08" rpy="0 0 0"/>
      <mass value="1.66108"/>
      <inertia ixx="0.0110324" ixy="0.00487319" ixz="0.00487319" iyy="0.0110324" iyz="-0.00487319" izz="0.0110324"/>
    </inertial>
    <collision name="right_upper_arm">
      <origin xyz="0.08 -0.08 -0.08" rpy="0 0.9553166181245093 2.356194490192345"/>
      <geometry><capsule radius="0.04" length="0.27712812921102037"/></geometry>
    </collision>
  </link>
  <link name="right_lower_arm">
    <inertial>
      <origin xyz="0.09 0.09 0.09" rpy="0 0 0"/>
      <mass value="0.961458"/>
      <inertia ixx="0.00575107" ixy="-0.00265054" ixz="-0.00265054" iyy="0.00575107" iyz="-0.00265054" izz="0.00575107"/>
    </inertial>
    <collision name="right_lower_arm">
      <origin xyz="0.09 0.09 0.09" rpy="0 0.9553166181245093 0.7853981633974483"/>
      <geometry><capsule radius="0.031" length="0.27712812921102037"/></geometry>
    </collision>
  </link>
  <link name="right_hand">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.268083"/>
      <inertia ixx="0.000171573" ixy="0" ixz="0" iyy="0.000171573" iyz="0" izz="0.000171573"/>
    </inertial>
    <collision name="right_hand">
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.04"/></geometry>
    </collision>
  </link>
  <link name="left_upper_arm__left_shoulder1"/>
  <link name="left_upper_arm">
    <inertial>
      <origin xyz="0.08 0.08 -0.08" rpy="0 0 0"/>
      <mass value="1.66108"/>
      <inertia ixx="0.0110324" ixy="-0.00487319" ixz="0.00487319" iyy="0.0110324" iyz="0.00487319" izz="0.0110324"/>
    </inertial>
    <collision name="left_upper_arm">
      <origin xyz="0.08 0.08 -0.08" rpy="0 0.9553166181245093 -2.356194490192345"/>
      <geometry><capsule radius="0.04" length="0.27712812921102037"/></geometry>
    </collision>
  </link>
  <link name="left_lower_arm">
    <inertial>
      <origin xyz="0.09 -0.09 0.09" rpy="0 0 0"/>
      <mass value="0.961458"/>
      <inertia ixx="0.00575107" ixy="0.00265054" ixz="-0.00265054" iyy="0.00575107" iyz="0.00265054" izz="0.00575107"/>
    </inertial>
    <collision name="left_lower_arm">
      <origin xyz="0.09 -0.09 0.09" rpy="0 0.9553166181245093 -0.7853981633974483"/>
      <geometry><capsule radius="0.031" length="0.27712812921102037"/></geometry>
    </collision>
  </link>
  <link name="left_hand">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.268083"/>
      <inertia ixx="0.000171573" ixy="0" ixz="0" iyy="0.000171573" iyz="0" izz="0.000171573"/>
    </inertial>
    <collision name="left_hand">
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.04"/></geometry>
    </collision>
  </link>
  <joint name="root" type="floating">
    <origin xyz="0 0 1.5" rpy="0 0 0"/>
    <parent link="world"/>
    <child link="torso"/>
  </joint>
  <joint name="head_fixed" type="fixed">
    <origin xyz="0 0 0.19" rpy="0 0 0"/>
    <parent link="torso"/>
    <child link="head"/>
  </joint>
  <joint name="abdomen_z" type="revolute">
    <origin xyz="-0.01025999896000416 0 -0.19500051999792" rpy="0 -0.003999994666679467 0"/>
    <parent link="torso"/>
    <child link="lower_waist__abdomen_z"/>
    <axis xyz="0 0 1"/>
    <limit lower="-0.7853981633974483" upper="0.7853981633974483" effort="40" velocity="100"/>
    <dynamics damping="5"/>
  </joint>
  <joint name="abdomen_y" type="revolute">
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <parent link="lower_waist__abdomen_z"/>
    <child link="lower_waist"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.3089969389957472" upper="0.5235987755982988" effort="40" velocity="100"/>
    <dynamics damping="5"/>
  </joint>
  <joint name="abdomen_x" type="revolute">
    <origin xyz="-0.0003999984000064 0 -0.13000079999680003" rpy="0 -0.003999994666679467 0"/>
    <parent link="lower_waist"/>
    <child link="pelvis"/>
    <axis xyz="1 0 0"/>
    <limit lower="-0.6108652381980153" upper="0.6108652381980153" effort="40" velocity="100"/>
    <dynamics damping="5"/>
  </joint>
  <joint name="right_hip_x" type="revolute">
    <origin xyz="0 -0.1 -0.14" rpy="0 0 0"/>
    <parent link="pelvis"/>
    <child link="right_thigh__right_hip_x"/>
    <axis xyz="1 0 0"/>
    <limit lower="-0.4363323129985824" upper="0.08726646259971647" effort="40" velocity="100"/>
    <dynamics damping="5"/>
  </joint>
  <joint name="right_hip_z" type="revolute">
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <parent link="right_thigh__right_hip_x"/>
    <child link="right_thigh__right_hip_z"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.0471975511965976" upper="0.6108652381980153" effort="40" velocity="100"/>
    <dynamics damping="5"/>
  </joint>
  <joint name="right_hip_y" type="revolute">
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <parent link="right_thigh__right_hip_z"/>
    <child link="right_thigh"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.9198621771937625" upper="0.3490658503988659" effort="120" velocity="100"/>
    <dynamics damping="5"/>
  </joint>
  <joint name="right_knee" type="revolute">
    <origin xyz="0 0.01 -0.383" rpy="0 0 0"/>
    <parent link="right_thigh"/>
    <child link="right_shin"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-2.792526803190927" upper="0.03490658503988659" effort="80" velocity="100"/>
    <dynamics damping="0.2"/>
  </joint>
  <joint name="right_ankle_y" type="revolute">
    <origin xyz="0 0 -0.33" rpy="0 0 0"/>
    <parent link="right_shin"/>
    <child link="right_foot__right_ankle_y"/>
    <axis xyz="0 1 0"/>
    <limit lower="-0.8726646259971648" upper="0.8726646259971648" effort="20" velocity="100"/>
    <dynamics damping="0.2"/>
  </joint>
  <joint name="right_ankle_x" type="revolute">
    <origin xyz="0 0 -0.04" rpy="0 0 0"/>
    <parent link="right_foot__right_ankle_y"/>
    <child link="right_foot"/>
    <axis xyz="0.8944271909999159 0 0.4472135954999579"/>
    <limit lower="-0.8726646259971648" upper="0.8726646259971648" effort="20" velocity="100"/>
    <dynamics damping="0.2"/>
  </joint>
  <joint name="left_hip_x" type="revolute">
    <origin xyz="0 0.1 -0.14" rpy="0 0 0"/>
    <parent link="pelvis"/>
    <child link="left_thigh__left_hip_x"/>
    <axis xyz="-1 0 0"/>
    <limit lower="-0.4363323129985824" upper="0.08726646259971647" effort="40" velocity="100"/>
    <dynamics damping="5"/>
  </joint>
  <joint name="left_hip_z" type="revolute">
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <parent link="left_thigh__left_hip_x"/>
    <child link="left_thigh__left_hip_z"/>
    <axis xyz="0 0 -1"/>
    <limit lower="-1.0471975511965976" upper="0.6108652381980153" effort="40" velocity="100"/>
    <dynamics damping="5"/>
  </joint>
  <joint name="left_hip_y" type="revolute">
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <parent link="left_thigh__left_hip_z"/>
    <child link="left_thigh"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.0943951023931953" upper="0.3490658503988659" effort="120" velocity="100"/>
    <dynamics damping="5"/>
  </joint>
  <joint name="left_knee" type="revolute">
    <origin xyz="0 -0.01 -0.383" rpy="0 0 0"/>
    <parent link="left_thigh"/>
    <child link="left_shin"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-2.792526803190927" upper="0.03490658503988659" effort="80" velocity="100"/>
    <dynamics damping="0.2"/>
  </joint>
  <joint name="left_ankle_y" type="revolute">
    <origin xyz="0 0 -0.33" rpy="0 0 0"/>
    <parent link="left_shin"/>
    <child link="left_foot__left_ankle_y"/>
    <axis xyz="0 1 0"/>
    <limit lower="-0.8726646259971648" upper="0.8726646259971648" effort="20" velocity="100"/>
    <dynamics damping="0.2"/>
  </joint>
  <joint name="left_ankle_x" type="revolute">
    <origin xyz="0 0 -0.04" rpy="0 0 0"/>
    <parent link="left_foot__left_ankle_y"/>
    <child link="left_foot"/>
    <axis xyz="0.8944271909999159 0 0.4472135954999579"/>
    <limit lower="-0.8726646259971648" upper="0.8726646259971648" effort="20" velocity="100"/>
    <dynamics damping="0.2"/>
  </joint>
  <joint name="right_shoulder1" type="revolute">
    <origin xyz="0 -0.17 0.06" rpy="0 0 0"/>
    <parent link="torso"/>
    <child link="right_upper_arm__right_shoulder1"/>
    <axis xyz="0.8164965809277261 0.4082482904638631 0.4082482904638631"/>
    <limit lower="-1.4835298641951802" upper="1.0471975511965976" effort="20" velocity="100"/>
    <dynamics damping="0.2"/>
  </joint>
  <joint name="right_shoulder2" type="revolute">
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <parent link="right_upper_arm__right_shoulder1"/>
    <child link="right_upper_arm"/>
    <axis xyz="0 -0.7071067811865475 0.7071067811865475"/>
    <limit lower="-1.4835298641951802" upper="1.0471975511965976" effort="20" velocity="100"/>
    <dynamics damping="0.2"/>
  </joint>
  <joint name="right_elbow" type="revolute">
    <origin xyz="0.18 -0.18 -0.18" rpy="0 0 0"/>
    <parent link="right_upper_arm"/>
    <child link="right_lower_arm"/>
    <axis xyz="0 -0.7071067811865475 0.7071067811865475"/>
    <limit lower="-1.5707963267948966" upper="0.8726646259971648" effort="40" velocity="100"/>
    <dynamics damping="0.2"/>
  </joint>
  <joint name="right_hand_fixed" type="fixed">
    <origin xyz="0.18 0.18 0.18" rpy="0 0 0"/>
    <parent link="right_lower_arm"/>
    <child link="right_hand"/>
  </joint>
  <joint name="left_shoulder1" type="revolute">
    <origin xyz="0 0.17 0.06" rpy="0 0 0"/>
    <parent link="torso"/>
    <child link="left_upper_arm__left_shoulder1"/>
    <axis xyz="0.8164965809277261 -0.4082482904638631 0.4082482904638631"/>
    <limit lower="-1.0471975511965976" upper="1.4835298641951802" effort="20" velocity="100"/>
    <dynamics damping="0.2"/>
  </joint>
  <joint name="left_shoulder2" type="revolute">
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <parent link="left_upper_arm__left_shoulder1"/>
    <child link="left_upper_arm"/>
    <axis xyz="0 0.7071067811865475 0.7071067811865475"/>
    <limit lower="-1.0471975511965976" upper="1.4835298641951802" effort="20" velocity="100"/>
    <dynamics damping="0.2"/>
  </joint>
  <joint name="left_elbow" type="revolute">
    <origin xyz="0.18 0.18 -0.18" rpy="0 0 0"/>
    <parent link="left_upper_arm"/>
    <child link="left_lower_arm"/>
    <axis xyz="0 -0.7071067811865475 -0.7071067811865475"/>
    <limit lower="-1.5707963267948966" upper="0.8726646259971648" effort="40" velocity="100"/>
    <dynamics damping="0.2"/>
  </joint>
  <joint name="left_hand_fixed" type="fixed">
    <origin xyz="0.18 -0.18 0.18" rpy="0 0 0"/>
    <parent link="left_lower_arm"/>
    <child link="left_hand"/>
  </joint>
</robot>
