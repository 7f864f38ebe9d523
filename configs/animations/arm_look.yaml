# A rotation channel on the arm: the wrist's orientation interpolated with SQUAD, realised by
# base, wrist_pitch and wrist_roll (ZYX). The shoulder and elbow are ordinary tracks.
name: arm_look
rotations:
  tool:
    joints: [base, wrist_pitch, wrist_roll]
    order: ZYX
    interpolation: squad
    keys:
      - {t: 0.0, euler: [0, 0, 0]}
      - {t: 1.0, euler: [30, 20, 0]}
      - {t: 2.0, euler: [-30, 30, 45]}
      - {t: 3.0, euler: [0, 0, 0]}
keyframes:
  - t: 0
    pose: {shoulder: 0, elbow: 0}
  - t: 1.5
    pose: {shoulder: 20, elbow: -40}
    ease: in_out
  - t: 3.0
    pose: {shoulder: 0, elbow: 0}
