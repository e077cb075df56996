<!-- simba's MJCF for DMC hopper-stand and hopper-hop, written from the task definition
     (ENVIRONMENTS_MUJOCO.md section 6). Only what affects dynamics, rewards and observations. -->
<mujoco model="hopper">
  <compiler angle="degree"/>
  <option timestep="0.005" integrator="Euler"/>
  <default>
    <default class="hopper">
      <joint type="hinge" axis="0 1 0" limited="true" damping="0.05" armature="0.2"/>
      <geom type="capsule" friction="1 0.005 0.0001" contype="1" conaffinity="1"/>
      <site type="sphere" size="0.05"/>
    </default>
    <default class="free">
      <joint limited="false" damping="0" armature="0" stiffness="0"/>
    </default>
  </default>
  <worldbody>
    <geom name="floor" type="plane" pos="48 0 0" size="50 1 0.2"/>
    <body name="torso" pos="0 0 1" childclass="hopper">
      <joint name="rootx" type="slide" axis="1 0 0" class="free"/>
      <joint name="rootz" type="slide" axis="0 0 1" class="free"/>
      <joint name="rooty" type="hinge" axis="0 1 0" class="free"/>
      <geom name="torso" fromto="0 0 -0.05 0 0 0.2" size="0.0653"/>
      <geom name="nose" fromto="0.08 0 0.13 0.15 0 0.14" size="0.03"/>
      <body name="pelvis" pos="0 0 -0.05">
        <joint name="waist" range="-30 30"/>
        <geom name="pelvis" fromto="0 0 0 0 0 -0.15" size="0.065"/>
        <body name="thigh" pos="0 0 -0.2">
          <joint name="hip" range="-170 10"/>
          <geom name="thigh" fromto="0 0 0 0 0 -0.33" size="0.04"/>
          <body name="calf" pos="0 0 -0.33">
            <joint name="knee" range="5 150"/>
            <geom name="calf" fromto="0 0 0 0 0 -0.32" size="0.03"/>
            <body name="foot" pos="0 0 -0.32">
              <joint name="ankle" range="-45 45"/>
              <geom name="foot" fromto="-0.08 0 0 0.17 0 0" size="0.04"/>
              <site name="touch_toe" pos="0.17 0 0"/>
              <site name="touch_heel" pos="-0.08 0 0"/>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>
  <sensor>
    <subtreelinvel name="torso_subtreelinvel" body="torso"/>
    <touch name="touch_toe" site="touch_toe"/>
    <touch name="touch_heel" site="touch_heel"/>
  </sensor>
  <actuator>
    <motor name="waist" joint="waist" gear="30" ctrlrange="-1 1" ctrllimited="true"/>
    <motor name="hip" joint="hip" gear="40" ctrlrange="-1 1" ctrllimited="true"/>
    <motor name="knee" joint="knee" gear="30" ctrlrange="-1 1" ctrllimited="true"/>
    <motor name="ankle" joint="ankle" gear="10" ctrlrange="-1 1" ctrllimited="true"/>
  </actuator>
</mujoco>
