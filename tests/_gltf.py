"""Small glTF files for tests, written with pygltflib: named nodes and animations of given keys."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pygltflib


@dataclass
class Track:
    """One channel: node index, path, interpolation, times (n,), values (n, k) — for CUBICSPLINE also the in-
    and out-tangents (n, k) — and optionally the output's component type (normalised integers)."""

    node: int
    path: str
    interpolation: str
    times: np.ndarray
    values: np.ndarray
    in_tangents: np.ndarray | None = None
    out_tangents: np.ndarray | None = None
    component: int = pygltflib.FLOAT


def write_gltf(path: Path, nodes: list[str | None], animations: dict[str, list[Track]],
               buffer: str = "glb") -> Path:
    """A glTF with these nodes and animations: ``buffer`` ``glb`` (binary), ``bin`` (a .gltf and its .bin) or
    ``datauri`` (a .gltf with the buffer embedded)."""
    blob = bytearray()
    gltf = pygltflib.GLTF2(asset=pygltflib.Asset(version="2.0", generator="servotween tests"),
                           nodes=[pygltflib.Node(name=n) for n in nodes],
                           scenes=[pygltflib.Scene(nodes=list(range(len(nodes))))], scene=0)

    def add(array: np.ndarray, kind: str, component: int = pygltflib.FLOAT) -> int:
        if component == pygltflib.FLOAT:
            data = np.asarray(array, "<f4")
        else:
            scale = {pygltflib.SHORT: 32767, pygltflib.BYTE: 127}[component]
            data = np.round(np.asarray(array) * scale).astype({pygltflib.SHORT: "<i2", pygltflib.BYTE: "<i1"}[component])
        while len(blob) % 4:
            blob.append(0)
        gltf.bufferViews.append(pygltflib.BufferView(buffer=0, byteOffset=len(blob), byteLength=data.nbytes))
        blob.extend(data.tobytes())
        flat = np.asarray(array, float).reshape(len(array), -1)
        gltf.accessors.append(pygltflib.Accessor(
            bufferView=len(gltf.bufferViews) - 1, componentType=component, count=len(array), type=kind,
            normalized=component != pygltflib.FLOAT or None,
            min=flat.min(axis=0).tolist() if kind == "SCALAR" else None,
            max=flat.max(axis=0).tolist() if kind == "SCALAR" else None))
        return len(gltf.accessors) - 1

    for name, tracks in animations.items():
        anim = pygltflib.Animation(name=name)
        for tr in tracks:
            k = tr.values.shape[1]
            out = tr.values
            if tr.interpolation == "CUBICSPLINE":
                out = np.stack([tr.in_tangents, tr.values, tr.out_tangents], axis=1).reshape(-1, k)
            anim.samplers.append(pygltflib.AnimationSampler(
                input=add(tr.times, "SCALAR"), output=add(out, f"VEC{k}", tr.component),
                interpolation=tr.interpolation))
            anim.channels.append(pygltflib.AnimationChannel(
                sampler=len(anim.samplers) - 1, target=pygltflib.AnimationChannelTarget(node=tr.node, path=tr.path)))
        gltf.animations.append(anim)
    gltf.buffers.append(pygltflib.Buffer(byteLength=len(blob)))
    gltf.set_binary_blob(bytes(blob))
    if buffer == "glb":
        path = path.with_suffix(".glb")
        gltf.save_binary(str(path))
        return path
    path = path.with_suffix(".gltf")
    if buffer == "bin":
        gltf.buffers[0].uri = path.with_suffix(".bin").name
        path.with_suffix(".bin").write_bytes(bytes(blob))
    else:
        gltf.convert_buffers(pygltflib.BufferFormat.DATAURI)
    gltf.save_json(str(path))
    return path


def axis_quat(axis, angle_rad) -> np.ndarray:
    """Quaternions (n, 4), glTF's (x, y, z, w), of rotations by angles (n,) about a unit axis."""
    a = np.asarray(axis, float) / np.linalg.norm(axis)
    half = np.asarray(angle_rad, float)[:, None] / 2
    return np.column_stack([np.sin(half) * a, np.cos(half)])
