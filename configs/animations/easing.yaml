# Slow-in / slow-out: `in` arrives at a key at rest, `out` leaves it at rest, `in_out` both.
# The curve sets the shape: sine, quad, cubic, quint, or min_jerk (the default; continuous acceleration).
name: easing
robot: arm
interpolation: linear
keyframes:
  - t: 0
    pose: {base: 0, shoulder: 0, elbow: 0, wrist_pitch: 0}
    ease: out
  - t: 1.5
    pose: {base: 45, shoulder: 30, elbow: -45, wrist_pitch: 20}
    ease: {type: in_out, curve: sine}
  - t: 3.5
    pose: {base: -45, shoulder: 0, elbow: -10, wrist_pitch: -20}
    ease: {type: in_out, curve: quint}
  - t: 4.5
    pose: {base: -30}
    ease: {type: in_out, curve: cubic}
  - t: 6.0
    pose: {base: 0, shoulder: 0, elbow: 0, wrist_pitch: 0}
    ease: {type: in, curve: quad}
