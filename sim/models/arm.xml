<!--
  servotween bundled desk arm: six hinge joints, each driven by a Dynamixel XM430-W350-like position servo.

  Joints (zero pose = arm straight up): base (z), shoulder (y), elbow (y), wrist_pitch (y), wrist_roll (z),
  gripper (one jaw, positive opens). Reach from the shoulder axis to the finger tips: about 0.41 m.

  Servo model (every joint; close to the identified XM430 parameters of MuJoCo Menagerie's Robotis OP3:
  kp 21.1, damping 1.084, armature 0.045, frictionloss 0.03):
    stall torque 4.1 N·m at 12 V, no-load speed 46 rpm = 4.8 rad/s, gear ratio 353.5.
    position actuator  kp = 21 N·m/rad  (Dynamixel default Position P gain 800 drives PWM to saturation at
                       about 0.2 rad of error: 4.1 N·m / 0.2 rad), kv = 0.3 N·m·s/rad (a light D term),
                       forcerange ±4.1 N·m (stall torque).
    joint damping      0.9 N·m·s/rad: back-EMF, stall torque / no-load speed = 4.1 / 4.8, plus gear losses.
                       Applied after the force clamp, so the servo has the motor's torque-speed line.
    joint armature     0.045 kg·m²: rotor inertia reflected through the 353.5:1 gearbox.
    joint frictionloss 0.03 N·m: gearbox Coulomb friction.
  Resulting behaviour: a 1 rad step of the base reaches 90 % in 0.25 s at up to 4.5 rad/s with 4 % overshoot;
  the outstretched arm (shoulder 90°) needs 1.4 N·m and sags 3.8° below its goal, as a P-only servo does.
  With torque off (actuator gains zeroed) the joints keep damping, armature and friction: an unpowered geared
  servo back-drives, slowly.

  Timestep 1 ms with implicitfast: damping is integrated implicitly so the 2 ms that stability alone would allow
  is possible, but 1 ms places a physics step exactly on every tick of any control rate dividing 1 kHz
  (50, 100, 125, 200, 250, 500 Hz), and a step costs only a few microseconds.

  Contacts: links (contype 1, conaffinity 0) touch the floor (contype 0, conaffinity 1) but never each other.
-->
<mujoco model="servotween_arm">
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
    <material name="link" rgba="0.93 0.55 0.16 1"/>
    <material name="plate" rgba="0.75 0.77 0.80 1"/>
    <material name="jaw" rgba="0.25 0.55 0.85 1"/>
  </asset>

  <default>
    <default class="servo">
      <joint type="hinge" damping="0.9" armature="0.045" frictionloss="0.03"/>
      <position kp="21" kv="0.3" forcerange="-4.1 4.1" inheritrange="1"/>
    </default>
    <geom contype="1" conaffinity="0" condim="3" material="link"/>
    <!-- Servo cases: visual only, mass included in the link geoms' masses. -->
    <default class="case">
      <geom type="box" size="0.017 0.024 0.014" material="servo" contype="0" conaffinity="0" mass="0"/>
    </default>
  </default>

  <worldbody>
    <light name="key" pos="0.6 -0.6 1.4" dir="-0.4 0.4 -1" directional="true" castshadow="false"
           diffuse="0.6 0.6 0.6"/>
    <geom name="floor" type="plane" size="1 1 0.05" material="floor" contype="0" conaffinity="1"/>
    <camera name="overview" pos="0.62 -0.62 0.52" xyaxes="0.707 0.707 0 -0.230 0.230 0.946" fovy="50"/>
    <camera name="side" pos="0 -0.95 0.3" xyaxes="1 0 0 0 0.105 0.994" fovy="45"/>
    <camera name="top" pos="0 0 0.9" xyaxes="1 0 0 0 1 0" fovy="45"/>
    <geom name="pedestal" type="cylinder" size="0.06 0.02" pos="0 0 0.02" material="plate"
          contype="0" conaffinity="0"/>

    <body name="turntable" pos="0 0 0.04">
      <joint name="base" class="servo" axis="0 0 1" range="-180 180"/>
      <geom name="turntable" type="cylinder" size="0.045 0.015" pos="0 0 0.015" mass="0.25" material="plate"/>
      <geom class="case" pos="0 0 0.045"/>

      <body name="upper_arm" pos="0 0 0.07">
        <joint name="shoulder" class="servo" axis="0 1 0" range="-100 100"/>
        <geom name="upper_arm" type="capsule" fromto="0 0 0 0 0 0.15" size="0.02" mass="0.25"/>
        <geom class="case" pos="0 0 0.15"/>

        <body name="forearm" pos="0 0 0.15">
          <joint name="elbow" class="servo" axis="0 1 0" range="-135 135"/>
          <geom name="forearm" type="capsule" fromto="0 0 0 0 0 0.13" size="0.017" mass="0.18"/>
          <geom class="case" pos="0 0 0.13"/>

          <body name="wrist" pos="0 0 0.13">
            <joint name="wrist_pitch" class="servo" axis="0 1 0" range="-100 100"/>
            <geom name="wrist" type="capsule" fromto="0 0 0 0 0 0.04" size="0.015" mass="0.12"/>
            <geom class="case" pos="0 0 0.035" euler="0 0 90"/>

            <body name="hand" pos="0 0 0.05">
              <joint name="wrist_roll" class="servo" axis="0 0 1" range="-180 180"/>
              <geom name="palm" type="box" size="0.015 0.03 0.012" pos="0 0 0.012" mass="0.09" material="plate"/>
              <geom name="finger" type="box" size="0.012 0.005 0.025" pos="0 -0.022 0.049" mass="0.02"
                    material="jaw"/>

              <body name="jaw" pos="0 0.022 0.024">
                <joint name="gripper" class="servo" axis="-1 0 0" range="-10 60"/>
                <geom name="jaw" type="box" size="0.012 0.005 0.025" pos="0 0 0.025" mass="0.03" material="jaw"/>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <actuator>
    <position name="base" class="servo" joint="base"/>
    <position name="shoulder" class="servo" joint="shoulder"/>
    <position name="elbow" class="servo" joint="elbow"/>
    <position name="wrist_pitch" class="servo" joint="wrist_pitch"/>
    <position name="wrist_roll" class="servo" joint="wrist_roll"/>
    <position name="gripper" class="servo" joint="gripper"/>
  </actuator>

  <keyframe>
    <key name="home" qpos="0 0 0 0 0 0" ctrl="0 0 0 0 0 0"/>
  </keyframe>
</mujoco>
