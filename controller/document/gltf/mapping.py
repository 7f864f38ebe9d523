"""The map from a glTF scene's nodes to a robot's joints (a YAML/JSON file, read with line marks).

```yaml
units: deg                  # of the animation written (deg, default, or rad); slide joints are metres
name: wave                  # optional: the animation's name (default: the glTF animation's)
tolerance: 0.0005           # optional: degrees a CUBICSPLINE rotation's angles may stray (keys are added)
joints:
  base:     {node: base, axis: [0, 1, 0]}             # a hinge: the angle the node's rotation turns about
  shoulder: {node: shoulder, axis: [0, 0, -1], offset: 5, direction: -1}
  carriage: {node: Slider, translation: x}           # a slide joint: one component of the translation
  gripper:  {node: Jaw, scaling: y, scale: 40}       # one component of the node's scale, times 40
rotations:                                           # three joints from one node's rotation
  head: {node: Head, joints: [neck_yaw, neck_pitch, neck_roll], order: ZYX}
```

Per joint: value = direction × scale × (what the node does, in the map's units) + offset. ``axis`` is in the
node's local frame (the frame its rotation turns: for Blender bones, the bone's own axes, Y along the bone).
A node is named by its name or by its index (``node: 3``). Every error is one line at the map's line.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal, cast

import numpy as np

from servotween.controller.errors import UserError
from servotween.controller.terms import UNITS, Units

from ..animation import parse_order
from ..source import Field, Mark, load_document
from .container import Scene

Drive = Literal["axis", "translation", "scaling"]
"""What of a node drives a joint: its rotation about an axis, a translation component, a scale component."""
_DRIVES: tuple[Drive, ...] = ("axis", "translation", "scaling")
_JOINT = ("node", *_DRIVES, "scale", "offset", "direction")
_ROTATION = ("node", "joints", "order")
_TOP = ("units", "name", "tolerance", "joints", "rotations")
TOLERANCE_DEG = 5e-4
"""Default largest distance (degrees) between a CUBICSPLINE rotation's angles and the keys they become."""
COMPONENTS = ("x", "y", "z")


@dataclass(frozen=True)
class JointMap:
    """One joint driven by one node.

    Attributes:
        joint: the joint's name.
        node: the node's index in the scene.
        drive: ``axis`` (a hinge: the node's rotation about ``axis``), ``translation`` or ``scaling`` (one
            component of the node's translation or scale).
        axis: the unit axis (3,) in the node's frame, for ``axis``; else the component's unit vector.
        scale, offset, direction: value = direction × scale × (angle in the map's units, metres, or the scale
            factor) + offset.
        mark: where the joint is written in the map (for errors).
    """

    joint: str
    node: int
    drive: Drive
    axis: np.ndarray = field(compare=False)
    scale: float = 1.0
    offset: float = 0.0
    direction: float = 1.0
    mark: Mark | None = field(default=None, compare=False)

    @property
    def path(self) -> str:
        """The glTF channel this joint reads: ``rotation``, ``translation`` or ``scale``."""
        return {"axis": "rotation", "translation": "translation", "scaling": "scale"}[self.drive]

    @property
    def component(self) -> int:
        """For ``translation`` and ``scaling``: the component's index (0..2)."""
        return int(np.argmax(self.axis))

    def error(self, message: str) -> UserError:
        assert self.mark is not None
        return self.mark.error(f"joints.{self.joint}: {message}")


@dataclass(frozen=True)
class RotationMap:
    """Three joints realising one node's rotation through an Euler sequence (an animation's rotation channel).

    Attributes:
        name: the channel's name.
        node: the node's index.
        joints: the three joints, in the sequence's order.
        order: scipy Euler sequence (``ZYX`` intrinsic, ``xyz`` extrinsic).
        mark: where the channel is written in the map.
    """

    name: str
    node: int
    joints: tuple[str, str, str]
    order: str
    mark: Mark | None = field(default=None, compare=False)

    def error(self, message: str) -> UserError:
        assert self.mark is not None
        return self.mark.error(f"rotations.{self.name}: {message}")


@dataclass(frozen=True)
class GltfMap:
    """A validated map: the animation's units and name, the tolerance (degrees) of CUBICSPLINE rotations, and
    what drives each joint."""

    source: Path
    units: Units
    name: str | None
    joints: tuple[JointMap, ...]
    rotations: tuple[RotationMap, ...]
    tolerance: float = TOLERANCE_DEG


