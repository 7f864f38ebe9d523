"""Draw the figures of docs/blender.md from the Blender export kept in tests/data/blender.

- ``blender/show.png``, ``blender/corners.png``: what ``servotween preview`` draws for the two imported actions
  on the bundled arm (``corners`` with the jumps `check` reports marked);
- ``blender/shoulder.png``: the show action's shoulder: glTF's curve (Appendix C), the imported keys (Blender's
  and the added ones) and Blender's own evaluation, with the distances from glTF's curve below.

    python docs/make_blender_figures.py       # writes docs/blender/*.png
"""

from __future__ import annotations

import json
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from servotween.controller.cli.preview import preview_figure  # noqa: E402
from servotween.controller.document.compile import compile_animation  # noqa: E402
from servotween.controller.document.gltf import import_gltf  # noqa: E402
from servotween.controller.document.gltf.container import Scene  # noqa: E402
from servotween.controller.document.gltf.curves import sample  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT / "tests" / "data" / "blender"
OUT = Path(__file__).with_name("blender")
ARM = ROOT / "configs" / "robots" / "arm.yaml"


def previews() -> None:
    for name in ("show", "corners"):
        anim = import_gltf(DATA / "arm.glb", DATA / "map.yaml", name).animation
        preview_figure(anim, ARM, dpi=80).savefig(OUT / f"{name}.png", dpi=80)


def shoulder() -> None:
    done = import_gltf(DATA / "arm.glb", DATA / "map.yaml", "show")
    motion = compile_animation(done.animation)
    scene = Scene(DATA / "arm.glb")
    channel = scene.clip("show").channel(scene.node_index("shoulder")[0], "rotation")
    axis = np.array([0.0, 0.0, -1.0])
    t = np.linspace(channel.times[0], channel.times[-1], 4001)
    k = np.clip(np.searchsorted(channel.times, t, side="right") - 1, 0, channel.times.size - 2)
    q = np.concatenate([sample(channel, i, t[k == i]) for i in range(channel.times.size - 1)])
    gltf = np.degrees(np.unwrap(2 * np.arctan2(q[:, :3] @ axis, q[:, 3])))
    ours = motion.sample(t)[:, motion.joints.index("shoulder")]
    pose = json.loads((DATA / "blender_pose.json").read_text())["actions"]["show"]
    bt = np.array(pose["times"])
    bq = np.array(pose["bones"]["shoulder"])
    blender = np.degrees(np.unwrap(2 * np.arctan2(bq[:, 1:] @ axis, bq[:, 0])))
    keys = [(key.t, key.pose["shoulder"]) for key in done.animation.keyframes if "shoulder" in key.pose]
    kept = set(np.round(channel.times, 8))
    fig, (top, bottom) = plt.subplots(2, 1, figsize=(8, 5.5), sharex=True, height_ratios=[2, 1])
    top.plot(t, gltf, color="#1f77b4", lw=2.5, label="glTF CUBICSPLINE (Appendix C)")
    top.plot(bt, blender, color="#d62728", lw=1, ls="--", label="Blender's own evaluation (its Bézier handles)")
    top.plot(t, ours, color="black", lw=0.8, label="servotween import, baked")
    for kt, kv in keys:
        mine = round(kt, 8) in kept
        top.plot(kt, kv, "o" if mine else ".", color="black" if mine else "#2ca02c", ms=7 if mine else 4)
    top.plot([], [], "o", color="black", label="Blender's keys (kept)")
    top.plot([], [], ".", color="#2ca02c", label="keys added to stay within 5e-4°")
    top.set_ylabel("shoulder (deg)")
    top.legend(fontsize=8, loc="upper right")
    top.set_title("show: the shoulder's free handles (lengths 0.25 and 0.45 of the interval)", fontsize=10)
    bottom.plot(t, (ours - gltf) * 1e4, color="black", lw=0.8, label="servotween − glTF (×10⁻⁴ deg)")
    bottom.plot(bt, (blender - np.interp(bt, t, gltf)), color="#d62728", lw=1, ls="--", label="Blender − glTF (deg)")
    bottom.axhline(0, color="grey", lw=0.5)
    bottom.set_xlabel("time (s)")
    bottom.legend(fontsize=8, loc="lower left")
    fig.tight_layout()
    fig.savefig(OUT / "shoulder.png", dpi=80)


if __name__ == "__main__":
    OUT.mkdir(exist_ok=True)
    previews()
    shoulder()
    print("wrote", *sorted(p.name for p in OUT.glob("*.png")))
