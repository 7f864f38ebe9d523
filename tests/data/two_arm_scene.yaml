# A robot config for one arm of a two-arm scene (two_arm_scene.xml): the left arm, under the bundled
# arm's joint names and limits; the right arm, the table and the cube are the rest of the scene.
name: left_arm
backend: sim
rate_hz: 100
units: deg
sim:
  model: two_arm_scene.xml
joints:
  base:        {mujoco: left/waist, limits: {min: -170, max: 170, velocity: 180, acceleration: 900}}
  shoulder:    {mujoco: left/shoulder, limits: {min: -95, max: 95, velocity: 120, acceleration: 600}}
  elbow:       {mujoco: left/elbow, limits: {min: -130, max: 130, velocity: 150, acceleration: 750}}
  wrist_pitch: {mujoco: left/wrist_angle, limits: {min: -95, max: 95, velocity: 200, acceleration: 1000}}
  wrist_roll:  {mujoco: left/wrist_rotate, limits: {min: -170, max: 170, velocity: 240, acceleration: 1200}}
  gripper:     {mujoco: left/gripper, limits: {min: -5, max: 55, velocity: 180, acceleration: 900}}
