# A wave with the lecture's principles (docs/principles.md): the arm dips before it rises (anticipation), the
# raise is quick and the return slow (timing), the shoulder leads and the elbow and wrist follow it (overlap),
# the waving wrist swings a little wider than keyed (exaggeration), and the wrist's pitch swings on past each
# stop and settles (follow-through).
robot: arm
name: wave_principles
interpolation: pchip
keyframes:
  - t: 0.0
    pose: {shoulder: 0, elbow: 0, wrist_pitch: 0, wrist_roll: 0}
    ease: out                                # leaves at rest: the trailing joints start without a jerk
    anticipate: {amount: 0.2, time: 0.4}
  - t: 1.4
    pose: {shoulder: 40, elbow: -50, wrist_pitch: -20}
    ease: in_out
  - t: 2.0
    pose: {wrist_roll: 30}
  - t: 2.65
    pose: {wrist_roll: -30}
  - t: 3.3
    pose: {wrist_roll: 30}
  - t: 3.95
    pose: {wrist_roll: 0}
    ease: in_out
  - t: 5.2
    pose: {shoulder: 0, elbow: 0, wrist_pitch: 0}
    ease: in_out
timing: [[0, 0], [1.4, 1.2], [3.95, 3.75], [5.2, 5.4]]   # old time -> new time: a quicker raise, a slower return
modifiers:
  - exaggerate: {factor: 1.25}
    joints: [wrist_roll]
  - overlap: 0.1                             # each trails the one before it by 0.1 s
    joints: [shoulder, elbow, wrist_pitch]
  - follow_through: {frequency: 2.5, damping: 0.3}
    joints: [wrist_pitch]
