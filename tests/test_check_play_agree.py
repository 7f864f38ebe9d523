"""`play` runs `check --robot`'s check before anything moves, and `check` checks what `play` will do.

- An animation beyond a position limit is refused (exit 1, check's lines, the flags that would play it);
  one beyond velocity, acceleration or torque too, unless --retime or --clamp.
- check covers what playback adds: the stop at the end of a curve that still moves there (played once),
  the start of one that leaves its first key moving, and with --loop the join; play does exactly that.
- play's warnings and check's lines use one time base, the animation's, and name it.
"""

from __future__ import annotations

import re

import numpy as np
import pytest

from servotween.controller.document.bundled import bundled_path

from _telemetry import read_telemetry
from _cli import run

ARM = str(bundled_path("robots/arm.yaml"))
FAST = """# Too fast for the elbow (and the shoulder): beyond velocity, acceleration and torque, within position.
interpolation: pchip
keyframes:
  - t: 0
    pose: {shoulder: 0, elbow: 0, gripper: 0}
  - t: 0.7
    pose: {shoulder: 60, elbow: -30, gripper: 55}
  - t: 1.2
    pose: {shoulder: 60, elbow: -120, gripper: 55}
  - t: 3.0
    pose: {shoulder: 0, elbow: 0, gripper: 0}
"""
LIMITS = {"base": (170.0, 180.0, 900.0), "elbow": (130.0, 150.0, 750.0)}   # max, velocity, acceleration


def write(tmp_path, name, text):
    path = tmp_path / name
    path.write_text(text)
    return path


# ------------------------------------------------------------------------------------ play refuses

@pytest.mark.parametrize("typo", ["1000", "1e5", "1e9"])
def test_a_mistyped_value_is_refused_before_anything_moves(tmp_path, capsys, typo):
    # Before: 60.97 s of playing, the arm swinging to -170° first, exit 0 ("outcome: done").
    anim = write(tmp_path, "typo.yaml", f"keyframes:\n  - {{t: 0, pose: {{base: 0}}}}\n"
                                        f"  - {{t: 1, pose: {{base: {typo}}}}}\n")
    telemetry = tmp_path / "t.csv"
    code, out, err = run(capsys, "play", anim, "--fast", "--telemetry", telemetry)
    assert code == 1
    assert out == "" and not telemetry.exists()             # nothing played, nothing written
    assert re.search(r"joint 'base': position reaches \S+ deg at t = 1\.000 s \(animation time\), "
                     r"beyond max 170 deg", err)
    last = err.strip().splitlines()[-1]
    assert last.startswith(f"servotween: {anim}: not played: --clamp plays it") and "position" in last


def test_the_refusal_shows_checks_lines_and_the_flags_that_would_play_it(tmp_path, capsys):
    fast = write(tmp_path, "fast.yaml", FAST)
    code, out, _ = run(capsys, "check", fast, "--robot", ARM)
    assert code == 1
    code, _, err = run(capsys, "play", fast, "--fast")
    assert code == 1
    lines = err.strip().splitlines()
    assert lines[:-1] == out.strip().splitlines()          # the same check, the same lines
    assert "--retime plays it slowed where needed" in lines[-1] and "--clamp" in lines[-1]
    assert re.search(r"\+\d+\.\d{3} s, \+\d+ %", lines[-1])  # how much longer --retime makes it


def test_retime_plays_it_slowed_where_needed_and_within_the_limits(tmp_path, capsys):
    telemetry = tmp_path / "t.csv"
    code, _, err = run(capsys, "play", write(tmp_path, "fast.yaml", FAST), "--fast", "--retime",
                       "--telemetry", telemetry)
    assert code == 0, err
    assert re.search(r"playing it retimed, \d+ of \d+ segments slowed: 3\.000 s -> \d+\.\d{3} s", err)
    assert "commands limited" not in err                   # the filter had nothing to limit
    header, rows, _ = read_telemetry(telemetry)
    assert rows[-1, 0] > 3.5                               # longer than the 3 s as written


def test_clamp_plays_it_through_the_filter_with_checks_lines_as_warnings(tmp_path, capsys):
    fast = write(tmp_path, "fast.yaml", FAST)
    code, _, err = run(capsys, "play", fast, "--fast", "--clamp")
    assert code == 0
    assert f"servotween: warning: {fast}:6: joint 'elbow': velocity reaches -253.6 deg/s" in err   # the key at 0.7 s
    assert "playing it through the safety filter (--clamp)" in err


def test_retime_cannot_fix_a_position_beyond_a_limit(tmp_path, capsys):
    anim = write(tmp_path, "far.yaml", "keyframes:\n  - {t: 0, pose: {base: 0}}\n  - {t: 1, pose: {base: 175}}\n")
    code, out, err = run(capsys, "play", anim, "--fast", "--retime")
    assert code == 1 and out == ""
    assert "retiming cannot fix a position beyond a limit" in err.strip().splitlines()[-1]
    assert run(capsys, "play", anim, "--fast", "--retime", "--clamp")[0] == 0


