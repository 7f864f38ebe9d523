"""A glTF 2.0 file's nodes and animations, read with pygltflib (``.gltf`` with its buffers, or ``.glb``).

pygltflib parses the container: the GLB chunks, the JSON, the buffers (a ``.bin`` beside the ``.gltf``, a
data URI, or the GLB's binary chunk). This module only turns the accessors an animation uses into numpy
arrays, as the glTF 2.0 specification lays them out (bufferView offset and stride, component type, the
normalised integer types that rotations may use), and checks what an animation sampler must satisfy:
increasing input times, one output value per key (three for CUBICSPLINE: in-tangent, value, out-tangent).

Rotations stay as glTF stores them, (x, y, z, w); times are seconds, tangents per second.
"""

from __future__ import annotations

import json
import struct
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from servotween.controller.errors import UserError

from ..source import suggest

if TYPE_CHECKING:
    import pygltflib

PATHS = {"translation": 3, "rotation": 4, "scale": 3}
"""Node properties a channel may animate that a map can use, and their components."""
SKIPPED_PATHS = ("weights",)
"""Channel paths that are read past: morph target weights have no joint to drive."""
INTERPOLATIONS = ("STEP", "LINEAR", "CUBICSPLINE")

_COMPONENTS = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4}
_TYPES = {5120: "<i1", 5121: "<u1", 5122: "<i2", 5123: "<u2", 5125: "<u4", 5126: "<f4"}
_NORMALISED = {5120: 127.0, 5121: 255.0, 5122: 32767.0, 5123: 65535.0}
"""Divisors of the normalised integer types (glTF 2.0, "Animations": rotations may be stored so)."""


@dataclass(frozen=True)
class Channel:
    """One animated property of one node.

    Attributes:
        node: the node's index in the file.
        path: ``translation``, ``rotation`` or ``scale``.
        interpolation: ``STEP``, ``LINEAR`` or ``CUBICSPLINE``.
        times: key times (s), shape (n,), strictly increasing.
        values: key values, shape (n, k): k = 3 (translation, scale) or 4 (rotation: x, y, z, w).
        in_tangents, out_tangents: CUBICSPLINE only, shape (n, k), per second; else None.
        index: the channel's index in its animation (for messages).
    """

    node: int
    path: str
    interpolation: str
    times: np.ndarray
    values: np.ndarray
    in_tangents: np.ndarray | None
    out_tangents: np.ndarray | None
    index: int


@dataclass(frozen=True)
class Clip:
    """One glTF animation: its name (``animation N`` when it has none), index and channels."""

    name: str
    index: int
    channels: tuple[Channel, ...]

    def channel(self, node: int, path: str) -> Channel | None:
        """The channel animating ``path`` of ``node``, or None."""
        return next((c for c in self.channels if c.node == node and c.path == path), None)


