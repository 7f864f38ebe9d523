# Global C2 cubic splines: smooth acceleration everywhere, but they overshoot keys (check it with
# `servotween check`). The base loops seamlessly (periodic; its keys are symmetric in time, so it also
# starts and ends at rest), the wrist starts and ends at rest (clamped), the shoulder, keyed from 0.4 s to
# 3.6 s, holds before and after: its natural spline is clamped at rest at those keys (as every held end key
# is), and their eases make its end segments minimum-jerk.
name: spline
robot: arm
interpolation: {method: cubic_spline, boundary: natural}
joints:
  base: {interpolation: {method: cubic_spline, boundary: periodic}}
  shoulder: {}
  wrist_pitch: {interpolation: {method: cubic_spline, boundary: clamped}}
keyframes:
  - t: 0
    pose: {base: 0, wrist_pitch: 0}
  - t: 0.4
    pose: {shoulder: 0}
    ease: out
  - t: 1.0
    pose: {base: 45, shoulder: 20, wrist_pitch: 30}
  - t: 2.0
    pose: {base: -20}
  - t: 2.5
    pose: {shoulder: -10, wrist_pitch: -20}
  - t: 3.0
    pose: {base: 45, shoulder: 20}
  - t: 3.6
    pose: {shoulder: 5}
    ease: in
  - t: 4.0
    pose: {base: 0, wrist_pitch: 0}
