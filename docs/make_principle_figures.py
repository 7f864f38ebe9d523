"""Render the figures of docs/principles.md with `servotween preview`'s own data and drawing.

Each figure is one principle on a bundled example (configs/animations/wave_principles.yaml on the arm,
head_breathe.yaml on the head): the example with that principle and without the others (a modifier or layer
keeps the example's keys, anticipation and timing included, so its dotted "as keyed" curve is the example's),
previewed by :func:`servotween.controller.session.preview.build_preview` (as ``servotween preview ANIM`` without
``--robot``: position and velocity) and drawn by its ``render``, with only the rows that show the principle.
Anticipation and timing change the keys themselves, so their figures show each joint twice: without the
principle ("before") and with it ("after"). The PNGs are reduced to a 64-colour palette to keep them small.

    python docs/make_principle_figures.py        # writes docs/principles/*.png
"""

from __future__ import annotations

import io
import shutil
import tempfile
from dataclasses import replace
from pathlib import Path

import yaml
from PIL import Image

from servotween.controller.session.preview import build_preview
from servotween.controller.cli.preview_plot import DPI, render

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ROOT / "configs" / "animations"
OUT = Path(__file__).with_name("principles")


def variant(example: str, folder: Path, *, anticipate: bool = True, timing: bool = True, modifier: str | None = None,
            layer: str | None = None) -> Path:
    """A copy of a bundled example with only the principles asked for (in ``folder``, beside its clips)."""
    doc = yaml.safe_load((EXAMPLES / example).read_text())
    for key in doc.get("keyframes", []):
        if not anticipate:
            key.pop("anticipate", None)
    if not timing:
        doc.pop("timing", None)
    doc["modifiers"] = [m for m in doc.get("modifiers", []) if modifier in m]
    doc["layers"] = [la for la in doc.get("layers", []) if layer in la]
    for k in ("modifiers", "layers"):
        if not doc[k]:
            del doc[k]
    kept = modifier or layer or ("anticipate" if anticipate else "timing" if timing else "keys")
    name = f"{Path(example).stem}_{kept}"
    doc["name"] = name
    path = folder / f"{name}.yaml"
    path.write_text(yaml.safe_dump(doc, sort_keys=False))
    return path


def figure(out: str, title: str, rows: list) -> None:
    """Draw the rows (from previews) as one figure and write it, palette-reduced, to docs/principles/OUT."""
    preview, _ = rows[0]
    fig = render(replace(preview, title=title, rows=tuple(r for _, r in rows),
                         methods=tuple(dict.fromkeys(s.method for _, r in rows for s in r.segments))), dpi=DPI)
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=DPI)
    image = Image.open(buffer).convert("RGB").quantize(colors=64, dither=Image.Dither.NONE)
    OUT.mkdir(exist_ok=True)
    image.save(OUT / out, optimize=True)
    print(f"docs/principles/{out}: {image.size[0]}×{image.size[1]} px, {(OUT / out).stat().st_size // 1024} KB")


def rows_of(path: Path, joints: tuple[str, ...], label: str = "") -> list:
    """The preview's rows of ``joints`` (in the animation's units, no robot: position and velocity)."""
    preview, _ = build_preview(path)
    return [(preview, replace(r, joint=f"{r.joint}{label}")) for r in preview.rows if r.joint in joints]


def main() -> None:
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        shutil.copy(EXAMPLES / "head_breath.yaml", folder / "head_breath.yaml")
        wave = "wave_principles.yaml"
        plain = variant(wave, folder, anticipate=False, timing=False)
        figure("anticipation.png", "anticipation: keyframes[0].anticipate {amount: 0.2, time: 0.4}",
               rows_of(plain, ("shoulder",), ": before") +
               rows_of(variant(wave, folder, timing=False), ("shoulder",), ": after"))
        figure("timing.png", "timing: [[0, 0], [1.4, 1.2], [3.95, 3.75], [5.2, 5.4]]",
               rows_of(plain, ("shoulder",), ": before") +
               rows_of(variant(wave, folder, anticipate=False), ("shoulder",), ": after"))
        figure("exaggerate.png", "exaggerate: {factor: 1.25} on wrist_roll (dotted: as keyed)",
               rows_of(variant(wave, folder, modifier="exaggerate"), ("wrist_roll",)))
        figure("overlap.png", "overlap: 0.1 on shoulder, elbow, wrist_pitch (dotted: as keyed)",
               rows_of(variant(wave, folder, modifier="overlap"), ("shoulder", "elbow", "wrist_pitch")))
        figure("follow_through.png", "follow_through: {frequency: 2.5, damping: 0.3} on wrist_pitch (dotted: as keyed)",
               rows_of(variant(wave, folder, modifier="follow_through"), ("wrist_pitch",)))
        head = "head_breathe.yaml"
        figure("clip_layer.png", "clip layer: head_breath.yaml, looped, faded in and out (dotted: as keyed)",
               rows_of(variant(head, folder, layer="clip"), ("neck_pitch", "neck_roll")))
        figure("noise_layer.png", "noise layer: {amplitude: 3.5, frequency: 1.2, seed: 3} (dotted: as keyed)",
               rows_of(variant(head, folder, layer="noise"), ("neck_yaw", "neck_pitch")))


if __name__ == "__main__":
    main()
