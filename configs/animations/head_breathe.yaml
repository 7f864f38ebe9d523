# The animatronic neck (configs/robots/head.yaml) alive between its poses (docs/principles.md): it looks left,
# then right and down, while it breathes (a clip layer: head_breath.yaml, looped and faded in and out) and its gaze
# wanders a little (a noise layer: seeded, so every run is the same).
robot: head
name: head_breathe
interpolation: pchip
keyframes:
  - t: 0.0
    pose: {neck_yaw: 0, neck_pitch: 0, neck_roll: 0}
    ease: out
  - t: 2.0
    pose: {neck_yaw: 35, neck_pitch: 5}
    ease: in_out
    anticipate: {amount: 0.1, time: 0.3}
  - t: 4.5
    pose: {neck_yaw: -30, neck_pitch: -8, neck_roll: 6}
    ease: in_out
  - t: 7.0
    pose: {neck_yaw: 0, neck_pitch: 0, neck_roll: 0}
    ease: in_out
layers:
  - clip: head_breath.yaml
    loop: true
    fade: {in: 1.0, out: 1.0}
  - noise: {amplitude: 3.5, frequency: 1.2, seed: 3}
    joints: [neck_yaw, neck_pitch]
    fade: {in: 0.5, out: 0.5}
