"""`servotween preview`: the figure of every bundled example on its robot, a recorded run on top, errors.

The figure is inspected in-process (``preview_figure`` returns it): one row of axes per joint, keys where
the file puts them, the violations `check` reports drawn on the joints it names, a recorded run's columns
as the telemetry file has them. Rendered at a low dpi to keep the file fast.
"""

from __future__ import annotations
from _cli import one_line, run

import csv
import math
import re
from collections import Counter
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from servotween.controller.document.bundled import bundled_path
from servotween.controller.cli.main import main
from servotween.controller.cli.preview import preview_figure
from servotween.controller.cli.preview_plot import BOTTOM, DPI, LEGEND_ROW, ROW_HEIGHT, TOP, WIDTH
from servotween.controller.document.animation import load_animation
from servotween.controller.document.compile import compile_animation
from servotween.controller.document.principles.keyed import keyed_animation

ROOT = Path(__file__).resolve().parents[1]
ANIMATIONS = ROOT / "configs" / "animations"
ROBOTS = ROOT / "configs" / "robots"
EXAMPLES = sorted(p.name for p in ANIMATIONS.iterdir() if p.suffix in (".yaml", ".json"))
LOW_DPI = 30


def robot_of(name: str) -> Path:
    """The robot an example is written for: its header comment names configs/robots/head.yaml, else the arm."""
    text = (ANIMATIONS / name).read_text()
    header = "".join(line for line in text.splitlines(keepends=True) if line.startswith("#"))
    return ROBOTS / ("head.yaml" if "robots/head.yaml" in header else "arm.yaml")


def rows_of(fig) -> dict[int, list]:
    """Axes by row of the grid, left to right."""
    rows: dict[int, list] = {}
    for ax in fig.axes:
        spec = ax.get_subplotspec()
        rows.setdefault(spec.rowspan.start, []).append((spec.colspan.start, ax))
    return {r: [ax for _, ax in sorted(cells, key=lambda c: c[0])] for r, cells in sorted(rows.items())}


def lines(ax, prefix: str) -> list:
    return [ln for ln in ax.get_lines() if (ln.get_gid() or "").startswith(prefix)]


def assert_labels_readable(fig) -> None:
    """Every axis label inside the figure, clear of the column to its left and of its own tick labels, and
    no offset text (``+10``, ``1e-4``) above an axis: checked on the drawn figure's text extents."""
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    for axes in rows_of(fig).values():
        for c, ax in enumerate(axes):
            assert ax.yaxis.get_offset_text().get_text() == ""
            label = ax.yaxis.label.get_window_extent(renderer)
            low, high = ax.get_ylim()
            ticks = [t.label1.get_window_extent(renderer) for t in ax.yaxis.get_major_ticks()
                     if low <= t.get_loc() <= high]               # the ones drawn
            left_edge = axes[c - 1].get_window_extent(renderer).x1 if c else fig.bbox.x0
            assert label.x0 >= left_edge, (ax.get_ylabel(), label.x0, left_edge)
            assert all(label.x1 <= t.x0 for t in ticks), ax.get_ylabel()


