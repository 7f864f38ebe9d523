<!--
  A test scene in the style of the public two-arm MJCF scenes (written here: no public model file is
  available offline, so this one stands in for them). Two desk arms stand on a table; every geom collides
  with every other (MuJoCo's defaults: contype = conaffinity = 1), as in those scenes.

  - left/…: the bundled arm (sim/models/arm.xml): the same bodies, masses, joints and servos, joints renamed
    in the style of those scenes (waist, shoulder, elbow, wrist_angle, wrist_rotate, gripper); it stands on
    a 19 mm plate, its turntable 1 mm above it.
  - right/…: a second arm, with a two-jaw gripper whose second jaw mirrors the first through an equality
    constraint (a mimic joint); in its home pose it leans over and rests its fingers on the table.
  - cube: a free 4 cm, 50 g cube on the table, pressed 1 mm into the side of the left arm's turntable.

  In the home keyframe 10 contacts are active: the cube on the table (4) and against the left arm's
  turntable (2), the right arm's jaws on the table (4).
-->
<mujoco model="two_arm_scene">
  <compiler angle="degree" autolimits="true"/>
  <option timestep="0.001" integrator="implicitfast"/>

  <visual>
    <global offwidth="640" offheight="480"/>
    <quality shadowsize="0"/>
  </visual>

  <default>
    <default class="servo">
      <joint type="hinge" damping="0.9" armature="0.045" frictionloss="0.03"/>
      <position kp="21" kv="0.3" forcerange="-4.1 4.1" inheritrange="1"/>
    </default>
    <geom condim="3" rgba="0.93 0.55 0.16 1"/>
    <default class="case">
      <geom type="box" size="0.017 0.024 0.014" rgba="0.15 0.15 0.17 1" contype="0" conaffinity="0" mass="0"/>
    </default>
  </default>

  <worldbody>
    <light name="key" pos="0.6 -0.6 1.8" dir="-0.4 0.4 -1" directional="true" castshadow="false"/>
    <geom name="floor" type="plane" size="2 2 0.05" rgba="0.8 0.8 0.8 1"/>
    <camera name="overview" pos="1.0 -1.0 1.0" xyaxes="0.707 0.707 0 -0.3 0.3 0.905" fovy="45"/>

    <body name="table" pos="0 0 0.38">
      <geom name="table_top" type="box" size="0.5 0.4 0.02" rgba="0.55 0.4 0.3 1"/>
      <geom name="leg1" type="box" size="0.02 0.02 0.18" pos="0.46 0.36 -0.2"/>
      <geom name="leg2" type="box" size="0.02 0.02 0.18" pos="-0.46 0.36 -0.2"/>
      <geom name="leg3" type="box" size="0.02 0.02 0.18" pos="0.46 -0.36 -0.2"/>
      <geom name="leg4" type="box" size="0.02 0.02 0.18" pos="-0.46 -0.36 -0.2"/>
    </body>

    <!-- the robot: the bundled arm, on the table -->
    <body name="left/mount" pos="0 -0.2 0.4">
      <geom name="left/plate" type="cylinder" size="0.04 0.0095" pos="0 0 0.0095" rgba="0.75 0.77 0.8 1"/>
      <body name="left/turntable" pos="0 0 0.02">
        <joint name="left/waist" class="servo" axis="0 0 1" range="-180 180"/>
        <geom name="left/turntable" type="cylinder" size="0.045 0.015" pos="0 0 0.015" mass="0.25"/>
        <geom class="case" pos="0 0 0.045"/>
        <body name="left/upper_arm" pos="0 0 0.07">
          <joint name="left/shoulder" class="servo" axis="0 1 0" range="-100 100"/>
          <geom name="left/upper_arm" type="capsule" fromto="0 0 0 0 0 0.15" size="0.02" mass="0.25"/>
          <geom class="case" pos="0 0 0.15"/>
          <body name="left/forearm" pos="0 0 0.15">
            <joint name="left/elbow" class="servo" axis="0 1 0" range="-135 135"/>
            <geom name="left/forearm" type="capsule" fromto="0 0 0 0 0 0.13" size="0.017" mass="0.18"/>
            <geom class="case" pos="0 0 0.13"/>
            <body name="left/wrist" pos="0 0 0.13">
              <joint name="left/wrist_angle" class="servo" axis="0 1 0" range="-100 100"/>
              <geom name="left/wrist" type="capsule" fromto="0 0 0 0 0 0.04" size="0.015" mass="0.12"/>
              <geom class="case" pos="0 0 0.035" euler="0 0 90"/>
              <body name="left/hand" pos="0 0 0.05">
                <joint name="left/wrist_rotate" class="servo" axis="0 0 1" range="-180 180"/>
                <geom name="left/palm" type="box" size="0.015 0.03 0.012" pos="0 0 0.012" mass="0.09"/>
                <geom name="left/finger" type="box" size="0.012 0.005 0.025" pos="0 -0.022 0.049" mass="0.02"/>
                <body name="left/jaw" pos="0 0.022 0.024">
                  <joint name="left/gripper" class="servo" axis="-1 0 0" range="-10 60"/>
                  <geom name="left/jaw" type="box" size="0.012 0.005 0.025" pos="0 0 0.025" mass="0.03"/>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>

    <!-- a second arm: its joints are not the robot's -->
    <body name="right/mount" pos="0 0.2 0.4">
      <geom name="right/plate" type="cylinder" size="0.04 0.0095" pos="0 0 0.0095" rgba="0.75 0.77 0.8 1"/>
      <body name="right/turntable" pos="0 0 0.02">
        <joint name="right/waist" class="servo" axis="0 0 1" range="-180 180"/>
        <geom name="right/turntable" type="cylinder" size="0.045 0.015" pos="0 0 0.015" mass="0.25"/>
        <body name="right/upper_arm" pos="0 0 0.07">
          <joint name="right/shoulder" class="servo" axis="0 1 0" range="-100 100"/>
          <geom name="right/upper_arm" type="capsule" fromto="0 0 0 0 0 0.15" size="0.02" mass="0.25"/>
          <body name="right/forearm" pos="0 0 0.15">
            <joint name="right/elbow" class="servo" axis="0 1 0" range="-135 135"/>
            <geom name="right/forearm" type="capsule" fromto="0 0 0 0 0 0.13" size="0.017" mass="0.18"/>
            <body name="right/wrist" pos="0 0 0.13">
              <joint name="right/wrist_angle" class="servo" axis="0 1 0" range="-100 100"/>
              <geom name="right/wrist" type="capsule" fromto="0 0 0 0 0 0.04" size="0.015" mass="0.12"/>
              <body name="right/hand" pos="0 0 0.05">
                <joint name="right/wrist_rotate" class="servo" axis="0 0 1" range="-180 180"/>
                <geom name="right/palm" type="box" size="0.015 0.03 0.012" pos="0 0 0.012" mass="0.09"/>
                <body name="right/jaw_a" pos="0 0.022 0.024">
                  <joint name="right/gripper" class="servo" axis="-1 0 0" range="-10 60"/>
                  <geom name="right/jaw_a" type="box" size="0.012 0.005 0.025" pos="0 0 0.025" mass="0.03"/>
                </body>
                <body name="right/jaw_b" pos="0 -0.022 0.024">
                  <joint name="right/gripper_mimic" axis="1 0 0" range="-10 60" damping="0.1"/>
                  <geom name="right/jaw_b" type="box" size="0.012 0.005 0.025" pos="0 0 0.025" mass="0.03"/>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>

    <body name="cube" pos="0.064 -0.2 0.4195">
      <freejoint name="cube"/>
      <geom name="cube" type="box" size="0.02 0.02 0.02" mass="0.05" rgba="0.2 0.6 0.3 1"/>
    </body>
  </worldbody>

  <equality>
    <joint name="right/gripper_mimic" joint1="right/gripper_mimic" joint2="right/gripper"/>
  </equality>

  <actuator>
    <position name="left/waist" class="servo" joint="left/waist"/>
    <position name="left/shoulder" class="servo" joint="left/shoulder"/>
    <position name="left/elbow" class="servo" joint="left/elbow"/>
    <position name="left/wrist_angle" class="servo" joint="left/wrist_angle"/>
    <position name="left/wrist_rotate" class="servo" joint="left/wrist_rotate"/>
    <position name="left/gripper" class="servo" joint="left/gripper"/>
    <position name="right/waist" class="servo" joint="right/waist"/>
    <position name="right/shoulder" class="servo" joint="right/shoulder"/>
    <position name="right/elbow" class="servo" joint="right/elbow"/>
    <position name="right/wrist_angle" class="servo" joint="right/wrist_angle"/>
    <position name="right/wrist_rotate" class="servo" joint="right/wrist_rotate"/>
    <position name="right/gripper" class="servo" joint="right/gripper"/>
  </actuator>
  <keyframe>
    <!-- radians: left arm (6), right arm (6 + the mimic jaw; shoulder 60°, elbow 60°, wrist 18.64°),
         cube (position, quaternion) -->
    <key name="home" qpos="0 0 0 0 0 0  0 1.047198 1.047198 0.325329 0 0 0  0.064 -0.2 0.4195 1 0 0 0"
         ctrl="0 0 0 0 0 0  0 1.047198 1.047198 0.325329 0 0"/>
  </keyframe>
</mujoco>
