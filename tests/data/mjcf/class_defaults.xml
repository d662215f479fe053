<!-- Hand-made for tests/mjcf.rs (MIT OR Apache-2.0, as the crate): MuJoCo idioms mjcf-rs 0.36
     reads wrongly or not at all. A class's geom pos beside the geom's own quat (Menagerie's
     Berkeley Humanoid writes its feet so), position actuators' inheritrange and dampratio (its
     and Unitree G1's servos), and joints' actuatorfrcrange (their torque limits). The numbers
     tests/mjcf.rs expects are MuJoCo 4.2's for this file. -->
<mujoco model="class defaults">
  <compiler angle="radian" autolimits="true"/>
  <default>
    <default class="leg">
      <joint axis="0 1 0" armature="0.01" range="-1 0.5" actuatorfrcrange="-7 7"/>
      <position kp="50" inheritrange="0.8"/>
      <default class="foot">
        <geom type="box" size="0.08 0.03 0.01" pos="0.03 0 -0.05"/>
      </default>
    </default>
    <default class="arm">
      <joint axis="1 0 0" range="-2 2" actuatorfrcrange="-3 3"/>
      <position kp="20" dampratio="1" ctrlrange="-1 1"/>
    </default>
  </default>
  <worldbody>
    <body name="torso" pos="0 0 0.5">
      <freejoint/>
      <geom type="box" size="0.1 0.1 0.1" mass="4"/>
      <body name="shin" pos="0 0 -0.1" childclass="leg">
        <joint name="knee"/>
        <geom type="capsule" fromto="0 0 0 0 0 -0.3" size="0.03" mass="1"/>
        <body name="foot" pos="0 0 -0.3">
          <joint name="ankle"/>
          <geom name="sole" class="foot" quat="0.9238795 0 0 0.3826834" mass="0.5"/>
          <geom name="heel" class="foot" pos="-0.05 0 -0.02" mass="0.1"/>
        </body>
      </body>
      <body name="arm" pos="0 0.15 0.05">
        <joint name="shoulder" class="arm"/>
        <geom type="capsule" fromto="0 0 0 0 0 -0.25" size="0.02" mass="0.5"/>
      </body>
    </body>
  </worldbody>
  <actuator>
    <position name="knee" joint="knee" class="leg"/>
    <motor name="ankle" joint="ankle" gear="10" ctrlrange="-1 1"/>
    <position name="shoulder" joint="shoulder" class="arm"/>
  </actuator>
</mujoco>
