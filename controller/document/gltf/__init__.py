"""glTF 2.0 scenes as animations: the container (read with pygltflib), the map from nodes to joints, and the
conversion that keeps glTF's STEP, LINEAR and CUBICSPLINE meaning.

Entry point: :func:`load_gltf_animation` returns the same :class:`~..animation.Animation` that
``load_animation`` returns for an animation file, so compiling, checking and playing are unchanged;
:func:`read_animation` takes either (what ``--map`` gives the commands); :func:`animation_text` writes one as
an animation file (what ``servotween import`` writes).

The conversion's modules are imported on first use of their names: a command reading an animation file (through
:func:`read_animation`) never needs them.

Imports: ``servotween.interp``, ``controller.errors``, ``controller.terms`` and ``controller.document``.
"""

from __future__ import annotations

import importlib
from pathlib import Path
from typing import TYPE_CHECKING, Any

from servotween.controller.errors import UserError

from ..animation import Animation, load_animation

GLTF_SUFFIXES = (".gltf", ".glb")
"""The file name endings read as glTF scenes (lower case)."""

_LAZY = {"GltfImport": ".convert", "import_gltf": ".convert", "load_gltf_animation": ".convert",
         "animation_text": ".text"}
"""Names imported on first use."""


def read_animation(path: str | Path, map_path: str | Path | None = None, clip: str | None = None) -> Animation:
    """An animation file, or a glTF scene through its map (``map_path``; ``clip``: which glTF animation).

    Raises:
        UserError: a glTF without a map, a map or ``clip`` for an animation file, or what loading finds.
    """
    if Path(path).suffix.lower() in GLTF_SUFFIXES:
        if map_path is None:
            raise UserError("a glTF scene needs --map MAP.yaml, which names the node (and axis) that drives "
                            "each joint; see docs/blender.md", str(path))
        from .convert import load_gltf_animation

        return load_gltf_animation(path, map_path, clip)
    for flag, given in (("--map", map_path), ("--animation", clip)):
        if given is not None:
            raise UserError(f"{flag} is for a glTF scene (.gltf or .glb); this is an animation file", str(path))
    return load_animation(path)


def __getattr__(name: str) -> Any:
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(module, __name__), name)
    globals()[name] = value                     # looked up once
    return value


if TYPE_CHECKING:
    from .convert import GltfImport, import_gltf, load_gltf_animation
    from .text import animation_text


__all__ = ["GLTF_SUFFIXES", "GltfImport", "animation_text", "import_gltf", "load_gltf_animation", "read_animation"]
