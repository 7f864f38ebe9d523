# The Hermite family: explicit tangents, Catmull-Rom, cardinal (tension) and Kochanek–Bartels (TCB).
name: hermite
robot: arm
interpolation: catmull_rom
joints:
  base: {interpolation: hermite}
  shoulder: {}
  elbow: {interpolation: {method: cardinal, tension: 0.5}}
  wrist_pitch: {interpolation: {method: kochanek_bartels, tension: 0.2, continuity: 0.0, bias: 0.3}}
keyframes:
  - t: 0
    pose: {base: 0, shoulder: 0, elbow: 0, wrist_pitch: 0}
  - t: 1.2
    pose: {base: 30, shoulder: 25, elbow: -40, wrist_pitch: 30}
    tangent: {base: 0}
  - t: 2.0
    pose: {base: 10, shoulder: 10, elbow: -20, wrist_pitch: -10}
    tangent: {base: -40}
  - t: 3.5
    pose: {base: 0, elbow: 0, wrist_pitch: 0}
  - t: 3.8
    pose: {shoulder: 0}
    interpolation: linear   # the segment that starts here; eased at both ends, so it starts and stops at rest
    ease: in_out
  - t: 4.8
    pose: {shoulder: 15}
    ease: in
