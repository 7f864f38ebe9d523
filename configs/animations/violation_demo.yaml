# Built to fail `servotween check --robot arm` (exit 1), to show what it reports: blocking in an animation
# with linear moves, the gripper snapping open and shut (step holds each key). A step is a jump in position
# (infinite velocity), a linear corner a jump in velocity (infinite acceleration). `play` refuses it;
# `play --clamp` plays it through the safety filter, which limits both and warns once per joint. Ease the
# keys (see easing.yaml) to make such moves playable as written.
name: violation_demo
robot: arm
interpolation: linear
joints:
  base: {}
  shoulder: {}
  gripper: {interpolation: step}
keyframes:
  - t: 0
    pose: {base: 0, shoulder: 0, gripper: 0}
  - t: 1.0
    pose: {base: 30, shoulder: 20, gripper: 45}
  - t: 2.5
    pose: {base: -30, gripper: 0}
  - t: 3.0
    pose: {shoulder: 0}
  - t: 4.0
    pose: {base: 0, gripper: 20}
