"""An imported animation written as an animation file (YAML): one flow-style key per line, as ``record`` writes.

Only what an import makes is written: per-joint methods (``joints:``), keys with their poses and tangents,
rotation channels of quaternion keys. Numbers are written exactly as the Animation holds them (the shortest
text that reads back as the same float), so loading the file gives the same animation.
"""

from __future__ import annotations

import json
import re
from typing import Iterable

from ..animation import Animation, Tangent

_PLAIN = re.compile(r"[A-Za-z_][A-Za-z0-9_.\-]*")
_YAML_WORDS = {"y", "n", "yes", "no", "on", "off", "true", "false", "null", "nan", "inf"}


def animation_text(anim: Animation, header: Iterable[str] = ()) -> str:
    """The animation file of ``anim`` (YAML); ``header``: comment lines written first (without ``#``)."""
    lines = [f"# {h}" for h in header]
    lines += [f"name: {json.dumps(anim.name)}", f"units: {anim.units}", "joints:"]
    for joint in anim.joints:
        method = anim.joint_interpolation.get(joint)
        lines.append(f"  {_name(joint)}: {{interpolation: {method.name}}}" if method else f"  {_name(joint)}: {{}}")
    if anim.keyframes:
        lines.append("keyframes:")
    for key in anim.keyframes:
        entries = [f"t: {_number(key.t)}",
                   "pose: {" + ", ".join(f"{_name(j)}: {_number(v)}" for j, v in key.pose.items()) + "}"]
        if key.tangent:
            entries.append("tangent: {" + ", ".join(f"{_name(j)}: {_tangent(m)}" for j, m in key.tangent.items())
                           + "}")
        lines.append("  - {" + ", ".join(entries) + "}")
    if anim.rotations:
        lines.append("rotations:")
    for r in anim.rotations:
        lines += [f"  {_name(r.name)}:", f"    joints: [{', '.join(map(_name, r.joints))}]", f"    order: {r.order}",
                  f"    interpolation: {r.interpolation}", "    keys:"]
        for k in r.keys:
            assert k.quat is not None
            lines.append(f"      - {{t: {_number(k.t)}, quat: [{', '.join(map(_number, k.quat))}]}}")
    return "\n".join(lines) + "\n"


def _number(x: float) -> str:
    return repr(float(x))


def _tangent(m: Tangent) -> str:
    return f"[{_number(m[0])}, {_number(m[1])}]" if isinstance(m, tuple) else _number(m)


def _name(name: str) -> str:
    """A joint or channel name as a YAML key: plain when YAML reads it back as that string, else quoted."""
    if _PLAIN.fullmatch(name) and name.lower() not in _YAML_WORDS:
        return name
    return json.dumps(name)
