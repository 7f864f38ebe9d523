# One breath of the animatronic neck (configs/robots/head.yaml): the head rises a little on the in-breath and
# sinks on the out-breath, ending where it starts with the same velocity (a periodic spline), so it loops
# without a seam. head_breathe.yaml layers it, looped, under its glances.
robot: head
name: head_breath
interpolation: {method: cubic_spline, boundary: periodic}
keyframes:
  - {t: 0.0, pose: {neck_pitch: 0, neck_roll: 0}}
  - {t: 1.6, pose: {neck_pitch: -3, neck_roll: 0.8}}
  - {t: 4.0, pose: {neck_pitch: 0, neck_roll: 0}}
