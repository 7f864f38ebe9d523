# A rotation channel on the arm: an orientation interpolated with SQUAD whose ZYX Euler angles drive
# base, wrist_pitch and wrist_roll. (On the arm the shoulder and elbow pitch sit between those joints, so
# the tool's orientation differs from the channel's; on the head, whose axes intersect, it is exact.)
# SQUAD is smooth through its evenly spaced inner keys; the eased first and last keys start and stop at rest.
name: arm_look
robot: arm
rotations:
  tool:
    joints: [base, wrist_pitch, wrist_roll]
    order: ZYX
    interpolation: squad
    keys:
      - {t: 0.0, euler: [0, 0, 0], ease: out}
      - {t: 1.0, euler: [30, 20, 0]}
      - {t: 2.0, euler: [-30, 30, 45]}
      - {t: 3.0, euler: [0, 0, 0], ease: in}
keyframes:
  - t: 0
    pose: {shoulder: 0, elbow: 0}
    ease: out
  - t: 1.5
    pose: {shoulder: 20, elbow: -40}
    ease: in_out
  - t: 3.0
    pose: {shoulder: 0, elbow: 0}
    ease: in
