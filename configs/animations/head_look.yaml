# For the animatronic neck (configs/robots/head.yaml): an orientation channel interpolated on
# quaternions (shortest-path slerp), realised exactly by the neck's Z-Y-X joints. Slerp turns a corner
# at every key, so each key is eased: the head settles on each gaze target and moves on from rest.
name: head_look
robot: head
units: deg
rotations:
  gaze:
    joints: [neck_yaw, neck_pitch, neck_roll]
    order: ZYX
    interpolation: slerp
    keys:
      - {t: 0.0, quat: [1, 0, 0, 0], ease: out}
      - {t: 1.5, euler: [40, 15, 0], ease: in_out}
      - {t: 3.0, euler: [-40, -10, 10], ease: {type: in_out, curve: sine}}
      - {t: 4.0, euler: [-40, 20, -10], ease: in_out}
      - {t: 5.5, quat: [1, 0, 0, 0], ease: in}