def load_map(path: str | Path, scene: Scene) -> GltfMap:
    """Read and validate a map for ``scene`` (its node names are what the map may name).

    Raises:
        UserError: at the map's line: an unknown field, a node the scene does not have (with the closest
            name and the scene's nodes), an axis of zero length, a joint named twice, ...
    """
    return parse_map(load_document(path), Path(path), scene)


def parse_map(root: Field, source: Path, scene: Scene) -> GltfMap:
    top = root.mapping(_TOP)
    if "joints" not in top and "rotations" not in top:
        raise root.error("expected 'joints' (joint -> {node: NAME, axis: [x, y, z]}) or 'rotations'")
    units = cast(Units, top["units"].choice(UNITS, "units")) if "units" in top else "deg"
    name = top["name"].string() if "name" in top else None
    tolerance = top["tolerance"].number(0, 1, exclusive_minimum=True) if "tolerance" in top else TOLERANCE_DEG
    seen: dict[str, int] = {}
    joints = []
    for joint, jf in (top["joints"].mapping() if "joints" in top else {}).items():
        _once(joint, jf, seen)
        joints.append(_joint(joint, jf, scene))
    rotations = []
    for channel, rf in (top["rotations"].mapping() if "rotations" in top else {}).items():
        entries = rf.mapping(_ROTATION, required=_ROTATION)
        items = entries["joints"].sequence()
        if len(items) != 3:
            raise entries["joints"].error(f"expected a list of 3 joint names, got {len(items)} items")
        names = []
        for item in items:
            _once(item.name(), item, seen)
            names.append(item.value)
        rotations.append(RotationMap(channel, _node(entries["node"], scene), cast(tuple[str, str, str], tuple(names)),
                                     parse_order(entries["order"]), rf.key_mark))
    if not joints and not rotations:
        raise root.error("the map drives no joint: expected at least one joint under 'joints' "
                         "(joint -> {node: NAME, axis: [x, y, z]}) or 'rotations'")
    return GltfMap(source, units, name, tuple(joints), tuple(rotations), tolerance)


def _once(joint: str, f: Field, seen: dict[str, int]) -> None:
    if joint in seen:
        raise f.error(f"joint {joint!r} is mapped twice (first at line {seen[joint]})", at_key=True)
    seen[joint] = f.key_mark.line


def _joint(joint: str, f: Field, scene: Scene) -> JointMap:
    entries = f.mapping(_JOINT, required=("node",))
    drives = [d for d in _DRIVES if d in entries]
    if len(drives) != 1:
        raise f.error(f"expected exactly one of axis: [x, y, z] (a hinge), translation: x|y|z (a slide joint) "
                      f"and scaling: x|y|z, got {' and '.join(drives) if drives else 'none'}", at_key=True)
    drive = drives[0]
    if drive == "axis":
        axis = _axis(entries["axis"])
    else:
        axis = np.eye(3)[COMPONENTS.index(entries[drive].choice(COMPONENTS, f"{drive} component"))]
    scale = entries["scale"].number() if "scale" in entries else 1.0
    if not scale > 0:
        raise entries["scale"].expected("a number > 0 (direction: -1 reverses the joint)")
    offset = entries["offset"].number() if "offset" in entries else 0.0
    direction = 1.0
    if "direction" in entries:
        direction = entries["direction"].number()
        if direction not in (1.0, -1.0):
            raise entries["direction"].expected("1 or -1")
    return JointMap(joint, _node(entries["node"], scene), drive, axis, scale, offset, direction, f.key_mark)


def _axis(f: Field) -> np.ndarray:
    if not isinstance(f.value, list) or len(f.value) != 3:
        raise f.expected("an axis [x, y, z] in the node's local frame, e.g. [0, 1, 0]")
    v = np.array([item.number() for item in f.sequence()])
    length = math.hypot(*v)
    if not length > 1e-9:
        raise f.error(f"the axis {[float(x) for x in v]} has zero length; expected the direction the node's "
                      "rotation turns about, in its local frame, e.g. [0, 1, 0]")
    return v / length


def _node(f: Field, scene: Scene) -> int:
    if isinstance(f.value, bool) or not isinstance(f.value, (str, int)):
        raise f.expected("a node's name, or its index")
    index, why = scene.node_index(f.value if isinstance(f.value, int) else f.name())
    if index is None:
        raise f.error(why)
    return index
