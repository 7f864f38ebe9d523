"""Khronos' InterpolationTest sample (tests/data/khronos/InterpolationTest, CC0): each of its nine animations
imported and baked against the glTF 2.0 specification's Appendix C, evaluated here independently (numpy on
the raw accessors read with pygltflib, scipy for slerp and rotation angles)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pygltflib
import pytest
from scipy.spatial.transform import Rotation, Slerp

from servotween.controller.document.compile import compile_animation
from servotween.controller.document.gltf import import_gltf

GLTF = Path(__file__).parent / "data" / "khronos" / "InterpolationTest" / "InterpolationTest.gltf"
ANIMATIONS = {        # animation: (node, how the map reads it, the component that moves)
    "Step Scale": ("Cube", "scaling: x", 0),
    "Linear Scale": ("Cube.001", "scaling: x", 0),          # CUBICSPLINE with zero tangents in this version
    "CubicSpline Scale": ("Cube.002", "scaling: x", 0),
    "Step Rotation": ("Cube.003", "axis: [0, 0, 1]", None),
    "CubicSpline Rotation": ("Cube.004", "axis: [0, 0, 1]", None),
    "Linear Rotation": ("Cube.005", "axis: [0, 0, 1]", None),
    "Step Translation": ("Cube.006", "translation: y", 1),
    "CubicSpline Translation": ("Cube.008", "translation: y", 1),
    "Linear Translation": ("Cube.009", "translation: y", 1),
}


def raw(name: str):
    """The animation's sampler: interpolation, input times (n,), output values (m, k), from the .bin."""
    gltf = pygltflib.GLTF2.load(str(GLTF))
    blob = (GLTF.parent / gltf.buffers[0].uri).read_bytes()
    anim = next(a for a in gltf.animations if a.name == name)
    sampler = anim.samplers[anim.channels[0].sampler]

    def read(index: int) -> np.ndarray:
        acc = gltf.accessors[index]
        view = gltf.bufferViews[acc.bufferView]
        k = {"SCALAR": 1, "VEC3": 3, "VEC4": 4}[acc.type]
        start = (view.byteOffset or 0) + (acc.byteOffset or 0)
        return np.frombuffer(blob, "<f4", acc.count * k, start).reshape(acc.count, k).astype(float)

    return sampler.interpolation, read(sampler.input)[:, 0], read(sampler.output)


def appendix_c(name: str, t: np.ndarray) -> np.ndarray:
    """The animation's value at times t: the moving component, or the rotation's angle about z (degrees)."""
    method, x, out = raw(name)
    rotation = ANIMATIONS[name][2] is None
    tt = np.clip(t, x[0], x[-1])
    k = np.clip(np.searchsorted(x, tt, side="right") - 1, 0, x.size - 2)
    if method == "STEP":
        v = out[np.searchsorted(x, tt, side="right") - 1]
    elif method == "LINEAR":
        if rotation:
            v = Slerp(x, Rotation.from_quat(out))(tt).as_quat()
        else:
            s = ((tt - x[k]) / (x[k + 1] - x[k]))[:, None]
            v = (1 - s) * out[k] + s * out[k + 1]
    else:
        a, p, b = out[0::3], out[1::3], out[2::3]
        d = (x[k + 1] - x[k])[:, None]
        s = ((tt - x[k]) / (x[k + 1] - x[k]))[:, None]
        v = ((2 * s**3 - 3 * s**2 + 1) * p[k] + d * (s**3 - 2 * s**2 + s) * b[k] + (-2 * s**3 + 3 * s**2) * p[k + 1]
             + d * (s**3 - s**2) * a[k + 1])
        if rotation:
            v = v / np.linalg.norm(v, axis=1, keepdims=True)
    if rotation:
        return np.degrees(np.unwrap(Rotation.from_quat(v).as_rotvec()[:, 2]))
    return v[:, ANIMATIONS[name][2]]


@pytest.mark.parametrize("name", list(ANIMATIONS))
def test_each_interpolation_test_channel_imports_and_matches_the_specification(tmp_path, name):
    node, read, _ = ANIMATIONS[name]
    mapping = tmp_path / "map.yaml"
    mapping.write_text(f"joints:\n  j: {{node: {node}, {read}}}\n")
    done = import_gltf(GLTF, mapping, name)
    method, x, _ = raw(name)
    assert done.report[0].startswith(f"j: node '{node}'") and method in done.report[0]
    assert set(np.round(x, 8)) <= {round(k.t, 8) for k in done.animation.keyframes}     # its keys kept
    # (times to 10 digits, as the animation file writes them: a step may move by 10⁻¹⁰ s, so STEP is compared
    # away from its keys)
    motion = compile_animation(done.animation)
    t = np.linspace(x[0], x[-1], 3001)
    t = t[np.min(np.abs(t[:, None] - x[None, :]), axis=1) > 1e-9] if method == "STEP" else t
    error = np.max(np.abs(motion.sample(t)[:, 0] - appendix_c(name, t)))
    if method == "CUBICSPLINE" and ANIMATIONS[name][2] is None:
        assert error <= 1.05 * 5e-4                  # a rotation's angle: within the map's tolerance
    else:
        assert error < 1e-8                          # exact (to the ten digits the file keeps)


def test_the_rotations_turn_the_documented_half_turn():
    """Step and Linear Rotation go 0 → −180° about z in 45° steps (the last key's quaternion has w = −0)."""
    for name in ("Step Rotation", "Linear Rotation"):
        _, x, _ = raw(name)
        np.testing.assert_allclose(appendix_c(name, x), [0, -45, -90, -135, -180], atol=1e-4)