class Scene:
    """A glTF file: its node names and its animations (decoded when asked for).

    Attributes:
        source: the file as the user named it.
        nodes: each node's name (``None`` for an unnamed node), by index.
        animation_names: each animation's name (``animation N`` when unnamed), by index.
    """

    def __init__(self, path: str | Path):
        self.source = Path(path)
        self._gltf = _load(self.source)
        self.nodes: tuple[str | None, ...] = tuple(n.name for n in self._gltf.nodes)
        self.animation_names = tuple(a.name or f"animation {i}" for i, a in enumerate(self._gltf.animations))
        self._buffers: dict[int, bytes] = {}

    def error(self, message: str) -> UserError:
        return UserError(message, str(self.source))

    def node_label(self, index: int) -> str:
        """How messages name node ``index``: its name, quoted, or ``#index`` when it has none."""
        name = self.nodes[index]
        return repr(name) if name else f"#{index}"

    def node_index(self, name: str | int) -> tuple[int | None, str]:
        """The index of the node a map names (by name, or by index as an integer), else None and why."""
        if isinstance(name, int):
            if 0 <= name < len(self.nodes):
                return name, ""
            return None, f"no node #{name}: the file has {len(self.nodes)} nodes (#0 to #{len(self.nodes) - 1})"
        found = [i for i, n in enumerate(self.nodes) if n == name]
        if len(found) == 1:
            return found[0], ""
        if found:
            return None, (f"{len(found)} nodes are named {name!r} (#{', #'.join(map(str, found))}); name one by "
                          "its index (node: N)")
        names = [n for n in self.nodes if n]
        listed = ", ".join(map(repr, names[:20])) + (", …" if len(names) > 20 else "")
        return None, f"no node named {name!r} in {self.source}{suggest(name, names)}; its nodes: {listed or 'none'}"

    def clip(self, name: str | None) -> Clip:
        """The animation called ``name`` (the first when None), decoded.

        Raises:
            UserError: the file has no animation, or none of that name, or one of its channels is broken.
        """
        if not self.animation_names:
            raise self.error("the file has no animations; export the scene with its animation (Blender: "
                             "Export glTF 2.0 > Animation)")
        if name is None:
            index = 0
        elif name in self.animation_names:
            index = self.animation_names.index(name)
        else:
            raise self.error(f"no animation named {name!r}{suggest(name, self.animation_names)}; the file's "
                             f"animations: {', '.join(map(repr, self.animation_names))}")
        animation = self._gltf.animations[index]
        channels = []
        for c, ch in enumerate(animation.channels):
            where = f"animations[{index}] ({self.animation_names[index]!r}) channels[{c}]"
            target = ch.target
            if target is None or target.node is None:     # a channel for an extension's target
                continue
            if target.path in SKIPPED_PATHS:
                continue
            if target.path not in PATHS:
                raise self.error(f"{where}: unsupported target path {target.path!r}; expected one of: "
                                 f"{', '.join([*PATHS, *SKIPPED_PATHS])}")
            if not 0 <= target.node < len(self.nodes):
                raise self.error(f"{where}: node {target.node} does not exist (the file has {len(self.nodes)})")
            if ch.sampler is None or not 0 <= ch.sampler < len(animation.samplers):
                raise self.error(f"{where}: sampler {ch.sampler} does not exist (the animation has "
                                 f"{len(animation.samplers)})")
            channels.append(self._channel(animation.samplers[ch.sampler], target.node, target.path, c,
                                          f"{where} (node {self.node_label(target.node)}, {target.path}): "
                                          f"samplers[{ch.sampler}]"))
        return Clip(self.animation_names[index], index, tuple(channels))

    def _channel(self, sampler, node: int, path: str, index: int, where: str) -> Channel:
        method = sampler.interpolation or "LINEAR"
        if method not in INTERPOLATIONS:
            raise self.error(f"{where}: unknown interpolation {method!r}; expected one of: {', '.join(INTERPOLATIONS)}")
        times = self._accessor(sampler.input, f"{where}: input", ("SCALAR",))[:, 0]
        if not np.all(np.isfinite(times)) or times.size == 0:
            raise self.error(f"{where}: input: expected at least one finite key time")
        if np.any(np.diff(times) <= 0):
            k = int(np.flatnonzero(np.diff(times) <= 0)[0])
            raise self.error(f"{where}: input: key times must strictly increase, got {times[k]:g} s then "
                             f"{times[k + 1]:g} s (keys {k} and {k + 1})")
        if times[0] < 0:
            raise self.error(f"{where}: input: key times must be >= 0 s, got {times[0]:g} s")
        k = PATHS[path]
        out = self._accessor(sampler.output, f"{where}: output", ("VEC4",) if k == 4 else ("VEC3",))
        per_key = 3 if method == "CUBICSPLINE" else 1
        if out.shape[0] != per_key * times.size:
            raise self.error(f"{where}: accessor count mismatch: the input has {times.size} keys, the output "
                             f"{out.shape[0]} values; expected {per_key * times.size}"
                             + (" (in-tangent, value, out-tangent per key)" if per_key == 3 else ""))
        if not np.all(np.isfinite(out)):
            raise self.error(f"{where}: output: expected finite values")
        if per_key == 3:
            a, v, b = out[0::3], out[1::3], out[2::3]
            return Channel(node, path, method, times, v, a, b, index)
        return Channel(node, path, method, times, out, None, None, index)

    def _accessor(self, index: int | None, where: str, types: tuple[str, ...]) -> np.ndarray:
        """Accessor ``index`` as floats, shape (count, components)."""
        accessors = self._gltf.accessors
        if index is None or not 0 <= index < len(accessors):
            raise self.error(f"{where}: accessor {index} does not exist (the file has {len(accessors)})")
        acc = accessors[index]
        where = f"{where} accessor {index}"
        if acc.type not in types:
            raise self.error(f"{where}: type {acc.type}; expected {' or '.join(types)}")
        if acc.componentType not in _TYPES:
            raise self.error(f"{where}: unknown componentType {acc.componentType}")
        if acc.sparse is not None:
            raise self.error(f"{where}: sparse accessors are not supported in animations; export without "
                             "sparse storage")
        n, k = acc.count or 0, _COMPONENTS[acc.type]
        dtype = np.dtype(_TYPES[acc.componentType])
        if acc.bufferView is None:                   # all zeros, as the specification says
            return np.zeros((n, k))
        if not 0 <= acc.bufferView < len(self._gltf.bufferViews):
            raise self.error(f"{where}: bufferView {acc.bufferView} does not exist")
        view = self._gltf.bufferViews[acc.bufferView]
        data = self._buffer(view.buffer, where)
        element = k * dtype.itemsize
        stride = view.byteStride or element
        start = (view.byteOffset or 0) + (acc.byteOffset or 0)
        end = start + (stride * (n - 1) + element if n else 0)
        if stride < element or end > (view.byteOffset or 0) + view.byteLength or end > len(data):
            raise self.error(f"{where}: {n} elements of {element} bytes (stride {stride}) do not fit in "
                             f"bufferView {acc.bufferView} ({view.byteLength} bytes) of its buffer")
        rows = np.ndarray((n, k), dtype=dtype, buffer=data, offset=start, strides=(stride, dtype.itemsize))
        values = rows.astype(float)
        if acc.componentType in _NORMALISED:
            if not acc.normalized:
                raise self.error(f"{where}: integer components must be normalized in an animation")
            values = np.maximum(values / _NORMALISED[acc.componentType], -1.0)
        return values

    def _buffer(self, index: int | None, where: str) -> bytes:
        if index is None or not 0 <= index < len(self._gltf.buffers):
            raise self.error(f"{where}: buffer {index} does not exist")
        if index not in self._buffers:
            uri = self._gltf.buffers[index].uri
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")          # pygltflib warns, then returns None: said below
                try:
                    data = self._gltf.get_data_from_buffer_uri(uri)
                except (OSError, ValueError) as e:
                    raise self.error(f"{where}: cannot read buffer {index} ({uri}): {e}") from None
            if data is None:
                beside = f" (looked for {self.source.parent / uri})" if uri and not uri.startswith("data:") else ""
                raise self.error(f"{where}: cannot read buffer {index}{beside}; keep the .bin beside the "
                                 ".gltf, or export a .glb")
            self._buffers[index] = data
        return self._buffers[index]


def _load(path: Path) -> pygltflib.GLTF2:
    """The parsed file; a UserError naming the file when it is not glTF 2.0."""
    import pygltflib          # here: an animation file never pays for it (a tenth of a second to import)

    if path.suffix.lower() not in (".gltf", ".glb"):
        raise UserError("expected a glTF file (.gltf or .glb)", str(path))
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            gltf = pygltflib.GLTF2.load(str(path))
    except FileNotFoundError:
        raise UserError("no such file", str(path)) from None
    except OSError as e:
        if e.errno is None:                         # pygltflib's own: not a GLB
            raise UserError(f"not a glTF 2.0 file: {e}", str(path)) from None
        raise UserError(f"cannot read: {e.strerror or e}", str(path)) from None
    except (ValueError, KeyError, TypeError, AttributeError, UnicodeDecodeError, struct.error,
            json.JSONDecodeError) as e:
        raise UserError(f"not a glTF 2.0 file: {e}", str(path)) from None
    if gltf is None or gltf.asset is None or not str(gltf.asset.version or "").startswith("2."):
        version = getattr(getattr(gltf, "asset", None), "version", None)
        raise UserError(f"expected a glTF 2.0 file, got asset version {version!r}", str(path))
    return gltf
