"""Broken tangents: `tangent: {joint: [in, out]}` on a hermite key arrives with one slope and leaves with another.

The oracle is scipy's CubicHermiteSpline, built segment by segment with each segment's own end slopes (the
slope leaving its first key, the slope arriving at its second), which is what a broken tangent means.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.interpolate import CubicHermiteSpline

from servotween.controller.cli.main import main
from servotween.controller.document.animation import load_animation
from servotween.controller.document.compile import compile_animation

FILE = """interpolation: hermite
keyframes:
  - {t: 0, pose: {a: 0, b: 1}, tangent: {a: 3}}
  - {t: 0.7, pose: {a: 10, b: 2}, tangent: {a: [20, -5], b: [1, 1]}}
  - {t: 2, pose: {a: 4, b: 0}, tangent: {a: [-2, 6]}}
  - {t: 2.5, pose: {a: 4, b: 3}, tangent: {a: 0}}
"""


def motion_of(tmp_path, text: str):
    path = tmp_path / "a.yaml"
    path.write_text(text)
    return compile_animation(load_animation(path))


def segment_oracle(x, y, leave, arrive):
    """The piecewise curve whose segment i is the cubic Hermite from (x_i, y_i, leave_i) to
    (x_{i+1}, y_{i+1}, arrive_{i+1})."""
    parts = [CubicHermiteSpline(x[i:i + 2], y[i:i + 2], [leave[i], arrive[i + 1]]) for i in range(len(x) - 1)]

    def f(t):
        i = np.clip(np.searchsorted(x, t, side="right") - 1, 0, len(parts) - 1)
        return np.array([parts[k](tt) for k, tt in zip(i, t)])
    return f


def test_each_segment_takes_its_own_end_slopes(tmp_path):
    motion = motion_of(tmp_path, FILE)
    x = np.array([0, 0.7, 2, 2.5])
    t = np.linspace(0, 2.5, 1001)
    a = segment_oracle(x, np.array([0, 10, 4, 4.0]), leave=[3, -5, 6, 0], arrive=[3, 20, -2, 0])
    np.testing.assert_allclose(motion.sample(t)[:, 0], a(t), atol=1e-12, rtol=0)
    # b: [1, 1] is the same as 1; its first and last keys take the Catmull-Rom slopes' end rule (zero)
    b = segment_oracle(x, np.array([1, 2, 0, 3.0]), leave=[0, 1, (3 - 2) / 1.8, 0], arrive=[0, 1, (3 - 2) / 1.8, 0])
    np.testing.assert_allclose(motion.sample(t)[:, 1], b(t), atol=1e-12, rtol=0)


def test_a_broken_key_is_a_corner_in_velocity(tmp_path):
    motion = motion_of(tmp_path, FILE)
    before, after = np.nextafter(0.7, 0), np.nextafter(0.7, 1)
    assert motion.sample(before)[0] == pytest.approx(10) and motion.sample(after)[0] == pytest.approx(10)
    assert motion.sample(before, 1)[0] == pytest.approx(20) and motion.sample(after, 1)[0] == pytest.approx(-5)


def test_on_a_segment_of_another_method_only_the_hermite_sides_count(tmp_path):
    motion = motion_of(tmp_path, """interpolation: hermite
keyframes:
  - {t: 0, pose: {a: 0}}
  - {t: 1, pose: {a: 10}, tangent: {a: [20, -5]}, interpolation: linear}
  - {t: 2, pose: {a: 0}}
""")
    assert motion.sample(np.nextafter(1.0, 0), 1)[0] == pytest.approx(20)      # the hermite segment arrives
    assert motion.sample(1.5, 1)[0] == pytest.approx(-10)                       # the linear one leaves


def test_a_held_end_notes_only_the_side_next_to_the_hold(tmp_path):
    motion = motion_of(tmp_path, """interpolation: hermite
keyframes:
  - {t: 0, pose: {b: 0}}
  - {t: 1, pose: {a: 0, b: 1}, tangent: {a: [7, 0]}}
  - {t: 2, pose: {a: 5, b: 0}, tangent: {a: [0, 9]}}
  - {t: 3, pose: {b: 2}}
""")
    assert not [w for w in motion.warnings if "tangent" in w]       # the in of the first, the out of the last
    motion = motion_of(tmp_path, """interpolation: hermite
keyframes:
  - {t: 0, pose: {b: 0}}
  - {t: 1, pose: {a: 0, b: 1}, tangent: {a: [0, 7]}}
  - {t: 2, pose: {a: 5, b: 0}}
  - {t: 3, pose: {b: 2}}
""")
    notes = [w for w in motion.warnings if "tangent" in w]
    assert len(notes) == 1 and "tangent at t = 1 s has no effect" in notes[0]


def test_check_names_the_broken_tangent_as_the_cause_of_the_jump(tmp_path, capsys):
    path = tmp_path / "broken.yaml"
    path.write_text("""interpolation: hermite
keyframes:
  - {t: 0, pose: {base: 0}}
  - {t: 1, pose: {base: 10}, tangent: {base: [20, -5]}}
  - {t: 2, pose: {base: 0}}
""")
    code = main(["check", str(path), "--robot", "arm"])
    out = capsys.readouterr().out
    assert code == 1
    line = out.splitlines()[0]
    assert line.startswith(f"{path}:4: joint 'base': velocity jumps by -25 deg/s at t = 1.000 s")
    assert "the key's tangent is broken on purpose, [in, out] = [20, -5] deg/s: one slope for both removes it" in line
    assert "`ease: in_out` on this key removes it" in line
