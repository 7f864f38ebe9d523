"""`play --from T --to T` plays a section of an animation (animation time): a blend-in to the pose at T_from, the
curve from there (eased in where it moves), to the pose at T_to (eased out), `--loop` through the loop join;
`check --from --to` checks exactly that section, as play does before anything moves; bad times are one line."""

from __future__ import annotations

import numpy as np
import pytest

from servotween.controller.document.bundled import bundled_path
from servotween.controller.document.animation import load_animation
from servotween.controller.document.compile import compile_animation

from _telemetry import read_telemetry
from _cli import run

TWO = ("keyframes:\n"
       "  - {t: 0, pose: {base: 0, shoulder: 0}, ease: out}\n"
       "  - {t: 2, pose: {base: 60, shoulder: 20}}\n"
       "  - {t: 3, pose: {base: 100, shoulder: 30}}\n"
       "  - {t: 3.4, pose: {base: 160, shoulder: 30}, ease: in}\n")
"""Within the arm's limits up to t = 3 s, beyond them (base at 250 °/s) in the last 0.4 s."""


@pytest.fixture
def two(tmp_path):
    path = tmp_path / "two.yaml"
    path.write_text(TWO)
    return path


def targets(path) -> np.ndarray:
    """The base and shoulder targets (deg), one row per tick."""
    header, rows, _ = read_telemetry(path)
    return rows[:, [header.index("base.target"), header.index("shoulder.target")]]


def test_check_and_play_take_the_section_alone(capsys, two, tmp_path):
    code, out, _ = run(capsys, "check", two)
    assert code == 1 and "at t = 3.1" in out
    code, out, _ = run(capsys, "check", two, "--from", 0.5, "--to", 3)
    assert code == 0 and "ok on arm (2 joints, 2.500 s" in out and "section 0.5 to 3 s (animation time)" in out
    assert "eases in over" in out and "eases out over" in out       # moving at both ends
    assert run(capsys, "play", two, "--fast")[0] == 1                # all of it: refused, as check says
    telemetry = tmp_path / "t.csv"
    code, out, err = run(capsys, "play", two, "--from", 0.5, "--to", 3, "--fast", "--telemetry", telemetry)
    assert code == 0 and "warning" not in err, err
    assert "playing two [0.5 to 3 s]: 2.50 s" in out
    motion = compile_animation(load_animation(two))
    got = targets(telemetry)
    start, end = motion.sample(0.5), motion.sample(3.0)
    np.testing.assert_allclose(got[-1], end, atol=1e-3)               # stops on the pose at T_to
    reached = np.flatnonzero(np.all(np.abs(got - start) < 1e-3, axis=1))
    assert reached.size and reached[0] > 1                            # blended in from rest to the pose at T_from
    played = got[reached[-1]:]
    assert played[:, 0].min() >= start[0] - 1e-3 and played[:, 0].max() <= end[0] + 1e-3   # never past the section
    # on the section's own path: every target after the blend-in is a pose of the curve between the two times
    t = np.linspace(0.5, 3.0, 5001)
    path = motion.sample(t)
    nearest = np.abs(played[:, None, 0] - path[None, :, 0]).argmin(axis=1)
    np.testing.assert_allclose(played[:, 1], path[nearest, 1], atol=0.05)


