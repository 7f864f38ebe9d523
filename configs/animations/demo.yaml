# The demo: the arm wakes up, looks around, waves and settles. PCHIP never overshoots a key,
# eased keys start and stop at rest.
name: demo
robot: arm
units: deg
interpolation: pchip
joints: [base, shoulder, elbow, wrist_pitch, wrist_roll, gripper]
keyframes:
  - t: 0.0
    pose: {base: 0, shoulder: 0, elbow: 0, wrist_pitch: 0, wrist_roll: 0, gripper: 0}
  - t: 1.5
    pose: {base: 40, shoulder: 30, elbow: -60, wrist_pitch: 30}
    ease: in_out
  - t: 3.0
    pose: {base: -40, wrist_roll: 90}
    ease: {type: in_out, curve: sine}
  - t: 4.0
    pose: {elbow: -90, wrist_pitch: 45, gripper: 40}
  - t: 4.5
    pose: {wrist_pitch: 10}
  - t: 5.0
    pose: {wrist_pitch: 45}
  - t: 5.5
    pose: {wrist_pitch: 10, gripper: 0}
  - t: 7.0
    pose: {base: 0, shoulder: 0, elbow: 0, wrist_pitch: 0, wrist_roll: 0, gripper: 0}
    ease: in
