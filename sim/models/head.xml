<!--
  servotween bundled animatronic head: a neck of three hinge joints whose axes meet in one point (the pivot,
  0.2 m above the floor), nested yaw (z) -> pitch (y) -> roll (x). All body frames are unrotated, so the head's
  orientation in the world is Rz(neck_yaw)·Ry(neck_pitch)·Rx(neck_roll): the intrinsic Euler order "ZYX"
  (scipy's uppercase convention), exactly. Zero pose: looking along +x, level. Right-hand rule about each axis:
  positive neck_yaw turns the face toward +y (its left), positive neck_pitch tilts the face down, positive
  neck_roll tips the top of the head toward -y (its right).

  Servos, solver and visual settings as in arm.xml (Dynamixel XM430-W350-like position actuators, implicitfast,
  1 ms timestep, shadow-free light, offscreen framebuffer 640x480).
-->
<mujoco model="servotween_head">
  <compiler angle="degree" autolimits="true"/>
  <option timestep="0.001" integrator="implicitfast"/>

  <visual>
    <global offwidth="640" offheight="480"/>
    <quality shadowsize="0"/>
    <headlight ambient="0.4 0.4 0.4" diffuse="0.5 0.5 0.5" specular="0.1 0.1 0.1"/>
  </visual>

  <asset>
    <texture name="sky" type="skybox" builtin="gradient" rgb1="0.55 0.65 0.78" rgb2="0.95 0.96 0.98"
             width="64" height="64"/>
    <texture name="grid" type="2d" builtin="checker" width="256" height="256"
             rgb1="0.82 0.84 0.86" rgb2="0.72 0.74 0.77"/>
    <material name="floor" texture="grid" texrepeat="8 8"/>
    <material name="servo" rgba="0.15 0.15 0.17 1"/>
    <material name="plate" rgba="0.75 0.77 0.80 1"/>
    <material name="skin" rgba="0.93 0.55 0.16 1"/>
    <material name="eye" rgba="0.97 0.97 0.97 1"/>
    <material name="pupil" rgba="0.05 0.05 0.08 1"/>
    <material name="nose" rgba="0.85 0.2 0.2 1"/>
  </asset>

  <default>
    <default class="servo">
      <joint type="hinge" damping="0.9" armature="0.045" frictionloss="0.03"/>
      <position kp="21" kv="0.3" forcerange="-4.1 4.1" inheritrange="1"/>
    </default>
    <geom contype="1" conaffinity="0" condim="3" material="skin"/>
    <default class="face">
      <geom contype="0" conaffinity="0" mass="0"/>
    </default>
  </default>

  <worldbody>
    <light name="key" pos="0.6 -0.6 1.4" dir="-0.4 0.4 -1" directional="true" castshadow="false"
           diffuse="0.6 0.6 0.6"/>
    <geom name="floor" type="plane" size="1 1 0.05" material="floor" contype="0" conaffinity="1"/>
    <camera name="overview" pos="0.34 -0.22 0.34" xyaxes="0.543 0.840 0 -0.182 0.118 0.976" fovy="45"/>
    <camera name="side" pos="0 -0.6 0.27" xyaxes="1 0 0 0 0 1" fovy="40"/>
    <camera name="top" pos="0 0 0.85" xyaxes="1 0 0 0 1 0" fovy="40"/>
    <geom name="column" type="cylinder" size="0.02 0.085" pos="0 0 0.085" material="plate"
          contype="0" conaffinity="0"/>

    <body name="yaw_link" pos="0 0 0.2">
      <joint name="neck_yaw" class="servo" axis="0 0 1" range="-90 90"/>
      <geom name="yaw_servo" type="box" size="0.017 0.024 0.014" pos="0 0 -0.005" mass="0.08" material="servo"/>

      <body name="pitch_link">
        <joint name="neck_pitch" class="servo" axis="0 1 0" range="-40 40"/>
        <geom name="pitch_servo" type="box" size="0.024 0.017 0.014" mass="0.08" material="servo"/>

        <body name="head">
          <joint name="neck_roll" class="servo" axis="1 0 0" range="-30 30"/>
          <geom name="skull" type="sphere" size="0.055" pos="0 0 0.06" mass="0.3"/>
          <geom name="eye_l" class="face" type="sphere" size="0.014" pos="0.047 0.022 0.072" material="eye"/>
          <geom name="eye_r" class="face" type="sphere" size="0.014" pos="0.047 -0.022 0.072" material="eye"/>
          <geom name="pupil_l" class="face" type="sphere" size="0.006" pos="0.06 0.022 0.072" material="pupil"/>
          <geom name="pupil_r" class="face" type="sphere" size="0.006" pos="0.06 -0.022 0.072" material="pupil"/>
          <geom name="nose" class="face" type="capsule" fromto="0.05 0 0.055 0.068 0 0.052" size="0.007"
                material="nose"/>
          <geom name="ear_l" class="face" type="cylinder" size="0.015 0.005" pos="0 0.056 0.06" euler="90 0 0"
                material="plate"/>
          <geom name="ear_r" class="face" type="cylinder" size="0.015 0.005" pos="0 -0.056 0.06" euler="90 0 0"
                material="plate"/>
        </body>
      </body>
    </body>
  </worldbody>

  <actuator>
    <position name="neck_yaw" class="servo" joint="neck_yaw"/>
    <position name="neck_pitch" class="servo" joint="neck_pitch"/>
    <position name="neck_roll" class="servo" joint="neck_roll"/>
  </actuator>

  <keyframe>
    <key name="home" qpos="0 0 0" ctrl="0 0 0"/>
  </keyframe>
</mujoco>
