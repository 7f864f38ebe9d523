# The map from make.py's armature (arm.glb) to servotween's bundled arm: each bone turns about the
# arm's joint axis, written in the bone's own frame (Y along the bone).
units: deg
joints:
  base: {node: base, axis: [0, 1, 0]}
  shoulder: {node: shoulder, axis: [0, 0, -1]}
  elbow: {node: elbow, axis: [0, 0, -1]}
  wrist_pitch: {node: wrist_pitch, axis: [0, 0, -1]}
  wrist_roll: {node: wrist_roll, axis: [0, 1, 0]}
  gripper: {node: gripper, axis: [-1, 0, 0]}