def test_loop_loops_the_section_through_the_join(capsys, two, tmp_path):
    telemetry = tmp_path / "loop.csv"
    code, out, err = run(capsys, "play", two, "--from", 1, "--to", 3, "--loop", 2, "--fast", "--telemetry",
                         telemetry)
    assert code == 0 and "warning" not in err, err
    assert out.count("loop 1 done") == 1
    motion = compile_animation(load_animation(two))
    got = targets(telemetry)
    start, end = motion.sample(1.0), motion.sample(3.0)
    begin = np.flatnonzero(np.all(np.abs(got - start) < 1e-3, axis=1))[0]     # blended in to it, at rest
    np.testing.assert_allclose(got[-1], end, atol=1e-3)                        # eased out on it, at rest
    # in between: the end of the first pass, the join back, the start of the second, each passed by moving (at
    # most one tick, 0.3°, away)
    distance = lambda pose: np.abs(got - pose).max(axis=1)                    # noqa: E731
    first_end = begin + int(np.argmin(distance(end)[begin:len(got) // 2]))
    again = first_end + int(np.argmin(distance(start)[first_end:]))
    assert distance(end)[first_end] < 0.5 and distance(start)[again] < 0.5
    assert begin < first_end < again < len(got) - 1
    assert got[begin:, 0].min() >= min(start[0], end[0]) - 5.0           # the join stays near the section


def test_a_section_of_the_part_beyond_the_limits_is_refused_as_check_says(capsys, two):
    code, out, _ = run(capsys, "check", two, "--from", 2.5)
    assert code == 1 and "section 2.5 to 3.4 s" in out
    code, _, err = run(capsys, "play", two, "--from", 2.5, "--fast")
    assert code == 1 and "not played: --retime" in err
    code, out, err = run(capsys, "play", two, "--from", 2.5, "--fast", "--retime")
    assert code == 0 and "playing it retimed" in err and "warning" not in err.replace("playing it retimed", "")


@pytest.mark.parametrize("flags, message", [
    (["--from", 3, "--to", 2], "--from 3 --to 2: expected --from before --to (a section of the animation, from 0 "
                               "to 3.4 s, animation time)"),
    (["--from", 3.4], "--from 3.4 --to 3.4: expected --from before --to"),
    (["--from", -1], "--from -1: outside the animation, whose keys run from 0 to 3.4 s (animation time)"),
    (["--to", 9], "--to 9: outside the animation, whose keys run from 0 to 3.4 s (animation time)"),
    (["--from", "two"], "play: argument --from: expected a time in seconds, got 'two'"),
    (["--to", "inf"], "play: argument --to: expected a finite time in seconds, got 'inf'"),
])
def test_bad_section_times_are_one_line_errors(capsys, two, flags, message):
    code, out, err = run(capsys, "play", two, "--fast", *flags)
    assert code == 2 and out == ""
    assert err.strip().splitlines() == [f"servotween: {message}"] or err.strip().startswith(f"servotween: {message}")
    assert len(err.strip().splitlines()) == 1


def test_check_refuses_a_section_where_it_means_nothing(capsys, two, tmp_path):
    code, _, err = run(capsys, "check", two, "--from", 1, "--fix", "-o", tmp_path / "f.yaml")
    assert code == 2 and "--fix retimes the whole file: not with --from/--to" in err
    code, _, err = run(capsys, "check", two, "--from", 1, "--robot", "none")
    assert code == 2 and "not with --robot none" in err


def test_a_rotation_channels_section_plays_within_it(capsys, tmp_path):
    # head_look's slerp turns a corner at each (eased) key; a section between keys plays on the head
    path = bundled_path("animations/head_look.yaml")
    motion = compile_animation(load_animation(path))
    keys = motion.key_times
    a, b = float(keys[1] + 0.3), float(keys[3] - 0.2)
    code, out, _ = run(capsys, "check", path, "--from", a, "--to", b)
    assert code == 0 and "ok on head" in out
    telemetry = tmp_path / "h.csv"
    code, _, err = run(capsys, "play", path, "--from", a, "--to", b, "--fast", "--telemetry", telemetry)
    assert code == 0 and "warning" not in err, err
    header, rows, _ = read_telemetry(telemetry)
    cols = [header.index(f"{j}.target") for j in ("neck_yaw", "neck_pitch", "neck_roll")]
    np.testing.assert_allclose(rows[-1, cols], motion.sample(b), atol=1e-3)


def test_a_section_ending_at_a_step_keeps_the_step():
    anim = load_animation(bundled_path("animations/violation_demo.yaml"))
    motion = compile_animation(anim)
    t0, t1 = motion.key_times[0], motion.key_times[2]
    part = motion.section(t0, t1)
    assert part.span == (t0, t1) and part.key_times.tolist() == motion.key_times[:3].tolist()
    t = np.linspace(t0, t1, 777)
    np.testing.assert_array_equal(part.sample(t), motion.sample(t))
    assert part.duration == t1 - t0
    with pytest.raises(ValueError, match="a section needs"):
        motion.section(t1, t0)


def test_live_edits_keep_playing_the_section(tmp_path):
    """A real-time play of a section while the test edits the animation: an edit applies to the same section; a
    version whose keys no longer reach --to is rejected in one line, playing on."""
    import signal
    import subprocess
    import sys

    from test_live_play import Lines, edit

    anim = tmp_path / "two.yaml"
    anim.write_text(TWO)
    copy = tmp_path / "arm.yaml"
    copy.write_text(bundled_path("robots/arm.yaml").read_text())
    proc = subprocess.Popen([sys.executable, "-m", "servotween.controller.cli", "play", str(anim), "--robot",
                             str(copy), "--from", "0.5", "--to", "3", "--loop", "0"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    stdout, stderr = Lines(proc.stdout), Lines(proc.stderr)
    try:
        stdout.wait_for("playing two [0.5 to 3 s]", timeout=30)
        edit(anim, "pose: {base: 60, shoulder: 20}", "pose: {base: 50, shoulder: 20}")
        stdout.wait_for("animation: keyframes[1].pose.base 60 -> 50")
        edit(anim, "{t: 3, pose", "{t: 2.5, pose")
        edit(anim, "{t: 3.4, pose", "{t: 2.9, pose")
        stderr.wait_for("--to 3: outside the animation, whose keys run from 0 to 2.9 s")
        proc.send_signal(signal.SIGINT)
        proc.wait(timeout=30)
    finally:
        proc.kill()
    assert proc.returncode == 130
    rejected = [e for e in stderr.drain() if "outside the animation" in e]
    assert rejected and rejected[0].startswith(f"servotween: {anim}: --to 3:") and "not applied" in rejected[0]
