# One polynomial through all keys of each joint (fine for a few keys; past 8 keys Runge's phenomenon
# makes it swing between keys, and servotween warns). A polynomial does not start or end at rest by
# itself: the first and last keys are eased, so the robot does.
name: polynomial
robot: arm
interpolation: {method: polynomial, solver: barycentric}
keyframes:
  - t: 0
    pose: {shoulder: 0, elbow: 0}
    ease: out
  - t: 0.8
    pose: {shoulder: 25, elbow: -30}
  - t: 2.0
    pose: {shoulder: 10, elbow: -50}
  - t: 3.0
    pose: {shoulder: 0, elbow: 0}
    ease: in