@pytest.mark.parametrize("name", EXAMPLES)
def test_every_example_on_its_robot(name, tmp_path, capsys):
    anim_path, robot = ANIMATIONS / name, robot_of(name)
    anim = load_animation(anim_path)
    motion = compile_animation(anim)
    fig = preview_figure(anim_path, robot, dpi=LOW_DPI)

    rows = rows_of(fig)
    assert len(rows) == len(motion.joints)                       # one row per joint, rotation joints too
    for r, joint in enumerate(motion.joints):
        pos, vel, torque = rows[r]                                # position | velocity | torque
        assert pos.get_ylabel().split("\n")[0] == joint
        assert lines(vel, "method:") and lines(torque, "torque")
    assert_labels_readable(fig)
    # Keys where the file puts them (as keyed: anticipation keys inserted, `timing` applied), in the robot's
    # degrees (pick.json is written in radians).
    to_deg = 180 / math.pi if anim.units == "rad" else 1.0
    anim = keyed_animation(anim)
    for tr in anim.tracks():
        pos = rows[motion.joints.index(tr.joint)][0]
        marked = sorted((float(x), float(y)) for ln in lines(pos, "keys:") for x, y in ln.get_xydata())
        expected = sorted((t, v * to_deg) for t, v in zip(tr.times, tr.values))
        np.testing.assert_allclose(marked, expected, atol=1e-9)
    for rot in anim.rotations:
        for joint in rot.joints:
            pos = rows[motion.joints.index(joint)][0]
            times = sorted(float(x) for ln in lines(pos, "keys:") for x in ln.get_xdata())
            np.testing.assert_allclose(times, [k.t for k in rot.keys])

    # The violations drawn are the ones `check` reports, on the same joints.
    code, out, _ = run(capsys, "check", anim_path, "--robot", robot)
    # (what playback adds, the ease-in, ease-out and loop join, included)
    reported = Counter(re.findall(r": joint '([^']+)':", out))
    assert code == (1 if re.search(r": joint '", out) else 0)
    drawn = Counter(motion.joints[r] for r, axes in rows.items() for ax in axes for _ in lines(ax, "violation:"))
    assert drawn == reported
    assert (f"{sum(reported.values())} limit violation" in fig._suptitle.get_text()) == bool(reported)

    # The PNG has the size chosen: the arm/head figure is 16 in wide, 1.8 in per joint plus the margins.
    width, height = fig.get_size_inches()
    assert width == WIDTH[3]
    legend_rows = (height - TOP - BOTTOM - ROW_HEIGHT * len(motion.joints)) / LEGEND_ROW
    assert legend_rows == pytest.approx(round(legend_rows)) and 1 <= round(legend_rows) <= 3
    out_png = tmp_path / "p.png"
    fig.savefig(out_png, format="png", dpi=LOW_DPI)
    with Image.open(out_png) as img:
        assert img.size == (round(width * LOW_DPI), round(height * LOW_DPI))


def test_cli_writes_the_png_once(tmp_path, capsys):
    out = tmp_path / "demo.png"
    code, text, _ = run(capsys, "preview", ANIMATIONS / "demo.yaml", "-o", out, "--robot", ROBOTS / "arm.yaml")
    assert code == 0
    with Image.open(out) as img:
        size = img.size
        assert img.format == "PNG"
    assert size[0] == WIDTH[3] * DPI == 1600                        # 16 in, 1.8 in per joint and the margins
    legend_rows = (size[1] / DPI - TOP - BOTTOM - 6 * ROW_HEIGHT) / LEGEND_ROW
    assert legend_rows == pytest.approx(round(legend_rows), abs=0.01) and 1 <= round(legend_rows) <= 3
    assert f"{size[0]}×{size[1]} px" in text and "6 joints" in text and "within limits" in text
    before = out.read_bytes()
    code, _, err = run(capsys, "preview", ANIMATIONS / "demo.yaml", "-o", out)
    one_line(err, str(out), "--force")
    assert code == 2 and out.read_bytes() == before
    code, _, _ = run(capsys, "preview", ANIMATIONS / "demo.yaml", "-o", out, "--force", "--robot", "none")
    assert code == 0 and out.read_bytes() != before                  # redrawn without a robot: 2 columns
    with Image.open(out) as img:
        assert img.size[0] == WIDTH[2] * DPI


def test_without_a_robot_the_file_units_and_no_limits():
    fig = preview_figure(ANIMATIONS / "pick.json", dpi=LOW_DPI)
    rows = rows_of(fig)
    assert all(len(axes) == 2 for axes in rows.values())          # position, velocity: no torque
    pos = rows[0][0]
    assert pos.get_ylabel() == "base\n(rad)"
    keys = sorted(float(y) for ln in lines(pos, "keys:") for y in ln.get_ydata())
    assert keys == pytest.approx([-0.5, 0.0, 0.0, 0.5])            # as written, in radians
    assert "no robot" in fig._suptitle.get_text()


