# The bundled animatronic neck: three hinges whose axes intersect in Z-Y-X order, so a rotation
# channel with `order: ZYX` and joints [neck_yaw, neck_pitch, neck_roll] realises its orientation exactly.
name: head
backend: sim
rate_hz: 100
units: deg
sim:
  model: builtin:head
dynamixel:
  port: /dev/ttyUSB0
  baudrate: 1000000
  protocol: 2
joints:
  neck_yaw:
    id: 1
    model: XM430-W350
    limits: {min: -80, max: 80, velocity: 180, acceleration: 900}
  neck_pitch:
    id: 2
    model: XM430-W350
    limits: {min: -35, max: 35, velocity: 120, acceleration: 600}
  neck_roll:
    id: 3
    model: XM430-W350
    limits: {min: -25, max: 25, velocity: 120, acceleration: 600}
playback:
  speed: 1.0
