<!-- One link and no joint (a quadrotor's file, as hector_quadrotor's): nothing in it moves, yet with a
     free root it is a body that falls and rests on the floor. -->
<robot name="lone_body">
  <link name="frame"><inertial><mass value="1.5"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.02"/></inertial>
    <collision><geometry><box size="0.4 0.4 0.1"/></geometry></collision></link>
</robot>