def test_methods_and_eases_are_told_apart():
    fig = preview_figure(ANIMATIONS / "hermite.yaml", ROBOTS / "arm.yaml", dpi=LOW_DPI)
    rows = rows_of(fig)
    shoulder = rows[1][0]
    methods = {ln.get_gid(): ln for ln in lines(shoulder, "method:")}
    assert set(methods) == {"method:catmull_rom", "method:linear"}   # the key at 3.8 s switches to linear
    assert methods["method:catmull_rom"].get_color() != methods["method:linear"].get_color()
    assert min(methods["method:linear"].get_xdata()) == pytest.approx(3.8)
    legend = [t.get_text() for t in fig.legends[0].get_texts()]
    assert "cardinal (tension 0.5)" in legend and "kochanek_bartels (tension 0.2, bias 0.3)" in legend

    fig = preview_figure(ANIMATIONS / "easing.yaml", dpi=LOW_DPI)
    base = rows_of(fig)[0][0]
    by_ease = {ln.get_gid(): (ln.get_marker(), list(ln.get_xdata())) for ln in lines(base, "keys:")}
    assert by_ease == {"keys:out": ("<", [0.0]), "keys:in_out": ("s", [1.5, 3.5, 4.5]), "keys:in": (">", [6.0])}
    curves = {t.get_text() for t in base.texts}
    assert {"sine", "quint", "cubic", "quad"} <= curves            # non-default ease curves are named


@pytest.fixture(scope="module")
def demo_run(tmp_path_factory):
    """Telemetry of a real lock-step run of the demo on the arm."""
    path = tmp_path_factory.mktemp("run") / "demo.csv"
    assert main(["play", str(ANIMATIONS / "demo.yaml"), "--robot", str(ROBOTS / "arm.yaml"), "--fast",
                 "--telemetry", str(path)]) == 0
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    numbers = [i for i, h in enumerate(rows[0]) if h != "faults"]
    assert rows[0][-1] == "faults" and all(r[-1] == "" for r in rows[1:])    # a healthy run
    return path, [rows[0][i] for i in numbers], np.array([[r[i] for i in numbers] for r in rows[1:]], dtype=float)


def test_recorded_run_is_overlaid_on_the_animation_time_line(demo_run):
    path, header, data = demo_run
    fig = preview_figure(ANIMATIONS / "demo.yaml", ROBOTS / "arm.yaml", path, dpi=LOW_DPI)
    motion = compile_animation(load_animation(ANIMATIONS / "demo.yaml"))
    legend = [t.get_text() for t in fig.legends[0].get_texts()]
    assert "run: target" in legend
    note = next(t for t in legend if t.startswith("run: measured"))
    shift = float(re.search(r"run time − ([0-9.]+) s", note).group(1))
    assert 0.05 < shift < 1.0                                      # the blend-in before the first key
    for r, joint in enumerate(motion.joints):
        pos = rows_of(fig)[r][0]
        (measured,), (reference,) = lines(pos, "run:measured"), lines(pos, "run:reference")
        np.testing.assert_array_equal(measured.get_ydata(), data[:, header.index(f"{joint}.meas")])
        np.testing.assert_array_equal(reference.get_ydata(), data[:, header.index(f"{joint}.target")])
        t = np.asarray(reference.get_xdata())
        np.testing.assert_allclose(t, data[:, 0] - shift, atol=0.006)
        # Shifted, the target follows the animation (it is feasible: the filter passed it unchanged),
        # to within one tick of its motion, plus the 5 ms the legend's shift (two decimals) may be off.
        inside = (t >= motion.span[0]) & (t <= motion.span[1])
        planned = motion.sample(t[inside])[:, r]
        speed = np.abs(motion.sample(t[inside], 1)[:, r]).max()
        assert np.abs(reference.get_ydata()[inside] - planned).max() <= (0.01 + 0.005) * speed + 1e-3


def test_without_target_columns_the_command_is_the_reference(demo_run, tmp_path):
    path, header, data = demo_run
    keep = [i for i, h in enumerate(header) if not h.endswith(".target")]
    with open(path, newline="") as f, open(tmp_path / "t.csv", "w", newline="") as g:
        csv.writer(g).writerows([[r[i] for i in keep] for r in csv.reader(f)])   # as older runs wrote it
    fig = preview_figure(ANIMATIONS / "demo.yaml", ROBOTS / "arm.yaml", tmp_path / "t.csv", dpi=LOW_DPI)
    assert "run: command" in [t.get_text() for t in fig.legends[0].get_texts()]
    (reference,) = lines(rows_of(fig)[2][0], "run:reference")
    np.testing.assert_array_equal(reference.get_ydata(), data[:, header.index("elbow.cmd")])


