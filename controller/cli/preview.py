"""`servotween preview`: draw an animation's curves as a PNG, one row per joint.

Position and velocity over time, coloured by interpolation method, keys marked by ease. With ``--robot``:
in the config's units, with its limits (as ``play`` enforces them), the violations ``check`` finds, and the
torque each joint needs (inverse dynamics of the robot's MJCF twin, when the config names one in
``sim.model``). With ``--robot`` also what playback adds to the curves, as ``check`` reports it: the slow-in
and slow-out of the playback clock at the first and last keys (the velocity as played, dotted) and, with
``--loop`` other than 1, the join from the last key back to the first (drawn after the last key).
With ``--telemetry``: a recorded run's reference and measured positions on top.

The data is :func:`servotween.controller.session.preview.build_preview`'s, the drawing :mod:`.preview_plot`'s.

Choices (docs/preview.md):

- the robot is ``--robot``, else the one the animation names (``robot:``), else none (unlike ``play`` and
  ``check``: the curves as written; ``--robot none``: none even when the file names one); without a robot
  values are in the animation's units and there are no limits; ``--telemetry`` needs a robot (the recording
  is in the config's units);
- the recorded run's time line starts with the blend-in, so it is shifted onto the animation's by the
  shift (a whole number of ticks) that best matches its reference column to the animation; the legend
  says by how much; a run at another speed does not line up;
- the PNG is written only after the whole figure is drawn; an existing file needs ``--force``; exit 0
  whatever limits the animation exceeds (``check`` is the command whose exit code says so).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import TYPE_CHECKING

from servotween.controller.document.animation import Animation
from servotween.controller.document.config import NO_ROBOT
from servotween.controller.document.gltf import read_animation
from servotween.controller.errors import EXIT_OK, UserError
from servotween.controller.output import claim_output, open_output
from servotween.controller.session.preview import build_preview

from .preview_plot import DPI, render
from .terminal import collector_paused

if TYPE_CHECKING:
    from matplotlib.figure import Figure


def run(args: argparse.Namespace) -> int:
    out = _output(args.output, args.force)
    robot = None if args.robot == NO_ROBOT else args.robot
    with collector_paused():
        anim = read_animation(args.animation, getattr(args, "map", None), getattr(args, "clip", None))
    preview, notes = build_preview(anim, robot, args.telemetry, loops=getattr(args, "loop", 1),
                                   file_robot=args.robot is None)
    for w in notes:
        print(f"servotween: warning: {w}", file=sys.stderr)
    fig = render(preview)
    with open_output(out, args.force, "preview", binary=True) as f:
        fig.savefig(f, format="png", dpi=DPI)
    w, h = (round(x * DPI) for x in fig.get_size_inches())
    print(f"{args.output}: wrote {w}×{h} px: {preview.title}")
    return EXIT_OK


def preview_figure(animation: str | Path | Animation, robot: str | Path | None = None,
                   telemetry: str | Path | None = None, dpi: float = DPI, loops: int = 1) -> Figure:
    """The figure ``servotween preview`` writes (for tests and scripts); UserError on bad input."""
    return render(build_preview(animation, robot, telemetry, loops=loops)[0], dpi=dpi)


def _output(path: str, force: bool) -> Path:
    if Path(path).suffix.lower() != ".png":
        raise UserError("expected a .png file name for the preview", path)
    return claim_output(path, force, "preview")