# ------------------------------------------------------------------------- check checks what play does

PERIODIC = """interpolation: {method: cubic_spline, boundary: periodic}
keyframes:
  - {t: 0, pose: {base: 0}}
  - {t: 1, pose: {base: 30}}
  - {t: 2, pose: {base: 0}}
  - {t: 3, pose: {base: -30}}
  - {t: 4, pose: {base: 0}}
"""


def test_a_periodic_spline_played_once_stops_on_its_last_key_within_the_limits(tmp_path, capsys):
    # It still moves at 47°/s at t = 4. Before: check said ok, play braked at -4104°/s² (warned, past the key).
    anim = write(tmp_path, "periodic.yaml", PERIODIC)
    code, out, _ = run(capsys, "check", anim, "--robot", ARM)
    assert code == 0 and "eases in over" in out and "eases out over" in out
    telemetry = tmp_path / "t.csv"
    code, _, err = run(capsys, "play", anim, "--fast", "--telemetry", telemetry)
    assert code == 0 and "warning" not in err
    header, rows, _ = read_telemetry(telemetry)
    base = rows[:, header.index("base.cmd")]
    dt = np.diff(rows[:, 0])
    v = np.diff(base) / dt
    a = np.diff(v) / dt[1:]
    assert base[-1] == 0.0 and abs(v[-1]) < 0.1           # on the last key, at rest
    assert base.max() <= 30.0 + 1e-4 and base.min() >= -30.0 - 1e-4
    assert np.abs(a).max() <= 900.0                       # the stop is within the limit


def test_check_loop_checks_the_join_that_play_loop_plays(tmp_path, capsys):
    # Ends at 160° moving at 90°/s: played once it eases out; looped, the join back to 0 swings past 170°.
    anim = write(tmp_path, "join.yaml", "interpolation: hermite\nkeyframes:\n"
                                        "  - {t: 0, pose: {base: 0}, tangent: {base: 0}}\n"
                                        "  - {t: 2, pose: {base: 160}, tangent: {base: 90}}\n")
    assert run(capsys, "check", anim, "--robot", ARM)[0] == 0
    code, out, _ = run(capsys, "check", anim, "--robot", ARM, "--loop", "2")
    assert code == 1
    assert re.search(r"joint 'base': position reaches 183\.\d deg in the loop join after t = 2\.000 s "
                     r"\(animation time\), beyond max 170 deg", out)
    assert "2 loops" in out and "loop join" in out.strip().splitlines()[-1]
    assert run(capsys, "play", anim, "--fast")[0] == 0
    code, _, err = run(capsys, "play", anim, "--fast", "--loop", "2")
    assert code == 1 and "in the loop join after t = 2.000 s (animation time)" in err
    assert "retiming cannot fix a position beyond a limit" in err


def test_check_at_a_speed_is_what_play_at_that_speed_refuses(tmp_path, capsys):
    anim = write(tmp_path, "nod.yaml", "keyframes:\n  - {t: 0, pose: {base: 0}, ease: in_out}\n"
                                       "  - {t: 1, pose: {base: 90}, ease: in_out}\n")
    assert run(capsys, "check", anim, "--robot", ARM)[0] == 0          # 169°/s at its fastest
    code, out, _ = run(capsys, "check", anim, "--robot", ARM, "--speed", "2")
    assert code == 1 and "velocity reaches 337.5 deg/s" in out and "speed 2" in out
    code, _, err = run(capsys, "play", anim, "--fast", "--speed", "2")
    assert code == 1 and "velocity reaches 337.5 deg/s" in err


# ------------------------------------------------------------------------------------ one time base

def test_play_warnings_and_check_lines_name_the_same_animation_time(tmp_path, capsys):
    # A spline keyed at the elbow's 130° limit overshoots it just before t = 1.6 s (animation time). Before:
    # check said "at t = 1.574 s", play said "at 1.83 s" (seconds since the start, blend-in included).
    anim = write(tmp_path, "overshoot.yaml", """
interpolation: {method: cubic_spline, boundary: natural}
keyframes:
  - {t: 0.0, pose: {elbow: 0}}
  - {t: 0.8, pose: {elbow: 90}}
  - {t: 1.6, pose: {elbow: 130}}
  - {t: 2.2, pose: {elbow: 100}}
  - {t: 3.0, pose: {elbow: 0}}
""")
    _, out, _ = run(capsys, "check", anim, "--robot", ARM)
    t_check = float(re.search(r"joint 'elbow': position reaches \S+ deg at t = (\S+) s \(animation time\)",
                              out).group(1))
    code, _, err = run(capsys, "play", anim, "--fast", "--clamp")
    assert code == 0
    t_play = float(re.search(r"joint 'elbow': desired position \S+ deg above the limit 130 deg at t = (\S+) s "
                             r"\(animation time\)", err).group(1))
    # play warns at the first tick beyond the limit, check names the worst point (1.574 s): the same bump
    assert t_check == pytest.approx(1.574, abs=1e-3)
    assert t_check - 0.05 <= t_play <= t_check + 0.01
