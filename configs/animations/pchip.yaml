# Monotone cubic (PCHIP): smooth, and never leaves the range of neighbouring keys — safe for keys that
# sit on a joint limit.
name: pchip
robot: arm
interpolation: pchip
keyframes:
  - t: 0
    pose: {shoulder: 0, elbow: 0, gripper: 0}
    ease: out
  - t: 1.2
    pose: {shoulder: 60, elbow: -30, gripper: 55}
  - t: 2.4
    pose: {shoulder: 60, elbow: -120, gripper: 55}
  - t: 4.4
    pose: {shoulder: 0, elbow: 0, gripper: 0}
    ease: in
