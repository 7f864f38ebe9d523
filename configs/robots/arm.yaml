# The bundled 6-joint desk arm, simulated in MuJoCo (servotween's default robot).
# Switch `backend` to dynamixel (and set dynamixel.port) to drive the real arm with the same joints.
name: arm
backend: sim
rate_hz: 100
units: deg
sim:
  model: builtin            # = builtin:arm; start pose: the model's `home` keyframe
dynamixel:
  port: /dev/ttyUSB0
  baudrate: 1000000
  protocol: 2
joints:                     # limits stay inside the MJCF ranges (base ±180, shoulder ±100, elbow ±135, ...)
  base:
    id: 1
    model: XM430-W350
    limits: {min: -170, max: 170, velocity: 180, acceleration: 900}
  shoulder:
    id: 2
    model: XM430-W350
    limits: {min: -95, max: 95, velocity: 120, acceleration: 600}
  elbow:
    id: 3
    model: XM430-W350
    limits: {min: -130, max: 130, velocity: 150, acceleration: 750}
  wrist_pitch:
    id: 4
    model: XM430-W350
    limits: {min: -95, max: 95, velocity: 200, acceleration: 1000}
  wrist_roll:
    id: 5
    model: XM430-W350
    limits: {min: -170, max: 170, velocity: 240, acceleration: 1200}
  gripper:
    id: 6
    model: XM430-W350
    limits: {min: -5, max: 55, velocity: 180, acceleration: 900}
playback:
  speed: 1.0