def _edit(src: Path, dst: Path, header=None, row=None) -> Path:
    lines_ = src.read_text().splitlines()
    if header is not None:
        lines_[0] = header(lines_[0])
    if row is not None:
        lines_[row[0] - 1] = row[1](lines_[row[0] - 1])
    dst.write_text("\n".join(lines_) + "\n")
    return dst


def test_bad_telemetry_is_a_one_line_error_at_its_line(demo_run, tmp_path, capsys):
    path, _, _ = demo_run
    anim, arm = ANIMATIONS / "demo.yaml", ROBOTS / "arm.yaml"
    png = tmp_path / "p.png"

    bad = _edit(path, tmp_path / "missing.csv", header=lambda h: h.replace("elbow.meas", "elbow.mes"))
    code, _, err = run(capsys, "preview", anim, "-o", png, "--robot", arm, "--telemetry", bad)
    assert code == 2
    col = path.read_text().splitlines()[0].index("elbow.meas") + 1
    one_line(err, f"{bad}:1:{col}:", "elbow.mes")

    bad = _edit(path, tmp_path / "unknown.csv", header=lambda h: h.replace("elbow.meas", "knee.meas"))
    code, _, err = run(capsys, "preview", anim, "-o", png, "--robot", arm, "--telemetry", bad)
    assert code == 2
    one_line(err, f"{bad}:1:{col}:", "unknown joint 'knee'")

    bad = tmp_path / "dropped.csv"
    with open(path, newline="") as f, open(bad, "w", newline="") as g:
        rows = list(csv.reader(f))
        keep = [i for i, h in enumerate(rows[0]) if h != "gripper.meas"]
        csv.writer(g).writerows([[r[i] for i in keep] for r in rows])
    code, _, err = run(capsys, "preview", anim, "-o", png, "--robot", arm, "--telemetry", bad)
    assert code == 2
    one_line(err, f"{bad}:1:", "no column 'gripper.meas'")

    bad = _edit(path, tmp_path / "nan.csv", row=(5, lambda r: r.replace(",", ",x", 3).replace(",x", ",", 2)))
    code, _, err = run(capsys, "preview", anim, "-o", png, "--robot", arm, "--telemetry", bad)
    assert code == 2
    line5 = bad.read_text().splitlines()[4]
    one_line(err, f"{bad}:5:{line5.index(',x') + 2}:", "expected a number")

    empty = tmp_path / "empty.csv"
    empty.write_text("")
    code, _, err = run(capsys, "preview", anim, "-o", png, "--robot", arm, "--telemetry", empty)
    assert code == 2
    one_line(err, f"{empty}:1:", "empty file")

    code, _, err = run(capsys, "preview", anim, "-o", png, "--robot", "none", "--telemetry", path)
    assert code == 2
    one_line(err, "--telemetry needs a robot")
    assert not png.exists()                                          # nothing written on bad input


def test_bad_arguments_are_one_line_errors(tmp_path, capsys):
    anim = ANIMATIONS / "demo.yaml"
    code, _, err = run(capsys, "preview", anim, "-o", tmp_path / "p.jpg")
    assert code == 2
    one_line(err, str(tmp_path / "p.jpg"), ".png")

    code, _, err = run(capsys, "preview", anim, "-o", tmp_path / "nowhere" / "p.png")
    assert code == 2
    one_line(err, "no such folder")

    demo = bundled_path("animations/demo.yaml")                            # named as bundled, wherever installed
    code, _, err = run(capsys, "preview", demo, "-o", tmp_path / "p.png", "--robot", ROBOTS / "head.yaml")
    assert code == 2
    line = demo.read_text().splitlines().index("  - t: 0.0") + 2           # the first key's pose entry
    one_line(err, f"demo.yaml (bundled):{line}:12:", "has no joint 'base'")

    code, _, err = run(capsys, "preview", anim)
    assert code == 2
    one_line(err, "preview:", "-o/--output")
    assert not list(tmp_path.iterdir())


