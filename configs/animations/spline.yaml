# Global C2 cubic splines: smooth acceleration everywhere, but they overshoot keys (check it with
# `servotween check`). The base loops seamlessly (periodic), the wrist starts and ends at rest (clamped).
name: spline
interpolation: {method: cubic_spline, boundary: natural}
joints:
  base: {interpolation: {method: cubic_spline, boundary: periodic}}
  shoulder: {}
  wrist_pitch: {interpolation: {method: cubic_spline, boundary: clamped}}
keyframes:
  - t: 0
    pose: {base: 0, shoulder: 0, wrist_pitch: 0}
  - t: 1.0
    pose: {base: 45, shoulder: 20, wrist_pitch: 30}
  - t: 2.5
    pose: {base: -20, shoulder: -10, wrist_pitch: -20}
  - t: 3.0
    pose: {base: 10, shoulder: 30}
  - t: 4.0
    pose: {base: 0, shoulder: 5, wrist_pitch: 0}