def test_what_playback_adds_is_drawn_as_check_reports_it(tmp_path, capsys):
    # Ends at 160° moving at 90°/s: played once it eases out; looped, the join back to 0 swings past 170°
    # (check: "position reaches 183.x deg in the loop join after t = 2.000 s").
    anim = tmp_path / "join.yaml"
    anim.write_text("interpolation: hermite\nkeyframes:\n"
                    "  - {t: 0, pose: {base: 0}, tangent: {base: 0}}\n"
                    "  - {t: 2, pose: {base: 160}, tangent: {base: 90}}\n")
    robot = ROBOTS / "arm.yaml"
    once = rows_of(preview_figure(anim, robot, dpi=LOW_DPI))[0]
    assert not lines(once[0], "played:") and not lines(once[0], "violation:")
    out_line = lines(once[1], "played:easing out")                # the clock slows to rest at the last key
    (ln,) = out_line
    t, v = ln.get_xydata().T
    assert t.min() < 2.0 and t.max() == pytest.approx(2.0) and v[-1] == pytest.approx(0.0, abs=1e-9)
    own = compile_animation(load_animation(anim)).sample(np.array([t[0]]), 1)[0, 0]
    assert v[0] == pytest.approx(own, rel=1e-6) and abs(v).max() <= abs(own) + 1e-6   # from the curve's speed

    code, out, _ = run(capsys, "check", anim, "--robot", robot, "--loop", "2")
    assert code == 1 and "loop join" in out
    looped = rows_of(preview_figure(anim, robot, dpi=LOW_DPI, loops=2))[0]
    (join,) = lines(looped[0], "played:loop join")
    t, q = join.get_xydata().T
    assert t[0] == pytest.approx(2.0) and q[0] == pytest.approx(160.0) and q[-1] == pytest.approx(0.0, abs=1e-9)
    peak = re.search(r"position reaches (\d+\.\d) deg in the loop join", out).group(1)
    assert q.max() == pytest.approx(float(peak), abs=0.1)         # the swing check names, drawn
    assert lines(looped[1], "played:easing out")                 # at the end of the second pass
    forever = rows_of(preview_figure(anim, robot, dpi=LOW_DPI, loops=0))[0]
    assert lines(forever[0], "played:loop join") and not lines(forever[1], "played:easing out")
    (cross,) = lines(looped[0], "violation:position")             # on the join, at its peak
    assert cross.get_xydata()[0] == pytest.approx((t[np.argmax(q)], q.max()))
    texts = [a.get_text() for ax in looped for a in ax.texts]
    assert any("in the loop join after 2.00 s: beyond max 170" in x for x in texts), texts
    code, _, _ = run(capsys, "preview", anim, "-o", tmp_path / "j.png", "--robot", robot, "--loop", "2")
    assert code == 0 and (tmp_path / "j.png").stat().st_size > 0


STILL = """name: still
keyframes:
  - {t: 0.0, pose: {base: 0, wrist_roll: 0, gripper: 20, shoulder: 10}}
  - {t: 1.5, pose: {base: 45, wrist_roll: 0, gripper: 20, shoulder: 10.0000005}, ease: in_out}
  - {t: 3.0, pose: {base: 0, wrist_roll: 0, gripper: 20, shoulder: 10}}
"""


def test_a_joint_that_does_not_move_gets_a_fixed_span_and_readable_labels(tmp_path):
    # wrist_roll, gripper and shoulder (5e-7 deg: rounding, not motion) stand still while the base waves;
    # the base's motion puts ~1e-4 N·m on the wrist: drawn near zero, not filling its row.
    anim = tmp_path / "still.yaml"
    anim.write_text(STILL)
    fig = preview_figure(anim, ROBOTS / "arm.yaml")
    rows = rows_of(fig)
    names = [ax.get_ylabel().split("\n")[0] for ax, *_ in rows.values()]
    assert names == ["base", "wrist_roll", "gripper", "shoulder"]
    for r, value in ((1, 0.0), (2, 20.0), (3, 10.00000025)):
        position, velocity, torque = rows[r]
        assert position.get_ylim() == pytest.approx((value - 1.0, value + 1.0), abs=1e-6)
        assert velocity.get_ylim() == pytest.approx((-1.0, 1.0))
        low, high = torque.get_ylim()
        needed = lines(torque, "torque")[0].get_ydata()
        assert high - low >= 0.2 * 4.1 and low < needed.min() <= needed.max() < high
    base = rows[0][0]
    assert base.get_ylim()[1] - base.get_ylim()[0] == pytest.approx(45 * 1.16)    # a moving joint: padded
    assert_labels_readable(fig)
